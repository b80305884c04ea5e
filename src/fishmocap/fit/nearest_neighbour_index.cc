#include "fishmocap/fit/nearest_neighbour_index.h"

#include <nanoflann.hpp>

#include "fishmocap/util/check.h"

namespace fishmocap {

// nanoflann's data-set adaptor over the row-major points.
struct NearestNeighbourIndex::Impl {
  int dimension = 1;
  std::vector<double> points;

  size_t kdtree_get_point_count() const { return points.size() / dimension; }
  double kdtree_get_pt(size_t index, size_t dim) const { return points[index * dimension + dim]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }

  // A tree of dimension Dim, or of any dimension for -1. nanoflann's search
  // keeps its per-dimension distances in a std::array when Dim is fixed, but
  // allocates a std::vector per search otherwise; 2-D points (contour points,
  // searched in the fit's residual loop) get the fixed-size tree.
  template <int Dim>
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Impl>, Impl, Dim, int>;
  std::unique_ptr<Tree<2>> tree_2d;
  std::unique_ptr<Tree<-1>> tree;  // other dimensions
};

NearestNeighbourIndex::NearestNeighbourIndex(int dimension, std::vector<double> points) : impl_(new Impl) {
  FISHMOCAP_CHECK(dimension >= 1) << "nearest-neighbour index: dimension must be >= 1, got " << dimension;
  FISHMOCAP_CHECK(points.size() % dimension == 0)
      << "nearest-neighbour index: " << points.size() << " values are not a multiple of dimension " << dimension;
  impl_->dimension = dimension;
  impl_->points = std::move(points);
  if (impl_->points.empty()) return;
  // The constructors build the tree.
  const nanoflann::KDTreeSingleIndexAdaptorParams params(10);
  if (dimension == 2) {
    impl_->tree_2d = std::make_unique<Impl::Tree<2>>(dimension, *impl_, params);
  } else {
    impl_->tree = std::make_unique<Impl::Tree<-1>>(dimension, *impl_, params);
  }
}

NearestNeighbourIndex::~NearestNeighbourIndex() = default;

int NearestNeighbourIndex::dimension() const { return impl_->dimension; }
int NearestNeighbourIndex::size() const { return int(impl_->kdtree_get_point_count()); }

int NearestNeighbourIndex::Search(const double* query, int k, int* indices, double* squared_distances) const {
  if (k <= 0) return 0;
  if (impl_->tree_2d) return int(impl_->tree_2d->knnSearch(query, size_t(k), indices, squared_distances));
  if (impl_->tree) return int(impl_->tree->knnSearch(query, size_t(k), indices, squared_distances));
  return 0;
}

}  // namespace fishmocap
