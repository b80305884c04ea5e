#include "fishmocap/scene/tank_points.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using Json = nlohmann::json;

constexpr const char* kFormat = "fishmocap-tank-points/1";

struct CornerSpec {
  const char* side;         // "front_left", ...
  const char* description;  // where it is, for a person
  double x, y;              // as fractions of W and D
};
constexpr CornerSpec kCornerSpecs[4] = {
    {"front_left", "front left (x = 0, y = 0)", 0, 0},
    {"front_right", "front right (x = W, y = 0)", 1, 0},
    {"back_right", "back right (x = W, y = D)", 1, 1},
    {"back_left", "back left (x = 0, y = D)", 0, 1},
};

}  // namespace

std::vector<TankCorner> TankCorners(const Tank& tank) {
  std::vector<TankCorner> corners;
  const Eigen::Vector3d& size = tank.inner_size;
  for (const bool floor : {true, false}) {
    for (const CornerSpec& spec : kCornerSpecs) {
      TankCorner corner;
      corner.name = std::string(floor ? "floor_" : "rim_") + spec.side;
      corner.description = floor ? std::string("inner floor corner, ") + spec.description + ", seen through the water"
                                 : std::string("inner top corner of the walls, ") + spec.description + ", in air";
      corner.point_in_world = Eigen::Vector3d(spec.x * size.x(), spec.y * size.y(), floor ? 0.0 : size.z());
      corner.under_water = corner.point_in_world.z() < tank.water_level;
      corners.push_back(corner);
    }
  }
  return corners;
}

std::vector<std::string> TankCornerNames() {
  std::vector<std::string> names;
  for (const TankCorner& corner : TankCorners(Tank{})) names.push_back(corner.name);
  return names;
}

TankPointPicks ParseTankPointPicks(const std::string& json_text, const std::string& source) {
  Json root;
  try {
    root = Json::parse(json_text);
  } catch (const Json::exception& error) {  // malformed, or a number beyond double's range
    FISHMOCAP_THROW(source << ": not JSON: " << error.what());
  }
  if (!root.is_object()) FISHMOCAP_THROW(source << ": expected a JSON object");
  if (root.value("format", Json()) != kFormat) FISHMOCAP_THROW(source << ": format: expected \"" << kFormat << "\"");
  TankPointPicks picks;
  picks.image = root.value("image", Json("")).is_string() ? root.value("image", std::string()) : std::string();
  for (const char* field : {"width", "height"}) {
    const Json value = root.value(field, Json());
    if (!value.is_number_integer() || value.get<int>() <= 0) {
      FISHMOCAP_THROW(source << ": " << field << ": expected the image's size in pixels (an integer > 0)");
    }
    (std::string(field) == "width" ? picks.width : picks.height) = value.get<int>();
  }
  const Json points = root.value("points", Json());
  if (!points.is_object()) {
    FISHMOCAP_THROW(source << ": points: expected an object {\"floor_front_left\": [u, v], ...}");
  }
  const std::vector<std::string> names = TankCornerNames();
  for (const std::string& name : names) {  // in TankCorners order, whatever the file's
    if (!points.contains(name)) continue;
    const Json& pixel = points[name];
    const std::string field = "points." + name;
    if (!pixel.is_array() || pixel.size() != 2 || !pixel[0].is_number() || !pixel[1].is_number()) {
      FISHMOCAP_THROW(source << ": " << field << ": expected [u, v] in pixels");
    }
    const Eigen::Vector2d uv(pixel[0].get<double>(), pixel[1].get<double>());
    if (!uv.allFinite() || uv.x() < -0.5 || uv.y() < -0.5 || uv.x() > picks.width - 0.5 ||
        uv.y() > picks.height - 0.5) {
      FISHMOCAP_THROW(source << ": " << field << ": [" << uv.x() << ", " << uv.y() << "] is outside the " << picks.width
                             << "x" << picks.height << " image");
    }
    picks.points.push_back({name, uv});
  }
  for (auto it = points.begin(); it != points.end(); ++it) {
    if (std::find(names.begin(), names.end(), it.key()) == names.end()) {
      std::string known;
      for (const std::string& name : names) known += (known.empty() ? "" : ", ") + name;
      FISHMOCAP_THROW(source << ": points." << it.key() << ": unknown tank point (known: " << known << ")");
    }
  }
  return picks;
}

TankPointPicks ReadTankPointPicks(const std::filesystem::path& path) {
  std::ifstream stream(path);
  if (!stream) FISHMOCAP_THROW(path.string() << ": cannot open the tank points file");
  std::ostringstream text;
  text << stream.rdbuf();
  return ParseTankPointPicks(text.str(), path.string());
}

std::string TankPointPicksToJson(const TankPointPicks& picks) {
  Json points = Json::object();
  for (const TankPointPick& pick : picks.points) points[pick.name] = {pick.pixel.x(), pick.pixel.y()};
  const Json root = {{"format", kFormat},
                     {"image", picks.image},
                     {"width", picks.width},
                     {"height", picks.height},
                     {"points", points}};
  return root.dump(2) + "\n";
}

}  // namespace fishmocap
