#include "fishmocap/fit/camera_from_points.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Pose block: angle-axis of the rotation world -> camera (radians), then the
// camera centre in the world (metres). Intrinsics block: f, k1, cx, cy.
using PoseBlock = std::array<double, 6>;
using IntrinsicsBlock = std::array<double, 4>;
enum IntrinsicsIndex { kFocal = 0, kK1 = 1, kCx = 2, kCy = 3 };

Eigen::Matrix3d RotationOf(const double* angle_axis) {
  Eigen::Matrix3d rotation;
  ceres::AngleAxisToRotationMatrix(angle_axis, ceres::ColumnMajorAdapter3x3(rotation.data()));
  return rotation;
}

Rigid3d CamFromWorld(const PoseBlock& pose) {
  const Eigen::Matrix3d rotation = RotationOf(pose.data());
  const Eigen::Vector3d center(pose[3], pose[4], pose[5]);
  return Rigid3d(Eigen::Quaterniond(rotation), -(rotation * center));
}

// The pixel of a direction in the camera frame for an intrinsics block
// (pinhole with radial k1). False outside the region where the distortion is
// monotone (r + k1 r³ grows while 1 + 3 k1 r² > 0) or for f <= 0.
bool ProjectDirection(const Eigen::Vector3d& in_cam, const double* intrinsics, Eigen::Vector2d* pixel) {
  if (!(in_cam.z() > 0) || !(intrinsics[kFocal] > 0)) return false;
  const Eigen::Vector2d normalized = in_cam.head<2>() / in_cam.z();
  const double r2 = normalized.squaredNorm();
  if (!(1 + 3 * intrinsics[kK1] * r2 > 0)) return false;
  *pixel =
      intrinsics[kFocal] * (1 + intrinsics[kK1] * r2) * normalized + Eigen::Vector2d(intrinsics[kCx], intrinsics[kCy]);
  return true;
}

// The pixel of a known point for the camera of (pose, intrinsics): through
// the interface when the point is in the water, straight otherwise. False
// where it has none (behind the camera, the camera not in air, no path).
// `placeholder`: any pinhole; the light path does not depend on it.
bool ProjectKnownPoint(const Tank& tank, ViewThrough view_through, const PinholeCamera& placeholder,
                       const Eigen::Vector3d& point, const double* pose, const double* intrinsics,
                       Eigen::Vector2d* pixel) {
  PoseBlock pose_block;
  std::copy(pose, pose + 6, pose_block.begin());
  const Rigid3d cam_from_world = CamFromWorld(pose_block);
  const Eigen::Vector3d center(pose[3], pose[4], pose[5]);
  Eigen::Vector3d direction = point - center;
  if (tank.WaterVolume().contains(point)) {
    try {
      const RefractiveCamera camera(placeholder, cam_from_world, MakeInterface(tank, view_through));
      if (!camera.AirRayDirection(point, RefractionMethod::kExact, &direction)) return false;
    } catch (const Error&) {
      return false;  // a trial pose left the air side of the interface
    }
  }
  return ProjectDirection(cam_from_world.rotation * direction, intrinsics, pixel);
}

// One observation's reprojection residual (pixels). The refractive
// projection carries derivatives for the point only, so Ceres takes central
// differences with respect to the camera.
struct KnownPointResidual {
  const Tank* tank;
  ViewThrough view_through;
  const PinholeCamera* placeholder;
  Eigen::Vector3d point;
  Eigen::Vector2d pixel;

  bool operator()(const double* pose, const double* intrinsics, double* residual) const {
    Eigen::Vector2d projected;
    if (!ProjectKnownPoint(*tank, view_through, *placeholder, point, pose, intrinsics, &projected)) return false;
    residual[0] = projected.x() - pixel.x();
    residual[1] = projected.y() - pixel.y();
    return true;
  }
};

// The largest group of points sharing one horizontal plane (equal z), with
// at least 4 not on one line; empty when there is none.
std::vector<int> PlanarGroup(const std::vector<KnownPointObservation>& points) {
  std::map<double, std::vector<int>> by_height;
  for (int i = 0; i < static_cast<int>(points.size()); ++i) by_height[points[i].point_in_world.z()].push_back(i);
  std::vector<int> best;
  for (const auto& [height, members] : by_height) {
    if (members.size() < 4 || members.size() <= best.size()) continue;
    // Not collinear: the 2-D scatter of the points has two non-zero extents.
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int i : members) mean += points[i].point_in_world.head<2>();
    mean /= members.size();
    Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
    for (int i : members) {
      const Eigen::Vector2d d = points[i].point_in_world.head<2>() - mean;
      scatter += d * d.transpose();
    }
    const Eigen::Vector2d extents = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(scatter).eigenvalues();
    if (extents.x() > 1e-6 * extents.y()) best = members;
  }
  return best;
}

// The plane-to-image homography (3x3, up to scale) by the normalised DLT
// (Hartley & Zisserman, Multiple View Geometry, algorithm 4.2) from plane
// points (x, y) to normalised image coordinates.
Eigen::Matrix3d Homography(const std::vector<Eigen::Vector2d>& plane, const std::vector<Eigen::Vector2d>& image) {
  auto normalising = [](const std::vector<Eigen::Vector2d>& points) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const Eigen::Vector2d& p : points) mean += p;
    mean /= points.size();
    double spread = 0;
    for (const Eigen::Vector2d& p : points) spread += (p - mean).norm();
    const double scale = std::sqrt(2.0) * points.size() / std::max(spread, 1e-300);
    Eigen::Matrix3d t;
    t << scale, 0, -scale * mean.x(), 0, scale, -scale * mean.y(), 0, 0, 1;
    return t;
  };
  const Eigen::Matrix3d t_plane = normalising(plane), t_image = normalising(image);
  Eigen::MatrixXd a(2 * plane.size(), 9);
  for (size_t i = 0; i < plane.size(); ++i) {
    const Eigen::Vector3d p = t_plane * plane[i].homogeneous();
    const Eigen::Vector3d q = t_image * image[i].homogeneous();
    a.row(2 * i) << 0, 0, 0, -q.z() * p.transpose(), q.y() * p.transpose();
    a.row(2 * i + 1) << q.z() * p.transpose(), 0, 0, 0, -q.x() * p.transpose();
  }
  const Eigen::VectorXd h = Eigen::JacobiSVD<Eigen::MatrixXd>(a, Eigen::ComputeFullV).matrixV().col(8);
  const Eigen::Matrix3d normalised = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(h.data());
  return t_image.inverse() * normalised * t_plane;
}

// The pose of a pinhole camera (no distortion, focal `focal`, principal
// point `principal`) from the points `group` of one horizontal plane z = z0:
// the homography H = λ [r1 r2 R·(0,0,z0) + t] (Zhang, "A flexible new
// technique for camera calibration", 2000, section 3.1). Refraction is
// ignored: for a plane under water it is a start, not an estimate.
std::optional<PoseBlock> PoseFromPlane(const std::vector<KnownPointObservation>& points, const std::vector<int>& group,
                                       double focal, const Eigen::Vector2d& principal) {
  std::vector<Eigen::Vector2d> plane, image;
  for (int i : group) {
    plane.push_back(points[i].point_in_world.head<2>());
    image.push_back((points[i].pixel - principal) / focal);
  }
  const Eigen::Matrix3d h = Homography(plane, image);
  double lambda = 2.0 / (h.col(0).norm() + h.col(1).norm());
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : plane) mean += p;
  mean /= plane.size();
  if ((h * mean.homogeneous()).z() * lambda < 0) lambda = -lambda;  // the points in front
  Eigen::Matrix3d rotation;
  rotation.col(0) = lambda * h.col(0);
  rotation.col(1) = lambda * h.col(1);
  rotation.col(2) = rotation.col(0).cross(rotation.col(1));
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(rotation, Eigen::ComputeFullU | Eigen::ComputeFullV);
  rotation = svd.matrixU() * svd.matrixV().transpose();
  if (rotation.determinant() < 0) return std::nullopt;
  const double z0 = points[group[0]].point_in_world.z();
  const Eigen::Vector3d translation = lambda * h.col(2) - z0 * rotation.col(2);
  const Eigen::Vector3d center = -(rotation.transpose() * translation);
  if (!center.allFinite()) return std::nullopt;
  PoseBlock pose;
  const double* rotation_data = rotation.data();
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(rotation_data), pose.data());
  pose[3] = center.x();
  pose[4] = center.y();
  pose[5] = center.z();
  return pose;
}

// Which intrinsics a solve estimates besides f.
struct FreeIntrinsics {
  bool k1 = false;
  bool principal_point = false;
  int NumParameters() const { return 7 + (k1 ? 1 : 0) + (principal_point ? 2 : 0); }
};

struct Solution {
  PoseBlock pose{};
  IntrinsicsBlock intrinsics{};
  ViewThrough view_through = ViewThrough::kWaterSurface;
  double cost = std::numeric_limits<double>::infinity();
};

// Adds every observation to `problem` for the blocks of `solution`.
void AddResiduals(const Tank& tank, const std::vector<KnownPointObservation>& points, const FreeIntrinsics& free,
                  const PinholeCamera& placeholder, Solution* solution, ceres::Problem* problem) {
  for (const KnownPointObservation& point : points) {
    auto* cost = new ceres::NumericDiffCostFunction<KnownPointResidual, ceres::CENTRAL, 2, 6, 4>(
        new KnownPointResidual{&tank, solution->view_through, &placeholder, point.point_in_world, point.pixel});
    problem->AddResidualBlock(cost, nullptr, solution->pose.data(), solution->intrinsics.data());
  }
  std::vector<int> fixed;
  if (!free.k1) fixed.push_back(kK1);
  if (!free.principal_point) {
    fixed.push_back(kCx);
    fixed.push_back(kCy);
  }
  if (!fixed.empty()) problem->SetManifold(solution->intrinsics.data(), new ceres::SubsetManifold(4, fixed));
}

// Levenberg-Marquardt from `start`; infinite cost when it fails.
Solution Refine(const Tank& tank, const std::vector<KnownPointObservation>& points, const FreeIntrinsics& free,
                const PinholeCamera& placeholder, Solution start) {
  ceres::Problem problem;
  AddResiduals(tank, points, free, placeholder, &start, &problem);
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = 200;
  solver.function_tolerance = 1e-15;
  solver.gradient_tolerance = 1e-15;
  solver.parameter_tolerance = 1e-14;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  start.cost = summary.IsSolutionUsable() && summary.termination_type != ceres::FAILURE
                   ? summary.final_cost
                   : std::numeric_limits<double>::infinity();
  return start;
}

// Covariances of the blocks (zero for held entries): the inverse Gauss-Newton
// Hessian (JᵀJ)⁻¹ scaled by the residual variance 2·cost / (2N − parameters);
// nullopt when J's columns, scaled to unit norm, have a condition number
// above 10⁷ (the points do not determine the parameters).
struct Uncertainty {
  Eigen::Matrix<double, 6, 6, Eigen::RowMajor> pose;
  Eigen::Matrix<double, 4, 4, Eigen::RowMajor> intrinsics;
};
std::optional<Uncertainty> UncertaintyOf(const Tank& tank, const std::vector<KnownPointObservation>& points,
                                         const FreeIntrinsics& free, const PinholeCamera& placeholder,
                                         Solution solution) {
  if (!std::isfinite(solution.cost)) return std::nullopt;
  ceres::Problem problem;
  AddResiduals(tank, points, free, placeholder, &solution, &problem);
  // The Jacobian in the tangent space: the pose's 6 columns, then the free
  // intrinsics in block order (f, k1, cx, cy).
  ceres::CRSMatrix crs;
  double cost = 0;
  if (!problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, &crs)) return std::nullopt;
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int k = crs.rows[row]; k < crs.rows[row + 1]; ++k) jacobian(row, crs.cols[k]) = crs.values[k];
  }
  // Columns scaled to unit norm, so that the rank test does not depend on units.
  const Eigen::VectorXd norms = jacobian.colwise().norm().transpose();
  if ((norms.array() <= 0).any()) return std::nullopt;
  const Eigen::MatrixXd scaled = jacobian * norms.cwiseInverse().asDiagonal();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(scaled, Eigen::ComputeThinV);
  const Eigen::VectorXd singular = svd.singularValues();
  if (!(singular(singular.size() - 1) > 1e-7 * singular(0))) return std::nullopt;
  const Eigen::MatrixXd scaled_covariance =
      svd.matrixV() * singular.cwiseInverse().cwiseAbs2().asDiagonal() * svd.matrixV().transpose();
  const Eigen::MatrixXd covariance = norms.cwiseInverse().asDiagonal() * scaled_covariance *
                                     norms.cwiseInverse().asDiagonal() *
                                     (2.0 * cost / (2.0 * points.size() - free.NumParameters()));
  // Back to the blocks' entries; held entries have no variance.
  std::vector<int> ambient = {0, 1, 2, 3, 4, 5, 6 + kFocal};
  if (free.k1) ambient.push_back(6 + kK1);
  if (free.principal_point) {
    ambient.push_back(6 + kCx);
    ambient.push_back(6 + kCy);
  }
  Eigen::Matrix<double, 10, 10> full = Eigen::Matrix<double, 10, 10>::Zero();
  for (size_t i = 0; i < ambient.size(); ++i) {
    for (size_t j = 0; j < ambient.size(); ++j) full(ambient[i], ambient[j]) = covariance(i, j);
  }
  Uncertainty uncertainty;
  uncertainty.pose = full.topLeftCorner<6, 6>();
  uncertainty.intrinsics = full.bottomRightCorner<4, 4>();
  return uncertainty;
}

// The search's best solution: from each of options.num_focal_starts focal
// lengths (log-spaced), the pose of the homography of the plane `group`, the
// interface it looks through (given, or chosen from that pose), then
// Levenberg-Marquardt over the `free` intrinsics; infinite cost when no start
// converges.
Solution BestOfFocalStarts(const Tank& tank, const std::vector<KnownPointObservation>& points,
                           const std::vector<int>& group, const CameraFromPointsOptions& options,
                           const FreeIntrinsics& free, const PinholeCamera& placeholder) {
  const Eigen::Vector2d image_center(placeholder.cx(), placeholder.cy());
  const double size = std::max(options.width, options.height);
  Solution best;
  for (int s = 0; s < options.num_focal_starts; ++s) {
    const double fraction = options.num_focal_starts == 1 ? 0.5 : s / (options.num_focal_starts - 1.0);
    const double focal =
        size * options.min_focal_widths * std::pow(options.max_focal_widths / options.min_focal_widths, fraction);
    const std::optional<PoseBlock> pose = PoseFromPlane(points, group, focal, image_center);
    if (!pose) continue;
    Solution start;
    start.pose = *pose;
    start.intrinsics = {focal, 0.0, image_center.x(), image_center.y()};
    const Eigen::Vector3d center((*pose)[3], (*pose)[4], (*pose)[5]);
    const Eigen::Vector3d axis = RotationOf(pose->data()).row(2).transpose();
    const std::optional<ViewThrough> through =
        options.view_through ? options.view_through : ChooseViewThrough(tank, center, axis);
    if (!through) continue;
    start.view_through = *through;
    const Solution refined = Refine(tank, points, free, placeholder, start);
    if (refined.cost < best.cost) best = refined;
  }
  return best;
}

// The camera of `solution` with its 1σ (`uncertainty`) and the residual of
// every point, into `result`.
void DescribeSolution(const Tank& tank, const std::vector<KnownPointObservation>& points,
                      const CameraFromPointsOptions& options, const PinholeCamera& placeholder, const Solution& best,
                      const Uncertainty& uncertainty, CameraFromPointsResult* out) {
  CameraFromPointsResult& result = *out;
  PinholeCamera::Distortion distortion{};
  distortion[0] = best.intrinsics[kK1];
  result.camera.pinhole = PinholeCamera(options.width, options.height, best.intrinsics[kFocal], best.intrinsics[kFocal],
                                        best.intrinsics[kCx], best.intrinsics[kCy], distortion);
  result.camera.cam_from_world = CamFromWorld(best.pose);
  result.camera.view_through = best.view_through;
  result.camera.view_through_given = options.view_through.has_value();
  const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>& intrinsics_covariance = uncertainty.intrinsics;
  const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>& pose_covariance = uncertainty.pose;
  result.focal_sigma_px = std::sqrt(intrinsics_covariance(kFocal, kFocal));
  result.k1_sigma = std::sqrt(intrinsics_covariance(kK1, kK1));
  result.principal_point_sigma_px =
      Eigen::Vector2d(intrinsics_covariance(kCx, kCx), intrinsics_covariance(kCy, kCy)).cwiseSqrt();
  result.center_sigma_m = pose_covariance.diagonal().segment<3>(3).cwiseSqrt();
  result.rotation_sigma_rad = std::sqrt(pose_covariance.diagonal().head<3>().sum());
  double squared = 0;
  for (const KnownPointObservation& point : points) {
    Eigen::Vector2d projected;
    FISHMOCAP_CHECK(ProjectKnownPoint(tank, best.view_through, placeholder, point.point_in_world, best.pose.data(),
                                      best.intrinsics.data(), &projected))
        << "point '" << point.name << "' is not visible from the fitted camera";
    result.residual_px.push_back(projected - point.pixel);
    squared += result.residual_px.back().squaredNorm();
  }
  result.rms_px = std::sqrt(squared / points.size());
}

}  // namespace

void CameraFromPointsOptions::Check() const {
  FISHMOCAP_CHECK(width > 0 && height > 0) << "width, height: the image size must be > 0 pixels";
  FISHMOCAP_CHECK(min_focal_widths > 0 && max_focal_widths >= min_focal_widths)
      << "min_focal_widths, max_focal_widths: need 0 < min <= max";
  FISHMOCAP_CHECK(num_focal_starts >= 1) << "num_focal_starts: at least 1";
  FISHMOCAP_CHECK(max_relative_sigma > 0) << "max_relative_sigma: must be > 0";
}

CameraFromPointsResult EstimateCameraFromPoints(const Tank& tank, const std::vector<KnownPointObservation>& points,
                                                const CameraFromPointsOptions& options) {
  options.Check();
  const FreeIntrinsics asked{options.estimate_k1, options.estimate_principal_point};
  const int num_equations = 2 * static_cast<int>(points.size());
  if (num_equations <= asked.NumParameters()) {
    FISHMOCAP_THROW(points.size() << (points.size() == 1 ? " point gives " : " points give ") << num_equations
                                  << " equations for " << asked.NumParameters() << " unknowns: pick at least "
                                  << asked.NumParameters() / 2 + 1 << " points");
  }
  const std::vector<int> group = PlanarGroup(points);
  if (group.empty()) {
    FISHMOCAP_THROW("no 4 of the " << points.size()
                                   << " points lie on one horizontal plane (the floor's or the rim's corners) without "
                                      "being on one line: pick all four corners of the floor or of the rim");
  }
  const Eigen::Vector2d image_center(0.5 * (options.width - 1), 0.5 * (options.height - 1));
  const double size = std::max(options.width, options.height);
  const PinholeCamera placeholder(options.width, options.height, size, size, image_center.x(), image_center.y());

  // The search, with the principal point as asked and k1 = 0: corners of a
  // rectangle seen squarely lie at one image radius, so k1 trades against f
  // and the distance there, and a free k1 would let noise choose among them.
  const FreeIntrinsics searched{false, asked.principal_point};
  Solution best = BestOfFocalStarts(tank, points, group, options, searched, placeholder);
  if (!std::isfinite(best.cost)) {
    FISHMOCAP_THROW(
        "no camera explains the points: from no start did the fit converge to a camera that sees them all (are the "
        "points named right, and the tank's size and water level?)");
  }
  std::optional<Uncertainty> uncertainty = UncertaintyOf(tank, points, searched, placeholder, best);
  FreeIntrinsics used = searched;
  CameraFromPointsResult result;
  if (asked.k1) {
    // k1 from the search's camera; kept where the points fix it to better
    // than a pixel at the image's corner.
    const Solution with_k1 = Refine(tank, points, asked, placeholder, best);
    const std::optional<Uncertainty> k1_uncertainty = UncertaintyOf(tank, points, asked, placeholder, with_k1);
    const double corner_radius = (image_center + Eigen::Vector2d(0.5, 0.5)).norm() / with_k1.intrinsics[kFocal];
    const double k1_effect_px = k1_uncertainty ? with_k1.intrinsics[kFocal] * std::pow(corner_radius, 3) *
                                                     std::sqrt(k1_uncertainty->intrinsics(kK1, kK1))
                                               : std::numeric_limits<double>::infinity();
    if (std::isfinite(with_k1.cost) && k1_effect_px <= 1.0) {
      best = with_k1;
      uncertainty = k1_uncertainty;
      used = asked;
    } else {
      std::ostringstream note;
      note.setf(std::ios::fixed);
      note.precision(1);
      note << "k1 held at 0: these points do not determine it (its 1σ moves the image's corner by ";
      if (std::isfinite(k1_effect_px)) {
        note << k1_effect_px << " px";
      } else {
        note << "an unbounded amount";
      }
      note << "); pick points spread over the image radius, or calibrate the lens with a board";
      result.notes.push_back(note.str());
    }
  }
  if (!uncertainty) {
    FISHMOCAP_THROW(
        "the points do not determine the camera (its information matrix is singular): pick the corners of both the "
        "floor and the rim, spread over the image");
  }

  result.num_parameters = used.NumParameters();
  DescribeSolution(tank, points, options, placeholder, best, *uncertainty, &result);
  const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>& pose_covariance = uncertainty->pose;

  // Determinacy: the focal length and the distance to the points.
  const double focal = best.intrinsics[kFocal];
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const KnownPointObservation& point : points) centroid += point.point_in_world;
  centroid /= points.size();
  const Eigen::Vector3d center(best.pose[3], best.pose[4], best.pose[5]);
  const double distance = (center - centroid).norm();
  const Eigen::Vector3d along = (center - centroid) / distance;
  const double distance_sigma = std::sqrt(along.transpose() * pose_covariance.block<3, 3>(3, 3) * along);
  if (result.focal_sigma_px > options.max_relative_sigma * focal ||
      distance_sigma > options.max_relative_sigma * distance) {
    FISHMOCAP_THROW("the points leave the camera undetermined: focal length "
                    << focal << " ± " << result.focal_sigma_px << " px, distance " << distance << " ± "
                    << distance_sigma << " m (1σ); pick the corners of both the floor and the rim");
  }
  return result;
}

}  // namespace fishmocap
