// The k-d tree search against a brute-force scan of the same points.
#include "fishmocap/fit/nearest_neighbour_index.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using testing::Uniform;

TEST(NearestNeighbourIndex, Nominal) {
  for (const int dimension : {2, 7, 32}) {
    const int num_points = 3000, k = 5;
    std::vector<double> points(size_t(num_points) * dimension);
    for (double& value : points) value = Uniform(-1.0, 1.0);
    const NearestNeighbourIndex index(dimension, points);
    EXPECT_EQ(index.size(), num_points);
    EXPECT_EQ(index.dimension(), dimension);
    for (int trial = 0; trial < 50; ++trial) {
      std::vector<double> query(dimension);
      for (double& value : query) value = Uniform(-1.2, 1.2);
      std::vector<std::pair<double, int>> brute_force;
      for (int i = 0; i < num_points; ++i) {
        double squared = 0.0;
        for (int d = 0; d < dimension; ++d) squared += std::pow(points[i * dimension + d] - query[d], 2);
        brute_force.push_back({squared, i});
      }
      std::sort(brute_force.begin(), brute_force.end());
      int indices[k];
      double squared_distances[k];
      ASSERT_EQ(index.Search(query.data(), k, indices, squared_distances), k);
      for (int j = 0; j < k; ++j) {
        EXPECT_EQ(indices[j], brute_force[j].second) << "dimension " << dimension << ", neighbour " << j;
        EXPECT_NEAR(squared_distances[j], brute_force[j].first, 1e-12);
      }
    }
  }
}

TEST(NearestNeighbourIndex, FewerPointsThanAskedFor) {
  const NearestNeighbourIndex index(2, {0.0, 0.0, 1.0, 1.0});
  int indices[4];
  double squared_distances[4];
  const double query[2] = {0.9, 0.9};
  ASSERT_EQ(index.Search(query, 4, indices, squared_distances), 2);
  EXPECT_EQ(indices[0], 1);
  EXPECT_EQ(indices[1], 0);
  const NearestNeighbourIndex empty(3, {});
  EXPECT_EQ(empty.Search(query, 1, indices, squared_distances), 0);
}

TEST(NearestNeighbourIndex, InvalidInputThrows) {
  EXPECT_THROW(NearestNeighbourIndex(0, {}), Error);
  EXPECT_THROW(NearestNeighbourIndex(3, {1.0, 2.0}), Error);
}

}  // namespace
}  // namespace fishmocap
