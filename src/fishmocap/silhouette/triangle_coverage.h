// How many triangles of a set of 2-D triangles cover a point, counted from
// the edges alone (the outer-contour test of model_contour.h, step 4).
//
// A triangle's boundary, traversed with the triangle on its left, winds once
// around each point inside the triangle and not around the points outside.
// Summed over a set of triangles, the count of triangles covering a point is
// therefore the winding number around it of all their edges, each edge a→b
// weighted by the net number of its triangles on its left: +1 for each whose
// third vertex c has Cross(b − a, c − a) > 0, −1 for each on its right. An
// edge between two triangles on opposite sides has weight 0 and drops out; on
// a projected closed surface what is left are the folds (weight ±2, the
// screen-space silhouette) and the edges of open parts (±1). That is far fewer
// edges than triangles, which is why the count is cheaper than testing the
// triangles.
//
// Points are in any 2-D frame (model_contour.cc uses pixels). A point that
// lies exactly on an edge gets the count of one side, the same one in Count
// and Crossings.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

namespace fishmocap {

class TriangleCoverage {
 public:
  // A change of the count along a segment p → q: at p + fraction (q − p),
  // fraction in [0, 1], the count changes by `change`.
  struct Crossing {
    double fraction;
    int change;
  };

  // Starts a new set; keeps the buffers.
  void Clear();
  // Adds the directed edge a → b with `weight` triangles net on its left
  // (weights of 0 may be left out).
  void AddEdge(const Eigen::Vector2d& a, const Eigen::Vector2d& b, int weight);
  // Builds the lookup grid over the edges added since Clear. Call before Count
  // and Crossings.
  void Build();

  // The number of triangles that cover p.
  int Count(const Eigen::Vector2d& p) const;
  // The changes of the count along p → q, in order of fraction; Count(q) is
  // Count(p) plus their sum. *crossings is overwritten.
  void Crossings(const Eigen::Vector2d& p, const Eigen::Vector2d& q, std::vector<Crossing>* crossings);

  int num_edges() const { return int(edges_.size()); }

 private:
  struct WeightedEdge {
    Eigen::Vector2d a, b;
    int weight;
    Eigen::Vector2d low, high;  // bounding box
  };
  // The count change from crossing `edge` on the way x → y (0 when the
  // segments do not cross); low and high are the box of x and y.
  static int Change(const WeightedEdge& edge, const Eigen::Vector2d& x, const Eigen::Vector2d& y,
                    const Eigen::Vector2d& low, const Eigen::Vector2d& high);
  // The cell that holds p, or -1 outside the grid.
  int CellOf(const Eigen::Vector2d& p) const;
  Eigen::Vector2d CellCentre(int cell) const;

  std::vector<WeightedEdge> edges_;
  // A grid of square cells over the edges' bounding box. Cell c lists the
  // edges whose bounding box overlaps it, cell_items_[cell_begin_[c] ..
  // cell_begin_[c + 1]), and holds the count at its centre.
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  double cell_size_ = 1.0, inverse_cell_ = 1.0;
  int width_ = 0, height_ = 0;
  std::vector<int> cell_begin_;
  std::vector<int> cell_items_;
  std::vector<int> centre_count_;
  std::vector<std::array<int, 4>> edge_cells_;  // per edge: its cells x0, y0, x1, y1
  std::vector<int> edge_stamp_;                 // per edge: Crossings call that saw it
  int stamp_ = 0;
};

}  // namespace fishmocap
