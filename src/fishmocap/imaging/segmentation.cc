#include "fishmocap/imaging/segmentation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

constexpr double kMadToSigma = 1.4826;  // σ / MAD for Gaussian noise
// Parts of a blob fainter than this fraction of its contrast (the median of
// its core, Segment) are not foreground: translucent fins are kept,
// compression artefacts around a moving fish are not.
constexpr double kFaintestPart = 0.25;
// A frame's noise is measured at least this many pixels away from its blobs
// (their blurred edges), and only from at least kMinNoisePixels pixels.
constexpr int kNoiseMargin = 3;
constexpr int64_t kMinNoisePixels = 1000;

cv::Mat Wrap(const Image8& image) {
  return cv::Mat(image.height, image.width, CV_8UC(image.channels), const_cast<uint8_t*>(image.data.data()));
}

// difference = per pixel the largest channel of |frame − background| (8-bit,
// one channel); `scratch` holds the per-channel differences of colour frames.
void MaxChannelDifference(const cv::Mat& frame, const cv::Mat& background, cv::Mat* scratch, cv::Mat* difference) {
  if (frame.channels() == 1) {
    cv::absdiff(frame, background, *difference);
    return;
  }
  cv::absdiff(frame, background, *scratch);
  difference->create(frame.rows, frame.cols, CV_8UC1);
  const int channels = frame.channels();
  for (int y = 0; y < frame.rows; ++y) {
    const uint8_t* in = scratch->ptr<uint8_t>(y);
    uint8_t* out = difference->ptr<uint8_t>(y);
    for (int x = 0; x < frame.cols; ++x, in += channels) {
      uint8_t largest = in[0];
      for (int c = 1; c < channels; ++c) largest = std::max(largest, in[c]);
      out[x] = largest;
    }
  }
}

// The `fraction` quantile (0 … 1) of a histogram of integer values,
// interpolated within its bin (values spread over [k − ½, k + ½)), so that
// quantised noise does not give 0.
double InterpolatedQuantile(const std::array<int64_t, 256>& histogram, double fraction) {
  int64_t total = 0;
  for (int64_t count : histogram) total += count;
  const double wanted = fraction * static_cast<double>(total);
  int64_t below = 0;
  for (int k = 0; k < 256; ++k) {
    if (histogram[k] > 0 && below + histogram[k] >= wanted) {
      const double lower = std::max(0.0, k - 0.5);  // |differences| start at 0
      const double width = k == 0 ? 0.5 : 1.0;
      return lower + width * (wanted - below) / histogram[k];
    }
    below += histogram[k];
  }
  return 0.0;
}

double InterpolatedMedian(const std::array<int64_t, 256>& histogram) { return InterpolatedQuantile(histogram, 0.5); }

// Clears the pixels p of `above` (a mask over `box`, a rectangle of `frame`)
// whose `difference` (over `frame`) is at most half the contrast of
// p's 3×3 neighbourhood: the largest, over p and its neighbours q (clipped to
// the frame), of the largest channel of |frame(q) − background(p)|. This
// contrast is measured against p's own background, not q's, so that a
// textured background (gravel seen from above) does not make p look faint
// beside a neighbour whose background differs more from the fish.
void DropPixelsFainterThanHalfTheirNeighbourhood(const cv::Mat& frame, const cv::Mat& background,
                                                 const cv::Mat& difference, const cv::Rect& box, cv::Mat* above) {
  const int channels = frame.channels();
  for (int y = 0; y < box.height; ++y) {
    const int v = box.y + y;
    const uint8_t* own = background.ptr<uint8_t>(v);
    const uint8_t* differences = difference.ptr<uint8_t>(v);
    uint8_t* keep = above->ptr<uint8_t>(y);
    for (int x = 0; x < box.width; ++x) {
      if (keep[x] == 0) continue;
      const int u = box.x + x;
      const int twice = 2 * differences[u];
      bool faint = false;
      for (int nv = std::max(v - 1, 0); nv <= std::min(v + 1, frame.rows - 1) && !faint; ++nv) {
        const uint8_t* row = frame.ptr<uint8_t>(nv);
        for (int nu = std::max(u - 1, 0); nu <= std::min(u + 1, frame.cols - 1) && !faint; ++nu) {
          for (int c = 0; c < channels; ++c) {
            faint = faint || std::abs(row[nu * channels + c] - own[u * channels + c]) >= twice;
          }
        }
      }
      if (faint) keep[x] = 0;
    }
  }
}

// Fills the background regions not connected to the mask's border.
void FillHoles(cv::Mat* mask) {
  cv::Mat padded;
  cv::copyMakeBorder(*mask, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::floodFill(padded, cv::Point(0, 0), cv::Scalar(128), nullptr, cv::Scalar(0), cv::Scalar(0), 4);
  cv::Mat inner = padded(cv::Rect(1, 1, mask->cols, mask->rows));
  *mask = (inner != 128);
}

// BackgroundModel::FromFrames takes the medians in blocks of kLanes values,
// sorted per value by odd-even transposition (a sorting network, so the
// lanes run side by side in SIMD registers): the median of the values and of
// their deviations from it, exactly. Beyond kNetworkFrames frames (the
// network grows with their square) each value is selected on its own.
constexpr size_t kLanes = 64;
constexpr size_t kNetworkFrames = 48;
// The image's noise level is counted in every kHistogramStride-th block.
constexpr size_t kHistogramStride = 4;

// Sorts `count` rows of kLanes values (rows[i · kLanes + lane]) per lane far
// enough for the median: in full up to kNetworkFrames rows; beyond, only the
// middle row (count odd) or the two middle rows (count even) are set.
void SortLanes(uint8_t* rows, size_t count) {
  using Vector16 = uint8_t __attribute__((vector_size(16)));
  if (count > kNetworkFrames) {
    std::vector<uint8_t> one(count);
    for (size_t lane = 0; lane < kLanes; ++lane) {
      for (size_t i = 0; i < count; ++i) one[i] = rows[i * kLanes + lane];
      std::nth_element(one.begin(), one.begin() + (count - 1) / 2, one.end());
      if (count % 2 == 1) {
        rows[(count / 2) * kLanes + lane] = one[count / 2];
      } else {  // both middle values: the upper is the smallest above the lower
        rows[(count / 2 - 1) * kLanes + lane] = one[count / 2 - 1];
        rows[(count / 2) * kLanes + lane] = *std::min_element(one.begin() + count / 2, one.end());
      }
    }
    return;
  }
  for (size_t pass = 0; pass < count; ++pass) {
    for (size_t i = pass % 2; i + 1 < count; i += 2) {
      for (size_t lane = 0; lane < kLanes; lane += sizeof(Vector16)) {
        Vector16 a, b;
        std::memcpy(&a, rows + i * kLanes + lane, sizeof(a));
        std::memcpy(&b, rows + (i + 1) * kLanes + lane, sizeof(b));
        const Vector16 low = a < b ? a : b, high = a < b ? b : a;
        std::memcpy(rows + i * kLanes + lane, &low, sizeof(low));
        std::memcpy(rows + (i + 1) * kLanes + lane, &high, sizeof(high));
      }
    }
  }
}

// Adds to `blob_mask` (over `box`, a rectangle of the window) the pixels
// around detected blob `label` (of `labels`, over the window) that the median
// method keeps as foreground (Segmenter::SegmentWindows): those whose
// `difference` exceeds `threshold` and a quarter of the blob's contrast
// (kFaintestPart), not fainter than half their neighbourhood
// (DropPixelsFainterThanHalfTheirNeighbourhood), and connected to the blob.
// `frame` and `background` are the window's; `part_labels` is scratch.
void AddForegroundAroundBlob(const cv::Mat& frame, const cv::Mat& background, const cv::Mat& difference,
                             const cv::Mat& threshold, const cv::Mat& labels, int label, const cv::Rect& box,
                             cv::Mat* part_labels, cv::Mat* blob_mask) {
  // The blob's contrast: the median difference of its core, the pixels
  // that differ at least kFaintestPart as much as its strongest (the
  // 99 % quantile). Noise above a low threshold (compressed video's
  // blocks near a moving fish, a few levels where the fish differs by
  // a hundred) joins fish into one detected blob but not its core, so
  // it does not dilute the contrast that the fish's pixels are
  // measured against.
  std::array<int64_t, 256> contrast{};
  for (int y = box.y; y < box.y + box.height; ++y) {
    for (int x = box.x; x < box.x + box.width; ++x) {
      if (labels.at<int>(y, x) == label) ++contrast[difference.at<uint8_t>(y, x)];
    }
  }
  const int core_from = int(std::ceil(kFaintestPart * InterpolatedQuantile(contrast, 0.99)));
  std::array<int64_t, 256> core{};
  std::copy(contrast.begin() + core_from, contrast.end(), core.begin() + core_from);
  const double median_contrast = InterpolatedMedian(core);
  // `kept`: above the noise threshold and not fainter than half the
  // neighbourhood; `above`: those also above the blob's faintest part.
  cv::Mat kept = difference(box) > threshold(box);
  DropPixelsFainterThanHalfTheirNeighbourhood(frame, background, difference, box, &kept);
  cv::Mat above = (difference(box) > cv::max(threshold(box), kFaintestPart * median_contrast)) & kept;
  // And the ring of kept pixels around those: the blurred edge of a fin
  // paler than a quarter of the body, whose pixels mix the fin and the
  // background by its coverage, belongs to the fin.
  cv::Mat near_above;
  cv::dilate(above, near_above, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  above |= kept & near_above;
  // Of the pixels left, those connected to the detected blob.
  const int num_parts = cv::connectedComponents(above, *part_labels, 8, CV_32S);
  std::vector<bool> touches(num_parts, false);
  for (int y = 0; y < box.height; ++y) {
    for (int x = 0; x < box.width; ++x) {
      if (labels.at<int>(box.y + y, box.x + x) == label) touches[part_labels->at<int>(y, x)] = true;
    }
  }
  touches[0] = false;
  cv::Mat keep = cv::Mat::zeros(box.size(), CV_8UC1);
  for (int y = 0; y < box.height; ++y) {
    for (int x = 0; x < box.width; ++x) {
      if (touches[part_labels->at<int>(y, x)]) keep.at<uint8_t>(y, x) = 255;
    }
  }
  cv::bitwise_or(*blob_mask, keep, *blob_mask);
}

// Adds to `histogram` the `difference` of every pixel at least kNoiseMargin
// pixels away from the blobs of `blob_mask` (both over one window);
// `near_blob` is scratch.
void CountNoiseAwayFromBlobs(const cv::Mat& blob_mask, const cv::Mat& difference, cv::Mat* near_blob,
                             std::array<int64_t, 256>* histogram) {
  cv::dilate(blob_mask, *near_blob,
             cv::getStructuringElement(cv::MORPH_RECT, {2 * kNoiseMargin + 1, 2 * kNoiseMargin + 1}));
  for (int y = 0; y < blob_mask.rows; ++y) {
    const uint8_t* differences = difference.ptr<uint8_t>(y);
    const uint8_t* near = near_blob->ptr<uint8_t>(y);
    for (int x = 0; x < blob_mask.cols; ++x) (*histogram)[differences[x]] += near[x] == 0;
  }
}

// Moves the blobs `found` in `window` (window pixels) to image pixels and
// appends them to *blobs. Returns whether one touches a window edge that is
// not an edge of the image (width × height).
bool MoveBlobsToImage(const cv::Rect& window, int width, int height, std::vector<ObservedBlob>* found,
                      std::vector<ObservedBlob>* blobs) {
  bool any_touches = false;
  for (ObservedBlob& blob : *found) {
    const bool touches = (blob.min_u == 0 && window.x > 0) || (blob.min_v == 0 && window.y > 0) ||
                         (blob.max_u == window.width - 1 && window.br().x < width) ||
                         (blob.max_v == window.height - 1 && window.br().y < height);
    any_touches = any_touches || touches;
    for (Eigen::Vector2d& point : blob.points) point += Eigen::Vector2d(window.x, window.y);
    blob.min_u += window.x;
    blob.max_u += window.x;
    blob.min_v += window.y;
    blob.max_v += window.y;
    blobs->push_back(std::move(blob));
  }
  return any_touches;
}

}  // namespace

const char* BackgroundMethodName(BackgroundMethod method) {
  switch (method) {
    case BackgroundMethod::kMedian: return "median";
    case BackgroundMethod::kMog2: return "mog2";
    case BackgroundMethod::kKnn: return "knn";
  }
  return "?";
}

BackgroundMethod ParseBackgroundMethod(const std::string& name) {
  if (name == "median") return BackgroundMethod::kMedian;
  if (name == "mog2") return BackgroundMethod::kMog2;
  if (name == "knn") return BackgroundMethod::kKnn;
  FISHMOCAP_THROW("--background: expected median, mog2 or knn, got '" << name << "'");
}

const char* ColourUseName(ColourUse use) {
  switch (use) {
    case ColourUse::kAuto: return "auto";
    case ColourUse::kColour: return "colour";
    case ColourUse::kLuma: return "luma";
  }
  return "?";
}

ColourUse ParseColourUse(const std::string& name) {
  if (name == "auto") return ColourUse::kAuto;
  if (name == "colour") return ColourUse::kColour;
  if (name == "luma") return ColourUse::kLuma;
  FISHMOCAP_THROW("--colour: expected auto, colour or luma, got '" << name << "'");
}

void SegmentationOptions::Check() const {
  FISHMOCAP_REQUIRE(threshold >= 0 && threshold < 255) << "--threshold must be 0 (automatic) … 254 levels";
  FISHMOCAP_REQUIRE(noise_sigmas > 0) << "noise_sigmas must be > 0";
  FISHMOCAP_REQUIRE(min_blob_area >= 1) << "min_blob_area must be >= 1, got " << min_blob_area;
  FISHMOCAP_REQUIRE(window_growth >= 0) << "window_growth must be >= 0";
  FISHMOCAP_REQUIRE(full_frame_every >= 1) << "--full-frame-every must be >= 1, got " << full_frame_every;
}

BackgroundModel BackgroundModel::FromFrames(const std::vector<Image8>& frames, double noise_sigmas) {
  FISHMOCAP_CHECK(frames.size() >= 3) << "the background needs at least 3 frames, got " << frames.size();
  const int width = frames.front().width, height = frames.front().height, channels = frames.front().channels;
  for (const Image8& frame : frames) {
    FISHMOCAP_CHECK(frame.width == width && frame.height == height && frame.channels == channels)
        << "background frames must be of one size and channel count";
  }
  BackgroundModel model;
  model.background = Image8(width, height, channels);
  model.threshold = Image8(width, height, 1);
  // Noise from the deviations of the frames from the median: what a frame's
  // difference from the background shows where no fish is. Differences of
  // consecutive frames alone would not do: a video codec copies static blocks
  // from frame to frame until its next keyframe, so they are mostly 0 although
  // each group of pictures differs from the next. But one deviation is always
  // 0, which makes them too small for few frames, where the differences of
  // consecutive frames are right (unbiased for independent noise; for Gaussian
  // noise of deviation σ, |a − b| has median 0.6745 · √2 · σ). The image's
  // noise level is the larger of the two.
  const double kPairToSigma = kMadToSigma / std::sqrt(2.0);
  std::array<int64_t, 256> deviation_histogram{}, pair_histogram{};
  const size_t n = frames.size();
  // The medians are taken per value: per pixel and channel.
  const size_t num_pixels = static_cast<size_t>(width) * height;
  const size_t num_values = num_pixels * channels;
  std::vector<uint8_t> value_deviation_median(num_values);
  std::vector<uint8_t> values(n * kLanes), sorted(n * kLanes), deviations(n * kLanes);
  for (size_t begin = 0; begin < num_values; begin += kLanes) {
    const size_t lanes = std::min(kLanes, num_values - begin);
    for (size_t f = 0; f < n; ++f) {
      std::copy_n(frames[f].data.data() + begin, lanes, values.data() + f * kLanes);
      std::fill(values.data() + f * kLanes + lanes, values.data() + (f + 1) * kLanes, uint8_t{0});
    }
    // The image's noise level from every kHistogramStride-th block: plenty of
    // values, at a fraction of the cost of counting them all.
    const bool counted = (begin / kLanes) % kHistogramStride == 0;
    for (size_t f = 0; counted && f + 1 < n; ++f) {
      for (size_t lane = 0; lane < lanes; ++lane) {
        const uint8_t a = values[f * kLanes + lane], b = values[(f + 1) * kLanes + lane];
        ++pair_histogram[std::max(a, b) - std::min(a, b)];
      }
    }
    sorted = values;
    SortLanes(sorted.data(), n);
    const uint8_t* median = sorted.data() + (n / 2) * kLanes;
    for (size_t f = 0; f < n; ++f) {
      for (size_t lane = 0; lane < kLanes; ++lane) {
        const uint8_t value = values[f * kLanes + lane];
        deviations[f * kLanes + lane] = static_cast<uint8_t>(std::max(value, median[lane]) - std::min(value, median[lane]));
      }
      for (size_t lane = 0; counted && lane < lanes; ++lane) ++deviation_histogram[deviations[f * kLanes + lane]];
    }
    std::copy_n(median, lanes, model.background.data.data() + begin);
    SortLanes(deviations.data(), n);
    std::copy_n(deviations.data() + (n / 2) * kLanes, lanes, value_deviation_median.data() + begin);
  }
  model.image_noise_sigma =
      std::max(kMadToSigma * InterpolatedMedian(deviation_histogram), kPairToSigma * InterpolatedMedian(pair_histogram));
  for (size_t p = 0; p < num_pixels; ++p) {
    const uint8_t* medians = value_deviation_median.data() + p * channels;
    const double sigma = std::max(kMadToSigma * *std::max_element(medians, medians + channels), model.image_noise_sigma);
    model.threshold.data[p] = static_cast<uint8_t>(std::clamp(std::ceil(noise_sigmas * sigma), 1.0, 254.0));
  }
  return model;
}

struct Segmenter::State {
  cv::Ptr<cv::BackgroundSubtractor> subtractor;  // MOG2 or KNN, else null
  std::vector<cv::Rect> windows;                 // where to segment the next frame; empty = full frame
  cv::Mat channel_difference, difference, threshold, near_blob, detected, labels, stats, centroids, window_mask, full_mask, part_labels;
};

double LumaForegroundShare(const std::vector<Image8>& colour, const BackgroundModel& colour_model,
                           const std::vector<Image8>& luma, const BackgroundModel& luma_model) {
  FISHMOCAP_CHECK(colour.size() == luma.size()) << colour.size() << " colour frames but " << luma.size() << " luma";
  const cv::Mat near_kernel =
      cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * kLumaShareReachPx + 1, 2 * kLumaShareReachPx + 1));
  int64_t found_by_colour = 0, found_by_both = 0;
  cv::Mat scratch, colour_difference, luma_difference, luma_found;
  for (size_t i = 0; i < colour.size(); ++i) {
    FISHMOCAP_CHECK(luma[i].width == colour[i].width && luma[i].height == colour[i].height && luma[i].channels == 1)
        << "luma frame " << i << " does not match its colour frame";
    MaxChannelDifference(Wrap(colour[i]), Wrap(colour_model.background), &scratch, &colour_difference);
    cv::absdiff(Wrap(luma[i]), Wrap(luma_model.background), luma_difference);
    cv::dilate(luma_difference > Wrap(luma_model.threshold), luma_found, near_kernel);
    for (int y = 0; y < colour_difference.rows; ++y) {
      const uint8_t* difference = colour_difference.ptr<uint8_t>(y);
      const uint8_t* threshold = &colour_model.threshold.data[size_t(y) * colour_model.threshold.width];
      const uint8_t* near_luma = luma_found.ptr<uint8_t>(y);
      for (int x = 0; x < colour_difference.cols; ++x) {
        if (difference[x] <= 2 * threshold[x]) continue;
        ++found_by_colour;
        if (near_luma[x]) ++found_by_both;
      }
    }
  }
  return found_by_colour == 0 ? 1.0 : double(found_by_both) / double(found_by_colour);
}

Segmenter::Segmenter(const SegmentationOptions& options, const std::vector<Image8>& background_frames)
    : options_(options), state_(std::make_unique<State>()) {
  options_.Check();
  FISHMOCAP_CHECK(!background_frames.empty()) << "the segmenter needs background frames";
  if (options_.method == BackgroundMethod::kMedian) {
    SetMedianModel(BackgroundModel::FromFrames(background_frames, options_.noise_sigmas));
    return;
  }
  if (options_.method == BackgroundMethod::kMog2) {
    state_->subtractor = cv::createBackgroundSubtractorMOG2(500, options_.threshold > 0 ? options_.threshold : 16.0, false);
  } else {
    state_->subtractor = cv::createBackgroundSubtractorKNN(500, options_.threshold > 0 ? options_.threshold : 400.0, false);
  }
  cv::Mat ignored;
  for (const Image8& frame : background_frames) state_->subtractor->apply(Wrap(frame), ignored);
  model_.background = background_frames.front();
}

Segmenter::Segmenter(const SegmentationOptions& options, const BackgroundModel& median)
    : options_(options), state_(std::make_unique<State>()) {
  options_.Check();
  FISHMOCAP_CHECK(options_.method == BackgroundMethod::kMedian) << "a built background model is the median method's";
  FISHMOCAP_CHECK(!median.background.data.empty()) << "the segmenter needs a background";
  SetMedianModel(median);
}

void Segmenter::SetMedianModel(BackgroundModel model) {
  model_ = std::move(model);
  if (options_.threshold > 0) {
    std::fill(model_.threshold.data.begin(), model_.threshold.data.end(),
              static_cast<uint8_t>(std::ceil(options_.threshold)));
  }
}

Segmenter::~Segmenter() = default;

void Segmenter::Focus(const std::vector<PixelBox>& boxes) {
  State& s = *state_;
  const cv::Rect image_rect(0, 0, model_.background.width, model_.background.height);
  s.windows.clear();
  for (const PixelBox& box : boxes) {
    const int width = box.max_u - box.min_u + 1, height = box.max_v - box.min_v + 1;
    const int grow_u = static_cast<int>(options_.window_growth * width) + 16;
    const int grow_v = static_cast<int>(options_.window_growth * height) + 16;
    const cv::Rect window =
        cv::Rect(box.min_u - grow_u, box.min_v - grow_v, width + 2 * grow_u, height + 2 * grow_v) & image_rect;
    if (window.area() > 0) s.windows.push_back(window);
  }
  // Merge overlapping windows, so that no blob is split between two.
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t i = 0; i < s.windows.size() && !merged; ++i) {
      for (size_t j = i + 1; j < s.windows.size() && !merged; ++j) {
        if ((s.windows[i] & s.windows[j]).area() > 0) {
          s.windows[i] |= s.windows[j];
          s.windows.erase(s.windows.begin() + j);
          merged = true;
        }
      }
    }
  }
}

bool Segmenter::SegmentWindows(const Image8& image, bool whole_image, bool with_mask, std::vector<ObservedBlob>* blobs,
                               std::array<int64_t, 256>* noise_histogram) {
  State& s = *state_;
  const cv::Rect image_rect(0, 0, image.width, image.height);
  const std::vector<cv::Rect> whole = {image_rect};
  const std::vector<cv::Rect>& windows = whole_image ? whole : s.windows;
  const bool median = options_.method == BackgroundMethod::kMedian;
  ObservedContourOptions contour_options;
  contour_options.min_blob_area = options_.min_blob_area;
  blobs->clear();
  small_blob_areas_.clear();
  noise_histogram->fill(0);
  last_segmented_pixels_ = 0;
  if (with_mask) s.full_mask = cv::Mat::zeros(image.height, image.width, CV_8UC1);
  bool contained = true;
  for (const cv::Rect& window : windows) {
    last_segmented_pixels_ += window.area();
    const cv::Mat frame = Wrap(image)(window);
    if (median) {
      MaxChannelDifference(frame, Wrap(model_.background)(window), &s.channel_difference, &s.difference);
      cv::max(Wrap(model_.threshold)(window), run_threshold_, s.threshold);
      cv::compare(s.difference, s.threshold, s.detected, cv::CMP_GT);
    } else {
      s.subtractor->apply(Wrap(image), s.detected);
    }
    // Detection: pixels above the noise threshold, in connected blobs of at
    // least the minimum area (isolated noise pixels fall out; thin fins,
    // which an opening would cut off, stay). Then around each detected
    // blob a pixel is foreground when its difference exceeds the noise
    // threshold, a quarter of the blob's median difference (kFaintestPart)
    // and half the contrast of its 3×3 neighbourhood against its own
    // background (DropPixelsFainterThanHalfTheirNeighbourhood), if it
    // connects to the blob. A pixel mixes fish and background by the fish's
    // coverage, so the edge of a blurred silhouette lies half-way across
    // the blur, for faint fins as for the body, instead of at its outer
    // fringe.
    const int num_labels = cv::connectedComponentsWithStats(s.detected, s.labels, s.stats, s.centroids, 8, CV_32S);
    s.window_mask = cv::Mat::zeros(window.height, window.width, CV_8UC1);
    for (int label = 1; label < num_labels; ++label) {
      const int area = s.stats.at<int>(label, cv::CC_STAT_AREA);
      if (area < options_.min_blob_area) {
        if (area >= kSmallBlobFraction * options_.min_blob_area) small_blob_areas_.push_back(area);
        continue;
      }
      const cv::Rect box =
          cv::Rect(s.stats.at<int>(label, cv::CC_STAT_LEFT) - 2, s.stats.at<int>(label, cv::CC_STAT_TOP) - 2,
                   s.stats.at<int>(label, cv::CC_STAT_WIDTH) + 4, s.stats.at<int>(label, cv::CC_STAT_HEIGHT) + 4) &
          cv::Rect(0, 0, window.width, window.height);
      cv::Mat blob_mask = s.window_mask(box);
      if (!median) {
        cv::bitwise_or(blob_mask, s.labels(box) == label, blob_mask);
        continue;
      }
      AddForegroundAroundBlob(frame, Wrap(model_.background)(window), s.difference, s.threshold, s.labels, label, box,
                              &s.part_labels, &blob_mask);
    }
    FillHoles(&s.window_mask);
    // The noise of a frame segmented whole (Segment).
    if (median && window == image_rect) {
      CountNoiseAwayFromBlobs(s.window_mask, s.difference, &s.near_blob, noise_histogram);
    }
    std::vector<ObservedBlob> found =
        ExtractObservedContours(s.window_mask.data, window.width, window.height, contour_options);
    contained = !MoveBlobsToImage(window, image.width, image.height, &found, blobs) && contained;
    if (with_mask) s.window_mask.copyTo(s.full_mask(window));
  }
  return contained;
}

// The following frames' threshold is at least noise_sigmas × the noise
// level of the last frame segmented whole. It is measured as the 99 %
// quantile of the differences away from the blobs, 2.576 σ for Gaussian
// noise: compressed video is mostly exact copies of the background with
// errors in some blocks, which a median would not see. Not in windows: their
// pixels away from the blobs lie mostly around the fish, where parts the
// segmentation missed (faint fins, a piece split off by an edge of the
// background) would raise the quantile, the raised threshold would miss
// more of the fish, and so on until the fish was lost (the oblique view of
// the side-window preset lost it every few frames).
bool Segmenter::UpdateNoiseLevel(const std::array<int64_t, 256>& noise_histogram) {
  int64_t noise_pixels = 0;
  for (int64_t count : noise_histogram) noise_pixels += count;
  if (options_.method != BackgroundMethod::kMedian || options_.threshold > 0 || noise_pixels < kMinNoisePixels) {
    return false;
  }
  const double sigma = InterpolatedQuantile(noise_histogram, 0.99) / 2.5758;
  run_threshold_ = std::clamp(std::ceil(options_.noise_sigmas * sigma), 1.0, 254.0);
  return true;
}

std::vector<ObservedBlob> Segmenter::Segment(const Image8& image, Image8* mask) {
  FISHMOCAP_CHECK(image.width == model_.background.width && image.height == model_.background.height &&
                  image.channels == model_.background.channels)
      << "frame is " << image.width << "x" << image.height << "x" << image.channels << ", the background "
      << model_.background.width << "x" << model_.background.height << "x" << model_.background.channels;
  State& s = *state_;
  const bool median = options_.method == BackgroundMethod::kMedian;
  const bool with_mask = mask != nullptr;
  std::vector<ObservedBlob> blobs;
  std::array<int64_t, 256> noise_histogram{};
  const bool full = !median || s.windows.empty() || ++frames_since_full_ >= options_.full_frame_every;
  if (full || !SegmentWindows(image, /*whole_image=*/false, with_mask, &blobs, &noise_histogram) || blobs.empty()) {
    SegmentWindows(image, /*whole_image=*/true, with_mask, &blobs, &noise_histogram);
    frames_since_full_ = 0;
  }
  // The first frame, which has no previous one, is segmented again with its
  // own noise level (UpdateNoiseLevel).
  const bool first_level = run_threshold_ == 0.0;
  if (UpdateNoiseLevel(noise_histogram) && first_level) {
    SegmentWindows(image, /*whole_image=*/true, with_mask, &blobs, &noise_histogram);
  }
  std::stable_sort(blobs.begin(), blobs.end(), [](const ObservedBlob& a, const ObservedBlob& b) { return a.area > b.area; });

  if (mask) {
    *mask = Image8(image.width, image.height, 1);
    std::copy(s.full_mask.datastart, s.full_mask.dataend, mask->data.begin());
  }
  return blobs;
}

}  // namespace fishmocap
