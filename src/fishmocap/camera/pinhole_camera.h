// Pinhole camera with OpenCV lens distortion.
//
// Conventions (docs/conventions.md): camera x right, y down, z forward; the
// centre of pixel (0,0) is at u=0, v=0. Distortion is OpenCV's: radial
// k1,k2,k3 (and k4,k5,k6 of the rational model) and tangential p1,p2.
#pragma once

#include <array>
#include <optional>

#include <Eigen/Core>

namespace fishmocap {

class PinholeCamera {
 public:
  // OpenCV's order: k1, k2, p1, p2, k3, k4, k5, k6. Unused entries are zero;
  // with k4 = k5 = k6 = 0 the rational model is the 5-coefficient model.
  using Distortion = std::array<double, 8>;

  PinholeCamera() = default;
  // width, height: image size in pixels (> 0); fx, fy (> 0), cx, cy: pixels.
  // Throws fishmocap::Error on invalid values.
  PinholeCamera(int width, int height, double fx, double fy, double cx, double cy,
                const Distortion& distortion = {});

  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  const Distortion& distortion() const { return distortion_; }

  // Applies the lens distortion to normalised image coordinates (x/z, y/z).
  template <typename T>
  Eigen::Matrix<T, 2, 1> Distort(const Eigen::Matrix<T, 2, 1>& undistorted) const;

  // Pixel of a direction (or point) in the camera frame. The caller ensures
  // direction.z() > 0. No image-bounds check.
  template <typename T>
  Eigen::Matrix<T, 2, 1> ProjectDirection(const Eigen::Matrix<T, 3, 1>& direction_in_cam) const {
    const T inverse_z = T(1) / direction_in_cam.z();
    return ProjectNormalized(Eigen::Matrix<T, 2, 1>(direction_in_cam.x() * inverse_z,
                                                    direction_in_cam.y() * inverse_z));
  }

  // Pixel of normalised image coordinates (x/z, y/z). No image-bounds check.
  template <typename T>
  Eigen::Matrix<T, 2, 1> ProjectNormalized(const Eigen::Matrix<T, 2, 1>& undistorted) const {
    const Eigen::Matrix<T, 2, 1> distorted = Distort(undistorted);
    return Eigen::Matrix<T, 2, 1>(T(fx_) * distorted.x() + T(cx_), T(fy_) * distorted.y() + T(cy_));
  }

  // Inverse of Distort by Newton's method. Returns nullopt when it does not
  // converge to 1e-12 (a pixel outside the range where the distortion is
  // invertible).
  std::optional<Eigen::Vector2d> Undistort(const Eigen::Vector2d& distorted) const;

  // Unit direction in the camera frame of the ray through a pixel; nullopt as
  // for Undistort.
  std::optional<Eigen::Vector3d> UnprojectToDirection(const Eigen::Vector2d& pixel) const;

  // True when the pixel lies on the image: u in [-0.5, width-0.5], v likewise.
  bool IsInImage(const Eigen::Vector2d& pixel) const;

  // True when the normalised coordinates lie within the region where the
  // distortion polynomial is monotone and covers the image (so a far
  // off-axis point cannot fold back into the image).
  bool IsInDistortionDomain(const Eigen::Vector2d& undistorted) const {
    return undistorted.squaredNorm() <= max_radius_squared_;
  }
  // The squared radius bound of IsInDistortionDomain.
  double max_distortion_radius_squared() const { return max_radius_squared_; }

 private:
  int width_ = 0;
  int height_ = 0;
  double fx_ = 1.0, fy_ = 1.0, cx_ = 0.0, cy_ = 0.0;
  Distortion distortion_{};
  double max_radius_squared_ = 0.0;
};

template <typename T>
Eigen::Matrix<T, 2, 1> PinholeCamera::Distort(const Eigen::Matrix<T, 2, 1>& undistorted) const {
  const Distortion& d = distortion_;
  const T x = undistorted.x();
  const T y = undistorted.y();
  const T r2 = x * x + y * y;
  const T r4 = r2 * r2;
  const T r6 = r4 * r2;
  const T radial = (T(1) + T(d[0]) * r2 + T(d[1]) * r4 + T(d[4]) * r6) /
                   (T(1) + T(d[5]) * r2 + T(d[6]) * r4 + T(d[7]) * r6);
  const T xy2 = T(2) * x * y;
  return Eigen::Matrix<T, 2, 1>(x * radial + T(d[2]) * xy2 + T(d[3]) * (r2 + T(2) * x * x),
                                y * radial + T(d[2]) * (r2 + T(2) * y * y) + T(d[3]) * xy2);
}

}  // namespace fishmocap
