#include "fishmocap/scene/scene.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {
namespace {

using Json = nlohmann::json;

constexpr const char* kFormat = "fishmocap-scene/1";
constexpr int kMaxImageSize = 100000;  // pixels; keeps width and height well inside int

// One table of the tank faces a camera can look through.
struct FaceInfo {
  ViewThrough view_through;
  const char* name;
  Eigen::Vector3d normal;  // outward
};
const std::array<FaceInfo, 6>& Faces() {
  static const std::array<FaceInfo, 6> faces = {{
      {ViewThrough::kFront, "front", -Eigen::Vector3d::UnitY()},
      {ViewThrough::kBack, "back", Eigen::Vector3d::UnitY()},
      {ViewThrough::kLeft, "left", -Eigen::Vector3d::UnitX()},
      {ViewThrough::kRight, "right", Eigen::Vector3d::UnitX()},
      {ViewThrough::kBottom, "bottom", -Eigen::Vector3d::UnitZ()},
      {ViewThrough::kWaterSurface, "water_surface", Eigen::Vector3d::UnitZ()},
  }};
  return faces;
}

// Collects the problems of one input, each "source: field: message".
class Problems {
 public:
  explicit Problems(std::string source) : source_(std::move(source)) {}
  void Add(const std::string& field, const std::string& message) {
    lines_ += (lines_.empty() ? "" : "\n") + source_ + ": " + field + ": " + message;
  }
  bool empty() const { return lines_.empty(); }
  void ThrowIfAny() const {
    if (!lines_.empty()) throw Error(lines_);
  }

 private:
  std::string source_;
  std::string lines_;
};

const char* JsonTypeName(const Json& value) { return value.type_name(); }

// Reads a required member of `object`; records a problem and returns nullptr
// when it is missing or of another JSON type.
const Json* Member(const Json& object, const std::string& key, const std::string& path, Json::value_t type,
                   Problems* problems) {
  const auto found = object.find(key);
  const std::string field = path.empty() ? key : path + "." + key;
  if (found == object.end()) {
    problems->Add(field, "missing");
    return nullptr;
  }
  const bool matches = type == Json::value_t::number_float ? found->is_number() : found->type() == type;
  if (!matches) {
    const char* expected = type == Json::value_t::number_float ? "number"
                           : type == Json::value_t::array      ? "array"
                           : type == Json::value_t::object     ? "object"
                                                               : "string";
    const bool vowel = expected[0] == 'a' || expected[0] == 'o';
    problems->Add(field,
                  std::string(vowel ? "expected an " : "expected a ") + expected + ", found " + JsonTypeName(*found));
    return nullptr;
  }
  return &*found;
}

std::optional<double> Number(const Json& object, const std::string& key, const std::string& path, Problems* problems) {
  const Json* value = Member(object, key, path, Json::value_t::number_float, problems);
  if (!value) return std::nullopt;
  return value->get<double>();
}

// An array of numbers, of one of the allowed lengths.
std::optional<std::vector<double>> NumberArray(const Json& object, const std::string& key, const std::string& path,
                                               const std::vector<size_t>& lengths, Problems* problems) {
  const Json* value = Member(object, key, path, Json::value_t::array, problems);
  if (!value) return std::nullopt;
  const std::string field = path + "." + key;
  bool length_ok = false;
  std::string allowed;
  for (size_t length : lengths) {
    length_ok |= value->size() == length;
    allowed += (allowed.empty() ? "" : " or ") + std::to_string(length);
  }
  if (!length_ok) {
    problems->Add(field, "expected " + allowed + " numbers, found " + std::to_string(value->size()));
    return std::nullopt;
  }
  std::vector<double> numbers;
  for (size_t i = 0; i < value->size(); ++i) {
    if (!(*value)[i].is_number()) {
      problems->Add(field + "[" + std::to_string(i) + "]",
                    std::string("expected a number, found ") + JsonTypeName((*value)[i]));
      return std::nullopt;
    }
    numbers.push_back((*value)[i].get<double>());
    if (!std::isfinite(numbers.back())) {
      problems->Add(field + "[" + std::to_string(i) + "]", "not finite");
      return std::nullopt;
    }
  }
  return numbers;
}

void WarnUnknownKeys(const Json& object, const std::string& path, std::initializer_list<const char*> known,
                     const std::string& source) {
  for (const auto& item : object.items()) {
    bool is_known = false;
    for (const char* key : known) is_known |= item.key() == key;
    if (!is_known) {
      LogWarning("{}: {}{}: unknown key, ignored", source, path.empty() ? "" : path + ".", item.key());
    }
  }
}

// Line and column of a byte offset, for parse errors.
std::string LineColumn(const std::string& text, size_t offset) {
  size_t line = 1, column = 1;
  for (size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

// Whether a point lies in the glass of any wall or the bottom.
bool InGlass(const Tank& tank, const Eigen::Vector3d& p) {
  const double t = tank.glass_thickness;
  const Eigen::Vector3d& s = tank.inner_size;
  const Eigen::AlignedBox3d outer(Eigen::Vector3d(-t, -t, -t), Eigen::Vector3d(s.x() + t, s.y() + t, s.z()));
  const Eigen::AlignedBox3d inner(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(s.x(), s.y(), s.z() + 1.0));
  return outer.contains(p) && !inner.contains(p);
}

// Height of the camera centre above the outer face of an interface (metres).
double HeightAboveOuterFace(const FlatInterface& face, const Eigen::Vector3d& center) {
  return face.normal.dot(center) - face.inner_offset - face.glass_thickness;
}

// The tank of a scene file. Each field's problems (Tank::Problems) follow
// its reading, in the order of the file; a field not read keeps its default
// and adds no problem of its own.
Tank ParseTank(const Json& root, Problems* problems) {
  Tank tank;
  const Json* json = Member(root, "tank", "", Json::value_t::object, problems);
  if (!json) return tank;
  // Until read, the size is NaN: no wall height to compare the water level with.
  tank.inner_size.setConstant(std::numeric_limits<double>::quiet_NaN());
  const auto report = [&](std::initializer_list<const char*> fields) {
    for (const auto& [field, what] : tank.Problems()) {
      if (std::find(fields.begin(), fields.end(), field) != fields.end()) problems->Add(field, what);
    }
  };
  const auto size = NumberArray(*json, "inner_size", "tank", {3}, problems);
  if (size) {
    tank.inner_size = Eigen::Vector3d((*size)[0], (*size)[1], (*size)[2]);
    report({"tank.inner_size"});
  }
  if (const auto thickness = Number(*json, "glass_thickness", "tank", problems)) {
    tank.glass_thickness = *thickness;
    report({"tank.glass_thickness"});
  }
  if (const Json* indices = Member(*json, "refractive_index", "tank", Json::value_t::object, problems)) {
    const auto air = Number(*indices, "air", "tank.refractive_index", problems);
    const auto glass = Number(*indices, "glass", "tank.refractive_index", problems);
    const auto water = Number(*indices, "water", "tank.refractive_index", problems);
    if (air && glass && water) {
      tank.n_air = *air;
      tank.n_glass = *glass;
      tank.n_water = *water;
      report({"tank.refractive_index", "tank.refractive_index.air"});
    }
  }
  if (const auto level = Number(*json, "water_level", "tank", problems)) {
    tank.water_level = *level;
    report({"tank.water_level"});
  }
  if (!size) tank.inner_size = Tank().inner_size;
  return tank;
}

// `names` holds the names of the cameras before this one (valid or not); this
// one's is appended.
void ParseCamera(const Json& json, const std::string& path, const Tank& tank, bool tank_valid,
                 std::vector<std::string>* names, Scene* scene, Problems* problems) {
  SceneCamera camera;
  bool valid = true;
  if (const Json* name = Member(json, "name", path, Json::value_t::string, problems)) {
    camera.name = name->get<std::string>();
    if (camera.name.empty()) {
      problems->Add(path + ".name", "must not be empty");
      valid = false;
    } else if (std::find(names->begin(), names->end(), camera.name) != names->end()) {
      problems->Add(path + ".name", "'" + camera.name + "' is used twice");
      valid = false;
    }
    names->push_back(camera.name);
  } else {
    valid = false;
  }
  const std::string label = camera.name.empty() ? path : path + " (" + camera.name + ")";
  const auto width = Number(json, "width", path, problems);
  const auto height = Number(json, "height", path, problems);
  for (const auto& [value, key] : {std::pair{width, "width"}, std::pair{height, "height"}}) {
    if (value && (*value < 1 || *value > kMaxImageSize || std::floor(*value) != *value)) {
      problems->Add(path + "." + key, "must be a whole number of pixels from 1 to " + std::to_string(kMaxImageSize));
      valid = false;
    }
  }
  valid &= width && height;
  const auto k = NumberArray(json, "K", path, {9}, problems);
  if (k) {
    const std::vector<double>& m = *k;
    if (m[0] <= 0 || m[4] <= 0) problems->Add(path + ".K", "focal lengths K[0] and K[4] must be > 0"), valid = false;
    if (m[1] != 0) problems->Add(path + ".K", "skew K[1] must be 0"), valid = false;
    if (m[3] != 0 || m[6] != 0 || m[7] != 0 || m[8] != 1) {
      problems->Add(path + ".K", "must have the form [fx, 0, cx, 0, fy, cy, 0, 0, 1]"), valid = false;
    }
  }
  valid &= k.has_value();
  PinholeCamera::Distortion distortion{};
  if (json.contains("distortion")) {
    if (const auto coefficients = NumberArray(json, "distortion", path, {4, 5, 8}, problems)) {
      std::copy(coefficients->begin(), coefficients->end(), distortion.begin());
    } else {
      valid = false;
    }
  }
  const auto r = NumberArray(json, "R", path, {9}, problems);
  const auto t = NumberArray(json, "t", path, {3}, problems);
  Eigen::Matrix3d rotation;
  if (r) {
    rotation = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r->data());
    const double orthonormality = (rotation * rotation.transpose() - Eigen::Matrix3d::Identity()).norm();
    if (orthonormality > 1e-6 || rotation.determinant() <= 0) {
      std::ostringstream message;
      message << "not a rotation (|R R^T - I| = " << orthonormality << ", det = " << rotation.determinant() << ")";
      problems->Add(path + ".R", message.str());
      valid = false;
    }
  }
  valid &= r && t;
  std::optional<ViewThrough> given;
  if (json.contains("view_through")) {
    if (const Json* view = Member(json, "view_through", path, Json::value_t::string, problems)) {
      given = ParseViewThrough(view->get<std::string>());
      if (!given) {
        problems->Add(path + ".view_through", "'" + view->get<std::string>() +
                                                  "' is not one of front, back, left, right, bottom, water_surface");
      }
    }
    valid &= given.has_value();
  }
  if (!valid) return;
  const std::vector<double>& m = *k;
  camera.pinhole =
      PinholeCamera(static_cast<int>(*width), static_cast<int>(*height), m[0], m[4], m[2], m[5], distortion);
  camera.cam_from_world = Rigid3d(Eigen::Quaterniond(rotation), Eigen::Vector3d((*t)[0], (*t)[1], (*t)[2]));
  if (!tank_valid) return;
  const Eigen::Vector3d center = camera.cam_from_world.Inverse().translation;
  if (tank.WaterVolume().contains(center)) {
    problems->Add(path + ".t", label + " is inside the water");
    return;
  }
  if (InGlass(tank, center)) {
    problems->Add(path + ".t", label + " is inside the glass");
    return;
  }
  const Eigen::Vector3d optical_axis = rotation.row(2).transpose();
  if (given) {
    const FlatInterface face = MakeInterface(tank, *given);
    if (HeightAboveOuterFace(face, center) <= 0) {
      problems->Add(path + ".view_through", std::string("the camera is not outside the ") + ViewThroughName(*given) +
                                                " interface, so it cannot look through it");
      return;
    }
    if (-face.normal.dot(optical_axis) <= 0) {
      problems->Add(path + ".view_through",
                    std::string("the camera looks away from the ") + ViewThroughName(*given) + " interface");
      return;
    }
    camera.view_through = *given;
  } else {
    const std::optional<ViewThrough> chosen = ChooseViewThrough(tank, center, optical_axis);
    if (!chosen) {
      problems->Add(path + ".view_through", "missing, and no interface faces the camera");
      return;
    }
    camera.view_through = *chosen;
    camera.view_through_given = false;
  }
  scene->cameras.push_back(camera);
}

}  // namespace

Eigen::AlignedBox3d Tank::WaterVolume() const {
  return Eigen::AlignedBox3d(Eigen::Vector3d::Zero(), Eigen::Vector3d(inner_size.x(), inner_size.y(), water_level));
}

std::vector<std::pair<std::string, std::string>> Tank::Problems() const {
  std::vector<std::pair<std::string, std::string>> problems;
  const bool size_valid = (inner_size.array() > 0).all();
  if (!size_valid) problems.emplace_back("tank.inner_size", "every size must be > 0 metres");
  if (!(glass_thickness > 0)) problems.emplace_back("tank.glass_thickness", "must be > 0 metres");
  if (!(n_air >= 1.0 && n_glass >= 1.0 && n_water >= 1.0)) {
    problems.emplace_back("tank.refractive_index", "every index must be >= 1");
  } else if (n_air > n_glass || n_air > n_water) {
    problems.emplace_back("tank.refractive_index.air", "must not exceed the glass and water indices");
  }
  if (!(water_level > 0)) {
    problems.emplace_back("tank.water_level", "must be > 0 metres");
  } else if (size_valid && water_level > inner_size.z()) {
    std::ostringstream message;
    message << water_level << " m is above the walls (inner height " << inner_size.z() << " m)";
    problems.emplace_back("tank.water_level", message.str());
  }
  return problems;
}

const char* ViewThroughName(ViewThrough view_through) {
  for (const FaceInfo& face : Faces()) {
    if (face.view_through == view_through) return face.name;
  }
  return "?";
}

std::optional<ViewThrough> ParseViewThrough(const std::string& name) {
  for (const FaceInfo& face : Faces()) {
    if (name == face.name) return face.view_through;
  }
  return std::nullopt;
}

FlatInterface MakeInterface(const Tank& tank, ViewThrough view_through) {
  const FaceInfo* info = nullptr;
  for (const FaceInfo& face : Faces()) {
    if (face.view_through == view_through) info = &face;
  }
  FISHMOCAP_CHECK(info != nullptr);
  const double t = tank.glass_thickness;
  const Eigen::Vector3d& size = tank.inner_size;
  FlatInterface face;
  face.normal = info->normal;
  face.n_air = tank.n_air;
  face.n_glass = tank.n_glass;
  face.n_water = tank.n_water;
  face.water_volume = tank.WaterVolume();
  // The two in-plane axes of the face, and the inner box's extent along them.
  int axis = 0;
  info->normal.cwiseAbs().maxCoeff(&axis);
  const int axis_u = axis == 0 ? 1 : 0;
  const int axis_v = axis == 2 ? 1 : 2;
  const bool outward_positive = info->normal(axis) > 0;
  auto rectangle = [&](double height, double grow, double v_top) {
    ApertureRectangle aperture;
    aperture.height = height;
    aperture.axis_u = Eigen::Vector3d::Unit(axis_u);
    aperture.axis_v = Eigen::Vector3d::Unit(axis_v);
    aperture.u_min = -grow;
    aperture.u_max = size(axis_u) + grow;
    aperture.v_min = -grow;
    aperture.v_max = v_top;
    return aperture;
  };
  if (view_through == ViewThrough::kWaterSurface) {
    face.inner_offset = tank.water_level;
    face.glass_thickness = 0.0;
    face.apertures[face.num_apertures++] = rectangle(0.0, 0.0, size.y());
    if (size.z() > tank.water_level) {
      face.apertures[face.num_apertures++] = rectangle(size.z() - tank.water_level, 0.0, size.y());
    }
    return face;
  }
  face.inner_offset = outward_positive ? size(axis) : 0.0;
  face.glass_thickness = t;
  if (view_through == ViewThrough::kBottom) {
    face.apertures[face.num_apertures++] = rectangle(0.0, 0.0, size.y());
    face.apertures[face.num_apertures++] = rectangle(t, t, size.y() + t);
  } else {
    face.apertures[face.num_apertures++] = rectangle(0.0, 0.0, tank.water_level);
    face.apertures[face.num_apertures++] = rectangle(t, t, size.z());
  }
  return face;
}

std::optional<ViewThrough> ChooseViewThrough(const Tank& tank, const Eigen::Vector3d& center,
                                             const Eigen::Vector3d& optical_axis) {
  std::optional<ViewThrough> best;
  double best_alignment = 0.0;
  for (const FaceInfo& info : Faces()) {
    const FlatInterface face = MakeInterface(tank, info.view_through);
    const double alignment = -face.normal.dot(optical_axis.normalized());
    if (HeightAboveOuterFace(face, center) > 0 && alignment > best_alignment) {
      best_alignment = alignment;
      best = info.view_through;
    }
  }
  return best;
}

int Scene::CameraIndex(const std::string& name) const {
  std::string names;
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].name == name) return static_cast<int>(i);
    names += (names.empty() ? "" : ", ") + cameras[i].name;
  }
  FISHMOCAP_THROW("no camera named '" << name << "' in the scene (cameras: " << names << ")");
}

RefractiveCamera Scene::MakeRefractiveCamera(int index) const {
  FISHMOCAP_CHECK(index >= 0 && index < static_cast<int>(cameras.size()));
  const SceneCamera& camera = cameras[index];
  return RefractiveCamera(camera.pinhole, camera.cam_from_world, MakeInterface(tank, camera.view_through));
}

Scene ParseScene(const std::string& json_text, const std::string& source) {
  Json root;
  try {
    root = Json::parse(json_text);
  } catch (const Json::parse_error& error) {
    FISHMOCAP_THROW(source << ": malformed JSON at " << LineColumn(json_text, error.byte > 0 ? error.byte - 1 : 0)
                           << " (" << error.what() << ")");
  } catch (const Json::exception& error) {  // a number beyond double's range
    FISHMOCAP_THROW(source << ": unusable JSON (" << error.what() << ")");
  }
  Problems problems(source);
  if (!root.is_object()) {
    problems.Add("(top level)", "expected an object");
    problems.ThrowIfAny();
  }
  WarnUnknownKeys(root, "", {"format", "units", "tank", "cameras"}, source);
  if (const Json* format = Member(root, "format", "", Json::value_t::string, &problems)) {
    if (format->get<std::string>() != kFormat) {
      problems.Add("format", "'" + format->get<std::string>() + "', expected '" + kFormat + "'");
    }
  }
  if (const Json* units = Member(root, "units", "", Json::value_t::string, &problems)) {
    if (units->get<std::string>() != "metre")
      problems.Add("units", "'" + units->get<std::string>() + "', expected 'metre'");
  }
  Scene scene;
  const bool top_valid = problems.empty();
  scene.tank = ParseTank(root, &problems);
  const bool tank_valid = top_valid && problems.empty();
  if (root.contains("tank") && root["tank"].is_object()) {
    WarnUnknownKeys(root["tank"], "tank", {"inner_size", "glass_thickness", "refractive_index", "water_level"}, source);
  }
  if (const Json* cameras = Member(root, "cameras", "", Json::value_t::array, &problems)) {
    if (cameras->empty()) problems.Add("cameras", "must hold at least one camera");
    std::vector<std::string> names;
    for (size_t i = 0; i < cameras->size(); ++i) {
      const std::string path = "cameras[" + std::to_string(i) + "]";
      if (!(*cameras)[i].is_object()) {
        problems.Add(path, std::string("expected an object, found ") + JsonTypeName((*cameras)[i]));
        continue;
      }
      WarnUnknownKeys((*cameras)[i], path, {"name", "width", "height", "K", "distortion", "R", "t", "view_through"},
                      source);
      ParseCamera((*cameras)[i], path, scene.tank, tank_valid, &names, &scene, &problems);
    }
  }
  problems.ThrowIfAny();
  for (const SceneCamera& camera : scene.cameras) {
    // A camera outside two faces (e.g. beyond a corner) can see the water
    // through both; fishmocap models only its own interface.
    const Eigen::Vector3d center = camera.cam_from_world.Inverse().translation;
    for (const FaceInfo& info : Faces()) {
      if (info.view_through != camera.view_through &&
          HeightAboveOuterFace(MakeInterface(scene.tank, info.view_through), center) > 0 &&
          info.view_through != ViewThrough::kWaterSurface) {
        LogWarning("{}: camera '{}' is also outside the {} face: what it sees through that face is not modelled",
                   source, camera.name, info.name);
      }
    }
    if (!camera.view_through_given) {
      LogInfo("{}: camera '{}' has no view_through; it looks through the {} interface", source, camera.name,
              ViewThroughName(camera.view_through));
    }
  }
  return scene;
}

Scene ReadScene(const std::filesystem::path& path) {
  std::ifstream stream(path);
  if (!stream) FISHMOCAP_THROW(path.string() << ": cannot open the scene file");
  std::stringstream text;
  text << stream.rdbuf();
  return ParseScene(text.str(), path.string());
}

std::string SceneToJson(const Scene& scene) {
  Json root;
  root["format"] = kFormat;
  root["units"] = "metre";
  const Tank& tank = scene.tank;
  root["tank"] = {{"inner_size", {tank.inner_size.x(), tank.inner_size.y(), tank.inner_size.z()}},
                  {"glass_thickness", tank.glass_thickness},
                  {"refractive_index", {{"air", tank.n_air}, {"glass", tank.n_glass}, {"water", tank.n_water}}},
                  {"water_level", tank.water_level}};
  root["cameras"] = Json::array();
  for (const SceneCamera& camera : scene.cameras) {
    const PinholeCamera& pinhole = camera.pinhole;
    const Eigen::Matrix3d rotation = camera.cam_from_world.rotation.toRotationMatrix();
    Json r = Json::array();
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) r.push_back(rotation(row, col));
    }
    const auto& d = pinhole.distortion();
    const bool rational = d[5] != 0 || d[6] != 0 || d[7] != 0;
    Json distortion = Json::array();
    for (int i = 0; i < (rational ? 8 : 5); ++i) distortion.push_back(d[i]);
    const Eigen::Vector3d& t = camera.cam_from_world.translation;
    root["cameras"].push_back({{"name", camera.name},
                               {"width", pinhole.width()},
                               {"height", pinhole.height()},
                               {"K", {pinhole.fx(), 0.0, pinhole.cx(), 0.0, pinhole.fy(), pinhole.cy(), 0.0, 0.0, 1.0}},
                               {"distortion", distortion},
                               {"R", r},
                               {"t", {t.x(), t.y(), t.z()}},
                               {"view_through", ViewThroughName(camera.view_through)}});
  }
  return root.dump(2) + "\n";
}

void WriteScene(const Scene& scene, const std::filesystem::path& path) {
  std::ofstream stream(path);
  if (!stream) FISHMOCAP_THROW(path.string() << ": cannot write the scene file");
  stream << SceneToJson(scene);
  if (!stream) FISHMOCAP_THROW(path.string() << ": write failed");
}

std::string DescribeScene(const Scene& scene) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(1);
  const Tank& tank = scene.tank;
  out << "tank: inner " << 100 * tank.inner_size.x() << " x " << 100 * tank.inner_size.y() << " x "
      << 100 * tank.inner_size.z() << " cm, glass " << 1000 * tank.glass_thickness << " mm, water level "
      << 100 * tank.water_level << " cm\n";
  out << std::setprecision(3) << "refractive indices: air " << tank.n_air << ", glass " << tank.n_glass << ", water "
      << tank.n_water << "\n";
  const Eigen::AlignedBox3d water = tank.WaterVolume();
  constexpr int kGrid = 16;
  for (int index = 0; index < static_cast<int>(scene.cameras.size()); ++index) {
    const SceneCamera& camera = scene.cameras[index];
    const RefractiveCamera refractive = scene.MakeRefractiveCamera(index);
    const Eigen::Vector3d center = refractive.center_in_world();
    out << std::setprecision(1) << "camera '" << camera.name << "': " << camera.pinhole.width() << "x"
        << camera.pinhole.height() << " px, f = " << camera.pinhole.fx() << " px, centre at (" << 100 * center.x()
        << ", " << 100 * center.y() << ", " << 100 * center.z() << ") cm, through the "
        << ViewThroughName(camera.view_through) << (camera.view_through_given ? "" : " (chosen from the geometry)")
        << "\n";
    // The part of the water it sees: a grid of points through the exact model.
    int visible = 0;
    Eigen::AlignedBox3d seen;
    for (int i = 0; i < kGrid; ++i) {
      for (int j = 0; j < kGrid; ++j) {
        for (int k = 0; k < kGrid; ++k) {
          const Eigen::Vector3d fraction((i + 0.5) / kGrid, (j + 0.5) / kGrid, (k + 0.5) / kGrid);
          const Eigen::Vector3d point = water.min() + fraction.cwiseProduct(water.sizes());
          Eigen::Vector2d pixel;
          if (refractive.Project(point, RefractionMethod::kExact, &pixel) == Visibility::kOk) {
            ++visible;
            seen.extend(point);
          }
        }
      }
    }
    out << "  sees " << 100.0 * visible / (kGrid * kGrid * kGrid) << " % of the water volume";
    if (visible > 0) {
      out << ": x " << 100 * seen.min().x() << "-" << 100 * seen.max().x() << ", y " << 100 * seen.min().y() << "-"
          << 100 * seen.max().y() << ", z " << 100 * seen.min().z() << "-" << 100 * seen.max().z()
          << " cm (grid-cell centres)";
    }
    out << "\n";
  }
  return out.str();
}

}  // namespace fishmocap
