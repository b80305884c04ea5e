#include "fishmocap/camera/pinhole_camera.h"

#include <cmath>

#include <Eigen/Dense>
#include <unsupported/Eigen/AutoDiff>

#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Distort and its 2×2 Jacobian at a point, by forward-mode automatic
// differentiation of the templated model.
Eigen::Matrix2d DistortJacobian(const PinholeCamera& camera, const Eigen::Vector2d& point,
                                Eigen::Vector2d* value) {
  using Dual = Eigen::AutoDiffScalar<Eigen::Vector2d>;
  const Eigen::Matrix<Dual, 2, 1> dual_point(Dual(point.x(), 2, 0), Dual(point.y(), 2, 1));
  const Eigen::Matrix<Dual, 2, 1> distorted = camera.Distort(dual_point);
  *value = Eigen::Vector2d(distorted.x().value(), distorted.y().value());
  Eigen::Matrix2d jacobian;
  jacobian.row(0) = distorted.x().derivatives().transpose();
  jacobian.row(1) = distorted.y().derivatives().transpose();
  return jacobian;
}

}  // namespace

PinholeCamera::PinholeCamera(int width, int height, double fx, double fy, double cx, double cy,
                             const Distortion& distortion)
    : width_(width), height_(height), fx_(fx), fy_(fy), cx_(cx), cy_(cy), distortion_(distortion) {
  FISHMOCAP_CHECK(width > 0 && height > 0) << "image size must be positive";
  FISHMOCAP_CHECK(fx > 0 && fy > 0 && std::isfinite(fx) && std::isfinite(fy))
      << "focal lengths must be positive";
  // The distortion domain: walk outwards from the centre along rays through the
  // image corners and edge midpoints; the domain radius is where the distorted
  // radius stops growing, or 1.5 times the radius needed to cover the image.
  const double corners[][2] = {{-0.5, -0.5}, {width - 0.5, -0.5}, {-0.5, height - 0.5},
                               {width - 0.5, height - 0.5}};
  double image_radius = 0.0;
  for (const auto& corner : corners) {
    image_radius = std::max(image_radius, std::hypot((corner[0] - cx) / fx, (corner[1] - cy) / fy));
  }
  double limit = 1.5 * image_radius;
  constexpr int kSteps = 2000;
  for (int direction = 0; direction < 16 && limit > 0; ++direction) {
    const double angle = direction * kPi / 8.0;
    const Eigen::Vector2d unit(std::cos(angle), std::sin(angle));
    double previous = 0.0;
    for (int step = 1; step <= kSteps; ++step) {
      const double radius = limit * step / kSteps;
      const double distorted = Distort<double>(radius * unit).dot(unit);
      if (distorted <= previous) {
        limit = radius * (step - 1) / step;
        break;
      }
      previous = distorted;
    }
  }
  max_radius_squared_ = limit * limit;
}

std::optional<Eigen::Vector2d> PinholeCamera::Undistort(const Eigen::Vector2d& distorted) const {
  Eigen::Vector2d point = distorted;
  for (int iteration = 0; iteration < 50; ++iteration) {
    Eigen::Vector2d value;
    const Eigen::Matrix2d jacobian = DistortJacobian(*this, point, &value);
    const Eigen::Vector2d step = jacobian.inverse() * (distorted - value);
    if (!step.allFinite()) return std::nullopt;
    point += step;
    if (step.norm() < 1e-15 * (1.0 + point.norm())) break;
  }
  if (!IsInDistortionDomain(point) || (Distort<double>(point) - distorted).norm() > 1e-12) {
    return std::nullopt;
  }
  return point;
}

std::optional<Eigen::Vector3d> PinholeCamera::UnprojectToDirection(const Eigen::Vector2d& pixel) const {
  const std::optional<Eigen::Vector2d> normalized =
      Undistort(Eigen::Vector2d((pixel.x() - cx_) / fx_, (pixel.y() - cy_) / fy_));
  if (!normalized) return std::nullopt;
  return Eigen::Vector3d(normalized->x(), normalized->y(), 1.0).normalized();
}

bool PinholeCamera::IsInImage(const Eigen::Vector2d& pixel) const {
  return pixel.x() >= -0.5 && pixel.x() <= width_ - 0.5 && pixel.y() >= -0.5 &&
         pixel.y() <= height_ - 0.5;
}

}  // namespace fishmocap
