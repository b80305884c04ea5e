// The scene: the tank (inner box, glass, refractive indices, water level) and
// the calibrated cameras, as stored in a fishmocap-scene/1 JSON file
// (docs/file-formats.md). World frame and units: docs/conventions.md.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/camera/refractive_camera.h"

namespace fishmocap {

struct Tank {
  Eigen::Vector3d inner_size{0.26, 0.18, 0.17};  // W (x), D (y), H (z) of the inner box, metres
  double glass_thickness = 0.004;                // metres, all walls and the bottom
  double n_air = 1.0;
  double n_glass = 1.49;
  double n_water = 1.333;
  double water_level = 0.15;  // metres above the inner bottom, <= inner_size.z()

  // The water volume [0,W]×[0,D]×[0,water_level].
  Eigen::AlignedBox3d WaterVolume() const;

  // What makes these values no tank, one (field, what is wrong) pair a
  // problem, the field as in a scene file ("tank.water_level"), in the order
  // inner_size, glass_thickness, refractive_index, water_level; empty when
  // every size is > 0 m, the glass is > 0 m, every index is >= 1 with the air's
  // at most the glass's and the water's, and 0 < water_level <= inner_size.z().
  // The water level is compared with the walls only when inner_size holds.
  // A NaN value is a problem of its field. The messages are those of
  // docs/file-formats.md, "Errors".
  std::vector<std::pair<std::string, std::string>> Problems() const;
};

// The interface a camera looks through.
enum class ViewThrough { kFront, kBack, kLeft, kRight, kBottom, kWaterSurface };
// "front", "back", "left", "right", "bottom", "water_surface".
const char* ViewThroughName(ViewThrough view_through);
std::optional<ViewThrough> ParseViewThrough(const std::string& name);

struct SceneCamera {
  std::string name;
  PinholeCamera pinhole;
  Rigid3d cam_from_world;
  ViewThrough view_through = ViewThrough::kFront;
  bool view_through_given = true;  // false when it was chosen from the geometry
};

struct Scene {
  Tank tank;
  std::vector<SceneCamera> cameras;

  // Index of the camera with this name; throws fishmocap::Error listing the
  // names when there is none.
  int CameraIndex(const std::string& name) const;
  // The refractive camera of cameras[index].
  RefractiveCamera MakeRefractiveCamera(int index) const;
};

// The interface of a tank face: outward normal, inner face, glass and the
// apertures (the inner face within the water, the outer pane, and for the
// water surface the tank's open top).
FlatInterface MakeInterface(const Tank& tank, ViewThrough view_through);

// The interface a camera at `center_in_world` looking along `optical_axis`
// (world frame) sees the water through: the face whose outer side holds the
// camera and that the optical axis meets most squarely. nullopt when none.
std::optional<ViewThrough> ChooseViewThrough(const Tank& tank, const Eigen::Vector3d& center_in_world,
                                             const Eigen::Vector3d& optical_axis);

// Parses and validates a scene. `source` names the input in messages. On any
// problem throws fishmocap::Error whose message holds one line per problem,
// each "source: field: what is wrong".
Scene ParseScene(const std::string& json_text, const std::string& source);
Scene ReadScene(const std::filesystem::path& path);

// Serialises a scene as fishmocap-scene/1 (view_through always written).
std::string SceneToJson(const Scene& scene);
void WriteScene(const Scene& scene, const std::filesystem::path& path);

// A human summary: the tank, and per camera its position in the tank frame,
// its interface and the part of the water volume it sees.
std::string DescribeScene(const Scene& scene);

}  // namespace fishmocap
