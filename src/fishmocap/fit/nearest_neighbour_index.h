// k-nearest-neighbour search over a fixed set of points of any dimension, in
// the Euclidean metric. The only user of nanoflann (a k-d tree).
#pragma once

#include <memory>
#include <vector>

namespace fishmocap {

class NearestNeighbourIndex {
 public:
  // Indexes `points`: num_points × dimension values, row-major (point i is
  // points[i * dimension … (i + 1) * dimension)). Throws fishmocap::Error for
  // dimension < 1 or a size that is not a multiple of it. An empty set is
  // allowed (every search then finds nothing).
  NearestNeighbourIndex(int dimension, std::vector<double> points);
  ~NearestNeighbourIndex();
  NearestNeighbourIndex(const NearestNeighbourIndex&) = delete;
  NearestNeighbourIndex& operator=(const NearestNeighbourIndex&) = delete;

  int dimension() const;
  int size() const;

  // The min(k, size()) points nearest to query (dimension() values), nearest
  // first: their indices and squared distances (arrays of k entries; only the
  // returned count is written). Thread-safe. Does not allocate for dimension
  // 2 (nanoflann's search of other dimensions allocates a small vector).
  int Search(const double* query, int k, int* indices, double* squared_distances) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fishmocap
