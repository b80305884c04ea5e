// Bundle adjustment of a scene's camera poses and tank parameters from
// calibration observations (Ceres is wrapped here).
//
// Two kinds of observation:
//   - marker corners: points on the outside of the tank at known world
//     positions, seen straight through air (pinhole projection with the lens
//     distortion, automatic derivatives);
//   - board corners under water: points of a board whose pose is unknown,
//     seen through the camera's interface by the exact refractive projection
//     (RefractiveCamera::Project, kExact). Their derivatives with respect to
//     camera pose and tank parameters are central differences, because the
//     refractive camera's templated projection carries derivatives for the
//     point only.
// Camera intrinsics stay fixed. Units: metres, radians, pixels.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "fishmocap/geometry/rigid3.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

struct MarkerCornerObservation {
  int camera = 0;                  // index into Scene::cameras
  Eigen::Vector3d point_in_world;  // metres
  Eigen::Vector2d pixel;           // observed, distorted image
};

struct BoardCornerObservation {
  int camera = 0;                  // index into Scene::cameras
  int board_view = 0;              // index into the board poses
  Eigen::Vector3d point_in_board;  // metres, board frame
  Eigen::Vector2d pixel;           // observed
};

struct SceneRefinementOptions {
  bool refine_camera_poses = true;
  bool refine_water_level = false;
  bool refine_glass_thickness = false;
  bool refine_water_index = false;
  // Huber loss scale on pixel residuals (pixels, > 0).
  double huber_px = 2.0;
  int max_iterations = 100;  // > 0
  // Threads Ceres uses (>= 1).
  int num_threads = 1;
  // Throws fishmocap::Error naming the first invalid field.
  void Check() const;
};

// One-sigma uncertainties from the inverse Gauss-Newton Hessian scaled by the
// residual variance.
struct CameraPoseUncertainty {
  Eigen::Vector3d center_std_m = Eigen::Vector3d::Zero();  // camera centre, world axes
  double rotation_std_rad = 0.0;                           // root of the summed angle variances
};

struct SceneRefinementResult {
  Scene scene;                                            // refined
  std::vector<Rigid3d> world_from_board;                  // refined board poses
  std::vector<double> marker_rms_px;                      // per camera (0 when it has no markers)
  std::vector<double> board_rms_px;                       // per camera (0 when it has no board corners)
  std::vector<CameraPoseUncertainty> camera_uncertainty;  // per camera; zero when not estimated
  double water_level_std_m = 0.0;
  double glass_thickness_std_m = 0.0;
  double water_index_std = 0.0;
  bool uncertainty_estimated = false;  // false when the covariance was rank deficient
  bool converged = false;
  std::string report;              // Ceres' brief report
  std::vector<std::string> notes;  // tank values asked for but kept (not observable)
};

// Refines `initial` (and the board poses `initial_world_from_board`, one per
// board view) to minimise the reprojection error of all observations. Throws
// fishmocap::Error on an observation naming a camera or board view that does
// not exist, when the solver fails, or when a refined value leaves its valid
// range. Tank values whose refinement is asked for but that no observation
// depends on are kept (result.notes says which).
SceneRefinementResult RefineScene(const Scene& initial, const std::vector<Rigid3d>& initial_world_from_board,
                                  const std::vector<MarkerCornerObservation>& markers,
                                  const std::vector<BoardCornerObservation>& board_corners,
                                  const SceneRefinementOptions& options);

// The pose of one board under water from its corners seen by the cameras of a
// fixed scene, starting from `initial`. Returns the refined pose and writes the
// RMS reprojection error (pixels).
Rigid3d RefineBoardPose(const Scene& scene, const Rigid3d& initial, const std::vector<BoardCornerObservation>& corners,
                        double* rms_px);

}  // namespace fishmocap
