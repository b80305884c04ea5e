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

  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Impl>, Impl, -1, int>;
  std::unique_ptr<Tree> tree;
};

NearestNeighbourIndex::NearestNeighbourIndex(int dimension, std::vector<double> points) : impl_(new Impl) {
  FISHMOCAP_CHECK(dimension >= 1) << "nearest-neighbour index: dimension must be >= 1, got " << dimension;
  FISHMOCAP_CHECK(points.size() % dimension == 0)
      << "nearest-neighbour index: " << points.size() << " values are not a multiple of dimension " << dimension;
  impl_->dimension = dimension;
  impl_->points = std::move(points);
  if (!impl_->points.empty()) {
    impl_->tree = std::make_unique<Impl::Tree>(dimension, *impl_, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    impl_->tree->buildIndex();
  }
}

NearestNeighbourIndex::~NearestNeighbourIndex() = default;

int NearestNeighbourIndex::dimension() const { return impl_->dimension; }
int NearestNeighbourIndex::size() const { return int(impl_->kdtree_get_point_count()); }

int NearestNeighbourIndex::Search(const double* query, int k, int* indices, double* squared_distances) const {
  if (!impl_->tree || k <= 0) return 0;
  return int(impl_->tree->knnSearch(query, size_t(k), indices, squared_distances));
}

}  // namespace fishmocap
