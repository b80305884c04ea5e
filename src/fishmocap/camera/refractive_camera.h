// A camera in air that looks into the water through a flat interface: a glass
// window (air -> glass -> water, two parallel planes) or the open water surface
// (air -> water, one plane).
//
// The light path from a point S in the water to the camera centre C lies in the
// plane spanned by C, S and the interface normal (the plane of refraction).
// With u = tan(angle in air), the lateral offset reached at the depth of S,
//   f(u) = h_air u + t_glass tan(theta_glass) + d tan(theta_water),
// is strictly increasing, so the exact projection is a 1-D root of f(u) = r
// (r: lateral distance of S from C). Halley's method (Newton's with the
// curvature, cubically convergent) is started from the paraxial value
// u0 = r / (h_air + t n_air/n_glass + d n_air/n_water), a proven lower bound,
// and safeguarded by the bracket [u0, r/h_air]. Derivatives follow
// from the implicit-function theorem (one Newton correction in the scalar type
// T). See docs/conventions.md for frames and units.
//
// The camera behind a flat interface has no single centre of projection:
// back-projection returns a ray in the water (origin on the inner face).
#pragma once

#include <array>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "fishmocap/camera/pinhole_camera.h"
#include "fishmocap/geometry/rigid3.h"
#include "fishmocap/geometry/ray.h"

namespace fishmocap {

// Which camera model projects through the interface.
enum class RefractionMethod {
  kExact,  // Snell's law at every face, solved exactly (default).
  kPaper,  // The reference method: one air/water plane at the outer face, crossing
           // point found per point by 1-D minimisation of its eq. 5 from eq. 6.
  kNone,   // Straight pinhole rays; the reference method's "without compensation".
};

// Parses "exact", "paper" or "none"; throws fishmocap::Error otherwise.
RefractionMethod ParseRefractionMethod(const std::string& name);
const char* RefractionMethodName(RefractionMethod method);

// Why a point has, or has no, pixel. Every projection returns one.
enum class Visibility {
  kOk,
  kNotInWater,               // the point is outside the water volume
  kBehindCamera,             // the ray leaves the camera backwards
  kOutsideAperture,          // the path misses the glass pane or the water surface opening
  kTotalInternalReflection,  // a face reflects the ray totally (back-projection)
  kOutsideImage,             // the pixel is off the image
};
// "ok", "not_in_water", "behind_camera", "outside_aperture",
// "total_internal_reflection", "outside_image".
const char* VisibilityName(Visibility visibility);

// A rectangle on a plane parallel to the interface, at `height` metres above the
// inner face along the normal. A ray must cross it inside
// [u_min,u_max] × [v_min,v_max], in world coordinates along axis_u and axis_v.
struct ApertureRectangle {
  double height = 0.0;
  Eigen::Vector3d axis_u = Eigen::Vector3d::UnitX();
  Eigen::Vector3d axis_v = Eigen::Vector3d::UnitY();
  double u_min = 0.0, u_max = 0.0, v_min = 0.0, v_max = 0.0;
  bool Contains(const Eigen::Vector3d& point) const;
};

// The interface between the camera's air and the water.
struct FlatInterface {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, from the water towards the camera
  double inner_offset = 0.0;     // the water-side face is {x : normal · x = inner_offset}, metres
  double glass_thickness = 0.0;  // metres; 0 for the open water surface
  double n_air = 1.0;
  double n_glass = 1.49;
  double n_water = 1.333;
  // The crossings a visible path must pass through (the pane, the opening).
  static constexpr int kMaxApertures = 3;
  std::array<ApertureRectangle, kMaxApertures> apertures{};
  int num_apertures = 0;
  // The water volume, world frame, metres.
  Eigen::AlignedBox3d water_volume;
};

class RefractiveCamera {
 public:
  // Throws fishmocap::Error when the camera centre is not on the air side of the
  // outer face, or when n_air is not the smallest refractive index.
  RefractiveCamera(const PinholeCamera& pinhole, const Rigid3d& cam_from_world,
                   const FlatInterface& interface);

  const PinholeCamera& pinhole() const { return pinhole_; }
  const Rigid3d& cam_from_world() const { return cam_from_world_; }
  const FlatInterface& interface() const { return interface_; }
  // Camera centre in the world frame, metres.
  const Eigen::Vector3d& center_in_world() const { return center_in_world_; }

  // Pixel of a point in the water (world frame, metres). *pixel is written only
  // when the result is kOk.
  Visibility Project(const Eigen::Vector3d& point_in_world, RefractionMethod method,
                     Eigen::Vector2d* pixel) const;

  // Project for points[0..count): visibility[i], and pixels[i] where it is kOk
  // (NaN elsewhere). The same results as Project point by point (the tests
  // bound the difference by 1e-9 px). kExact and kNone process several points
  // at once in SIMD lanes (refractive_batch.cc); kPaper goes point by point.
  // The arrays of this and the other batch functions may be null when count
  // is 0.
  void ProjectPoints(const Eigen::Vector3d* points_in_world, int count, RefractionMethod method,
                     Eigen::Vector2d* pixels, Visibility* visibility) const;

  // Project plus the 2×3 Jacobian d pixel / d point (pixels per metre).
  // kExact and kNone only (throws for kPaper, which has no derivative).
  Visibility ProjectWithJacobian(const Eigen::Vector3d& point_in_world, RefractionMethod method,
                                 Eigen::Vector2d* pixel,
                                 Eigen::Matrix<double, 2, 3>* dpixel_dpoint) const;

  // The 2×3 Jacobian d pixel / d point (pixels per metre) of the projection of
  // a point in the water, without visibility checks (the caller knows the
  // point is visible, or wants the derivative of the same formula anyway).
  // kExact and kNone only (throws for kPaper).
  Eigen::Matrix<double, 2, 3> ProjectionJacobian(const Eigen::Vector3d& point_in_world,
                                                 RefractionMethod method) const;

  // ProjectionJacobian for points[0..count) into jacobians[i], computed
  // analytically in SIMD lanes (refractive_batch.cc). kExact and kNone only.
  void ProjectionJacobians(const Eigen::Vector3d* points_in_world, int count, RefractionMethod method,
                           Eigen::Matrix<double, 2, 3>* jacobians) const;

  // Exact projection templated on the scalar (double, ceres::Jet, Eigen
  // AutoDiffScalar). `air_tangent` is SolveAirTangent at the point's double
  // value, so derivatives are exact; no visibility checks are made.
  template <typename T>
  Eigen::Matrix<T, 2, 1> ProjectExact(const Eigen::Matrix<T, 3, 1>& point_in_world,
                                      double air_tangent) const;

  // The direction in the world frame in which light leaves the camera centre
  // to reach the point (unnormalised), for kExact, kPaper or kNone. This is the
  // core of Project, without image or aperture checks; false when it has none.
  bool AirRayDirection(const Eigen::Vector3d& point_in_world, RefractionMethod method,
                       Eigen::Vector3d* direction_in_world) const;

  // The instruction set of the batch functions below in this process: "avx2"
  // or "baseline" (SSE2 on x86-64; also when FISHMOCAP_SIMD=baseline is set).
  static const char* BatchInstructionSet();

  // AirRayDirection for points[0..count): directions[i], and ok[i] 1 where
  // AirRayDirection returns true (0 elsewhere), as ProjectPoints does for Project.
  void AirRayDirections(const Eigen::Vector3d* points_in_world, int count, RefractionMethod method,
                        Eigen::Vector3d* directions_in_world, char* ok) const;

  // AirRayDirections plus the pixel of each direction, checked only for the
  // camera's side and the distortion domain (not for the water volume, the
  // apertures or the image bounds): in_view[i] is 1 and pixels[i] set where
  // the direction exists, points forward and lies within the domain; 0 and
  // NaN elsewhere.
  void AirRayPixels(const Eigen::Vector3d* points_in_world, int count, RefractionMethod method,
                    Eigen::Vector3d* directions_in_world, Eigen::Vector2d* pixels, char* in_view) const;

  // Unit direction, at the point, of the in-water path towards the camera: the
  // refracted viewing direction, by which the reference decides which
  // triangles face the camera (ContourExtractor::SilhouetteEdges). For kNone
  // it is the straight direction to the camera centre.
  Visibility ViewingDirectionInWater(const Eigen::Vector3d& point_in_world,
                                     RefractionMethod method,
                                     Eigen::Vector3d* direction_to_camera) const;

  // The ray in the water seen by a pixel: origin on the inner face (for kNone,
  // where the straight ray crosses the inner face), unit direction into the
  // water. kOutsideAperture when the path misses the pane or opening.
  Visibility BackProject(const Eigen::Vector2d& pixel, RefractionMethod method,
                         Ray3d* ray_in_water) const;

  // u = tan(angle in air) of the exact path to a point at lateral distance
  // `lateral` and `depth` below the inner face (metres, both >= 0).
  double SolveAirTangent(double lateral, double depth) const;

 private:
  // Image, aperture and facing checks of a path leaving the camera along
  // air_direction; writes the pixel when visible.
  Visibility CheckPath(const Eigen::Vector3d& air_direction, RefractionMethod method,
                       Eigen::Vector2d* pixel) const;
  bool PaperAirRayDirection(const Eigen::Vector3d& point_in_world, Eigen::Vector3d* direction) const;
  // A point's coordinates in its plane of refraction: the vector from the
  // camera centre's normal line to the point along the faces, its length
  // (the lateral distance r), and the depth below the inner face (negative
  // above it); metres.
  struct InPlane {
    Eigen::Vector3d lateral_vector;
    double lateral;
    double depth;
  };
  InPlane InPlaneOfRefraction(const Eigen::Vector3d& point_in_world) const;

  PinholeCamera pinhole_;
  Rigid3d cam_from_world_;
  Eigen::Matrix3d rotation_cam_from_world_;
  FlatInterface interface_;
  Eigen::Vector3d center_in_world_;
  double camera_height_ = 0.0;  // above the inner face along the normal, metres
  double air_height_ = 0.0;     // camera_height_ - glass_thickness
};

template <typename T>
Eigen::Matrix<T, 2, 1> RefractiveCamera::ProjectExact(const Eigen::Matrix<T, 3, 1>& point_in_world,
                                                      double air_tangent) const {
  using std::sqrt;
  const FlatInterface& face = interface_;
  const Eigen::Matrix<T, 3, 1> normal = face.normal.cast<T>();
  const Eigen::Matrix<T, 3, 1> from_center = point_in_world - center_in_world_.cast<T>();
  const T along_normal = from_center.dot(normal);
  const Eigen::Matrix<T, 3, 1> lateral_vector = from_center - along_normal * normal;
  const T depth = -(along_normal + T(camera_height_));
  // Terms of f(u) at the solved u; only depth and the lateral distance carry
  // derivatives, so one Newton correction gives du/dpoint exactly.
  const double u = air_tangent;
  const double inv_q_glass =
      1.0 / sqrt(face.n_glass * face.n_glass +
                 (face.n_glass * face.n_glass - face.n_air * face.n_air) * u * u);
  const double inv_q_water =
      1.0 / sqrt(face.n_water * face.n_water +
                 (face.n_water * face.n_water - face.n_air * face.n_air) * u * u);
  const double tan_glass = face.n_air * u * inv_q_glass;
  const double tan_water = face.n_air * u * inv_q_water;
  // f'(u); evaluated in T (its derivative multiplies f(u) - r = 0, so it is harmless).
  const T slope = T(air_height_ + face.glass_thickness * face.n_air * face.n_glass * face.n_glass *
                                      inv_q_glass * inv_q_glass * inv_q_glass) +
                  depth * T(face.n_air * face.n_water * face.n_water * inv_q_water * inv_q_water *
                            inv_q_water);
  T lateral_over_tangent;  // u / r, the scale of the lateral vector in the air direction
  const T lateral_squared = lateral_vector.squaredNorm();
  if (lateral_squared > T(1e-24)) {
    const T lateral = sqrt(lateral_squared);
    const T u_t = T(u) + (lateral - T(air_height_ * u + face.glass_thickness * tan_glass) -
                          depth * T(tan_water)) /
                             slope;
    lateral_over_tangent = u_t / lateral;
  } else {
    // On the normal through the camera: u / r -> 1 / f'(0).
    lateral_over_tangent =
        T(1) / (T(air_height_ + face.glass_thickness * face.n_air / face.n_glass) +
                depth * T(face.n_air / face.n_water));
  }
  const Eigen::Matrix<T, 3, 1> air_direction = lateral_over_tangent * lateral_vector - normal;
  const Eigen::Matrix<T, 3, 1> direction_in_cam = rotation_cam_from_world_.cast<T>() * air_direction;
  return pinhole_.ProjectDirection(direction_in_cam);
}

}  // namespace fishmocap
