#include "fishmocap/fit/scene_refinement.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {
namespace {

using PoseParameters = std::array<double, 6>;  // angle-axis (radians), translation (metres)

PoseParameters ToParameters(const Rigid3d& pose) {
  const Eigen::AngleAxisd angle_axis(pose.rotation);
  const Eigen::Vector3d rotation = angle_axis.angle() * angle_axis.axis();
  return {rotation.x(), rotation.y(), rotation.z(), pose.translation.x(), pose.translation.y(), pose.translation.z()};
}

Rigid3d FromParameters(const double* parameters) {
  const Eigen::Vector3d rotation(parameters[0], parameters[1], parameters[2]);
  const double angle = rotation.norm();
  const Eigen::Quaterniond quaternion =
      angle > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, rotation / angle)) : Eigen::Quaterniond::Identity();
  return Rigid3d(quaternion, Eigen::Vector3d(parameters[3], parameters[4], parameters[5]));
}

// Tank parameters refined: water level (m), glass thickness (m), water index.
using TankParameters = std::array<double, 3>;

Tank WithParameters(Tank tank, const double* parameters) {
  tank.water_level = parameters[0];
  tank.glass_thickness = parameters[1];
  tank.n_water = parameters[2];
  return tank;
}

// A marker corner seen straight through air by a pinhole camera.
struct MarkerResidual {
  const PinholeCamera* pinhole;
  Eigen::Vector3d point_in_world;
  Eigen::Vector2d pixel;

  template <typename T>
  bool operator()(const T* cam_from_world, T* residual) const {
    const T point[3] = {T(point_in_world.x()), T(point_in_world.y()), T(point_in_world.z())};
    T rotated[3];
    ceres::AngleAxisRotatePoint(cam_from_world, point, rotated);
    const Eigen::Matrix<T, 3, 1> in_cam(rotated[0] + cam_from_world[3], rotated[1] + cam_from_world[4],
                                        rotated[2] + cam_from_world[5]);
    if (!(in_cam.z() > T(0))) return false;
    const Eigen::Matrix<T, 2, 1> projected = pinhole->ProjectDirection(in_cam);
    residual[0] = projected.x() - T(pixel.x());
    residual[1] = projected.y() - T(pixel.y());
    return true;
  }
};

// Metres a corner is kept below a trial water surface.
constexpr double kSurfaceMargin = 1e-9;

// A board corner under water, projected exactly through the camera's interface.
struct BoardResidual {
  const SceneCamera* camera;
  const Tank* tank;
  Eigen::Vector3d point_in_board;
  Eigen::Vector2d pixel;

  bool operator()(const double* cam_from_world, const double* world_from_board, const double* tank_parameters,
                  double* residual) const {
    Tank refined = WithParameters(*tank, tank_parameters);
    if (!(refined.glass_thickness >= 0 && refined.n_water > refined.n_air)) return false;
    const Rigid3d pose = FromParameters(cam_from_world);
    const Eigen::Vector3d point = FromParameters(world_from_board) * point_in_board;
    // A trial step may lower the surface below a corner; the path is then
    // taken from a surface through the corner (continuous at the surface), so
    // the residual grows smoothly instead of failing.
    if (camera->view_through == ViewThrough::kWaterSurface) {
      refined.water_level = std::max(refined.water_level, point.z() + kSurfaceMargin);
    }
    try {
      const RefractiveCamera refractive(camera->pinhole, pose, MakeInterface(refined, camera->view_through));
      Eigen::Vector3d air_direction;
      if (!refractive.AirRayDirection(point, RefractionMethod::kExact, &air_direction)) return false;
      const Eigen::Vector3d in_cam = pose.rotation * air_direction;
      if (in_cam.z() <= 0) return false;
      const Eigen::Vector2d projected = camera->pinhole.ProjectDirection(in_cam);
      residual[0] = projected.x() - pixel.x();
      residual[1] = projected.y() - pixel.y();
      return true;
    } catch (const Error&) {
      return false;  // the camera left the air side of its interface
    }
  }
};

struct Problem {
  std::vector<PoseParameters> cameras;
  std::vector<PoseParameters> boards;
  TankParameters tank{};
  ceres::Problem problem;
  std::vector<std::pair<int, ceres::ResidualBlockId>> marker_blocks;  // camera, block
  std::vector<std::pair<int, ceres::ResidualBlockId>> board_blocks;
};

void AddResiduals(const Scene& scene, const std::vector<MarkerCornerObservation>& markers,
                  const std::vector<BoardCornerObservation>& board_corners, double huber_px, Problem* p) {
  const int num_cameras = static_cast<int>(scene.cameras.size());
  const int num_boards = static_cast<int>(p->boards.size());
  for (const MarkerCornerObservation& marker : markers) {
    FISHMOCAP_CHECK(marker.camera >= 0 && marker.camera < num_cameras)
        << "marker observation of camera " << marker.camera;
    auto* cost = new ceres::AutoDiffCostFunction<MarkerResidual, 2, 6>(
        new MarkerResidual{&scene.cameras[marker.camera].pinhole, marker.point_in_world, marker.pixel});
    p->marker_blocks.emplace_back(marker.camera, p->problem.AddResidualBlock(cost, new ceres::HuberLoss(huber_px),
                                                                             p->cameras[marker.camera].data()));
  }
  for (const BoardCornerObservation& corner : board_corners) {
    FISHMOCAP_CHECK(corner.camera >= 0 && corner.camera < num_cameras)
        << "board observation of camera " << corner.camera;
    FISHMOCAP_CHECK(corner.board_view >= 0 && corner.board_view < num_boards)
        << "board observation of board view " << corner.board_view;
    auto* cost = new ceres::NumericDiffCostFunction<BoardResidual, ceres::CENTRAL, 2, 6, 6, 3>(
        new BoardResidual{&scene.cameras[corner.camera], &scene.tank, corner.point_in_board, corner.pixel});
    p->board_blocks.emplace_back(
        corner.camera,
        p->problem.AddResidualBlock(cost, new ceres::HuberLoss(huber_px), p->cameras[corner.camera].data(),
                                    p->boards[corner.board_view].data(), p->tank.data()));
  }
}

// RMS of the unweighted residuals of the blocks of `camera` (-1: of all blocks); 0 when there are none.
double Rms(const Problem& p, const std::vector<std::pair<int, ceres::ResidualBlockId>>& blocks, int camera) {
  double sum = 0.0;
  int count = 0;
  for (const auto& [block_camera, block] : blocks) {
    if (camera >= 0 && block_camera != camera) continue;
    double residual[2];
    p.problem.EvaluateResidualBlock(block, /*apply_loss_function=*/false, nullptr, residual, nullptr);
    sum += residual[0] * residual[0] + residual[1] * residual[1];
    count += 2;
  }
  return count > 0 ? std::sqrt(sum / count) : 0.0;
}

ceres::Solver::Summary Solve(const SceneRefinementOptions& options, Problem* p) {
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  solver.max_num_iterations = options.max_iterations;
  solver.num_threads = options.num_threads;
  solver.function_tolerance = 1e-12;
  solver.parameter_tolerance = 1e-12;
  solver.gradient_tolerance = 1e-14;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &p->problem, &summary);
  LogDebug("scene refinement: {}", summary.BriefReport());
  return summary;
}

// The camera centre's standard deviations from the pose covariance (angle-axis,
// translation) by a numerical Jacobian of centre = -R^T t.
Eigen::Vector3d CenterStd(const PoseParameters& pose, const Eigen::Matrix<double, 6, 6>& covariance) {
  Eigen::Matrix<double, 3, 6> jacobian;
  for (int k = 0; k < 6; ++k) {
    PoseParameters plus = pose, minus = pose;
    plus[k] += 1e-7;
    minus[k] -= 1e-7;
    jacobian.col(k) =
        (FromParameters(plus.data()).Inverse().translation - FromParameters(minus.data()).Inverse().translation) / 2e-7;
  }
  return (jacobian * covariance * jacobian.transpose()).diagonal().cwiseSqrt();
}

void EstimateUncertainty(const SceneRefinementOptions& options, const ceres::Solver::Summary& summary, Problem* p,
                         SceneRefinementResult* result) {
  const int num_cameras = static_cast<int>(p->cameras.size());
  result->camera_uncertainty.assign(num_cameras, CameraPoseUncertainty{});
  const int redundancy = summary.num_residuals_reduced - summary.num_effective_parameters_reduced;
  if (redundancy <= 0) return;
  const double variance = 2.0 * summary.final_cost / redundancy;
  ceres::Covariance::Options covariance_options;
  // Sparse QR: Ceres' dense SVD path mixes Eigen allocations across its
  // library and ours (AddressSanitizer reports a bad free).
  covariance_options.algorithm_type = ceres::SPARSE_QR;
  covariance_options.num_threads = options.num_threads;
  ceres::Covariance covariance(covariance_options);
  std::vector<std::pair<const double*, const double*>> blocks;
  for (int i = 0; i < num_cameras; ++i) {
    if (options.refine_camera_poses && p->problem.HasParameterBlock(p->cameras[i].data())) {
      blocks.emplace_back(p->cameras[i].data(), p->cameras[i].data());
    }
  }
  const bool tank_free =
      p->problem.HasParameterBlock(p->tank.data()) && !p->problem.IsParameterBlockConstant(p->tank.data());
  if (tank_free) blocks.emplace_back(p->tank.data(), p->tank.data());
  if (blocks.empty() || !covariance.Compute(blocks, &p->problem)) return;
  result->uncertainty_estimated = true;
  for (int i = 0; i < num_cameras; ++i) {
    if (!options.refine_camera_poses || !p->problem.HasParameterBlock(p->cameras[i].data())) continue;
    Eigen::Matrix<double, 6, 6, Eigen::RowMajor> pose_covariance;
    covariance.GetCovarianceBlock(p->cameras[i].data(), p->cameras[i].data(), pose_covariance.data());
    pose_covariance *= variance;
    result->camera_uncertainty[i].center_std_m = CenterStd(p->cameras[i], pose_covariance);
    result->camera_uncertainty[i].rotation_std_rad = std::sqrt(pose_covariance.topLeftCorner<3, 3>().trace());
  }
  if (tank_free) {
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> tank_covariance;
    covariance.GetCovarianceBlock(p->tank.data(), p->tank.data(), tank_covariance.data());
    tank_covariance *= variance;
    result->water_level_std_m = std::sqrt(std::max(0.0, tank_covariance(0, 0)));
    result->glass_thickness_std_m = std::sqrt(std::max(0.0, tank_covariance(1, 1)));
    result->water_index_std = std::sqrt(std::max(0.0, tank_covariance(2, 2)));
  }
}

}  // namespace

void SceneRefinementOptions::Check() const {
  FISHMOCAP_CHECK(huber_px > 0) << "huber_px: must be positive";
  FISHMOCAP_CHECK(max_iterations > 0) << "max_iterations: must be positive";
  FISHMOCAP_CHECK(num_threads >= 1) << "num_threads: at least 1";
}

SceneRefinementResult RefineScene(const Scene& initial, const std::vector<Rigid3d>& initial_world_from_board,
                                  const std::vector<MarkerCornerObservation>& markers,
                                  const std::vector<BoardCornerObservation>& board_corners,
                                  const SceneRefinementOptions& options) {
  options.Check();
  Problem p;
  for (const SceneCamera& camera : initial.cameras) p.cameras.push_back(ToParameters(camera.cam_from_world));
  for (const Rigid3d& board : initial_world_from_board) p.boards.push_back(ToParameters(board));
  p.tank = {initial.tank.water_level, initial.tank.glass_thickness, initial.tank.n_water};
  AddResiduals(initial, markers, board_corners, options.huber_px, &p);
  for (PoseParameters& camera : p.cameras) {
    if (!options.refine_camera_poses && p.problem.HasParameterBlock(camera.data())) {
      p.problem.SetParameterBlockConstant(camera.data());
    }
  }
  SceneRefinementResult result;
  // A tank value is refined only when some board corner's path depends on it.
  bool through_glass = false, through_surface = false;
  for (const BoardCornerObservation& corner : board_corners) {
    const bool surface = initial.cameras[corner.camera].view_through == ViewThrough::kWaterSurface;
    through_surface = through_surface || surface;
    through_glass = through_glass || !surface;
  }
  // A board pose that one camera alone sees leaves the tank values open: a
  // thicker glass or another water level shifts its image as moving the
  // board does. Only a pose that two cameras see fixes them.
  std::map<int, std::set<int>> cameras_of_view;
  for (const BoardCornerObservation& corner : board_corners) cameras_of_view[corner.board_view].insert(corner.camera);
  const bool any_shared_view = std::any_of(cameras_of_view.begin(), cameras_of_view.end(),
                                           [](const auto& view) { return view.second.size() >= 2; });
  // A camera with neither marker corners nor a board pose that another
  // camera sees has its pose fixed by nothing but its own boards, which move
  // with it: it is kept.
  for (size_t c = 0; c < p.cameras.size(); ++c) {
    const bool has_markers = std::any_of(markers.begin(), markers.end(),
                                         [&](const MarkerCornerObservation& m) { return m.camera == int(c); });
    const bool in_shared_view = std::any_of(cameras_of_view.begin(), cameras_of_view.end(), [&](const auto& view) {
      return view.second.size() >= 2 && view.second.count(int(c)) > 0;
    });
    if (has_markers || in_shared_view || !p.problem.HasParameterBlock(p.cameras[c].data())) continue;
    if (!p.problem.IsParameterBlockConstant(p.cameras[c].data())) {
      p.problem.SetParameterBlockConstant(p.cameras[c].data());
      result.notes.push_back("camera '" + initial.cameras[c].name + "' kept: it has no marker corner and shares no "
                             "board pose with another camera, so its boards alone cannot place it");
    }
  }
  if (!any_shared_view && !board_corners.empty()) {
    if (options.refine_water_level && through_surface) {
      result.notes.push_back("water level kept: no board pose is seen by two cameras (one camera's view of a board "
                             "trades the board's depth against the water level)");
    }
    if (options.refine_glass_thickness && through_glass) {
      result.notes.push_back("glass thickness kept: no board pose is seen by two cameras (one camera's view of a "
                             "board trades the board's position against the glass)");
    }
    through_surface = through_glass = false;
  } else {
    if (options.refine_water_level && !through_surface) {
      result.notes.push_back("water level kept: no board corner is seen through the water surface");
    }
    if (options.refine_glass_thickness && !through_glass) {
      result.notes.push_back("glass thickness kept: no board corner is seen through a glass window");
    }
  }
  if (p.problem.HasParameterBlock(p.tank.data())) {
    std::vector<int> fixed;
    if (!(options.refine_water_level && through_surface)) fixed.push_back(0);
    if (!(options.refine_glass_thickness && through_glass)) fixed.push_back(1);
    if (!options.refine_water_index) fixed.push_back(2);
    if (fixed.size() == 3) {
      p.problem.SetParameterBlockConstant(p.tank.data());
    } else if (!fixed.empty()) {
      p.problem.SetManifold(p.tank.data(), new ceres::SubsetManifold(3, fixed));
    }
  }
  const ceres::Solver::Summary summary = Solve(options, &p);
  FISHMOCAP_REQUIRE(summary.termination_type != ceres::FAILURE)
      << "the scene refinement failed (Ceres: " << summary.message
      << "); check that the under-water board images show the board whole and sharp";
  result.converged = summary.termination_type == ceres::CONVERGENCE;
  result.report = summary.BriefReport();
  result.scene = initial;
  for (size_t i = 0; i < p.cameras.size(); ++i)
    result.scene.cameras[i].cam_from_world = FromParameters(p.cameras[i].data());
  result.scene.tank = WithParameters(initial.tank, p.tank.data());
  const Tank& refined = result.scene.tank;
  const std::vector<std::pair<std::string, std::string>> impossible = refined.Problems();
  if (!impossible.empty()) {
    // The views do not describe one scene: say by how much they disagree.
    std::ostringstream disagreement;
    for (size_t camera = 0; camera < p.cameras.size(); ++camera) {
      disagreement << (camera == 0 ? "" : ", ") << "camera '" << initial.cameras[camera].name << "' " << std::fixed
                   << std::setprecision(1) << Rms(p, p.board_blocks, int(camera)) << " px";
    }
    FISHMOCAP_THROW("the refinement found no consistent scene: the refined water level "
                    << refined.water_level << " m, glass thickness " << refined.glass_thickness << " m and water index "
                    << refined.n_water << " are impossible (" << impossible.front().first << ": "
                    << impossible.front().second << "), and the under-water board corners stay off by (rms) "
                    << disagreement.str()
                    << "; check that each under-water image pair shows the same board pose in every camera");
  }
  for (const PoseParameters& board : p.boards) result.world_from_board.push_back(FromParameters(board.data()));
  const int num_cameras = static_cast<int>(initial.cameras.size());
  for (int camera = 0; camera < num_cameras; ++camera) {
    result.marker_rms_px.push_back(Rms(p, p.marker_blocks, camera));
    result.board_rms_px.push_back(Rms(p, p.board_blocks, camera));
  }
  EstimateUncertainty(options, summary, &p, &result);
  return result;
}

Rigid3d RefineBoardPose(const Scene& scene, const Rigid3d& initial, const std::vector<BoardCornerObservation>& corners,
                        double* rms_px) {
  Problem p;
  for (const SceneCamera& camera : scene.cameras) p.cameras.push_back(ToParameters(camera.cam_from_world));
  p.boards.push_back(ToParameters(initial));
  p.tank = {scene.tank.water_level, scene.tank.glass_thickness, scene.tank.n_water};
  std::vector<BoardCornerObservation> single = corners;
  for (BoardCornerObservation& corner : single) corner.board_view = 0;
  AddResiduals(scene, {}, single, /*huber_px=*/2.0, &p);
  for (PoseParameters& camera : p.cameras) {
    if (p.problem.HasParameterBlock(camera.data())) p.problem.SetParameterBlockConstant(camera.data());
  }
  p.problem.SetParameterBlockConstant(p.tank.data());
  SceneRefinementOptions options;
  Solve(options, &p);
  *rms_px = Rms(p, p.board_blocks, /*camera=*/-1);
  return FromParameters(p.boards[0].data());
}

}  // namespace fishmocap
