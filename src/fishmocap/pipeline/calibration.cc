#include "fishmocap/pipeline/calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include <Eigen/SVD>
#include <nlohmann/json.hpp>

#include "fishmocap/imaging/draw.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"
#include "fishmocap/util/progress.h"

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

// The 3×3 grid cell names of the coverage report.
std::string RegionName(int column, int row) {
  static const char* kRows[] = {"top", "middle", "bottom"};
  static const char* kColumns[] = {"left", "centre", "right"};
  return std::string(kRows[row]) + "-" + kColumns[column];
}

// Rotation angle (radians) between two rotations.
double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) { return a.angularDistance(b); }

// ---- markers

struct FaceFrame {
  Eigen::Vector3d origin;  // the outer face's lower-left corner as a viewer outside sees it
  Eigen::Vector3d right;   // unit, to the viewer's right
  Eigen::Vector3d up;      // unit, the viewer's up
  double width, height;    // metres along right and up
};

// A marker whose lower-left corner is at (a, b) metres in a face frame.
TankMarker MarkerOnFace(int id, const FaceFrame& face, double a, double b, double size) {
  const Eigen::Vector3d lower_left = face.origin + a * face.right + b * face.up;
  TankMarker marker;
  marker.id = id;
  marker.corners = {lower_left + size * face.up, lower_left + size * (face.up + face.right),
                    lower_left + size * face.right, lower_left};
  return marker;
}

void AddCornerMarkers(int first_id, const FaceFrame& face, double size, double gap, std::vector<TankMarker>* out) {
  const double right = face.width - gap - size, top = face.height - gap - size;
  out->push_back(MarkerOnFace(first_id + 0, face, gap, top, size));
  out->push_back(MarkerOnFace(first_id + 1, face, right, top, size));
  out->push_back(MarkerOnFace(first_id + 2, face, right, gap, size));
  out->push_back(MarkerOnFace(first_id + 3, face, gap, gap, size));
}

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
    const Json root = ReadJsonFile(input.points_file, "points file");
    if (!root.contains("points") || !root["points"].is_array()) {
      FISHMOCAP_THROW(result.source << ": points: expected an array of {\"world\": [x,y,z], \"pixel\": [u,v]}");
    }
    for (size_t i = 0; i < root["points"].size(); ++i) {
      const Json& point = root["points"][i];
      const std::string field = "points[" + std::to_string(i) + "]";
      if (!point.is_object()) {
        FISHMOCAP_THROW(result.source << ": " << field << ": expected {\"world\": [x,y,z], \"pixel\": [u,v]}");
      }
      result.points.push_back(ReadVector3(point.value("world", Json()), result.source, field + ".world"));
      result.pixels.push_back(ReadPixel(point.value("pixel", Json()), result.source, field + ".pixel"));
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

// ---- water line

// v of the water line in a column: the sub-pixel position of the strongest
// vertical gradient within +-radius rows of the predicted row.
std::optional<double> FindHorizontalEdge(const Image8& image, int column, double predicted_row, int radius) {
  const int centre = static_cast<int>(std::lround(predicted_row));
  double best = 0.0;
  int best_row = -1;
  auto gradient = [&](int row) {  // smoothed over 5 columns
    double sum = 0.0;
    for (int dx = -2; dx <= 2; ++dx) {
      const int x = std::clamp(column + dx, 0, image.width - 1);
      sum += image.At(x, std::clamp(row + 1, 0, image.height - 1)) - image.At(x, std::clamp(row - 1, 0, image.height - 1));
    }
    return std::abs(sum) / 10.0;
  };
  for (int row = std::max(1, centre - radius); row <= std::min(image.height - 2, centre + radius); ++row) {
    const double g = gradient(row);
    if (g > best) {
      best = g;
      best_row = row;
    }
  }
  if (best_row < 0 || best < 4.0) return std::nullopt;  // no edge of 4 grey levels per pixel
  const double below = gradient(best_row - 1), above = gradient(best_row + 1);
  const double curvature = below - 2 * best + above;
  const double offset = curvature < 0 ? 0.5 * (below - above) / curvature : 0.0;
  return best_row + std::clamp(offset, -0.5, 0.5);
}

// Resolution of a detected surface height, metres.
constexpr double kWaterLevelTolerance = 1e-7;

}  // namespace

// ------------------------------------------------------------ intrinsics

void IntrinsicsCalibrationOptions::Check() const {
  board.Check();
  FISHMOCAP_CHECK(min_corners >= 6) << "min_corners: at least 6";
  FISHMOCAP_CHECK(min_sharpness >= 0) << "min_sharpness: must be >= 0";
  FISHMOCAP_CHECK(min_views >= 3) << "min_views: at least 3";
  FISHMOCAP_CHECK(max_rms_px > 0) << "max_rms_px: must be positive";
}

IntrinsicsCalibration CalibrateIntrinsicsFromImages(const std::vector<std::filesystem::path>& images,
                                                    const IntrinsicsCalibrationOptions& options) {
  options.Check();
  FISHMOCAP_CHECK(!images.empty()) << "no board images given";
  const std::string folder = images.front().parent_path().string();
  IntrinsicsCalibration calibration;
  std::vector<BoardDetection> used;
  std::vector<size_t> used_index;
  int width = 0, height = 0;
  Progress progress("board images", static_cast<int64_t>(images.size()), options.quiet);
  for (const std::filesystem::path& path : images) {
    const Image8 image = ReadImage(path, 1);
    if (width == 0) {
      width = image.width;
      height = image.height;
    } else if (image.width != width || image.height != height) {
      FISHMOCAP_THROW(path.string() << ": image is " << image.width << "x" << image.height << ", the first was " << width
                                    << "x" << height);
    }
    const BoardDetection detection = DetectBoard(image, options.board);
    IntrinsicsViewReport report;
    report.image = path.filename().string();
    report.num_corners = static_cast<int>(detection.pixels.size());
    report.sharpness = detection.sharpness;
    std::ostringstream why;
    if (detection.pixels.empty()) {
      why << "board not found (" << options.board.ToString() << ")";
    } else if (report.num_corners < options.min_corners) {
      why << "too few corners (" << report.num_corners << " < " << options.min_corners << ")";
    } else if (detection.sharpness < options.min_sharpness) {
      why << "blurred (sharpness " << detection.sharpness << " < " << options.min_sharpness << ")";
    }
    report.rejection = why.str();
    if (report.rejection.empty()) {
      used.push_back(detection);
      used_index.push_back(calibration.views.size());
    } else {
      LogInfo("{}: rejected: {}", path.string(), report.rejection);
    }
    calibration.views.push_back(report);
    progress.Advance();
  }
  progress.Finish();
  if (static_cast<int>(used.size()) < options.min_views) {
    std::string rejected;
    for (const IntrinsicsViewReport& view : calibration.views) {
      if (!view.rejection.empty()) rejected += "; " + view.image + ": " + view.rejection;
    }
    FISHMOCAP_THROW(folder << ": too few views: " << used.size() << " of " << images.size()
                           << " board images are usable, need " << options.min_views << rejected);
  }
  calibration.estimate = CalibrateIntrinsics(used, options.board, width, height, options.solver);
  if (calibration.estimate.rms_px > options.max_rms_px) {
    FISHMOCAP_THROW(folder << ": reprojection RMS " << calibration.estimate.rms_px << " px exceeds " << options.max_rms_px
                           << " px: does the board description " << options.board.ToString()
                           << " match the printed board?");
  }
  for (size_t i = 0; i < used.size(); ++i) calibration.views[used_index[i]].rms_px = calibration.estimate.view_rms_px[i];
  std::array<int, 9> counts{};
  for (const BoardDetection& view : used) {
    for (const Eigen::Vector2d& pixel : view.pixels) {
      const int column = std::clamp(static_cast<int>(3 * (pixel.x() + 0.5) / width), 0, 2);
      const int row = std::clamp(static_cast<int>(3 * (pixel.y() + 0.5) / height), 0, 2);
      ++counts[row * 3 + column];
    }
  }
  for (int row = 0; row < 3; ++row) {
    for (int column = 0; column < 3; ++column) {
      if (counts[row * 3 + column] == 0) calibration.uncovered_regions.push_back(RegionName(column, row));
    }
  }
  return calibration;
}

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

// ---------------------------------------------------------------- markers

const TankMarker* MarkerLayout::Find(int id) const {
  for (const TankMarker& marker : markers) {
    if (marker.id == id) return &marker;
  }
  return nullptr;
}

MarkerLayout DefaultMarkerLayout(const Tank& tank, double marker_size) {
  FISHMOCAP_CHECK(marker_size > 0) << "marker size must be positive";
  const double t = tank.glass_thickness, w = tank.inner_size.x(), d = tank.inner_size.y(), h = tank.inner_size.z();
  constexpr double kGap = 0.003;  // from the pane's outer edges, metres
  FISHMOCAP_CHECK(2 * (marker_size + kGap) < std::min({w, d, h}))
      << "markers of " << marker_size << " m do not fit twice on the tank's smallest side";
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(), z = Eigen::Vector3d::UnitZ();
  const double outer_w = w + 2 * t, outer_d = d + 2 * t, outer_h = h + t;
  MarkerLayout layout;
  layout.marker_size = marker_size;
  AddCornerMarkers(0, {{-t, -t, -t}, x, z, outer_w, outer_h}, marker_size, kGap, &layout.markers);           // front
  AddCornerMarkers(4, {{w + t, d + t, -t}, -x, z, outer_w, outer_h}, marker_size, kGap, &layout.markers);    // back
  AddCornerMarkers(8, {{-t, d + t, -t}, -y, z, outer_d, outer_h}, marker_size, kGap, &layout.markers);       // left
  AddCornerMarkers(12, {{w + t, -t, -t}, y, z, outer_d, outer_h}, marker_size, kGap, &layout.markers);       // right
  // Tabs at the top: up on the print is +y (towards the back).
  const double left = -t - kGap - marker_size, right = w + t + kGap;
  const double front = -t, back = d + t - marker_size;
  const FaceFrame top{{0, 0, h}, x, y, 0, 0};
  layout.markers.push_back(MarkerOnFace(16, top, left, back, marker_size));
  layout.markers.push_back(MarkerOnFace(17, top, right, back, marker_size));
  layout.markers.push_back(MarkerOnFace(18, top, right, front, marker_size));
  layout.markers.push_back(MarkerOnFace(19, top, left, front, marker_size));
  return layout;
}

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

Image8 DrawMarkerSheet(const MarkerLayout& layout, int dpi) {
  FISHMOCAP_CHECK(dpi >= 72 && dpi <= 1200) << "dpi: 72 … 1200";
  const double pixels_per_metre = dpi / 0.0254;
  const int marker_pixels = static_cast<int>(std::lround(layout.marker_size * pixels_per_metre));
  FISHMOCAP_CHECK(marker_pixels >= 24) << "markers of " << layout.marker_size << " m are too small at " << dpi << " dpi";
  const int page_width = static_cast<int>(std::lround(0.210 * pixels_per_metre));
  const int page_height = static_cast<int>(std::lround(0.297 * pixels_per_metre));
  const int cell = marker_pixels * 2;  // marker, white border for cutting, and the label
  const int margin = static_cast<int>(std::lround(0.01 * pixels_per_metre));
  const int columns = std::max(1, (page_width - 2 * margin) / cell);
  const int rows_per_page = std::max(1, (page_height - 2 * margin) / cell);
  const int per_page = columns * rows_per_page;
  const int num_markers = static_cast<int>(layout.markers.size());
  const int pages = std::max(1, (num_markers + per_page - 1) / per_page);
  Image8 sheet(page_width * pages, page_height, 1, 255);
  for (int i = 0; i < num_markers; ++i) {
    const int page = i / per_page, slot = i % per_page;
    const int x0 = page * page_width + margin + (slot % columns) * cell + marker_pixels / 2;
    const int y0 = margin + (slot / columns) * cell + marker_pixels / 4;
    const Image8 marker = DrawMarker(layout.dictionary, layout.markers[i].id, marker_pixels);
    for (int y = 0; y < marker_pixels; ++y) {
      for (int x = 0; x < marker_pixels; ++x) sheet.At(x0 + x, y0 + y) = marker.At(x, y);
    }
    std::ostringstream label;
    label << "id " << layout.markers[i].id << "  " << layout.marker_size * 1000 << " mm";
    DrawText(label.str(), Eigen::Vector2d(x0, y0 + marker_pixels + marker_pixels / 5.0), {0, 0, 0}, marker_pixels / 6.0,
             &sheet);
  }
  return sheet;
}

// ------------------------------------------------------------- tank poses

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

double DetectWaterLevel(const Scene& scene, int camera_index, const Image8& image, const std::string& source) {
  const SceneCamera& camera = scene.cameras.at(camera_index);
  FISHMOCAP_CHECK(camera.view_through == ViewThrough::kFront)
      << source << ": water level detection needs a camera looking through the front window";
  // Project with the water filling the whole tank, so every height is "in water".
  Scene full = scene;
  full.tank.water_level = scene.tank.inner_size.z();
  const RefractiveCamera refractive = full.MakeRefractiveCamera(camera_index);
  auto row_of = [&](double x, double height, double* u) -> std::optional<double> {
    Eigen::Vector2d pixel;
    if (refractive.Project(Eigen::Vector3d(x, 1e-6, height), RefractionMethod::kExact, &pixel) != Visibility::kOk) {
      return std::nullopt;
    }
    *u = pixel.x();
    return pixel.y();
  };
  std::vector<double> heights;
  const double width = scene.tank.inner_size.x();
  for (int i = 0; i < 25; ++i) {
    const double x = width * (0.25 + 0.5 * i / 24.0);
    double u = 0.0;
    const std::optional<double> predicted = row_of(x, scene.tank.water_level, &u);
    if (!predicted) continue;
    const int column = static_cast<int>(std::lround(u));
    if (column < 2 || column >= image.width - 2) continue;
    const std::optional<double> observed = FindHorizontalEdge(image, column, *predicted, /*radius=*/60);
    if (!observed) continue;
    // Secant iterations on the height whose projection lands on the observed row.
    double h0 = scene.tank.water_level, h1 = scene.tank.water_level + 0.002;
    double u0 = 0, u1 = 0;
    std::optional<double> v0 = row_of(x, h0, &u0), v1 = row_of(x, h1, &u1);
    for (int iteration = 0; iteration < 20 && v0 && v1 && std::abs(h1 - h0) > kWaterLevelTolerance; ++iteration) {
      const double h2 = h1 + (*observed - *v1) * (h1 - h0) / (*v1 - *v0);
      h0 = h1;
      v0 = v1;
      h1 = std::clamp(h2, 0.0, scene.tank.inner_size.z());
      v1 = row_of(x, h1, &u1);
    }
    if (v1) heights.push_back(h1);
  }
  if (heights.size() < 5) {
    FISHMOCAP_THROW(source << ": no water line found on the front window near the predicted level "
                           << scene.tank.water_level << " m (found in " << heights.size() << " of 25 columns)");
  }
  std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
  return heights[heights.size() / 2];
}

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

// -------------------------------------------------------------- refinement

void RefineCalibrationOptions::Check() const {
  board.Check();
  refinement.Check();
  FISHMOCAP_CHECK(min_corners >= 4) << "min_corners: at least 4";
}

namespace {

// What each kind of board view contributed to `result` (refined already):
// per kind (single[v]: board view v is seen by one camera), its views,
// corners and their reprojection RMS in the refined scene.
void CountBoardViewKinds(const std::vector<bool>& single, const std::vector<BoardCornerObservation>& corners,
                         RefineCalibration* result) {
  std::vector<RefractiveCamera> refined_cameras;
  for (int c = 0; c < static_cast<int>(result->refined.cameras.size()); ++c) {
    refined_cameras.push_back(result->refined.MakeRefractiveCamera(c));
  }
  std::array<double, 2> squared_sum = {0.0, 0.0};
  for (const BoardCornerObservation& o : corners) {
    const int kind = single[size_t(o.board_view)] ? 1 : 0;
    ++result->board_corners_of_kind[kind];
    Eigen::Vector2d pixel;
    const Eigen::Vector3d point = result->refinement.world_from_board[size_t(o.board_view)] * o.point_in_board;
    if (refined_cameras[size_t(o.camera)].Project(point, RefractionMethod::kExact, &pixel) == Visibility::kOk) {
      squared_sum[size_t(kind)] += (pixel - o.pixel).squaredNorm();
    }
  }
  for (int kind = 0; kind < 2; ++kind) {
    result->board_views_of_kind[kind] = static_cast<int>(std::count(single.begin(), single.end(), kind == 1));
    result->board_rms_px_of_kind[kind] = result->board_corners_of_kind[kind] > 0
                                             ? std::sqrt(squared_sum[kind] / result->board_corners_of_kind[kind])
                                             : 0.0;
  }
}

}  // namespace

RefineCalibration RefineCalibrationFromImages(const Scene& scene, const std::vector<MarkerCornerObservation>& markers,
                                              const std::vector<std::pair<std::string, std::filesystem::path>>& image_dirs,
                                              const RefineCalibrationOptions& options) {
  options.Check();
  FISHMOCAP_CHECK(!image_dirs.empty()) << "no under-water board images given";
  const std::vector<Eigen::Vector3d> board_points = options.board.CornerPoints();
  // Board view name (file name) -> observations of it.
  std::map<std::string, std::vector<BoardCornerObservation>> views;
  std::vector<std::string> rejected;
  for (const auto& [name, dir] : image_dirs) {
    const int camera = scene.CameraIndex(name);
    if (!std::filesystem::is_directory(dir)) FISHMOCAP_THROW(dir.string() << ": not a folder of board images");
    std::vector<std::filesystem::path> paths;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      if (entry.is_regular_file()) paths.push_back(entry.path());
    }
    std::sort(paths.begin(), paths.end());
    for (const std::filesystem::path& path : paths) {
      const BoardDetection detection = DetectBoard(ReadImage(path, 1), options.board);
      if (static_cast<int>(detection.pixels.size()) < options.min_corners) {
        rejected.push_back(path.string() + ": " + (detection.pixels.empty() ? "board not found" : "too few corners"));
        continue;
      }
      for (size_t i = 0; i < detection.pixels.size(); ++i) {
        views[path.filename().string()].push_back(
            {camera, 0, board_points[detection.corner_ids[i]], detection.pixels[i]});
      }
    }
  }
  for (const std::string& line : rejected) LogInfo("{}: not used", line);
  if (views.empty()) {
    FISHMOCAP_THROW(image_dirs.front().second.string() << ": no usable under-water board image ("
                                                       << options.board.ToString() << ")");
  }
  // A board pose seen by two or more cameras ties them to each other through
  // the water; one seen by one camera only constrains that camera's pose, the
  // glass and the water level through the refraction alone (its own depth
  // trades against the interface), together with the marker corners.
  std::set<std::string> single_camera_views;
  for (const auto& [view_name, observations] : views) {
    std::set<int> cameras;
    for (const BoardCornerObservation& o : observations) cameras.insert(o.camera);
    if (cameras.size() == 1) single_camera_views.insert(view_name);
  }
  // Initial board poses: PnP in the camera with most corners (ignoring
  // refraction), then refined through the refraction with the scene fixed.
  std::vector<Rigid3d> world_from_board;
  std::vector<BoardCornerObservation> corners;
  for (auto& [view_name, observations] : views) {
    std::map<int, int> per_camera;
    for (const BoardCornerObservation& o : observations) ++per_camera[o.camera];
    const int best = std::max_element(per_camera.begin(), per_camera.end(),
                                      [](const auto& a, const auto& b) { return a.second < b.second; })
                         ->first;
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Vector2d> pixels;
    for (const BoardCornerObservation& o : observations) {
      if (o.camera != best) continue;
      points.push_back(o.point_in_board);
      pixels.push_back(o.pixel);
    }
    const std::optional<Rigid3d> cam_from_board = SolvePnP(points, pixels, scene.cameras[best].pinhole);
    if (!cam_from_board) FISHMOCAP_THROW(view_name << ": camera '" << scene.cameras[best].name << "': no board pose");
    double rms = 0.0;
    const Rigid3d pose =
        RefineBoardPose(scene, scene.cameras[best].cam_from_world.Inverse() * *cam_from_board, observations, &rms);
    LogDebug("board view {}: initial refractive RMS {:.3f} px", view_name, rms);
    for (BoardCornerObservation& o : observations) {
      o.board_view = static_cast<int>(world_from_board.size());
      corners.push_back(o);
    }
    world_from_board.push_back(pose);
  }
  RefineCalibration result;
  result.initial = scene;
  result.num_board_views = static_cast<int>(world_from_board.size());
  result.num_board_corners = static_cast<int>(corners.size());
  result.refinement = RefineScene(scene, world_from_board, markers, corners, options.refinement);
  result.refined = result.refinement.scene;
  std::vector<bool> single;  // per board view (the views' order): seen by one camera
  for (const auto& [view_name, observations] : views) single.push_back(single_camera_views.count(view_name) > 0);
  CountBoardViewKinds(single, corners, &result);
  auto add = [&](const std::string& line) { result.changes.push_back(line); };
  {
    std::ostringstream views_line;
    views_line << "board views: " << result.board_views_of_kind[0] << " seen by two or more cameras ("
               << result.board_corners_of_kind[0] << " corners, RMS " << result.board_rms_px_of_kind[0] << " px), "
               << result.board_views_of_kind[1] << " by one camera (" << result.board_corners_of_kind[1]
               << " corners, RMS " << result.board_rms_px_of_kind[1] << " px)";
    add(views_line.str());
  }
  if (!result.refinement.converged) add("the solver stopped before converging: " + result.refinement.report);
  for (const std::string& note : result.refinement.notes) add(note);
  std::ostringstream line;
  for (size_t i = 0; i < scene.cameras.size(); ++i) {
    const Rigid3d& before = scene.cameras[i].cam_from_world;
    const Rigid3d& after = result.refined.cameras[i].cam_from_world;
    line.str("");
    line << "camera '" << scene.cameras[i].name << "': centre moved "
         << (after.Inverse().translation - before.Inverse().translation).norm() * 1000 << " mm, rotated "
         << Degrees(AngleBetween(before.rotation, after.rotation)) << " deg; board RMS "
         << result.refinement.board_rms_px[i] << " px, marker RMS " << result.refinement.marker_rms_px[i] << " px";
    add(line.str());
  }
  const Tank& a = scene.tank;
  const Tank& b = result.refined.tank;
  const SceneRefinementResult& r = result.refinement;
  auto tank_line = [&](const char* name, double before, double after, double std_dev, double to_mm, const char* unit) {
    line.str("");
    const std::string suffix = *unit ? std::string(" ") + unit : "";
    line << name << " " << before;
    if (after == before && std_dev == 0) {
      line << suffix << " (kept)";
    } else {
      line << " -> " << after << suffix << " (" << (after - before) * to_mm << (to_mm == 1 ? "" : " mm") << ", std "
           << std_dev * to_mm << (to_mm == 1 ? "" : " mm") << ")";
    }
    add(line.str());
  };
  tank_line("water level", a.water_level, b.water_level, r.water_level_std_m, 1000, "m");
  tank_line("glass thickness", a.glass_thickness, b.glass_thickness, r.glass_thickness_std_m, 1000, "m");
  tank_line("water index", a.n_water, b.n_water, r.water_index_std, 1, "");
  return result;
}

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

// ------------------------------------------------------------------- check

Image8 DrawSceneCheck(const Scene& scene, int camera_index, const Image8& image) {
  const SceneCamera& camera = scene.cameras.at(camera_index);
  FISHMOCAP_CHECK(image.width == camera.pinhole.width() && image.height == camera.pinhole.height())
      << "the image is " << image.width << "x" << image.height << " but camera '" << camera.name << "' is "
      << camera.pinhole.width() << "x" << camera.pinhole.height();
  Image8 canvas(image.width, image.height, 3);
  for (size_t i = 0; i < static_cast<size_t>(image.width) * image.height; ++i) {
    for (int c = 0; c < 3; ++c) canvas.data[3 * i + c] = image.data[i * image.channels + (image.channels == 3 ? c : 0)];
  }
  const RefractiveCamera refractive = scene.MakeRefractiveCamera(camera_index);
  constexpr double kInset = 1e-6;  // keeps boundary points inside the water volume, metres
  const Eigen::Vector3d low = Eigen::Vector3d::Constant(kInset);
  const Eigen::Vector3d high =
      Eigen::Vector3d(scene.tank.inner_size.x(), scene.tank.inner_size.y(), scene.tank.water_level) - low;
  // A 3-D segment sampled every millimetre, drawn as visible runs.
  auto draw_segment = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Rgb& color, double width) {
    const int steps = std::max(2, static_cast<int>(std::ceil((b - a).norm() / 0.001)));
    std::vector<Eigen::Vector2d> run;
    for (int i = 0; i <= steps; ++i) {
      Eigen::Vector2d pixel;
      if (refractive.Project(a + (b - a) * (static_cast<double>(i) / steps), RefractionMethod::kExact, &pixel) ==
          Visibility::kOk) {
        run.push_back(pixel);
      } else {
        DrawPolyline(run, false, color, width, &canvas);
        run.clear();
      }
    }
    DrawPolyline(run, false, color, width, &canvas);
  };
  const Rgb kGrid{255, 0, 255}, kEdges{255, 220, 0}, kWaterLine{0, 230, 255};
  for (double x = 0.0; x <= high.x() + 1e-9; x += 0.01) {
    draw_segment({std::max(x, low.x()), high.y(), low.z()}, {std::max(x, low.x()), high.y(), high.z()}, kGrid, 1);
  }
  for (double z = 0.0; z <= high.z() + 1e-9; z += 0.01) {
    draw_segment({low.x(), high.y(), std::max(z, low.z())}, {high.x(), high.y(), std::max(z, low.z())}, kGrid, 1);
  }
  for (int axis = 0; axis < 3; ++axis) {
    for (int corner = 0; corner < 4; ++corner) {
      Eigen::Vector3d a, b;
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      a[axis] = low[axis];
      b[axis] = high[axis];
      a[u] = b[u] = (corner & 1) ? high[u] : low[u];
      a[v] = b[v] = (corner & 2) ? high[v] : low[v];
      const bool water_line = a.z() == high.z() && b.z() == high.z();
      draw_segment(a, b, water_line ? kWaterLine : kEdges, water_line ? 3 : 2);
    }
  }
  return canvas;
}

}  // namespace fishmocap
