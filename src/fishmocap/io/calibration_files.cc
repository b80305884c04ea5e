#include "fishmocap/io/calibration_files.h"

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <limits>
#include <set>

#include <nlohmann/json.hpp>

#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using Json = nlohmann::json;

Json ReadJsonFile(const std::filesystem::path& path, const char* what) {
  std::ifstream stream(path);
  if (!stream) FISHMOCAP_THROW(path.string() << ": cannot open the " << what);
  Json root;
  try {
    root = Json::parse(stream);
  } catch (const Json::exception& error) {
    FISHMOCAP_THROW(path.string() << ": not valid JSON (" << error.what() << ")");
  }
  if (!root.is_object()) FISHMOCAP_THROW(path.string() << ": the " << what << " must be a JSON object");
  return root;
}

// object[key] when it is a string, `fallback` when absent; anything else throws.
std::string ReadOptionalString(const Json& object, const std::string& key, const std::string& fallback,
                               const std::string& source, const std::string& field) {
  if (!object.contains(key)) return fallback;
  if (!object[key].is_string()) FISHMOCAP_THROW(source << ": " << field << ": expected a string");
  return object[key].get<std::string>();
}

// An integer JSON value that fits an int, or nullopt.
std::optional<int> AsInt(const Json& value) {
  if (value.is_number_unsigned()) {
    if (value.get<std::uint64_t>() > std::uint64_t(std::numeric_limits<int>::max())) return std::nullopt;
    return static_cast<int>(value.get<std::uint64_t>());
  }
  if (!value.is_number_integer()) return std::nullopt;
  const std::int64_t v = value.get<std::int64_t>();
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) return std::nullopt;
  return static_cast<int>(v);
}

Eigen::Vector2d ReadPixel(const Json& value, const std::string& source, const std::string& field) {
  if (!value.is_array() || value.size() != 2 || !value[0].is_number() || !value[1].is_number()) {
    FISHMOCAP_THROW(source << ": " << field << ": expected [u, v]");
  }
  return Eigen::Vector2d(value[0].get<double>(), value[1].get<double>());
}

void WriteTextFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream stream(path);
  if (!stream || !(stream << text)) FISHMOCAP_THROW(path.string() << ": cannot write");
}

Eigen::Vector3d ReadVector3(const Json& value, const std::string& source, const std::string& field) {
  if (!value.is_array() || value.size() != 3 || !value[0].is_number() || !value[1].is_number() || !value[2].is_number()) {
    FISHMOCAP_THROW(source << ": " << field << ": expected [x, y, z] (metres)");
  }
  return Eigen::Vector3d(value[0].get<double>(), value[1].get<double>(), value[2].get<double>());
}

Json ToJson(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

}  // namespace

// ---------------------------------------------------------------- intrinsics

void WriteIntrinsics(const IntrinsicsCalibration& calibration, const BoardSpec& board, const std::filesystem::path& path) {
  const PinholeCamera& camera = calibration.estimate.camera;
  Json root;
  root["format"] = "fishmocap-intrinsics/1";
  root["width"] = camera.width();
  root["height"] = camera.height();
  root["K"] = {camera.fx(), 0.0, camera.cx(), 0.0, camera.fy(), camera.cy(), 0.0, 0.0, 1.0};
  const bool rational = camera.distortion()[5] != 0 || camera.distortion()[6] != 0 || camera.distortion()[7] != 0;
  const int num_coefficients = rational ? 8 : 5;
  root["distortion"] = std::vector<double>(camera.distortion().begin(), camera.distortion().begin() + num_coefficients);
  root["rms_px"] = calibration.estimate.rms_px;
  root["outlier_corners"] = calibration.estimate.num_outliers;
  root["std_fx_fy_cx_cy_px"] = calibration.estimate.std_fx_fy_cx_cy;
  root["board"] = board.ToString();
  Json views = Json::array();
  for (const IntrinsicsViewReport& view : calibration.views) {
    Json entry = {{"image", view.image}, {"corners", view.num_corners}, {"sharpness", view.sharpness}};
    if (view.rejection.empty()) {
      entry["rms_px"] = view.rms_px;
    } else {
      entry["rejected"] = view.rejection;
    }
    views.push_back(entry);
  }
  root["views"] = views;
  root["uncovered_regions"] = calibration.uncovered_regions;
  WriteTextFile(path, root.dump(2) + "\n");
}

PinholeCamera ReadIntrinsics(const std::filesystem::path& path) {
  const Json root = ReadJsonFile(path, "intrinsics file");
  const std::string source = path.string();
  if (ReadOptionalString(root, "format", "", source, "format") != "fishmocap-intrinsics/1") {
    FISHMOCAP_THROW(source << ": format: expected \"fishmocap-intrinsics/1\"");
  }
  const std::optional<int> width = AsInt(root.value("width", Json())), height = AsInt(root.value("height", Json()));
  if (!width || *width <= 0) FISHMOCAP_THROW(source << ": width: expected a positive integer");
  if (!height || *height <= 0) FISHMOCAP_THROW(source << ": height: expected a positive integer");
  try {
    const std::vector<double> k = root.at("K").get<std::vector<double>>();
    if (k.size() != 9) FISHMOCAP_THROW(source << ": K: expected 9 numbers");
    const std::vector<double> d = root.at("distortion").get<std::vector<double>>();
    if (d.size() != 5 && d.size() != 8) FISHMOCAP_THROW(source << ": distortion: expected 5 or 8 numbers");
    PinholeCamera::Distortion distortion{};
    std::copy(d.begin(), d.end(), distortion.begin());
    return PinholeCamera(*width, *height, k[0], k[4], k[2], k[5], distortion);
  } catch (const Json::exception& error) {
    FISHMOCAP_THROW(source << ": " << error.what());
  }
}

// ------------------------------------------------------------------ markers

std::string MarkerLayoutToJson(const MarkerLayout& layout) {
  Json root;
  root["format"] = "fishmocap-markers/1";
  root["dictionary"] = layout.dictionary;
  root["marker_size"] = layout.marker_size;
  Json markers = Json::array();
  for (const TankMarker& marker : layout.markers) {
    Json corners = Json::array();
    for (const Eigen::Vector3d& corner : marker.corners) corners.push_back(ToJson(corner));
    markers.push_back({{"id", marker.id}, {"corners", corners}});
  }
  root["markers"] = markers;
  return root.dump(2) + "\n";
}

MarkerLayout ReadMarkerLayout(const std::filesystem::path& path) {
  const Json root = ReadJsonFile(path, "marker layout");
  const std::string source = path.string();
  if (ReadOptionalString(root, "format", "", source, "format") != "fishmocap-markers/1") {
    FISHMOCAP_THROW(source << ": format: expected \"fishmocap-markers/1\"");
  }
  MarkerLayout layout;
  layout.dictionary = ReadOptionalString(root, "dictionary", layout.dictionary, source, "dictionary");
  CheckDictionaryName(layout.dictionary);
  const Json marker_size = root.value("marker_size", Json());
  layout.marker_size = marker_size.is_number() ? marker_size.get<double>() : 0.0;
  if (!(layout.marker_size > 0)) FISHMOCAP_THROW(source << ": marker_size: must be a positive number of metres");
  if (!root.contains("markers") || !root["markers"].is_array() || root["markers"].empty()) {
    FISHMOCAP_THROW(source << ": markers: expected a non-empty array");
  }
  std::set<int> ids;
  for (size_t i = 0; i < root["markers"].size(); ++i) {
    const Json& entry = root["markers"][i];
    const std::string field = "markers[" + std::to_string(i) + "]";
    TankMarker marker;
    if (!entry.is_object()) FISHMOCAP_THROW(source << ": " << field << ": expected {\"id\", \"corners\"}");
    const std::optional<int> id = AsInt(entry.value("id", Json()));
    if (!id) FISHMOCAP_THROW(source << ": " << field << ".id: expected an integer");
    marker.id = *id;
    if (!ids.insert(marker.id).second) FISHMOCAP_THROW(source << ": " << field << ".id: " << marker.id << " appears twice");
    const Json corners = entry.value("corners", Json());
    if (!corners.is_array() || corners.size() != 4) FISHMOCAP_THROW(source << ": " << field << ".corners: expected 4 points");
    for (int k = 0; k < 4; ++k) {
      marker.corners[k] = ReadVector3(corners[k], source, field + ".corners[" + std::to_string(k) + "]");
    }
    layout.markers.push_back(marker);
  }
  return layout;
}

// ----------------------------------------------------------- clicked points

std::vector<ClickedPoint> ReadClickedPoints(const std::filesystem::path& path) {
  const std::string source = path.string();
  const Json root = ReadJsonFile(path, "points file");
  if (!root.contains("points") || !root["points"].is_array()) {
    FISHMOCAP_THROW(source << ": points: expected an array of {\"world\": [x,y,z], \"pixel\": [u,v]}");
  }
  std::vector<ClickedPoint> points;
  for (size_t i = 0; i < root["points"].size(); ++i) {
    const Json& point = root["points"][i];
    const std::string field = "points[" + std::to_string(i) + "]";
    if (!point.is_object()) {
      FISHMOCAP_THROW(source << ": " << field << ": expected {\"world\": [x,y,z], \"pixel\": [u,v]}");
    }
    points.push_back({ReadVector3(point.value("world", Json()), source, field + ".world"),
                      ReadPixel(point.value("pixel", Json()), source, field + ".pixel")});
  }
  return points;
}

// ---------------------------------------------------------- tank calibration

std::string TankCalibrationReportJson(const TankCalibration& calibration) {
  const Scene& scene = calibration.scene;
  const SceneRefinementResult& refinement = calibration.refinement;
  Json root;
  root["format"] = "fishmocap-calibration/1";
  root["tank"] = {{"inner_size", ToJson(scene.tank.inner_size)},
                  {"glass_thickness", scene.tank.glass_thickness},
                  {"water_level", scene.tank.water_level},
                  {"water_level_source", calibration.detected_water_level ? "detected" : "given"}};
  root["solver"] = refinement.report;
  root["uncertainty_estimated"] = refinement.uncertainty_estimated;
  Json cameras = Json::array();
  for (size_t i = 0; i < scene.cameras.size(); ++i) {
    const SceneCamera& camera = scene.cameras[i];
    const CameraPoseUncertainty& uncertainty = refinement.camera_uncertainty[i];
    Json residuals = Json::array();
    for (const CornerResidual& r : calibration.residuals[i]) {
      residuals.push_back({{"marker", r.marker}, {"corner", r.corner}, {"du", r.residual_px.x()}, {"dv", r.residual_px.y()}});
    }
    cameras.push_back({{"name", camera.name},
                       {"source", calibration.sources[i]},
                       {"view_through", ViewThroughName(camera.view_through)},
                       {"center", ToJson(camera.cam_from_world.Inverse().translation)},
                       {"rms_px", refinement.marker_rms_px[i]},
                       {"center_std_m", ToJson(uncertainty.center_std_m)},
                       {"rotation_std_deg", Degrees(uncertainty.rotation_std_rad)},
                       {"corner_residuals_px", residuals}});
  }
  root["cameras"] = cameras;
  Json observations = Json::array();
  for (const MarkerCornerObservation& o : calibration.observations) {
    observations.push_back({{"camera", scene.cameras[o.camera].name},
                            {"world", ToJson(o.point_in_world)},
                            {"pixel", {o.pixel.x(), o.pixel.y()}}});
  }
  root["marker_observations"] = observations;
  return root.dump(2) + "\n";
}

std::vector<MarkerCornerObservation> ReadMarkerObservations(const std::filesystem::path& report, const Scene& scene) {
  const Json root = ReadJsonFile(report, "calibration report");
  const std::string source = report.string();
  if (!root.contains("marker_observations") || !root["marker_observations"].is_array()) {
    FISHMOCAP_THROW(source << ": marker_observations: missing (write the report with `fishmocap calibrate tank`)");
  }
  std::vector<MarkerCornerObservation> observations;
  for (size_t i = 0; i < root["marker_observations"].size(); ++i) {
    const Json& entry = root["marker_observations"][i];
    const std::string field = "marker_observations[" + std::to_string(i) + "]";
    MarkerCornerObservation observation;
    if (!entry.is_object()) FISHMOCAP_THROW(source << ": " << field << ": expected {\"camera\", \"world\", \"pixel\"}");
    try {
      observation.camera = scene.CameraIndex(ReadOptionalString(entry, "camera", "", source, field + ".camera"));
    } catch (const Error& error) {
      FISHMOCAP_THROW(source << ": " << field << ".camera: " << error.what());
    }
    observation.point_in_world = ReadVector3(entry.value("world", Json()), source, field + ".world");
    observation.pixel = ReadPixel(entry.value("pixel", Json()), source, field + ".pixel");
    observations.push_back(observation);
  }
  return observations;
}

// ---------------------------------------------------------------- refinement

std::string RefineReportJson(const RefineCalibration& calibration) {
  Json root;
  root["format"] = "fishmocap-refinement/1";
  root["board_views"] = calibration.num_board_views;
  root["board_corners"] = calibration.num_board_corners;
  for (int kind = 0; kind < 2; ++kind) {
    root[kind == 0 ? "shared_board_views" : "single_camera_board_views"] = {
        {"views", calibration.board_views_of_kind[kind]},
        {"corners", calibration.board_corners_of_kind[kind]},
        {"rms_px", calibration.board_rms_px_of_kind[kind]}};
  }
  root["solver"] = calibration.refinement.report;
  root["changes"] = calibration.changes;
  root["water_level"] = {{"before", calibration.initial.tank.water_level},
                         {"after", calibration.refined.tank.water_level},
                         {"std_m", calibration.refinement.water_level_std_m}};
  root["glass_thickness"] = {{"before", calibration.initial.tank.glass_thickness},
                             {"after", calibration.refined.tank.glass_thickness},
                             {"std_m", calibration.refinement.glass_thickness_std_m}};
  root["water_index"] = {{"before", calibration.initial.tank.n_water},
                         {"after", calibration.refined.tank.n_water},
                         {"std", calibration.refinement.water_index_std}};
  Json cameras = Json::array();
  for (size_t i = 0; i < calibration.refined.cameras.size(); ++i) {
    const CameraPoseUncertainty& u = calibration.refinement.camera_uncertainty[i];
    cameras.push_back({{"name", calibration.refined.cameras[i].name},
                       {"board_rms_px", calibration.refinement.board_rms_px[i]},
                       {"marker_rms_px", calibration.refinement.marker_rms_px[i]},
                       {"center", ToJson(calibration.refined.cameras[i].cam_from_world.Inverse().translation)},
                       {"center_std_m", ToJson(u.center_std_m)},
                       {"rotation_std_deg", Degrees(u.rotation_std_rad)}});
  }
  root["cameras"] = cameras;
  return root.dump(2) + "\n";
}

}  // namespace fishmocap
