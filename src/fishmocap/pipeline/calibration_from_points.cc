#include "fishmocap/pipeline/calibration_from_points.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using Json = nlohmann::json;

Json ToJson(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

PickedCameraCalibration CalibrateFromPickedPoints(const Tank& tank, const TankPointPicks& picks,
                                                  const std::string& source, const std::string& camera_name,
                                                  CameraFromPointsOptions options) {
  options.width = picks.width;
  options.height = picks.height;
  std::vector<KnownPointObservation> observations;
  const std::vector<TankCorner> corners = TankCorners(tank);
  for (const TankPointPick& pick : picks.points) {
    for (const TankCorner& corner : corners) {
      if (corner.name == pick.name) observations.push_back({corner.name, corner.point_in_world, pick.pixel});
    }
  }
  PickedCameraCalibration calibration;
  try {
    calibration.estimate = EstimateCameraFromPoints(tank, observations, options);
  } catch (const Error& error) {
    FISHMOCAP_THROW(source << ": " << error.what());
  }
  calibration.points = picks.points;
  calibration.scene.tank = tank;
  calibration.scene.cameras = {calibration.estimate.camera};
  calibration.scene.cameras[0].name = camera_name;
  return calibration;
}

std::string PickedCalibrationReportJson(const PickedCameraCalibration& calibration) {
  const CameraFromPointsResult& estimate = calibration.estimate;
  const SceneCamera& camera = calibration.scene.cameras.at(0);
  Json points = Json::array();
  for (size_t i = 0; i < calibration.points.size(); ++i) {
    const TankPointPick& pick = calibration.points[i];
    const Eigen::Vector2d& residual = estimate.residual_px[i];
    points.push_back({{"name", pick.name},
                      {"pixel", {pick.pixel.x(), pick.pixel.y()}},
                      {"residual_px", {residual.x(), residual.y()}}});
  }
  const Json root = {
      {"format", "fishmocap-points-calibration/1"},
      {"camera", camera.name},
      {"view_through", ViewThroughName(camera.view_through)},
      {"focal_px", camera.pinhole.fx()},
      {"focal_sigma_px", estimate.focal_sigma_px},
      {"k1", camera.pinhole.distortion()[0]},
      {"k1_sigma", estimate.k1_sigma},
      {"principal_point_px", {camera.pinhole.cx(), camera.pinhole.cy()}},
      {"principal_point_sigma_px", {estimate.principal_point_sigma_px.x(), estimate.principal_point_sigma_px.y()}},
      {"center_m", ToJson(camera.cam_from_world.Inverse().translation)},
      {"center_sigma_m", ToJson(estimate.center_sigma_m)},
      {"rotation_sigma_deg", Degrees(estimate.rotation_sigma_rad)},
      {"rms_px", estimate.rms_px},
      {"num_parameters", estimate.num_parameters},
      {"points", points},
      {"notes", estimate.notes},
  };
  return root.dump(2) + "\n";
}

std::vector<std::string> DescribePickedCalibration(const PickedCameraCalibration& calibration) {
  const CameraFromPointsResult& estimate = calibration.estimate;
  const SceneCamera& camera = calibration.scene.cameras.at(0);
  const Eigen::Vector3d center = camera.cam_from_world.Inverse().translation;
  std::vector<std::string> lines;
  std::ostringstream line;
  line.setf(std::ios::fixed);
  line.precision(1);
  line << "camera '" << camera.name << "' through the " << ViewThroughName(camera.view_through) << ": focal length "
       << camera.pinhole.fx() << " ± " << estimate.focal_sigma_px << " px, principal point (" << camera.pinhole.cx()
       << ", " << camera.pinhole.cy() << ") px";
  lines.push_back(line.str());
  line.str("");
  line.precision(4);
  line << "k1 " << camera.pinhole.distortion()[0] << " ± " << estimate.k1_sigma << "; centre (" << center.x() << ", "
       << center.y() << ", " << center.z() << ") m ± (" << estimate.center_sigma_m.x() * 1000 << ", "
       << estimate.center_sigma_m.y() * 1000 << ", " << estimate.center_sigma_m.z() * 1000
       << ") mm; height above the floor " << center.z() << " ± " << estimate.center_sigma_m.z() * 1000 << " mm";
  lines.push_back(line.str());
  line.str("");
  size_t worst = 0;
  for (size_t i = 1; i < estimate.residual_px.size(); ++i) {
    if (estimate.residual_px[i].norm() > estimate.residual_px[worst].norm()) worst = i;
  }
  line.precision(2);
  line << calibration.points.size() << " points, " << estimate.num_parameters << " unknowns: RMS " << estimate.rms_px
       << " px, worst " << calibration.points[worst].name << " " << estimate.residual_px[worst].norm() << " px";
  lines.push_back(line.str());
  for (const std::string& note : estimate.notes) lines.push_back(note);
  return lines;
}

}  // namespace fishmocap
