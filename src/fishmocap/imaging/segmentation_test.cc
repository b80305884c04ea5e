#include "fishmocap/imaging/segmentation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

constexpr int kWidth = 320, kHeight = 240;
constexpr double kNoiseSigma = 2.0;  // 8-bit levels
constexpr double kRadius = 25.0;     // pixels
constexpr double kContrast = 50.0;   // the disc is this much darker than the background

// A textured static background (values 90 … 170, varying over a few pixels).
std::vector<double> Texture() {
  std::mt19937_64 random(7);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<double> phases(8);
  for (double& phase : phases) phase = 6.28 * uniform(random);
  std::vector<double> texture(kWidth * kHeight);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      texture[v * kWidth + u] = 130 + 20 * std::sin(0.31 * u + phases[0]) * std::cos(0.23 * v + phases[1]) +
                                20 * std::sin(0.07 * u + 0.11 * v + phases[2]);
    }
  }
  return texture;
}

// Fraction of pixel (u, v) covered by the disc, from 8 × 8 samples.
double Coverage(int u, int v, const Eigen::Vector2d& centre, double inner_radius) {
  int inside = 0;
  for (int i = 0; i < 8; ++i) {
    for (int j = 0; j < 8; ++j) {
      const double r = (Eigen::Vector2d(u - 0.5 + (i + 0.5) / 8, v - 0.5 + (j + 0.5) / 8) - centre).norm();
      inside += r <= kRadius && r >= inner_radius;
    }
  }
  return inside / 64.0;
}

// A frame: texture, a dark anti-aliased disc (a ring with inner_radius > 0),
// Gaussian noise.
Image8 Frame(const std::vector<double>& texture, const Eigen::Vector2d& centre, unsigned seed,
             double inner_radius = 0.0) {
  std::mt19937_64 random(seed);
  std::normal_distribution<double> noise(0.0, kNoiseSigma);
  Image8 frame(kWidth, kHeight, 1);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const double value = texture[v * kWidth + u] - kContrast * Coverage(u, v, centre, inner_radius) + noise(random);
      frame.At(u, v) = static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
    }
  }
  return frame;
}

// Background frames with the disc at different places (each pixel shows it in
// a minority of them).
std::vector<Image8> BackgroundFrames(const std::vector<double>& texture) {
  std::vector<Image8> frames;
  for (int k = 0; k < 9; ++k) frames.push_back(Frame(texture, {40.0 + 30.0 * k, 40.0 + 18.0 * k}, 100 + k));
  return frames;
}

// The signed distances of a blob's contour points from the disc's edge
// (pixels; positive outside): their mean and largest magnitude.
struct EdgeErrors {
  double mean = 0.0;
  double worst = 0.0;
};
EdgeErrors EdgeErrorsFromTheDisc(const ObservedBlob& blob, const Eigen::Vector2d& centre) {
  EdgeErrors errors;
  for (const Eigen::Vector2d& point : blob.points) {
    const double error = (point - centre).norm() - kRadius;
    errors.mean += error / blob.points.size();
    errors.worst = std::max(errors.worst, std::abs(error));
  }
  return errors;
}

// The per-pixel medians and thresholds against sorting each value's frames
// on its own, for gray and colour frames, odd and even frame counts and an
// image whose size is no multiple of the block of values that FromFrames
// sorts together.
TEST(Segmentation, BackgroundIsThePerPixelMedian) {
  std::mt19937_64 random(11);
  std::uniform_int_distribution<int> level(100, 139);  // thresholds well below their 254 limit
  for (int channels : {1, 3}) {
    for (int count : {3, 4, 25, 60, 61}) {  // beyond 48 frames without the sorting network
      std::vector<Image8> frames(count, Image8(37, 11, channels));
      for (Image8& frame : frames) {
        for (uint8_t& value : frame.data) value = static_cast<uint8_t>(level(random));
      }
      const BackgroundModel model = BackgroundModel::FromFrames(frames, 4.0);
      ASSERT_EQ(model.background.channels, channels);
      double largest_pixel_sigma = 0.0;
      for (int p = 0; p < 37 * 11; ++p) {
        double pixel_sigma = 0.0;  // in the pixel's noisiest channel
        for (int c = 0; c < channels; ++c) {
          std::vector<int> values, deviations;
          for (int f = 0; f < count; ++f) values.push_back(frames[f].data[p * channels + c]);
          std::vector<int> sorted = values;
          std::sort(sorted.begin(), sorted.end());
          const int median = sorted[count / 2];
          ASSERT_EQ(model.background.data[p * channels + c], median) << count << " frames, value " << p << "." << c;
          for (int value : values) deviations.push_back(std::abs(value - median));
          std::sort(deviations.begin(), deviations.end());
          pixel_sigma = std::max(pixel_sigma, 1.4826 * deviations[count / 2]);
        }
        // threshold = ceil(4 sigma), sigma = the larger of the pixel's and the image's.
        const double sigma = std::max(pixel_sigma, model.image_noise_sigma);
        ASSERT_EQ(model.threshold.data[p], static_cast<uint8_t>(std::ceil(4.0 * sigma)))
            << channels << " channels, " << count << " frames, pixel " << p;
        largest_pixel_sigma = std::max(largest_pixel_sigma, pixel_sigma);
      }
      EXPECT_GT(largest_pixel_sigma, model.image_noise_sigma);  // both branches of the threshold occur
    }
  }
}

TEST(Segmentation, NoiseLevelIsEstimatedFromTheBackgroundFrames) {
  const BackgroundModel model = BackgroundModel::FromFrames(BackgroundFrames(Texture()), 4.0);
  EXPECT_NEAR(model.image_noise_sigma, kNoiseSigma, 0.25 * kNoiseSigma);
  // The background is the texture itself, the moving disc removed.
  const std::vector<double> texture = Texture();
  double worst = 0.0;
  for (size_t p = 0; p < texture.size(); ++p) worst = std::max(worst, std::abs(model.background.data[p] - texture[p]));
  EXPECT_LT(worst, 4 * kNoiseSigma);
}

TEST(Segmentation, AutomaticThresholdPlacesTheContourOnTheTrueEdge) {
  const std::vector<double> texture = Texture();
  Segmenter segmenter(SegmentationOptions{}, BackgroundFrames(texture));
  const Eigen::Vector2d centre(150.3, 110.7);
  const std::vector<ObservedBlob> blobs = segmenter.Segment(Frame(texture, centre, 1));
  ASSERT_EQ(blobs.size(), 1u);  // no noise blobs
  const EdgeErrors errors = EdgeErrorsFromTheDisc(blobs[0], centre);
  EXPECT_LT(std::abs(errors.mean), 0.15);  // unbiased: neither the faint fringe nor the dark core
  EXPECT_LT(errors.worst, 1.0);
}

// The disc with a pale fin (18 levels against the disc's 50: paler than a
// quarter of it, which keeps the fin's inside but not its blurred edge), on
// a flat background: a band out of the disc's side whose top and bottom
// edges are blurred over 2 pixels (the fin's darkening ramps linearly from
// 0 to 18 levels across them) and slope, so that the pixel grid cuts them at
// every sub-pixel offset. The fin's contour points lie on average within
// 0.35 px of the middle of the ramps, where half the fin darkens the pixel
// (docs/validation.md, "The ring of a pale fin's edge"). The rest of the
// offset is the half-neighbourhood rule's: the largest of nine noisy
// neighbours reads the fin's contrast high.
TEST(Segmentation, APaleFinKeepsItsEdge) {
  const std::vector<double> texture(kWidth * kHeight, 130.0);  // flat: see the test below for a textured one
  Segmenter segmenter(SegmentationOptions{}, BackgroundFrames(texture));
  const Eigen::Vector2d centre(150.3, 110.7);
  const double fin_left = centre.x() + kRadius - 3.0, fin_right = centre.x() + kRadius + 30.0;
  // The edges slope, so that the pixel grid cuts them at every sub-pixel offset.
  constexpr double kFinSlope = 0.1;
  const double fin_top = centre.y() - 5.3, fin_bottom = centre.y() + 4.6;
  auto fin_coverage = [&](int u, int v) {
    double sum = 0.0;
    for (int i = 0; i < 8; ++i) {
      for (int j = 0; j < 8; ++j) {
        const double x = u - 0.5 + (i + 0.5) / 8, y = v - 0.5 + (j + 0.5) / 8;
        if (x < fin_left || x > fin_right) continue;
        const double shift = kFinSlope * (x - fin_left);
        sum += std::clamp(0.5 + 0.5 * std::min(y - fin_top - shift, fin_bottom + shift - y), 0.0, 1.0);
      }
    }
    return sum / 64.0;
  };
  std::mt19937_64 random(3);
  std::normal_distribution<double> noise(0.0, kNoiseSigma);
  Image8 frame(kWidth, kHeight, 1);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const double disc = Coverage(u, v, centre, 0.0);
      const double darker = std::max(kContrast * disc, 18.0 * fin_coverage(u, v));
      frame.At(u, v) = static_cast<uint8_t>(std::clamp(std::lround(texture[v * kWidth + u] - darker + noise(random)), 0L, 255L));
    }
  }
  const std::vector<ObservedBlob> blobs = segmenter.Segment(frame);
  ASSERT_FALSE(blobs.empty());
  // The fin's top and bottom edges, away from the disc and the fin's end.
  // (Where the fin meets the disc, its pixels are fainter than half the
  // disc's beside them and drop out, so the fin comes out as a blob of its
  // own: the points of every blob count.)
  double sum = 0.0;
  int count = 0;
  for (const ObservedBlob& blob : blobs) {
    for (const Eigen::Vector2d& point : blob.points) {
      if (point.x() < centre.x() + kRadius + 4.0 || point.x() > fin_right - 4.0) continue;
      const double shift = kFinSlope * (point.x() - fin_left);  // the edges' distances, along v
      sum += point.y() < centre.y() ? fin_top + shift - point.y() : point.y() - fin_bottom - shift;  // positive outside
      ++count;
    }
  }
  ASSERT_GT(count, 40);
  std::printf("[ figures ] pale fin: mean signed edge error %.3f px over %d points\n", sum / count, count);
  EXPECT_LT(std::abs(sum / count), 0.35);
}

// A gravel-like background: Voronoi cells of flat values 70 … 190 with sharp
// borders, about 12 pixels across, as the tank floor seen from above.
std::vector<double> Stones() {
  std::mt19937_64 random(5);
  std::uniform_real_distribution<double> u(0.0, kWidth), v(0.0, kHeight), value(70.0, 190.0);
  std::vector<Eigen::Vector2d> seeds(500);
  std::vector<double> values(seeds.size());
  for (size_t k = 0; k < seeds.size(); ++k) seeds[k] = {u(random), v(random)}, values[k] = value(random);
  std::vector<double> texture(kWidth * kHeight);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      size_t nearest = 0;
      for (size_t k = 1; k < seeds.size(); ++k) {
        if ((seeds[k] - Eigen::Vector2d(x, y)).squaredNorm() < (seeds[nearest] - Eigen::Vector2d(x, y)).squaredNorm()) {
          nearest = k;
        }
      }
      texture[y * kWidth + x] = values[nearest];
    }
  }
  return texture;
}

// A dark disc of one colour (kFishValue) over the stones: each pixel mixes the
// disc and its own background by the disc's coverage, as light does.
constexpr double kFishValue = 35.0;
Image8 FrameOverStones(const std::vector<double>& stones, const Eigen::Vector2d& centre, unsigned seed) {
  std::mt19937_64 random(seed);
  std::normal_distribution<double> noise(0.0, kNoiseSigma);
  Image8 frame(kWidth, kHeight, 1);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const double coverage = Coverage(u, v, centre, 0.0);
      const double value = (1.0 - coverage) * stones[v * kWidth + u] + coverage * kFishValue + noise(random);
      frame.At(u, v) = static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
    }
  }
  return frame;
}

// The edge of a fish over stones of different brightness: a pixel half
// covered by the fish over a dark stone differs less from its background than
// its neighbour over a bright stone does from its own. The contour must still
// follow the true edge all round.
TEST(Segmentation, ContourFollowsTheTrueEdgeOverATexturedBackground) {
  const std::vector<double> stones = Stones();
  std::vector<Image8> background_frames;
  for (int k = 0; k < 9; ++k) {
    background_frames.push_back(FrameOverStones(stones, {40.0 + 30.0 * k, 40.0 + 18.0 * k}, 200 + k));
  }
  Segmenter segmenter(SegmentationOptions{}, background_frames);
  for (const Eigen::Vector2d& centre : {Eigen::Vector2d(150.3, 110.7), Eigen::Vector2d(95.6, 160.2)}) {
    const std::vector<ObservedBlob> blobs = segmenter.Segment(FrameOverStones(stones, centre, 1));
    ASSERT_EQ(blobs.size(), 1u);
    const EdgeErrors errors = EdgeErrorsFromTheDisc(blobs[0], centre);
    EXPECT_LT(std::abs(errors.mean), 0.15) << "disc at " << centre.transpose();
    EXPECT_LT(errors.worst, 1.0) << "disc at " << centre.transpose();
  }
}

TEST(Segmentation, WindowsAroundThePreviousBlobGiveTheFullFrameResult) {
  const std::vector<double> texture = Texture();
  const std::vector<Image8> background = BackgroundFrames(texture);
  Segmenter windowed(SegmentationOptions{}, background);
  SegmentationOptions full_options;
  full_options.full_frame_every = 1;
  Segmenter full(full_options, background);
  for (int k = 0; k < 5; ++k) {
    const Image8 frame = Frame(texture, {120.0 + 4.0 * k, 100.0 + 3.0 * k}, 10 + k);
    const std::vector<ObservedBlob> a = windowed.Segment(frame);
    const std::vector<ObservedBlob> b = full.Segment(frame);
    ASSERT_EQ(a.size(), 1u);
    ASSERT_EQ(b.size(), 1u);
    windowed.Focus({{a[0].min_u, a[0].min_v, a[0].max_u, a[0].max_v}});
    EXPECT_EQ(a[0].points, b[0].points) << k;
    EXPECT_EQ(full.last_segmented_pixels(), kWidth * kHeight);
    if (k > 0) {
      EXPECT_LT(windowed.last_segmented_pixels(), kWidth * kHeight / 3) << k;
    }
  }
  // A fish that jumps out of the windows is found by the full-frame fallback,
  // and without a focus every frame is segmented in full.
  const std::vector<ObservedBlob> jumped = windowed.Segment(Frame(texture, {260.0, 60.0}, 30));
  ASSERT_EQ(jumped.size(), 1u);
  EXPECT_GT(jumped[0].min_u, 200);
  windowed.Focus({});
  windowed.Segment(Frame(texture, {260.0, 60.0}, 31));
  EXPECT_EQ(windowed.last_segmented_pixels(), kWidth * kHeight);
}

TEST(Segmentation, HolesAreFilled) {
  const std::vector<double> texture = Texture();
  Segmenter segmenter(SegmentationOptions{}, BackgroundFrames(texture));
  Image8 mask;
  const std::vector<ObservedBlob> blobs = segmenter.Segment(Frame(texture, {160.0, 120.0}, 3, 10.0), &mask);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_NEAR(blobs[0].area, kPi * kRadius * kRadius, 0.05 * kPi * kRadius * kRadius);
  EXPECT_EQ(mask.At(160, 120), 255);  // the ring's hole
  EXPECT_EQ(mask.At(10, 10), 0);
}

TEST(Segmentation, GaussianMixtureModelFindsTheDisc) {
  const std::vector<double> texture = Texture();
  SegmentationOptions options;
  options.method = BackgroundMethod::kMog2;
  std::vector<Image8> background;
  for (int k = 0; k < 30; ++k) background.push_back(Frame(texture, {-100.0, -100.0}, 200 + k));  // fish-free
  Segmenter segmenter(options, background);
  const Eigen::Vector2d centre(170.0, 90.0);
  const std::vector<ObservedBlob> blobs = segmenter.Segment(Frame(texture, centre, 5));
  ASSERT_GE(blobs.size(), 1u);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& point : blobs[0].points) mean += point;
  mean /= blobs[0].points.size();
  EXPECT_LT((mean - centre).norm(), 1.0);
}

// The colour frames of a gray texture with a disc as bright as the texture
// (same luma) but of another hue: only a colour difference sees it.
Image8 HueFrame(const std::vector<double>& texture, const Eigen::Vector2d& centre, unsigned seed) {
  std::mt19937_64 random(seed);
  std::normal_distribution<double> noise(0.0, kNoiseSigma);
  const double shift[3] = {-40.0, 40.0 * 0.299 / 0.587, 0.0};  // R, G, B: no change of Rec. 601 luma
  Image8 frame(kWidth, kHeight, 3);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const double coverage = Coverage(u, v, centre, 0.0);
      for (int c = 0; c < 3; ++c) {
        const double value = texture[v * kWidth + u] + shift[c] * coverage + noise(random);
        frame.At(u, v, c) = static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
      }
    }
  }
  return frame;
}

Image8 Luma(const Image8& rgb) {
  Image8 gray(rgb.width, rgb.height, 1);
  for (size_t i = 0; i < gray.data.size(); ++i) {
    gray.data[i] = static_cast<uint8_t>(
        std::lround(0.299 * rgb.data[3 * i] + 0.587 * rgb.data[3 * i + 1] + 0.114 * rgb.data[3 * i + 2]));
  }
  return gray;
}

TEST(Segmentation, ColourFindsAFishAsBrightAsTheBackground) {
  const std::vector<double> texture = Texture();
  std::vector<Image8> background, gray_background;
  for (int k = 0; k < 9; ++k) {
    background.push_back(HueFrame(texture, {40.0 + 30.0 * k, 40.0 + 18.0 * k}, 100 + k));
    gray_background.push_back(Luma(background.back()));
  }
  const Eigen::Vector2d centre(150.3, 110.7);
  const Image8 frame = HueFrame(texture, centre, 1);
  Segmenter colour(SegmentationOptions{}, background);
  const std::vector<ObservedBlob> blobs = colour.Segment(frame);
  ASSERT_EQ(blobs.size(), 1u);
  const EdgeErrors errors = EdgeErrorsFromTheDisc(blobs[0], centre);
  EXPECT_LT(std::abs(errors.mean), 0.15);
  EXPECT_LT(errors.worst, 1.0);
  // The same frames in gray show no disc.
  Segmenter gray(SegmentationOptions{}, gray_background);
  const std::vector<ObservedBlob> gray_blobs = gray.Segment(Luma(frame));
  const int gray_area = gray_blobs.empty() ? 0 : gray_blobs[0].area;
  EXPECT_LT(gray_area, 0.2 * kPi * kRadius * kRadius);
}

// The share of the colour foreground that luma finds: about none for a disc
// that differs in hue only, all of it for a dark disc in a colour frame.
TEST(Segmentation, LumaForegroundShareTellsWhetherColourIsNeeded) {
  const std::vector<double> texture = Texture();
  std::vector<Image8> hue, hue_luma, dark, dark_luma;
  for (int k = 0; k < 9; ++k) {
    const Eigen::Vector2d centre(40.0 + 30.0 * k, 40.0 + 18.0 * k);
    hue.push_back(HueFrame(texture, centre, 100 + k));
    hue_luma.push_back(Luma(hue.back()));
    dark_luma.push_back(Frame(texture, centre, 100 + k));
    Image8 rgb(kWidth, kHeight, 3);
    for (size_t i = 0; i < dark_luma.back().data.size(); ++i) {
      for (int c = 0; c < 3; ++c) rgb.data[3 * i + c] = dark_luma.back().data[i];
    }
    dark.push_back(rgb);
  }
  auto share = [](const std::vector<Image8>& colour, const std::vector<Image8>& luma) {
    return LumaForegroundShare(colour, BackgroundModel::FromFrames(colour, 4.0), luma,
                               BackgroundModel::FromFrames(luma, 4.0));
  };
  EXPECT_LT(share(hue, hue_luma), 0.2);
  EXPECT_GT(share(dark, dark_luma), 0.99);
  const BackgroundModel hue_model = BackgroundModel::FromFrames(hue, 4.0);
  const BackgroundModel luma_model = BackgroundModel::FromFrames(hue_luma, 4.0);
  hue_luma.pop_back();
  EXPECT_THROW(LumaForegroundShare(hue, hue_model, hue_luma, luma_model), Error);
}

// Compressed video: the background frames are exact copies (the codec copied
// the static blocks), so their noise level is 0, but the frames that follow
// carry sensor noise and block errors. The threshold then follows the frame's
// own noise, away from the blobs, from the first frame on. (Without the
// per-frame level, the first frame shows dozens of blobs.)
TEST(Segmentation, BlockErrorsOfCompressedFramesRaiseTheThreshold) {
  const std::vector<double> texture = Texture();
  Image8 still(kWidth, kHeight, 1);
  for (size_t p = 0; p < texture.size(); ++p) still.data[p] = static_cast<uint8_t>(std::lround(texture[p]));
  Segmenter segmenter(SegmentationOptions{}, std::vector<Image8>(3, still));
  EXPECT_LT(segmenter.model().image_noise_sigma, 0.5);
  std::mt19937_64 random(5);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector2d centre(120.0 + 5.0 * k, 100.0 + 4.0 * k);
    Image8 frame = Frame(texture, centre, 40 + k);
    int error_blocks = 0;
    for (int block_v = 0; block_v < kHeight / 8; ++block_v) {
      for (int block_u = 0; block_u < kWidth / 8; ++block_u) {
        if (uniform(random) > 0.03) continue;
        ++error_blocks;
        const int error = uniform(random) < 0.5 ? -5 : 5;
        for (int v = 8 * block_v; v < 8 * block_v + 8; ++v) {
          for (int u = 8 * block_u; u < 8 * block_u + 8; ++u) {
            frame.At(u, v) = static_cast<uint8_t>(std::clamp(frame.At(u, v) + error, 0, 255));
          }
        }
      }
    }
    ASSERT_GT(error_blocks, 10);
    const std::vector<ObservedBlob> blobs = segmenter.Segment(frame);
    ASSERT_EQ(blobs.size(), 1u) << "frame " << k;  // the disc, no error block
    EXPECT_NEAR(blobs[0].area, kPi * kRadius * kRadius, 0.08 * kPi * kRadius * kRadius) << "frame " << k;
    segmenter.Focus({{blobs[0].min_u, blobs[0].min_v, blobs[0].max_u, blobs[0].max_v}});
  }
}

// Compressed video of a static scene copies the background exactly, so the
// noise level (and the threshold) is about a level, while the blocks around
// a moving fish err by several. Blocks of 6 levels around and between two
// dark discs (100 levels, 8 px apart) join them into one detected blob; the
// blob's contrast, measured on its core, still leaves the blocks out: two
// blobs of the discs' areas.
TEST(Segmentation, CompressionBlocksAroundFishDoNotJoinThem) {
  const std::vector<double> texture = Texture();
  Image8 still(kWidth, kHeight, 1);
  for (size_t p = 0; p < texture.size(); ++p) still.data[p] = static_cast<uint8_t>(std::lround(texture[p]));
  Segmenter segmenter(SegmentationOptions{}, std::vector<Image8>(3, still));
  const double radius = 12.0;
  const std::vector<Eigen::Vector2d> centres = {{140.0, 120.0}, {172.0, 120.0}};
  for (int k = 0; k < 3; ++k) {
    Image8 frame = still;
    for (int v = 0; v < kHeight; ++v) {
      for (int u = 0; u < kWidth; ++u) {
        double darker = 0.0;
        for (const Eigen::Vector2d& centre : centres) {
          int inside = 0;
          for (int i = 0; i < 8; ++i) {
            for (int j = 0; j < 8; ++j) {
              inside += (Eigen::Vector2d(u - 0.5 + (i + 0.5) / 8, v - 0.5 + (j + 0.5) / 8) - centre).norm() <= radius;
            }
          }
          darker += 100.0 * inside / 64.0;  // the disc's coverage of the pixel
        }
        // 8 × 8 blocks around the discs err by 6 levels, alternately up and down.
        const bool near = u >= 120 && u < 192 && v >= 104 && v < 136;
        const int block = (u / 8 + v / 8) % 2 ? 6 : -6;
        const double value = texture[size_t(v * kWidth + u)] - darker + (near && darker == 0.0 ? block : 0);
        frame.At(u, v) = static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
      }
    }
    const std::vector<ObservedBlob> blobs = segmenter.Segment(frame);
    ASSERT_EQ(blobs.size(), 2u) << "frame " << k;
    for (const ObservedBlob& blob : blobs) {
      EXPECT_NEAR(blob.area, kPi * radius * radius, 0.1 * kPi * radius * radius) << "frame " << k;
    }
  }
}

// A fish whose contrast fades from 50 levels at one side to 10 at the other,
// beside a faint fin (9 levels, 4.5 σ; 40 × 30 pixels, 7 % of the window
// around the fish) that the segmentation leaves out. The fin must not count
// as the windows' noise, or each frame's threshold would rise above the faded
// side's contrast and the next frame would lose more of the fish (with the
// windows' noise measured, the blob fell from 1893 to 25 pixels in 11 frames).
TEST(Segmentation, FaintPartsBesideTheFishDoNotRaiseTheThreshold) {
  const std::vector<double> texture = Texture();
  const Eigen::Vector2d centre(150.0, 110.0);
  auto fish_frame = [&](unsigned seed) {
    std::mt19937_64 random(seed);
    std::normal_distribution<double> noise(0.0, kNoiseSigma);
    Image8 frame(kWidth, kHeight, 1);
    for (int v = 0; v < kHeight; ++v) {
      for (int u = 0; u < kWidth; ++u) {
        const double fade = std::clamp((u - (centre.x() - kRadius)) / (2 * kRadius), 0.0, 1.0);
        const bool fin = u >= centre.x() + kRadius + 2 && u < centre.x() + kRadius + 42 && std::abs(v - centre.y()) < 15;
        const double darker = (50.0 - 40.0 * fade) * Coverage(u, v, centre, 0.0) + (fin ? 9.0 : 0.0);
        const double value = texture[v * kWidth + u] - darker + noise(random);
        frame.At(u, v) = static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
      }
    }
    return frame;
  };
  Segmenter segmenter(SegmentationOptions{}, BackgroundFrames(texture));
  std::vector<int> areas;
  for (int k = 0; k < 12; ++k) {
    const std::vector<ObservedBlob> blobs = segmenter.Segment(fish_frame(60 + k));
    ASSERT_EQ(blobs.size(), 1u) << "frame " << k;
    areas.push_back(blobs[0].area);
    segmenter.Focus({{blobs[0].min_u, blobs[0].min_v, blobs[0].max_u, blobs[0].max_v}});
  }
  EXPECT_LT(segmenter.last_segmented_pixels(), kWidth * kHeight / 3);  // the last frame was windowed
  EXPECT_NEAR(areas.front(), kPi * kRadius * kRadius, 0.08 * kPi * kRadius * kRadius);
  for (size_t k = 1; k < areas.size(); ++k) EXPECT_GT(areas[k], 0.95 * areas.front()) << "frame " << k;
}

TEST(Segmentation, InvalidOptionsAndFramesThrow) {
  EXPECT_THROW(ParseBackgroundMethod("average"), Error);
  SegmentationOptions options;
  options.full_frame_every = 0;
  EXPECT_THROW(Segmenter(options, BackgroundFrames(Texture())), Error);
  EXPECT_THROW(BackgroundModel::FromFrames({Image8(4, 4, 1), Image8(4, 4, 1)}, 4.0), Error);
  Segmenter segmenter(SegmentationOptions{}, BackgroundFrames(Texture()));
  EXPECT_THROW(segmenter.Segment(Image8(10, 10, 1)), Error);
  EXPECT_THROW(segmenter.Segment(Image8(kWidth, kHeight, 3)), Error);  // gray background, colour frame
  EXPECT_THROW(BackgroundModel::FromFrames({Image8(4, 4, 1), Image8(4, 4, 3), Image8(4, 4, 1)}, 4.0), Error);
}

}  // namespace
}  // namespace fishmocap
