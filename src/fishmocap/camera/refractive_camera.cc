#include "fishmocap/camera/refractive_camera.h"

#include <algorithm>
#include <cmath>

#include <boost/math/tools/minima.hpp>
#include <unsupported/Eigen/AutoDiff>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Refracts a unit direction crossing a face with unit normal `normal` (pointing
// back towards where the ray comes from), from index n_from to n_to (Snell's law
// in vector form). Returns false on total internal reflection.
bool Refract(const Eigen::Vector3d& direction, const Eigen::Vector3d& normal, double n_from,
             double n_to, Eigen::Vector3d* refracted) {
  const double ratio = n_from / n_to;
  const double cos_in = -normal.dot(direction);
  const double sin2_out = ratio * ratio * (1.0 - cos_in * cos_in);
  if (sin2_out > 1.0) return false;
  *refracted = ratio * direction + (ratio * cos_in - std::sqrt(1.0 - sin2_out)) * normal;
  return true;
}

}  // namespace

RefractionMethod ParseRefractionMethod(const std::string& name) {
  if (name == "exact") return RefractionMethod::kExact;
  if (name == "paper") return RefractionMethod::kPaper;
  if (name == "none") return RefractionMethod::kNone;
  FISHMOCAP_THROW("unknown refraction method '" << name << "' (expected exact, paper or none)");
}

const char* RefractionMethodName(RefractionMethod method) {
  switch (method) {
    case RefractionMethod::kExact: return "exact";
    case RefractionMethod::kPaper: return "paper";
    case RefractionMethod::kNone: return "none";
  }
  return "?";
}

const char* VisibilityName(Visibility visibility) {
  switch (visibility) {
    case Visibility::kOk: return "ok";
    case Visibility::kNotInWater: return "not_in_water";
    case Visibility::kBehindCamera: return "behind_camera";
    case Visibility::kOutsideAperture: return "outside_aperture";
    case Visibility::kTotalInternalReflection: return "total_internal_reflection";
    case Visibility::kOutsideImage: return "outside_image";
  }
  return "?";
}

bool ApertureRectangle::Contains(const Eigen::Vector3d& point) const {
  const double u = axis_u.dot(point);
  const double v = axis_v.dot(point);
  return u >= u_min && u <= u_max && v >= v_min && v <= v_max;
}

RefractiveCamera::RefractiveCamera(const PinholeCamera& pinhole, const Rigid3d& cam_from_world,
                                   const FlatInterface& interface)
    : pinhole_(pinhole),
      cam_from_world_(cam_from_world),
      rotation_cam_from_world_(cam_from_world.rotation.toRotationMatrix()),
      interface_(interface),
      center_in_world_(cam_from_world.Inverse().translation) {
  FISHMOCAP_CHECK(std::abs(interface.normal.norm() - 1.0) < 1e-9) << "interface normal must be unit";
  FISHMOCAP_CHECK(interface.glass_thickness >= 0.0) << "glass thickness must be >= 0";
  FISHMOCAP_CHECK(interface.n_air > 0 && interface.n_air <= interface.n_glass &&
                  interface.n_air <= interface.n_water)
      << "the air's refractive index must be the smallest";
  camera_height_ = interface.normal.dot(center_in_world_) - interface.inner_offset;
  air_height_ = camera_height_ - interface.glass_thickness;
  FISHMOCAP_CHECK(air_height_ > 0.0)
      << "the camera centre must lie on the air side of the interface's outer face";
}

double RefractiveCamera::SolveAirTangent(double lateral, double depth) const {
  const FlatInterface& face = interface_;
  const double t = face.glass_thickness;
  const double n_air2 = face.n_air * face.n_air;
  const double glass_n2 = face.n_glass * face.n_glass, glass_k = glass_n2 - n_air2;
  const double water_n2 = face.n_water * face.n_water, water_k = water_n2 - n_air2;
  // Bracket: tan(theta_i) <= (n_air / n_i) u gives the paraxial lower bound; the
  // glass and water terms are >= 0 so u <= lateral / h_air.
  double low = lateral / (air_height_ + t * face.n_air / face.n_glass + depth * face.n_air / face.n_water);
  double high = lateral / air_height_;
  double u = low;
  for (int iteration = 0; iteration < 100; ++iteration) {
    const double u2 = u * u;
    const double inv_q_glass = 1.0 / std::sqrt(glass_n2 + glass_k * u2);
    const double inv_q_water = 1.0 / std::sqrt(water_n2 + water_k * u2);
    const double glass_term = t * glass_n2 * inv_q_glass * inv_q_glass * inv_q_glass;  // t n_g² / q_g³
    const double water_term = depth * water_n2 * inv_q_water * inv_q_water * inv_q_water;
    const double value = air_height_ * u + face.n_air * u * (t * inv_q_glass + depth * inv_q_water) -
                         lateral;
    const double slope = air_height_ + face.n_air * (glass_term + water_term);
    // f''(u) = -3 n_air u (t n_g² k_g / q_g⁵ + d n_w² k_w / q_w⁵).
    const double curvature = -3.0 * face.n_air * u *
                             (glass_term * glass_k * inv_q_glass * inv_q_glass +
                              water_term * water_k * inv_q_water * inv_q_water);
    if (value < 0.0) {
      low = u;
    } else {
      high = u;
    }
    // Halley's step, cubically convergent: the error after a step of 1e-5 u is
    // of order 1e-15 u, below rounding of the result, so no confirming step.
    const double step = -value * slope / (slope * slope - 0.5 * value * curvature);
    if (std::abs(step) <= 1e-5 * u) return u + step;
    u += step;
    if (!(u > low && u < high)) u = 0.5 * (low + high);  // safeguard: bisect
  }
  return u;
}

bool RefractiveCamera::PaperAirRayDirection(const Eigen::Vector3d& point,
                                            Eigen::Vector3d* direction) const {
  // Reference method, section 4.2: one refracting plane I (here the outer face,
  // air -> water), the line g = I ∩ P in the plane P through C, S and the normal,
  // and the crossing g(x) found by minimising eq. 5 from the start of eq. 6.
  const Eigen::Vector3d& normal = interface_.normal;
  const Eigen::Vector3d& camera = center_in_world_;
  const double plane_offset = interface_.inner_offset + interface_.glass_thickness;
  const Eigen::Vector3d origin = camera - (normal.dot(camera) - plane_offset) * normal;  // o
  Eigen::Vector3d lateral = point - camera;
  lateral -= lateral.dot(normal) * normal;
  const double lateral_distance = lateral.norm();
  if (lateral_distance < 1e-12) {
    *direction = -normal;
    return true;
  }
  const Eigen::Vector3d line_direction = lateral / lateral_distance;  // r
  // Eq. 6: D is where the straight segment S-C meets the plane.
  const double camera_height = normal.dot(camera) - plane_offset;
  const double point_height = normal.dot(point) - plane_offset;
  const Eigen::Vector3d straight_crossing =
      camera + (camera_height / (camera_height - point_height)) * (point - camera);
  const double start = (straight_crossing - origin).dot(line_direction);
  const double index_ratio = interface_.n_water / interface_.n_air;
  // Eq. 5: sin(alpha) / sin(beta) - n1/n2, squared, as a function of x; alpha at
  // the camera, beta at the point (eqs. 3, 4).
  auto objective = [&](double x) {
    const Eigen::Vector3d on_line = origin + x * line_direction;
    const Eigen::Vector3d to_camera = on_line - camera;
    const Eigen::Vector3d to_point = on_line - point;
    const double sin_alpha = to_camera.cross(normal).norm() / to_camera.norm();
    const double sin_beta = to_point.cross(normal).norm() / to_point.norm();
    const double residual = sin_alpha / sin_beta - index_ratio;
    return residual * residual;
  };
  // The crossing lies between D and the foot of S: the minimiser searches there.
  const std::pair<double, double> minimum = boost::math::tools::brent_find_minima(
      objective, start, lateral_distance * (1.0 - 1e-12), std::numeric_limits<double>::digits);
  *direction = origin + minimum.first * line_direction - camera;
  return true;
}

bool RefractiveCamera::AirRayDirection(const Eigen::Vector3d& point, RefractionMethod method,
                                       Eigen::Vector3d* direction) const {
  switch (method) {
    case RefractionMethod::kNone:
      *direction = point - center_in_world_;
      return true;
    case RefractionMethod::kPaper:
      return PaperAirRayDirection(point, direction);
    case RefractionMethod::kExact: {
      const InPlane in_plane = InPlaneOfRefraction(point);
      if (in_plane.depth < 0.0) return false;
      if (in_plane.lateral < 1e-12) {
        *direction = -interface_.normal;
        return true;
      }
      const double u = SolveAirTangent(in_plane.lateral, in_plane.depth);
      *direction = (u / in_plane.lateral) * in_plane.lateral_vector - interface_.normal;
      return true;
    }
  }
  return false;
}

RefractiveCamera::InPlane RefractiveCamera::InPlaneOfRefraction(const Eigen::Vector3d& point) const {
  const Eigen::Vector3d from_center = point - center_in_world_;
  const double along_normal = from_center.dot(interface_.normal);
  InPlane in_plane;
  in_plane.lateral_vector = from_center - along_normal * interface_.normal;
  in_plane.lateral = in_plane.lateral_vector.norm();
  in_plane.depth = -(along_normal + camera_height_);
  return in_plane;
}

Visibility RefractiveCamera::CheckPath(const Eigen::Vector3d& air_direction,
                                       RefractionMethod method, Eigen::Vector2d* pixel) const {
  const Eigen::Vector3d direction_in_cam = rotation_cam_from_world_ * air_direction;
  if (direction_in_cam.z() <= 0.0) return Visibility::kBehindCamera;
  // The air path crosses plane heights h >= glass_thickness at C + (H - h) a /
  // (-a·n); the inner face is reached inside the water at the point's side.
  const Eigen::Vector3d& normal = interface_.normal;
  const double descent = -normal.dot(air_direction);
  if (descent <= 0.0) return Visibility::kOutsideAperture;
  // Under the exact model a face inside the glass is crossed by the refracted
  // glass segment; the other models follow their straight line.
  const bool exact = method == RefractionMethod::kExact;
  const double inverse_descent = 1.0 / descent;
  const Eigen::Vector3d outer = center_in_world_ + (air_height_ * inverse_descent) * air_direction;
  // Both directions are scaled to unit descent, so their lateral parts are the
  // tangents of the angles to the normal: tan_glass = n_air tan_air / q_glass.
  Eigen::Vector3d glass_direction = inverse_descent * air_direction;
  if (exact) {
    const Eigen::Vector3d lateral = glass_direction + normal;
    const double n_glass2 = interface_.n_glass * interface_.n_glass;
    const double q_glass =
        std::sqrt(n_glass2 + (n_glass2 - interface_.n_air * interface_.n_air) * lateral.squaredNorm());
    glass_direction = (interface_.n_air / q_glass) * lateral - normal;
  }
  for (int i = 0; i < interface_.num_apertures; ++i) {
    const ApertureRectangle& aperture = interface_.apertures[i];
    if (aperture.height > camera_height_) continue;  // the camera is below this opening
    const Eigen::Vector3d crossing =
        aperture.height >= interface_.glass_thickness
            ? Eigen::Vector3d(center_in_world_ + ((camera_height_ - aperture.height) * inverse_descent) * air_direction)
            : Eigen::Vector3d(outer + (interface_.glass_thickness - aperture.height) * glass_direction);
    if (!aperture.Contains(crossing)) return Visibility::kOutsideAperture;
  }
  const double inverse_z = 1.0 / direction_in_cam.z();
  const Eigen::Vector2d normalized(direction_in_cam.x() * inverse_z, direction_in_cam.y() * inverse_z);
  if (!pinhole_.IsInDistortionDomain(normalized)) return Visibility::kOutsideImage;
  *pixel = pinhole_.ProjectNormalized(normalized);
  if (!pinhole_.IsInImage(*pixel)) return Visibility::kOutsideImage;
  return Visibility::kOk;
}

Visibility RefractiveCamera::Project(const Eigen::Vector3d& point, RefractionMethod method,
                                     Eigen::Vector2d* pixel) const {
  if (!interface_.water_volume.contains(point)) return Visibility::kNotInWater;
  Eigen::Vector3d air_direction;
  if (!AirRayDirection(point, method, &air_direction)) return Visibility::kNotInWater;
  Eigen::Vector2d candidate;
  const Visibility visibility = CheckPath(air_direction, method, &candidate);
  if (visibility == Visibility::kOk) *pixel = candidate;
  return visibility;
}

Visibility RefractiveCamera::ProjectWithJacobian(const Eigen::Vector3d& point,
                                                 RefractionMethod method, Eigen::Vector2d* pixel,
                                                 Eigen::Matrix<double, 2, 3>* dpixel_dpoint) const {
  FISHMOCAP_CHECK(method != RefractionMethod::kPaper)
      << "the paper refraction method has no derivative";
  const Visibility visibility = Project(point, method, pixel);
  if (visibility == Visibility::kOk) *dpixel_dpoint = ProjectionJacobian(point, method);
  return visibility;
}

Eigen::Matrix<double, 2, 3> RefractiveCamera::ProjectionJacobian(const Eigen::Vector3d& point,
                                                                 RefractionMethod method) const {
  FISHMOCAP_CHECK(method != RefractionMethod::kPaper)
      << "the paper refraction method has no derivative";
  using Dual = Eigen::AutoDiffScalar<Eigen::Vector3d>;
  Eigen::Matrix<Dual, 3, 1> dual_point;
  for (int i = 0; i < 3; ++i) dual_point(i) = Dual(point(i), 3, i);
  Eigen::Matrix<Dual, 2, 1> dual_pixel;
  if (method == RefractionMethod::kExact) {
    const InPlane in_plane = InPlaneOfRefraction(point);
    dual_pixel = ProjectExact(dual_point, SolveAirTangent(in_plane.lateral, std::max(0.0, in_plane.depth)));
  } else {
    const Eigen::Matrix<Dual, 3, 1> in_cam =
        rotation_cam_from_world_.cast<Dual>() * (dual_point - center_in_world_.cast<Dual>());
    dual_pixel = pinhole_.ProjectDirection(in_cam);
  }
  Eigen::Matrix<double, 2, 3> jacobian;
  jacobian.row(0) = dual_pixel.x().derivatives().transpose();
  jacobian.row(1) = dual_pixel.y().derivatives().transpose();
  return jacobian;
}

Visibility RefractiveCamera::ViewingDirectionInWater(const Eigen::Vector3d& point,
                                                     RefractionMethod method,
                                                     Eigen::Vector3d* direction_to_camera) const {
  Eigen::Vector3d air_direction;
  if (!AirRayDirection(point, method, &air_direction)) return Visibility::kNotInWater;
  if (method == RefractionMethod::kNone) {
    *direction_to_camera = -air_direction.normalized();
    return Visibility::kOk;
  }
  // The in-water direction has the same lateral part of the ray invariant:
  // n_water sin(theta_water) = n_air sin(theta_air).
  const Eigen::Vector3d& normal = interface_.normal;
  const Eigen::Vector3d unit = air_direction.normalized();
  Eigen::Vector3d in_water;
  if (!Refract(unit, normal, interface_.n_air, interface_.n_water, &in_water)) {
    return Visibility::kTotalInternalReflection;
  }
  *direction_to_camera = -in_water;
  return Visibility::kOk;
}

Visibility RefractiveCamera::BackProject(const Eigen::Vector2d& pixel, RefractionMethod method,
                                         Ray3d* ray_in_water) const {
  const std::optional<Eigen::Vector3d> direction_in_cam = pinhole_.UnprojectToDirection(pixel);
  if (!direction_in_cam) return Visibility::kOutsideImage;
  const Eigen::Vector3d& normal = interface_.normal;
  const Eigen::Vector3d air_direction = rotation_cam_from_world_.transpose() * *direction_in_cam;
  const double descent = -normal.dot(air_direction);
  if (descent <= 0.0) return Visibility::kOutsideAperture;
  const bool exact = method == RefractionMethod::kExact;
  // Crossings of the air ray with each face and opening above the glass.
  for (int i = 0; i < interface_.num_apertures; ++i) {
    const ApertureRectangle& aperture = interface_.apertures[i];
    if ((exact && aperture.height < interface_.glass_thickness) || aperture.height > camera_height_) continue;
    const Eigen::Vector3d crossing =
        center_in_world_ + ((camera_height_ - aperture.height) / descent) * air_direction;
    if (!aperture.Contains(crossing)) return Visibility::kOutsideAperture;
  }
  const Eigen::Vector3d outer = center_in_world_ + (air_height_ / descent) * air_direction;
  if (method == RefractionMethod::kNone) {
    *ray_in_water = {center_in_world_ + (camera_height_ / descent) * air_direction, air_direction};
    return Visibility::kOk;
  }
  if (method == RefractionMethod::kPaper) {
    Eigen::Vector3d in_water;
    if (!Refract(air_direction, normal, interface_.n_air, interface_.n_water, &in_water)) {
      return Visibility::kTotalInternalReflection;
    }
    const double water_descent = -normal.dot(in_water);
    *ray_in_water = {outer + (interface_.glass_thickness / water_descent) * in_water, in_water};
    return Visibility::kOk;
  }
  Eigen::Vector3d in_glass, in_water;
  if (!Refract(air_direction, normal, interface_.n_air, interface_.n_glass, &in_glass) ||
      !Refract(in_glass, normal, interface_.n_glass, interface_.n_water, &in_water)) {
    return Visibility::kTotalInternalReflection;
  }
  const Eigen::Vector3d inner = outer + (interface_.glass_thickness / -normal.dot(in_glass)) * in_glass;
  for (int i = 0; i < interface_.num_apertures; ++i) {
    const ApertureRectangle& aperture = interface_.apertures[i];
    if (aperture.height >= interface_.glass_thickness) continue;
    const Eigen::Vector3d crossing =
        outer + ((interface_.glass_thickness - aperture.height) / -normal.dot(in_glass)) * in_glass;
    if (!aperture.Contains(crossing)) return Visibility::kOutsideAperture;
  }
  *ray_in_water = {inner, in_water};
  return Visibility::kOk;
}

}  // namespace fishmocap
