// A camera with unknown intrinsics from image points of known tank points
// (Ceres is wrapped here): the focal length, the radial distortion k1,
// optionally the principal point, and the pose.
//
// A point in the water (a floor corner, say) is seen through the camera's
// interface by the exact refractive projection (RefractiveCamera, kExact);
// a point in air (a rim corner) straight, by the pinhole with its distortion.
// Pixels are square (fx = fy = f); k2, p1, p2, k3 are zero.
//
// Why both kinds of point: a camera looking squarely down at the floor sees
// its corners as a rectangle whose size fixes only f / distance. The rim,
// nearer by the height of the walls (and the floor, seen shallower through
// the water by about 1 / n_water), breaks that: two rectangles at known
// heights fix f and the distance apart.
//
// Units: metres, radians, pixels.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "fishmocap/scene/scene.h"

namespace fishmocap {

struct KnownPointObservation {
  std::string name;                // for messages and the report
  Eigen::Vector3d point_in_world;  // metres; inside the water volume: seen through the water
  Eigen::Vector2d pixel;           // observed, distorted image
};

struct CameraFromPointsOptions {
  int width = 0, height = 0;  // the image's size, pixels (> 0)
  // k1 is estimated where the points determine it (its 1σ moves the image's
  // corner by at most 1 px); else held at 0, with a note.
  bool estimate_k1 = true;
  bool estimate_principal_point = false;  // otherwise the image centre
  // The face the camera looks into the water through; nullopt: chosen from
  // the pose (ChooseViewThrough).
  std::optional<ViewThrough> view_through;
  // Starts of the search: focal lengths log-spaced over
  // [min_focal_widths, max_focal_widths] × max(width, height), each giving a
  // pose from the points of one plane (a homography).
  double min_focal_widths = 0.3, max_focal_widths = 10.0;
  int num_focal_starts = 16;
  // A result whose 1σ focal length or camera distance to the tank exceeds
  // this fraction of itself is an error: the points do not fix the camera.
  double max_relative_sigma = 0.05;
  void Check() const;  // throws fishmocap::Error naming the field
};

struct CameraFromPointsResult {
  SceneCamera camera;                        // name empty; the caller names it
  std::vector<Eigen::Vector2d> residual_px;  // per observation, projected − observed
  double rms_px = 0.0;
  // 1σ from the inverse Gauss-Newton Hessian scaled by the residual variance
  // (2·cost / (2N − parameters)).
  double focal_sigma_px = 0.0;
  double k1_sigma = 0.0;                                               // 0 when k1 is fixed
  Eigen::Vector2d principal_point_sigma_px = Eigen::Vector2d::Zero();  // 0 when fixed
  Eigen::Vector3d center_sigma_m = Eigen::Vector3d::Zero();            // camera centre, world axes
  double rotation_sigma_rad = 0.0;                                     // root of the summed angle-axis variances
  int num_parameters = 0;                                              // estimated
  std::vector<std::string> notes;  // what was asked for but held (k1 the points do not determine)
};

// Estimates the camera. Throws fishmocap::Error with one line saying what is
// wrong: fewer equations than unknowns plus one, no four points of one tank
// plane (floor or rim) that are not collinear, no start that converges to a
// camera in front of the points on the air side of an interface, or a result
// that the points leave undetermined
// (CameraFromPointsOptions::max_relative_sigma).
CameraFromPointsResult EstimateCameraFromPoints(const Tank& tank, const std::vector<KnownPointObservation>& points,
                                                const CameraFromPointsOptions& options);

}  // namespace fishmocap
