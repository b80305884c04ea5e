// Named points of a tank that a user can pick in an image, and the
// `fishmocap-tank-points/1` file that holds the picks (docs/file-formats.md).
//
// The corners are those of the inner box (docs/conventions.md, world frame):
// "floor_*" at z = 0, seen through the water; "rim_*" at the top of the walls,
// z = inner height, in air. "front" is y = 0 and "back" y = D; "left" is
// x = 0 and "right" x = W.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "fishmocap/scene/scene.h"

namespace fishmocap {

struct TankCorner {
  std::string name;                // e.g. "floor_front_left"
  std::string description;         // for a person picking it
  Eigen::Vector3d point_in_world;  // metres
  bool under_water = false;        // inside the water: seen through it, refracted
};

// The eight inner corners of `tank`: the floor's, then the rim's, each front
// left, front right, back right, back left.
std::vector<TankCorner> TankCorners(const Tank& tank);

// The names of TankCorners, in its order (they do not depend on the tank).
std::vector<std::string> TankCornerNames();

struct TankPointPick {
  std::string name;       // a TankCorners name
  Eigen::Vector2d pixel;  // picked, distorted image; the centre of pixel (0,0) is (0,0)
};

struct TankPointPicks {
  std::string image;          // the image the points were picked on (as given to the page)
  int width = 0, height = 0;  // its size, pixels
  std::vector<TankPointPick> points;
};

// Parses a fishmocap-tank-points/1 document. `source` names the input in
// messages; every problem throws fishmocap::Error "source: field: what".
TankPointPicks ParseTankPointPicks(const std::string& json_text, const std::string& source);
TankPointPicks ReadTankPointPicks(const std::filesystem::path& path);
std::string TankPointPicksToJson(const TankPointPicks& picks);

}  // namespace fishmocap
