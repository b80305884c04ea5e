#include "fishmocap/pipeline/tank_calibration.h"

#include <algorithm>
#include <utility>

#include <Eigen/SVD>

#include "fishmocap/imaging/calibration_targets.h"
#include "fishmocap/imaging/image_io.h"
#include "fishmocap/imaging/water_line.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {
namespace {

// Rejects a set of 3-D points that does not span a plane well (collinear or
// coincident points): the second singular value of the centred points must be
// at least 5 % of the first.
bool IsDegenerate(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 4) return true;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::MatrixXd centred(points.size(), 3);
  for (size_t i = 0; i < points.size(); ++i) centred.row(i) = (points[i] - mean).transpose();
  const Eigen::Vector3d singular = Eigen::JacobiSVD<Eigen::MatrixXd>(centred).singularValues();
  return singular(0) <= 1e-9 || singular(1) < 0.05 * singular(0);
}

std::string IdList(const std::vector<int>& ids) {
  std::string text;
  for (int id : ids) text += (text.empty() ? "" : ", ") + std::to_string(id);
  return text.empty() ? "none" : text;
}

// The 2-D/3-D correspondences of one camera, from its marker image or points file.
struct CameraCorrespondences {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> pixels;
  std::vector<std::pair<int, int>> labels;  // marker id and corner, or (-1, index)
  std::string source;
};

CameraCorrespondences GatherCorrespondences(const TankCameraInput& input, const MarkerLayout& layout, int min_markers) {
  CameraCorrespondences result;
  const std::string who = "camera '" + input.name + "'";
  if (!input.points_file.empty()) {
    result.source = input.points_file.string();
    const std::vector<ClickedPoint> clicked = ReadClickedPoints(input.points_file);
    for (size_t i = 0; i < clicked.size(); ++i) {
      result.points.push_back(clicked[i].world);
      result.pixels.push_back(clicked[i].pixel);
      result.labels.emplace_back(-1, static_cast<int>(i));
    }
    if (result.points.size() < 4) {
      FISHMOCAP_THROW(result.source << ": " << who << ": " << result.points.size() << " points given, need at least 4");
    }
  } else {
    result.source = input.marker_image.string();
    const Image8 image = ReadImage(input.marker_image, 1);
    if (image.width != input.intrinsics.width() || image.height != input.intrinsics.height()) {
      FISHMOCAP_THROW(result.source << ": " << who << ": image is " << image.width << "x" << image.height
                                    << " but the intrinsics are for " << input.intrinsics.width() << "x"
                                    << input.intrinsics.height());
    }
    std::vector<int> seen, unknown;
    for (const MarkerDetection& marker : DetectMarkers(image, layout.dictionary)) {
      const TankMarker* known = layout.Find(marker.id);
      if (!known) {
        unknown.push_back(marker.id);
        continue;
      }
      seen.push_back(marker.id);
      for (int k = 0; k < 4; ++k) {
        result.points.push_back(known->corners[k]);
        result.pixels.push_back(marker.corners[k]);
        result.labels.emplace_back(marker.id, k);
      }
    }
    if (static_cast<int>(seen.size()) < min_markers) {
      FISHMOCAP_THROW(result.source << ": " << who << " sees " << seen.size() << " marker(s) of the layout (ids "
                                    << IdList(seen) << "), need at least " << min_markers
                                    << " (a marker missing, covered or out of view?"
                                    << (unknown.empty() ? "" : " ids not in the layout: " + IdList(unknown)) << ")");
    }
  }
  if (IsDegenerate(result.points)) {
    FISHMOCAP_THROW(result.source << ": " << who
                                  << ": degenerate marker layout: the known 3-D points seen are (nearly) collinear or "
                                     "coincident, so they do not fix the camera pose");
  }
  return result;
}

// Empty when all cameras are linked through shared marker corners (or clicked
// world points, equal to 0.1 mm); otherwise a sentence naming the cameras
// linked to the first one against the rest, with their sources and markers.
std::string UnlinkedCameras(const std::vector<TankCameraInput>& cameras,
                            const std::vector<CameraCorrespondences>& found) {
  const size_t n = cameras.size();
  auto share = [&](size_t a, size_t b) {
    for (size_t i = 0; i < found[a].points.size(); ++i) {
      for (size_t j = 0; j < found[b].points.size(); ++j) {
        const bool same_marker = found[a].labels[i].first >= 0 && found[a].labels[i] == found[b].labels[j];
        const bool same_point = (found[a].points[i] - found[b].points[j]).norm() < 1e-4;
        if (same_marker || same_point) return true;
      }
    }
    return false;
  };
  // Cameras reachable from camera 0 through shared points.
  std::vector<bool> linked(n, false);
  std::vector<size_t> stack = {0};
  linked[0] = true;
  while (!stack.empty()) {
    const size_t a = stack.back();
    stack.pop_back();
    for (size_t b = 0; b < n; ++b) {
      if (!linked[b] && share(a, b)) {
        linked[b] = true;
        stack.push_back(b);
      }
    }
  }
  if (std::all_of(linked.begin(), linked.end(), [](bool l) { return l; })) return "";
  auto describe = [&](bool in_group) {
    std::string text;
    for (size_t c = 0; c < n; ++c) {
      if (linked[c] != in_group) continue;
      std::vector<int> ids;
      for (const auto& label : found[c].labels) {
        if (label.first >= 0 && (ids.empty() || ids.back() != label.first)) ids.push_back(label.first);
      }
      text += (text.empty() ? "" : ", ") + found[c].source + ": camera '" + cameras[c].name + "' (" +
              (ids.empty() ? "clicked points" : "markers " + IdList(ids)) + ")";
    }
    return text;
  };
  return "cameras that see no common markers: " + describe(true) + " share no marker with " + describe(false);
}

}  // namespace

void TankCalibrationOptions::Check() const {
  FISHMOCAP_CHECK(min_markers >= 1) << "min_markers: at least 1";
  refinement.Check();
}

TankCalibration CalibrateTank(const Tank& tank, const MarkerLayout& layout, const std::vector<TankCameraInput>& cameras,
                              const TankCalibrationOptions& options) {
  options.Check();
  FISHMOCAP_CHECK(!cameras.empty()) << "no cameras given";
  TankCalibration calibration;
  Scene initial;
  initial.tank = tank;
  std::vector<CameraCorrespondences> correspondences;
  for (const TankCameraInput& input : cameras) {
    correspondences.push_back(GatherCorrespondences(input, layout, options.min_markers));
  }
  const std::string unlinked = UnlinkedCameras(cameras, correspondences);
  if (!unlinked.empty() && options.require_common_markers) {
    FISHMOCAP_THROW(unlinked << " (re-take the images so that every camera sees a marker another camera sees)");
  }
  if (!unlinked.empty()) LogInfo("{}; each of their poses rests on its own markers' known positions", unlinked);
  std::vector<std::vector<std::pair<int, int>>> labels;
  for (size_t index = 0; index < cameras.size(); ++index) {
    const TankCameraInput& input = cameras[index];
    const CameraCorrespondences& found = correspondences[index];
    const std::optional<Rigid3d> pose = SolvePnP(found.points, found.pixels, input.intrinsics);
    if (!pose) FISHMOCAP_THROW(found.source << ": camera '" << input.name << "': PnP found no pose");
    SceneCamera camera;
    camera.name = input.name;
    camera.pinhole = input.intrinsics;
    camera.cam_from_world = *pose;
    const Eigen::Vector3d center = pose->Inverse().translation;
    const Eigen::Vector3d axis = pose->rotation.conjugate() * Eigen::Vector3d::UnitZ();
    const std::optional<ViewThrough> through = input.view_through ? input.view_through : ChooseViewThrough(tank, center, axis);
    if (!through) {
      FISHMOCAP_THROW(found.source << ": camera '" << input.name << "': the pose found (centre " << center.transpose()
                                   << " m) looks through no tank face");
    }
    camera.view_through = *through;
    camera.view_through_given = input.view_through.has_value();
    initial.cameras.push_back(camera);
    for (size_t i = 0; i < found.points.size(); ++i) {
      calibration.observations.push_back({static_cast<int>(index), found.points[i], found.pixels[i]});
    }
    labels.push_back(found.labels);
    calibration.sources.push_back(found.source);
    LogInfo("camera '{}': {} corners from {}; PnP centre ({:.4f}, {:.4f}, {:.4f}) m", input.name, found.points.size(),
            found.source, center.x(), center.y(), center.z());
  }
  SceneRefinementOptions refinement = options.refinement;
  refinement.refine_water_level = refinement.refine_glass_thickness = refinement.refine_water_index = false;
  calibration.refinement = RefineScene(initial, {}, calibration.observations, {}, refinement);
  calibration.scene = calibration.refinement.scene;
  if (options.detect_water_level) {
    for (size_t index = 0; index < cameras.size(); ++index) {
      if (calibration.scene.cameras[index].view_through != ViewThrough::kFront || cameras[index].marker_image.empty()) continue;
      const Image8 image = ReadImage(cameras[index].marker_image, 1);
      calibration.detected_water_level =
          DetectWaterLevel(calibration.scene, static_cast<int>(index), image, cameras[index].marker_image.string());
      calibration.scene.tank.water_level = *calibration.detected_water_level;
      LogInfo("water level {:.5f} m detected in {}", *calibration.detected_water_level, cameras[index].marker_image.string());
      break;
    }
    if (!calibration.detected_water_level) {
      FISHMOCAP_THROW("water level detection needs a marker image of a camera looking through the front window");
    }
  }
  // Residuals per camera, labelled.
  calibration.residuals.resize(cameras.size());
  std::vector<size_t> next(cameras.size(), 0);
  for (const MarkerCornerObservation& observation : calibration.observations) {
    const SceneCamera& camera = calibration.scene.cameras[observation.camera];
    const Eigen::Vector3d in_cam = camera.cam_from_world * observation.point_in_world;
    const std::pair<int, int> label = labels[observation.camera][next[observation.camera]++];
    calibration.residuals[observation.camera].push_back(
        {label.first, label.second, camera.pinhole.ProjectDirection(in_cam) - observation.pixel});
  }
  return calibration;
}

}  // namespace fishmocap
