#include "fishmocap/imaging/segmentation.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

constexpr int kWidth = 320, kHeight = 240;
constexpr double kNoiseSigma = 2.0;  // gray levels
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

// The per-pixel medians against sorting each pixel's values on its own, for
// odd and even frame counts and an image whose size is no multiple of the
// block of pixels that FromFrames sorts together.
TEST(Segmentation, BackgroundIsThePerPixelMedian) {
  std::mt19937_64 random(11);
  std::uniform_int_distribution<int> gray(0, 255);
  for (int count : {3, 4, 25, 60, 61}) {  // beyond 48 frames without the sorting network
    std::vector<Image8> frames(count, Image8(37, 11, 1));
    for (Image8& frame : frames) {
      for (uint8_t& value : frame.data) value = static_cast<uint8_t>(gray(random));
    }
    const BackgroundModel model = BackgroundModel::FromFrames(frames, 4.0);
    double largest_pair_sigma = 0.0;
    for (size_t p = 0; p < frames[0].data.size(); ++p) {
      std::vector<int> values, pairs;
      for (int f = 0; f < count; ++f) values.push_back(frames[f].data[p]);
      for (int f = 0; f + 1 < count; ++f) pairs.push_back(std::abs(values[f] - values[f + 1]));
      std::sort(values.begin(), values.end());
      std::sort(pairs.begin(), pairs.end());
      ASSERT_EQ(model.background.data[p], values[count / 2]) << count << " frames, pixel " << p;
      // threshold = ceil(4 sigma), sigma = the larger of the pixel's and the image's.
      const double pixel_sigma = 1.4826 / std::sqrt(2.0) * pairs[(count - 1) / 2];
      const double sigma = std::max(pixel_sigma, model.image_noise_sigma);
      ASSERT_EQ(model.threshold.data[p], static_cast<uint8_t>(std::clamp(std::ceil(4.0 * sigma), 1.0, 254.0)))
          << count << " frames, pixel " << p;
      largest_pair_sigma = std::max(largest_pair_sigma, pixel_sigma);
    }
    EXPECT_GT(largest_pair_sigma, model.image_noise_sigma);  // both branches of the threshold occur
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
  double sum = 0.0, worst = 0.0;
  for (const Eigen::Vector2d& point : blobs[0].points) {
    const double error = (point - centre).norm() - kRadius;
    sum += error;
    worst = std::max(worst, std::abs(error));
  }
  const double mean = sum / blobs[0].points.size();
  EXPECT_LT(std::abs(mean), 0.15);  // unbiased: neither the faint fringe nor the dark core
  EXPECT_LT(worst, 1.0);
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
  EXPECT_NEAR(blobs[0].area, M_PI * kRadius * kRadius, 0.05 * M_PI * kRadius * kRadius);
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

TEST(Segmentation, InvalidOptionsAndFramesThrow) {
  EXPECT_THROW(ParseBackgroundMethod("average"), Error);
  SegmentationOptions options;
  options.full_frame_every = 0;
  EXPECT_THROW(Segmenter(options, BackgroundFrames(Texture())), Error);
  EXPECT_THROW(BackgroundModel::FromFrames({Image8(4, 4, 1), Image8(4, 4, 1)}, 4.0), Error);
  Segmenter segmenter(SegmentationOptions{}, BackgroundFrames(Texture()));
  EXPECT_THROW(segmenter.Segment(Image8(10, 10, 1)), Error);
}

}  // namespace
}  // namespace fishmocap
