// Rays and planes in 3-D.
#pragma once

#include <Eigen/Core>

namespace fishmocap {

// Points origin + lambda * direction, lambda >= 0. direction is unit length.
struct Ray3d {
  Eigen::Vector3d origin;
  Eigen::Vector3d direction;
  Eigen::Vector3d At(double lambda) const { return origin + lambda * direction; }
};

// The plane {x : normal · x = offset}; normal is unit length.
struct Plane3d {
  Eigen::Vector3d normal;
  double offset = 0.0;
  // Signed distance of a point, positive on the side the normal points to.
  double SignedDistance(const Eigen::Vector3d& point) const { return normal.dot(point) - offset; }
};

// Closest point to a set of rays in the least-squares sense (sum of squared
// perpendicular distances). Returns false when the rays are (nearly) parallel.
bool IntersectRaysLeastSquares(const Ray3d* rays, int num_rays, Eigen::Vector3d* point);

}  // namespace fishmocap
