#include "fishmocap/imaging/observed_contour.h"

#include <algorithm>
#include <cmath>
#include <random>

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

// Inside the outer contour: the blob's pixels and its holes' (by a flood
// fill of the outside from the border), on a U with a hole in one arm.
TEST(ObservedContour, BlobContainsItsPixelsAndHoles) {
  const int width = 30, height = 24;
  Mask mask(width, height);
  for (int v = 4; v < 20; ++v) {
    for (int u = 5; u < 25; ++u) {
      const bool gap = u >= 11 && u < 19 && v < 14;  // the U's opening, from the top
      const bool hole = u >= 6 && u < 9 && v >= 8 && v < 11;
      if (!gap && !hole) mask.Set(u, v);
    }
  }
  const std::vector<ObservedBlob> blobs = ExtractObservedContours(mask.pixels.data(), width, height, {});
  ASSERT_EQ(blobs.size(), 1u);
  std::vector<bool> outside(size_t(width * height), false);
  std::vector<int> stack;
  for (int u = 0; u < width; ++u) stack.insert(stack.end(), {u, (height - 1) * width + u});
  for (int v = 0; v < height; ++v) stack.insert(stack.end(), {v * width, v * width + width - 1});
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    if (outside[size_t(i)] || mask.pixels[size_t(i)]) continue;
    outside[size_t(i)] = true;
    const int u = i % width, v = i / width;
    if (u > 0) stack.push_back(i - 1);
    if (u + 1 < width) stack.push_back(i + 1);
    if (v > 0) stack.push_back(i - width);
    if (v + 1 < height) stack.push_back(i + width);
  }
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      EXPECT_EQ(BlobContains(blobs[0], Eigen::Vector2d(u + 0.3, v - 0.2)), !outside[size_t(v * width + u)])
          << u << ", " << v;
    }
  }
}

// Reference: the outer crack points by definition, from flood fills written
// out pixel by pixel (foreground blobs by options.connectivity, the outside as
// the background reached from the border by the complementary one), compared
// on random masks of squares, holes and specks.
TEST(ObservedContour, AgreesWithFloodFillsOnRandomMasks) {
  std::mt19937 random(5);
  for (int trial = 0; trial < 200; ++trial) {
    const int width = 20 + int(random() % 60), height = 20 + int(random() % 40);
    Mask mask(width, height);
    for (int square = 0; square < 6; ++square) {
      const int u0 = int(random() % width), v0 = int(random() % height);
      const int size = 1 + int(random() % 12);
      const bool set = random() % 4 != 0;  // a quarter of the squares cut holes
      for (int v = v0; v < std::min(height, v0 + size); ++v) {
        for (int u = u0; u < std::min(width, u0 + size); ++u) set ? mask.Set(u, v) : mask.Clear(u, v);
      }
    }
    // Salt and pepper: diagonal contacts, one-pixel holes and leaks.
    for (int speck = 0; speck < width * height / 8; ++speck) {
      const int u = int(random() % width), v = int(random() % height);
      random() % 2 ? mask.Set(u, v) : mask.Clear(u, v);
    }
    ObservedContourOptions options;
    options.connectivity = trial % 2 ? 8 : 4;
    options.min_blob_area = 1 + trial % 7;
    const std::vector<ObservedBlob> blobs = ExtractObservedContours(mask.pixels.data(), width, height, options);

    // label: -1 foreground not yet labelled, -2 background, -3 outside, >= 0 blob.
    std::vector<int> label(mask.pixels.size());
    for (size_t i = 0; i < label.size(); ++i) label[i] = mask.pixels[i] ? -1 : -2;
    const int steps[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {1, -1}, {-1, 1}, {-1, -1}};
    auto fill = [&](int start, int from, int to, int neighbours) {
      std::vector<int> stack = {start};
      label[start] = to;
      while (!stack.empty()) {
        const int i = stack.back();
        stack.pop_back();
        for (int k = 0; k < neighbours; ++k) {
          const int u = i % width + steps[k][0], v = i / width + steps[k][1];
          if (u < 0 || u >= width || v < 0 || v >= height || label[v * width + u] != from) continue;
          label[v * width + u] = to;
          stack.push_back(v * width + u);
        }
      }
    };
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        const bool border = u == 0 || v == 0 || u == width - 1 || v == height - 1;
        if (border && label[v * width + u] == -2) fill(v * width + u, -2, -3, 12 - options.connectivity);
      }
    }
    std::vector<ObservedBlob> expected;
    for (int i = 0; i < width * height; ++i) {
      if (label[i] != -1) continue;
      fill(i, -1, int(expected.size()), options.connectivity);
      expected.emplace_back();
    }
    for (int i = 0; i < width * height; ++i) {
      if (label[i] < 0) continue;
      ObservedBlob& blob = expected[label[i]];
      const int u = i % width, v = i / width;
      if (blob.area++ == 0) blob.min_u = blob.max_u = u, blob.min_v = blob.max_v = v;
      blob.min_u = std::min(blob.min_u, u), blob.max_u = std::max(blob.max_u, u);
      blob.min_v = std::min(blob.min_v, v), blob.max_v = std::max(blob.max_v, v);
      for (int k = 0; k < 4; ++k) {
        const int nu = u + steps[k][0], nv = v + steps[k][1];
        if (nu >= 0 && nu < width && nv >= 0 && nv < height && label[nv * width + nu] == -3) {
          blob.points.emplace_back(u + 0.5 * steps[k][0], v + 0.5 * steps[k][1]);
        }
      }
    }
    expected.erase(std::remove_if(expected.begin(), expected.end(),
                                  [&](const ObservedBlob& blob) { return blob.area < options.min_blob_area; }),
                   expected.end());
    std::stable_sort(expected.begin(), expected.end(),
                     [](const ObservedBlob& a, const ObservedBlob& b) { return a.area > b.area; });

    ASSERT_EQ(blobs.size(), expected.size()) << "trial " << trial;
    for (size_t b = 0; b < blobs.size(); ++b) {
      EXPECT_EQ(blobs[b].area, expected[b].area) << "trial " << trial << " blob " << b;
      EXPECT_EQ(blobs[b].min_u, expected[b].min_u);
      EXPECT_EQ(blobs[b].max_u, expected[b].max_u);
      EXPECT_EQ(blobs[b].min_v, expected[b].min_v);
      EXPECT_EQ(blobs[b].max_v, expected[b].max_v);
      auto less = [](const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
        return p.y() != q.y() ? p.y() < q.y() : p.x() < q.x();
      };
      std::vector<Eigen::Vector2d> points = blobs[b].points, expected_points = expected[b].points;
      std::sort(points.begin(), points.end(), less);
      std::sort(expected_points.begin(), expected_points.end(), less);
      EXPECT_EQ(points, expected_points) << "trial " << trial << " blob " << b;
    }
  }
}

}  // namespace
}  // namespace fishmocap
