// Synthetic dataset presets, declared in one table: replicas of the reference
// method's datasets (its section 5.1) and variants.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/model/fish_model.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/synth/swim_motion.h"

namespace fishmocap {

// Where a camera of a preset stands and looks (world frame, metres).
struct CameraPlacement {
  std::string name;
  Eigen::Vector3d center;
  Eigen::Vector3d look_at;      // a point the optical axis passes through
  Eigen::Vector3d image_down;   // the world direction that appears downwards in the image
  double focal_px = 1600.0;     // at the preset's image size
  ViewThrough view_through = ViewThrough::kFront;
};

struct DatasetPreset {
  std::string name;
  std::string description;
  Tank tank;
  int width = 1920;
  int height = 1080;
  double frame_rate = 57.0;
  std::vector<CameraPlacement> cameras;
  std::string species = "sailfin_molly_female";
  int num_fish = 1;
  double fish_length = 0.05;  // snout to tail tip, metres (the mean, with fish_length_spread)
  // Each fish's length is fish_length × (1 + u · spread), u uniform in
  // [−1, 1] per fish (seeded), its ground-truth scale 1 + u · spread.
  double fish_length_spread = 0.0;
  // Photo-like images: gravel on the floor, or (false) an evenly lit plain
  // floor of floor_albedo; the room around the tank (its half size, metres,
  // beyond the cameras).
  bool gravel = true;
  double floor_albedo = 0.85;
  double room_half_size = 1.5;
  Interaction interaction = Interaction::kFollowing;
  int default_frames = 1000;
  int empty_leading_frames = 10;  // fish-free frames first, for background learning
};

// Every preset, in table order.
const std::vector<DatasetPreset>& DatasetPresets();
// The preset of this name; throws fishmocap::Error listing the names otherwise.
const DatasetPreset& FindDatasetPreset(const std::string& name);
// The scene of a preset: its tank and calibrated cameras (no distortion).
Scene PresetScene(const DatasetPreset& preset);

// The preset's species model scaled to its fish_length (snout to tail tip
// along body x), so that its fish have scale 1 (or their own spread).
FishModel PresetFishModel(const DatasetPreset& preset);

}  // namespace fishmocap
