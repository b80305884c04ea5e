// Fish silhouettes from the frames of a static camera (reference section 3.2):
// a background model, a foreground threshold from the noise level, clean-up,
// and the outer contours of the blobs, segmenting only windows around the
// previous frame's blobs once the fish have been found.
//
// Frames are gray or colour (RGB). A pixel's difference from the background
// is the largest of its channels' absolute differences, so that a fish is
// found where it differs from the background in colour but not in brightness
// (pale fins before pale walls), and where it differs in brightness only.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fishmocap/imaging/image_io.h"
#include "fishmocap/imaging/observed_contour.h"

namespace fishmocap {

enum class BackgroundMethod {
  kMedian,  // per-pixel temporal median of sampled frames (static light)
  kMog2,    // OpenCV's Gaussian mixture model (slowly changing light)
  kKnn,     // OpenCV's k-nearest-neighbour model (slowly changing light)
};
// "median", "mog2", "knn"; Parse throws fishmocap::Error for another word.
const char* BackgroundMethodName(BackgroundMethod method);
BackgroundMethod ParseBackgroundMethod(const std::string& name);

// Which of a frame's channels the segmentation compares.
enum class ColourUse {
  kAuto,    // luma when it finds what colour finds (LumaForegroundShare), else colour
  kColour,  // every channel (the largest channel difference)
  kLuma,    // brightness only: a video's Y plane, a colour image's luma
};
// "auto", "colour", "luma"; Parse throws fishmocap::Error for another word.
const char* ColourUseName(ColourUse use);
ColourUse ParseColourUse(const std::string& name);
// ColourUse::kAuto takes luma when LumaForegroundShare is at least this: luma
// misses at most 1 % of the pixels that colour finds different.
inline constexpr double kLumaShareForLuma = 0.99;

struct SegmentationOptions {
  BackgroundMethod method = BackgroundMethod::kMedian;
  // Colour frames only (gray frames have one channel to compare); the caller
  // reads the frames accordingly (pipeline/view_input.h).
  ColourUse colour = ColourUse::kAuto;
  // Foreground threshold on the difference from the background (the largest
  // channel difference, 8-bit levels); 0 chooses it per pixel from the noise
  // of the background frames (BackgroundModel::threshold), and at least
  // noise_sigmas × the noise level away from the blobs of the last frame
  // segmented whole (Segment; median method).
  double threshold = 0.0;
  // The automatic detection threshold, in noise standard deviations.
  double noise_sigmas = 4.0;
  // Blobs with fewer pixels are dropped (the caller derives it from the
  // expected fish size in the view), >= 1.
  int min_blob_area = 20;
  // Region of interest: after Focus(boxes), frames are segmented only in
  // windows around the boxes, each grown by this fraction of its size plus 16
  // pixels. Every full_frame_every-th frame (and whenever the windows show
  // nothing, or a blob touches a window's edge) the whole frame is segmented.
  // 1 segments every frame in full.
  double window_growth = 0.5;
  int full_frame_every = 57;
  void Check() const;
};

// The per-pixel background of a static scene and its noise level.
struct BackgroundModel {
  Image8 background;  // the per-channel median of the frames (their channels)
  // Per-pixel detection threshold (one channel, 8-bit levels): noise_sigmas ×
  // the larger of the image's and the pixel's robust noise standard deviation.
  // The pixel's is in its noisiest channel: 1.4826 × the median absolute
  // deviation of the frames from the background.
  Image8 threshold;
  // 8-bit levels, over the image's values (every fourth block of 64
  // consecutive values, all channels): the larger of the same estimate and
  // 1.4826 / √2 × the median absolute difference of consecutive frames
  // (segmentation.cc says why both).
  double image_noise_sigma = 0.0;

  // From frames of one size and channel count (>= 3 frames; fish may appear
  // in a minority of them at each pixel). Throws fishmocap::Error for fewer
  // frames or mixed sizes.
  static BackgroundModel FromFrames(const std::vector<Image8>& frames, double noise_sigmas);
};

// Of the pixels of `colour` frames that differ clearly from their background
// (the largest channel difference beyond twice the threshold of
// `colour_model`, their BackgroundModel), the share that luma also finds:
// within kLumaShareReachPx pixels of a pixel of the `luma` frames (the same
// frames' luma) that differs from `luma_model` (theirs) beyond its threshold. In [0, 1]; 1 when colour
// finds nothing. The reach forgives the colour that a video's half-resolution
// chroma smears across an edge; near 1 means that the fish differ from the
// background in brightness wherever they differ in colour, so that luma
// alone segments them. The frames are background samples (fish in a
// minority of them at each pixel). Throws fishmocap::Error when the two
// lists differ in length or size.
inline constexpr int kLumaShareReachPx = 2;
double LumaForegroundShare(const std::vector<Image8>& colour, const BackgroundModel& colour_model,
                           const std::vector<Image8>& luma, const BackgroundModel& luma_model);

// Segmenter::last_small_blob_areas: blobs of at least this fraction of the
// minimum area are reported when dropped (a fish of a quarter of the length
// covers a sixteenth of the area).
inline constexpr double kSmallBlobFraction = 1.0 / 16.0;

class Segmenter {
 public:
  // `background_frames` seed the model (median: build it; MOG2/KNN: learn
  // from them first). Throws fishmocap::Error for invalid options.
  Segmenter(const SegmentationOptions& options, const std::vector<Image8>& background_frames);
  // The median method (options.method) with its model built already
  // (BackgroundModel::FromFrames), so that several segmenters of one
  // recording build it once. Throws for another method or an empty model.
  Segmenter(const SegmentationOptions& options, const BackgroundModel& median);
  ~Segmenter();

  // The blobs of one frame `image` (the background frames' size and channels),
  // largest first (observed_contour.h), with holes filled. With `mask`, also
  // the full-frame binary mask (0/255). With the automatic threshold, a frame
  // segmented whole also has its noise measured, which sets the following
  // frames' threshold floor (segmentation.cc), so results depend on the order
  // of the frames. Throws
  // fishmocap::Error for a frame of another size or channel count.
  std::vector<ObservedBlob> Segment(const Image8& image, Image8* mask = nullptr);

  // Where the fish are (pixel boxes, inclusive), for the next frames'
  // windows; no boxes: segment whole frames (no fish is known).
  struct PixelBox {
    int min_u = 0, min_v = 0, max_u = 0, max_v = 0;
  };
  void Focus(const std::vector<PixelBox>& boxes);

  // Pixels segmented in the last call (the region of interest's size).
  int64_t last_segmented_pixels() const { return last_segmented_pixels_; }
  // The areas (pixels) of the blobs that the last call dropped as smaller
  // than options.min_blob_area but not smaller than a sixteenth of it
  // (kSmallBlobFraction): a fish a quarter of the expected length, which the
  // caller should hear about, not noise.
  const std::vector<int>& last_small_blob_areas() const { return small_blob_areas_; }
  const BackgroundModel& model() const { return model_; }

 private:
  // The median model, with a fixed threshold (options_.threshold > 0) filled in.
  void SetMedianModel(BackgroundModel model);
  // Segments `image` in the windows of Focus (whole_image: in one window,
  // the whole image): *blobs (image pixels, holes filled, unsorted), the
  // areas of the small blobs dropped, the pixels segmented, with_mask the
  // full-frame mask in the state, and with the median method the histogram
  // of the differences at least kNoiseMargin pixels away from the blobs of a
  // window that is the whole image. Returns false when a blob touches a
  // window edge that is not an image edge (the window was too small).
  bool SegmentWindows(const Image8& image, bool whole_image, bool with_mask, std::vector<ObservedBlob>* blobs,
                      std::array<int64_t, 256>* noise_histogram);
  // Sets run_threshold_ from the histogram of SegmentWindows (segmentation.cc
  // says why); returns whether a level was measured: not for the MOG2 or KNN
  // method, a fixed threshold, or fewer than kMinNoisePixels pixels (a frame
  // segmented in windows counts none).
  bool UpdateNoiseLevel(const std::array<int64_t, 256>& noise_histogram);

  struct State;
  SegmentationOptions options_;
  BackgroundModel model_;
  std::unique_ptr<State> state_;
  int frames_since_full_ = 0;
  // Threshold floor from the noise of the last frame segmented whole
  // (Segment), 8-bit levels; 0 until a frame's noise is measured.
  double run_threshold_ = 0.0;
  std::vector<int> small_blob_areas_;
  int64_t last_segmented_pixels_ = 0;
};

}  // namespace fishmocap
