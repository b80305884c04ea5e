#include "fishmocap/util/assignment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <set>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

constexpr double kForbidden = std::numeric_limits<double>::infinity();

// How good an assignment is: its number of allowed pairs and their total cost.
struct Score {
  int pairs = 0;
  double cost = 0.0;
};

// The score of an assignment; fails the test when it is not one-to-one or
// uses a forbidden pair.
Score ScoreOf(const std::vector<std::vector<double>>& cost, const std::vector<int>& column_of_row) {
  EXPECT_EQ(column_of_row.size(), cost.size());
  Score score;
  std::set<int> taken;
  for (size_t r = 0; r < column_of_row.size(); ++r) {
    const int c = column_of_row[r];
    if (c < 0) continue;
    EXPECT_TRUE(taken.insert(c).second) << "column " << c << " twice";
    EXPECT_TRUE(std::isfinite(cost[r][c])) << "forbidden pair " << r << ", " << c;
    ++score.pairs;
    score.cost += cost[r][c];
  }
  return score;
}

// The best score by trying every assignment of each row to a free column or
// none.
void BruteForce(const std::vector<std::vector<double>>& cost, size_t row, std::vector<bool>* taken, Score so_far,
                Score* best) {
  if (row == cost.size()) {
    if (so_far.pairs > best->pairs || (so_far.pairs == best->pairs && so_far.cost < best->cost)) *best = so_far;
    return;
  }
  BruteForce(cost, row + 1, taken, so_far, best);
  for (size_t c = 0; c < taken->size(); ++c) {
    if ((*taken)[c] || !std::isfinite(cost[row][c])) continue;
    (*taken)[c] = true;
    BruteForce(cost, row + 1, taken, {so_far.pairs + 1, so_far.cost + cost[row][c]}, best);
    (*taken)[c] = false;
  }
}

TEST(OptimalAssignment, MatchesBruteForceOnRandomMatrices) {
  std::mt19937 random(7);
  std::uniform_int_distribution<int> size(0, 6);
  std::uniform_real_distribution<double> value(-5.0, 20.0), chance(0.0, 1.0);
  for (int trial = 0; trial < 2000; ++trial) {
    const int num_rows = size(random), num_columns = size(random);
    const double forbidden_share = trial % 3 == 0 ? 0.0 : 0.4;
    std::vector<std::vector<double>> cost(num_rows, std::vector<double>(num_columns));
    for (auto& row : cost) {
      for (double& c : row) {
        // Some integer costs, so that ties occur.
        c = chance(random) < forbidden_share ? kForbidden
                                             : (trial % 2 ? std::round(value(random) / 5.0) : value(random));
      }
    }
    Score best;
    std::vector<bool> taken(num_columns, false);
    BruteForce(cost, 0, &taken, {}, &best);
    const Score score = ScoreOf(cost, OptimalAssignment(cost));
    SCOPED_TRACE("trial " + std::to_string(trial) + ": " + std::to_string(num_rows) + "x" +
                 std::to_string(num_columns));
    EXPECT_EQ(score.pairs, best.pairs);
    EXPECT_NEAR(score.cost, best.cost, 1e-9);
  }
}

TEST(OptimalAssignment, PrefersMorePairsToALowerCost) {
  // 0->0 alone costs 1; 0->1 and 1->0 cost 100 but make two pairs.
  EXPECT_EQ(OptimalAssignment({{1.0, 50.0}, {50.0, kForbidden}}), (std::vector<int>{1, 0}));
}

TEST(OptimalAssignment, HandlesFortyRowsAndColumns) {
  // A shuffled identity: cost 0 on the permutation, 1 elsewhere.
  std::vector<int> permutation(40);
  for (int i = 0; i < 40; ++i) permutation[i] = (i * 7 + 3) % 40;
  std::vector<std::vector<double>> cost(40, std::vector<double>(40, 1.0));
  for (int i = 0; i < 40; ++i) cost[i][permutation[i]] = 0.0;
  EXPECT_EQ(OptimalAssignment(cost), permutation);
}

TEST(OptimalAssignment, RejectsRaggedAndNaNCosts) {
  EXPECT_THROW(OptimalAssignment({{1.0, 2.0}, {1.0}}), Error);
  EXPECT_THROW(OptimalAssignment({{std::nan("")}}), Error);
}

}  // namespace
}  // namespace fishmocap
