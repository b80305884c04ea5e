#include "fishmocap/geometry/ray.h"

#include <Eigen/Dense>

namespace fishmocap {

bool IntersectRaysLeastSquares(const Ray3d* rays, int num_rays, Eigen::Vector3d* point) {
  Eigen::Matrix3d normal_matrix = Eigen::Matrix3d::Zero();
  Eigen::Vector3d right_side = Eigen::Vector3d::Zero();
  for (int i = 0; i < num_rays; ++i) {
    const Eigen::Matrix3d projector =
        Eigen::Matrix3d::Identity() - rays[i].direction * rays[i].direction.transpose();
    normal_matrix += projector;
    right_side += projector * rays[i].origin;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(normal_matrix);
  if (num_rays < 2 || eigen.eigenvalues()(0) < 1e-9 * eigen.eigenvalues()(2)) return false;
  *point = normal_matrix.ldlt().solve(right_side);
  return true;
}

}  // namespace fishmocap
