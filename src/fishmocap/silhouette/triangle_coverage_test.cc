#include "fishmocap/silhouette/triangle_coverage.h"

#include <map>
#include <utility>

#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"

namespace fishmocap {
namespace {

using testing::Uniform;
using Triangle = std::array<Eigen::Vector2d, 3>;

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// The independent count: a point-in-triangle test per triangle.
int BruteForceCount(const std::vector<Triangle>& triangles, const Eigen::Vector2d& q) {
  int count = 0;
  for (const Triangle& t : triangles) {
    const double area = Cross(t[1] - t[0], t[2] - t[0]);
    bool inside = area != 0.0;
    for (int k = 0; k < 3 && inside; ++k) inside = area * Cross(t[(k + 1) % 3] - t[k], q - t[k]) > 0.0;
    count += inside;
  }
  return count;
}

// Adds the triangles' edges with their weights, edges shared by triangles
// (equal vertex pairs) merged into one, as the contour extraction does.
void AddTriangles(const std::vector<Triangle>& triangles, TriangleCoverage* coverage) {
  auto key = [](const Eigen::Vector2d& p) { return std::make_pair(p.x(), p.y()); };
  std::map<std::pair<std::pair<double, double>, std::pair<double, double>>, std::pair<Eigen::Vector2d, int>> edges;
  for (const Triangle& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector2d a = t[k], b = t[(k + 1) % 3];
      if (key(b) < key(a)) std::swap(a, b);
      const double side = Cross(b - a, t[(k + 2) % 3] - a);
      auto& entry = edges[{key(a), key(b)}];
      entry.first = b;
      entry.second += side > 0.0 ? 1 : (side < 0.0 ? -1 : 0);
    }
  }
  coverage->Clear();
  for (const auto& [ends, edge] : edges) {
    coverage->AddEdge(Eigen::Vector2d(ends.first.first, ends.first.second), edge.first, edge.second);
  }
  coverage->Build();
}

// Counts at random points and the changes along random segments, against the
// brute-force count, for `triangles` inside [0, 100]².
void ExpectMatchesBruteForce(const std::vector<Triangle>& triangles, TriangleCoverage* coverage) {
  AddTriangles(triangles, coverage);
  std::vector<TriangleCoverage::Crossing> crossings;
  int covered = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector2d p(Uniform(-5, 105), Uniform(-5, 105));
    const int expected = BruteForceCount(triangles, p);
    ASSERT_EQ(coverage->Count(p), expected) << "at " << p.transpose();
    covered += expected > 0;
    // A short segment (as between contour samples) and a long one.
    const double length = trial % 2 ? 2.0 : 40.0;
    const Eigen::Vector2d q = p + Eigen::Vector2d(Uniform(-length, length), Uniform(-length, length));
    coverage->Crossings(p, q, &crossings);
    int count = expected;
    double previous = 0.0;
    for (const TriangleCoverage::Crossing& crossing : crossings) {
      ASSERT_GE(crossing.fraction, previous);
      // Just before the crossing, the count so far holds.
      const double before = 0.5 * (previous + crossing.fraction);
      if (crossing.fraction - previous > 1e-9) {
        ASSERT_EQ(BruteForceCount(triangles, p + before * (q - p)), count);
      }
      count += crossing.change;
      previous = crossing.fraction;
    }
    ASSERT_EQ(count, BruteForceCount(triangles, q)) << p.transpose() << " -> " << q.transpose();
  }
  EXPECT_GT(covered, 100);  // the points do fall inside triangles
}

TEST(TriangleCoverage, TriangleSoup) {
  std::vector<Triangle> triangles;
  for (int i = 0; i < 60; ++i) {
    const Eigen::Vector2d centre(Uniform(10, 90), Uniform(10, 90));
    Triangle t;
    for (Eigen::Vector2d& vertex : t) vertex = centre + Eigen::Vector2d(Uniform(-12, 12), Uniform(-12, 12));
    triangles.push_back(t);
  }
  TriangleCoverage coverage;
  ExpectMatchesBruteForce(triangles, &coverage);
}

// A perturbed grid mesh folded over itself (as a projected closed surface
// is): shared edges between triangles on opposite sides cancel, the fold
// edges count twice.
TEST(TriangleCoverage, FoldedMesh) {
  constexpr int kSide = 12;
  std::vector<Eigen::Vector2d> points;
  for (int j = 0; j <= kSide; ++j) {
    for (int i = 0; i <= kSide; ++i) {
      const double u = 5.0 + 90.0 * i / kSide, v = 5.0 + 90.0 * j / kSide;
      // Beyond the middle column the sheet folds back over the first half.
      const double folded_u = u < 50.0 ? u : 100.0 - u + 0.3 * (v - 50.0) * 0.1;
      points.emplace_back(folded_u + Uniform(-1.5, 1.5), v + Uniform(-1.5, 1.5));
    }
  }
  std::vector<Triangle> triangles;
  for (int j = 0; j < kSide; ++j) {
    for (int i = 0; i < kSide; ++i) {
      const int p00 = j * (kSide + 1) + i, p10 = p00 + 1, p01 = p00 + kSide + 1, p11 = p01 + 1;
      triangles.push_back({points[p00], points[p10], points[p11]});
      triangles.push_back({points[p00], points[p11], points[p01]});
    }
  }
  TriangleCoverage coverage;
  ExpectMatchesBruteForce(triangles, &coverage);
  // The weights cancel inside the sheet: far fewer edges than triangle sides.
  EXPECT_LT(coverage.num_edges(), int(triangles.size()));
}

TEST(TriangleCoverage, EmptySetCoversNothing) {
  TriangleCoverage coverage;
  coverage.Clear();
  coverage.Build();
  EXPECT_EQ(coverage.Count({1.0, 2.0}), 0);
  std::vector<TriangleCoverage::Crossing> crossings{{0.5, 1}};
  coverage.Crossings({0.0, 0.0}, {3.0, 3.0}, &crossings);
  EXPECT_TRUE(crossings.empty());
}

}  // namespace
}  // namespace fishmocap
