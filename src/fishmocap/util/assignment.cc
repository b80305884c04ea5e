#include "fishmocap/util/assignment.h"

#include <cmath>
#include <limits>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// The Hungarian method for num_rows <= num_columns, every cost finite: the
// column of each row, each row assigned. a[r][c] with rows and columns from 1
// (row and column 0 are the virtual start of each augmenting path).
std::vector<int> AssignAllRows(const std::vector<std::vector<double>>& a, int num_rows, int num_columns) {
  const double kInfinity = std::numeric_limits<double>::infinity();
  std::vector<double> u(num_rows + 1, 0.0), v(num_columns + 1, 0.0);  // row and column potentials
  std::vector<int> row_of(num_columns + 1,
                          0);  // the row assigned to each column, 0: none
  std::vector<int> way(num_columns + 1,
                       0);  // the previous column on the shortest path
  for (int r = 1; r <= num_rows; ++r) {
    row_of[0] = r;
    int column = 0;
    std::vector<double> reduced(num_columns + 1, kInfinity);  // shortest reduced distance to each column
    std::vector<bool> used(num_columns + 1, false);
    do {
      used[column] = true;
      const int row = row_of[column];
      double delta = kInfinity;
      int next = 0;
      for (int c = 1; c <= num_columns; ++c) {
        if (used[c]) continue;
        const double d = a[row - 1][c - 1] - u[row] - v[c];
        if (d < reduced[c]) {
          reduced[c] = d;
          way[c] = column;
        }
        if (reduced[c] < delta) {
          delta = reduced[c];
          next = c;
        }
      }
      for (int c = 0; c <= num_columns; ++c) {
        if (used[c]) {
          u[row_of[c]] += delta;
          v[c] -= delta;
        } else {
          reduced[c] -= delta;
        }
      }
      column = next;
    } while (row_of[column] != 0);
    do {  // augment along the path
      const int previous = way[column];
      row_of[column] = row_of[previous];
      column = previous;
    } while (column != 0);
  }
  std::vector<int> column_of_row(num_rows, -1);
  for (int c = 1; c <= num_columns; ++c) {
    if (row_of[c] != 0) column_of_row[row_of[c] - 1] = c - 1;
  }
  return column_of_row;
}

}  // namespace

std::vector<int> OptimalAssignment(const std::vector<std::vector<double>>& cost) {
  const int num_rows = static_cast<int>(cost.size());
  const int num_columns = num_rows == 0 ? 0 : static_cast<int>(cost[0].size());
  // A forbidden pair costs more than any two sets of allowed pairs differ, so
  // that fewer forbidden pairs always win.
  double sum = 0.0;
  for (int r = 0; r < num_rows; ++r) {
    FISHMOCAP_CHECK(static_cast<int>(cost[r].size()) == num_columns)
        << "OptimalAssignment: row " << r << " has " << cost[r].size() << " costs, row 0 " << num_columns;
    for (double c : cost[r]) {
      FISHMOCAP_CHECK(!std::isnan(c) && c != -std::numeric_limits<double>::infinity())
          << "OptimalAssignment: a cost in row " << r << " is NaN or -infinity";
      if (std::isfinite(c)) sum += std::abs(c);
    }
  }
  const double forbidden = 2.0 * sum + 1.0;
  // Rows no more than columns: transpose otherwise.
  const bool transpose = num_rows > num_columns;
  const int n = transpose ? num_columns : num_rows, m = transpose ? num_rows : num_columns;
  std::vector<std::vector<double>> a(n, std::vector<double>(m));
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      const double c = transpose ? cost[j][i] : cost[i][j];
      a[i][j] = std::isfinite(c) ? c : forbidden;
    }
  }
  const std::vector<int> assigned = AssignAllRows(a, n, m);
  std::vector<int> column_of_row(num_rows, -1);
  for (int i = 0; i < n; ++i) {
    const int j = assigned[i];
    const int row = transpose ? j : i, column = transpose ? i : j;
    if (std::isfinite(cost[row][column])) column_of_row[row] = column;
  }
  return column_of_row;
}

}  // namespace fishmocap
