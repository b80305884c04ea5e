// The optimal one-to-one assignment of rows to columns of a cost matrix.
#pragma once

#include <vector>

namespace fishmocap {

// cost[r][c]: the cost of assigning row r to column c; +infinity forbids the
// pair. Returns the column of each row (-1: none), a one-to-one assignment
// that has, among all with the most allowed pairs, the least total cost.
// Rows and columns may differ in number. The Hungarian method with potentials
// (Jonker–Volgenant style shortest augmenting paths), O(n² m) for n <= m.
// Throws fishmocap::Error when the rows differ in length or a cost is NaN or
// −infinity.
std::vector<int> OptimalAssignment(const std::vector<std::vector<double>>& cost);

}  // namespace fishmocap
