#include "fishmocap/imaging/observed_contour.h"

#include <cmath>

#include <gtest/gtest.h>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

struct Mask {
  int width, height;
  std::vector<uint8_t> pixels;
  Mask(int w, int h) : width(w), height(h), pixels(size_t(w) * h, 0) {}
  void Set(int u, int v) { pixels[size_t(v) * width + u] = 255; }
  void Clear(int u, int v) { pixels[size_t(v) * width + u] = 0; }
};

TEST(ObservedContour, Nominal) {
  // A 10×10 square of pixels u ∈ [10, 19], v ∈ [5, 14]: 40 crack points on
  // the lines u = 9.5, u = 19.5, v = 4.5, v = 14.5.
  Mask mask(40, 30);
  for (int v = 5; v < 15; ++v) for (int u = 10; u < 20; ++u) mask.Set(u, v);
  const std::vector<ObservedBlob> blobs = ExtractObservedContours(mask.pixels.data(), mask.width, mask.height);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_EQ(blobs[0].area, 100);
  EXPECT_EQ(blobs[0].min_u, 10);
  EXPECT_EQ(blobs[0].max_v, 14);
  ASSERT_EQ(blobs[0].points.size(), 40u);
  for (const Eigen::Vector2d& p : blobs[0].points) {
    const bool on_side = (p.x() == 9.5 || p.x() == 19.5) && p.y() >= 5 && p.y() <= 14;
    const bool on_top = (p.y() == 4.5 || p.y() == 14.5) && p.x() >= 10 && p.x() <= 19;
    EXPECT_TRUE(on_side || on_top) << p.transpose();
  }
}

TEST(ObservedContour, HolesAreNotOuterContour) {
  Mask mask(30, 30);
  for (int v = 5; v < 15; ++v) for (int u = 5; u < 15; ++u) mask.Set(u, v);
  for (int v = 8; v < 11; ++v) for (int u = 8; u < 11; ++u) mask.Clear(u, v);
  const std::vector<ObservedBlob> blobs = ExtractObservedContours(mask.pixels.data(), mask.width, mask.height);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_EQ(blobs[0].area, 91);
  EXPECT_EQ(blobs[0].points.size(), 40u);
}

TEST(ObservedContour, ConnectivityAndMinimumArea) {
  Mask mask(30, 30);
  // Two 5×5 squares touching at one corner, and a 2-pixel speck.
  for (int v = 0; v < 5; ++v) for (int u = 0; u < 5; ++u) {
    mask.Set(5 + u, 5 + v);
    mask.Set(10 + u, 10 + v);
  }
  mask.Set(25, 25);
  mask.Set(26, 25);
  ObservedContourOptions options;
  options.min_blob_area = 3;
  options.connectivity = 8;
  EXPECT_EQ(ExtractObservedContours(mask.pixels.data(), 30, 30, options).size(), 1u);
  options.connectivity = 4;
  const std::vector<ObservedBlob> blobs = ExtractObservedContours(mask.pixels.data(), 30, 30, options);
  EXPECT_EQ(blobs.size(), 2u);
  options.min_blob_area = 1;
  EXPECT_EQ(ExtractObservedContours(mask.pixels.data(), 30, 30, options).size(), 3u);
  EXPECT_EQ(AllContourPoints(blobs).size(), 40u);
}

TEST(ObservedContour, CrackPointsOfADiscAreUnbiased) {
  // A disc sampled at pixel centres: crack points lie on the circle on
  // average; pixel centres of the boundary lie about half a pixel inside.
  const double radius = 40.3;
  const Eigen::Vector2d center(60.37, 55.81);
  Mask mask(120, 110);
  for (int v = 0; v < mask.height; ++v) {
    for (int u = 0; u < mask.width; ++u) {
      if ((Eigen::Vector2d(u, v) - center).norm() <= radius) mask.Set(u, v);
    }
  }
  const std::vector<ObservedBlob> blobs = ExtractObservedContours(mask.pixels.data(), mask.width, mask.height);
  ASSERT_EQ(blobs.size(), 1u);
  double mean_radius = 0.0;
  for (const Eigen::Vector2d& p : blobs[0].points) mean_radius += (p - center).norm();
  mean_radius /= blobs[0].points.size();
  EXPECT_NEAR(mean_radius, radius, 0.05);
}

TEST(ObservedContour, ClippedAtTheImageBorder) {
  Mask mask(20, 20);
  for (int v = 0; v < 5; ++v) for (int u = 0; u < 5; ++u) mask.Set(u, v);
  const std::vector<ObservedBlob> blobs = ExtractObservedContours(mask.pixels.data(), 20, 20);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_EQ(blobs[0].points.size(), 10u);  // only towards the image's inside
}

TEST(ObservedContour, InvalidInputThrows) {
  Mask mask(4, 4);
  ObservedContourOptions options;
  options.connectivity = 6;
  EXPECT_THROW(ExtractObservedContours(mask.pixels.data(), 4, 4, options), Error);
  EXPECT_THROW(ExtractObservedContours(mask.pixels.data(), 0, 4), Error);
}

}  // namespace
}  // namespace fishmocap
