#include "fishmocap/silhouette/triangle_coverage.h"

#include <algorithm>
#include <cmath>

namespace fishmocap {
namespace {

// Grid cells per edge: enough that a cell holds a few edges, few enough that
// the build stays a small part of the cost.
constexpr double kCellsPerEdge = 2.0;
// At most this many cells along the longer side, whatever the edges' spread.
constexpr double kMaxCellsAlong = 1024.0;

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

}  // namespace

inline int TriangleCoverage::Change(const WeightedEdge& edge, const Eigen::Vector2d& x, const Eigen::Vector2d& y,
                                    const Eigen::Vector2d& low, const Eigen::Vector2d& high) {
  // Segments whose boxes are apart do not cross (most candidates).
  if (edge.high.x() < low.x() || edge.low.x() > high.x() || edge.high.y() < low.y() || edge.low.y() > high.y()) {
    return 0;
  }
  // Sides of the edge's line: +1 left, -1 right or on it; of the line x → y:
  // on it counts as left. The segments cross when both pairs differ.
  const Eigen::Vector2d direction = edge.b - edge.a;
  const int side_x = Cross(direction, x - edge.a) > 0.0 ? 1 : -1;
  const int side_y = Cross(direction, y - edge.a) > 0.0 ? 1 : -1;
  if (side_x == side_y) return 0;
  const Eigen::Vector2d path = y - x;
  if ((Cross(path, edge.a - x) >= 0.0) == (Cross(path, edge.b - x) >= 0.0)) return 0;
  // From its right to its left adds the edge's triangles.
  return edge.weight * (side_y - side_x) / 2;
}

void TriangleCoverage::Clear() { edges_.clear(); }

void TriangleCoverage::AddEdge(const Eigen::Vector2d& a, const Eigen::Vector2d& b, int weight) {
  if (weight != 0) edges_.push_back({a, b, weight, a.cwiseMin(b), a.cwiseMax(b)});
}

int TriangleCoverage::CellOf(const Eigen::Vector2d& p) const {
  const Eigen::Vector2d position = (p - origin_) * inverse_cell_;
  // Truncation is floor here: negative positions are outside.
  if (!(position.x() >= 0.0 && position.y() >= 0.0 && position.x() < width_ && position.y() < height_)) return -1;
  return int(position.y()) * width_ + int(position.x());
}

Eigen::Vector2d TriangleCoverage::CellCentre(int cell) const {
  return origin_ + cell_size_ * Eigen::Vector2d(cell % width_ + 0.5, cell / width_ + 0.5);
}

void TriangleCoverage::Build() {
  const int num_edges = int(edges_.size());
  width_ = height_ = 0;
  cell_begin_.assign(1, 0);
  cell_items_.clear();
  centre_count_.clear();
  edge_stamp_.assign(num_edges, stamp_);
  if (num_edges == 0) return;
  Eigen::Vector2d low = edges_[0].a, high = edges_[0].a;
  for (const WeightedEdge& edge : edges_) {
    low = low.cwiseMin(edge.low);
    high = high.cwiseMax(edge.high);
  }
  const Eigen::Vector2d extent = high - low;
  const double longer = extent.maxCoeff();
  cell_size_ = std::max({std::sqrt(extent.x() * extent.y() / (kCellsPerEdge * num_edges)), longer / kMaxCellsAlong,
                         1e-9 * std::max(1.0, low.cwiseAbs().maxCoeff())});
  inverse_cell_ = 1.0 / cell_size_;
  origin_ = low;
  width_ = int(extent.x() * inverse_cell_) + 1;
  height_ = int(extent.y() * inverse_cell_) + 1;
  const int num_cells = width_ * height_;

  // The cells of each edge's box; count the edges of each cell, then fill the
  // cells in order.
  cell_begin_.assign(num_cells + 1, 0);
  edge_cells_.resize(num_edges);
  for (int e = 0; e < num_edges; ++e) {
    const WeightedEdge& edge = edges_[e];
    const Eigen::Vector2d box_low = (edge.low - origin_) * inverse_cell_;
    const Eigen::Vector2d box_high = (edge.high - origin_) * inverse_cell_;
    std::array<int, 4>& range = edge_cells_[e];
    range = {std::clamp(int(box_low.x()), 0, width_ - 1), std::clamp(int(box_low.y()), 0, height_ - 1),
             std::clamp(int(box_high.x()), 0, width_ - 1), std::clamp(int(box_high.y()), 0, height_ - 1)};
    for (int y = range[1]; y <= range[3]; ++y) {
      for (int x = range[0]; x <= range[2]; ++x) ++cell_begin_[y * width_ + x + 1];
    }
  }
  for (int c = 0; c < num_cells; ++c) cell_begin_[c + 1] += cell_begin_[c];
  cell_items_.resize(cell_begin_[num_cells]);
  for (int e = 0; e < num_edges; ++e) {
    const std::array<int, 4>& range = edge_cells_[e];
    for (int y = range[1]; y <= range[3]; ++y) {
      for (int x = range[0]; x <= range[2]; ++x) cell_items_[cell_begin_[y * width_ + x]++] = e;
    }
  }
  // The fill advanced every begin to the next cell's; shift back.
  for (int c = num_cells; c > 0; --c) cell_begin_[c] = cell_begin_[c - 1];
  cell_begin_[0] = 0;

  // The count at each cell centre: the winding number of the edges around it,
  // from a ray along +u through the centres of the cell's row. An edge going
  // towards +v adds its weight to the centres left of where it crosses the
  // ray, one going towards −v subtracts it; an edge crosses the row's ray
  // when the ray is in [lower v, upper v) (so that two edges meeting on the
  // ray count once). First each crossing is added at the last cell left of it,
  // then every row is summed from the right.
  centre_count_.assign(num_cells, 0);
  for (const WeightedEdge& edge : edges_) {
    const double v_low = std::min(edge.a.y(), edge.b.y()), v_high = std::max(edge.a.y(), edge.b.y());
    if (v_low == v_high) continue;
    const int sign = edge.b.y() > edge.a.y() ? edge.weight : -edge.weight;
    // A row or two more than needed (truncation for floor and ceil); the
    // test below picks the rows.
    const int first_row = std::max(0, int((v_low - origin_.y()) * inverse_cell_ - 0.5) - 1);
    const int last_row = std::min(height_ - 1, int((v_high - origin_.y()) * inverse_cell_ - 0.5) + 1);
    for (int y = first_row; y <= last_row; ++y) {
      const double v = origin_.y() + (y + 0.5) * cell_size_;
      if (v < v_low || v >= v_high) continue;
      const double u = edge.a.x() + (v - edge.a.y()) * (edge.b.x() - edge.a.x()) / (edge.b.y() - edge.a.y());
      int x = std::clamp(int((u - origin_.x()) * inverse_cell_ - 0.5), -1, width_ - 1);
      while (x + 1 < width_ && origin_.x() + (x + 1.5) * cell_size_ < u) ++x;
      while (x >= 0 && origin_.x() + (x + 0.5) * cell_size_ >= u) --x;
      if (x >= 0) centre_count_[y * width_ + x] += sign;
    }
  }
  for (int y = 0; y < height_; ++y) {
    int* row = centre_count_.data() + y * width_;
    for (int x = width_ - 2; x >= 0; --x) row[x] += row[x + 1];
  }
}

int TriangleCoverage::Count(const Eigen::Vector2d& p) const {
  const int cell = CellOf(p);
  if (cell < 0) return 0;  // outside the edges' box: no triangle
  // From the cell's centre to p, inside the cell: only its edges can cross.
  const Eigen::Vector2d centre = CellCentre(cell);
  int count = centre_count_[cell];
  const Eigen::Vector2d low = centre.cwiseMin(p), high = centre.cwiseMax(p);
  for (int i = cell_begin_[cell]; i < cell_begin_[cell + 1]; ++i) {
    count += Change(edges_[cell_items_[i]], centre, p, low, high);
  }
  return count;
}

void TriangleCoverage::Crossings(const Eigen::Vector2d& p, const Eigen::Vector2d& q, std::vector<Crossing>* crossings) {
  crossings->clear();
  if (width_ == 0) return;
  ++stamp_;
  const Eigen::Vector2d box_low = p.cwiseMin(q), box_high = p.cwiseMax(q);
  const Eigen::Vector2d low = (box_low - origin_) * inverse_cell_;
  const Eigen::Vector2d high = (box_high - origin_) * inverse_cell_;
  // Truncation is floor for the non-negative positions that matter; cells
  // beyond the grid hold nothing.
  const int x0 = std::max(0, int(low.x())), y0 = std::max(0, int(low.y()));
  const int x1 = std::min(width_ - 1, int(std::min(high.x(), double(width_))));
  const int y1 = std::min(height_ - 1, int(std::min(high.y(), double(height_))));
  if (high.x() < 0.0 || high.y() < 0.0) return;
  const Eigen::Vector2d path = q - p;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const int cell = y * width_ + x;
      for (int i = cell_begin_[cell]; i < cell_begin_[cell + 1]; ++i) {
        const int e = cell_items_[i];
        if (edge_stamp_[e] == stamp_) continue;
        edge_stamp_[e] = stamp_;
        const WeightedEdge& edge = edges_[e];
        const int change = Change(edge, p, q, box_low, box_high);
        if (change == 0) continue;
        const Eigen::Vector2d direction = edge.b - edge.a;
        const double fraction = std::clamp(Cross(edge.a - p, direction) / Cross(path, direction), 0.0, 1.0);
        crossings->push_back({fraction, change});
      }
    }
  }
  std::sort(crossings->begin(), crossings->end(),
            [](const Crossing& a, const Crossing& b) { return a.fraction < b.fraction; });
}

}  // namespace fishmocap
