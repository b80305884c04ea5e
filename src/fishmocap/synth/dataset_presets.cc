#include "fishmocap/synth/dataset_presets.h"

#include <array>

#include "fishmocap/model/species.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

Tank MakeTank(double width, double depth, double height, double water_level) {
  Tank tank;
  tank.inner_size = Eigen::Vector3d(width, depth, height);
  tank.water_level = water_level;
  return tank;
}

// A small variant for tests and CI: 640×360 (a third of the resolution), 30 frames.
DatasetPreset Small(DatasetPreset preset) {
  preset.name += "-small";
  preset.description += " (640x360, 30 frames)";
  const double ratio = 640.0 / preset.width;
  preset.width = 640;
  preset.height = 360;
  for (CameraPlacement& camera : preset.cameras) camera.focal_px *= ratio;
  preset.default_frames = 30;
  preset.empty_leading_frames = 3;
  return preset;
}

std::vector<DatasetPreset> MakePresets() {
  const Eigen::Vector3d down = -Eigen::Vector3d::UnitZ();
  // Reference dataset 1: 26 × 18 × 17 cm tank, one female sailfin molly of
  // about 5 cm spanning 180-200 px, front and top cameras, 57 fps.
  DatasetPreset dataset1;
  dataset1.name = "paper-dataset-1";
  dataset1.description = "reference dataset 1: 26x18x17 cm tank, one 5 cm female sailfin molly, front + top";
  dataset1.tank = MakeTank(0.26, 0.18, 0.17, 0.15);
  dataset1.cameras = {
      {"front", {0.13, -0.35, 0.075}, {0.13, 0.09, 0.075}, down, 1600.0, ViewThrough::kFront},
      {"top", {0.13, 0.09, 0.55}, {0.13, 0.09, 0.0}, -Eigen::Vector3d::UnitY(), 1710.0, ViewThrough::kWaterSurface},
  };
  // Reference dataset 2: 60 × 30 × 30 cm tank, two female mollies of about
  // 120-140 px, occluding each other in one and in both views.
  DatasetPreset dataset2 = dataset1;
  dataset2.name = "paper-dataset-2";
  dataset2.description = "reference dataset 2: 60x30x30 cm tank, two 5 cm female sailfin mollies, front + top";
  dataset2.tank = MakeTank(0.60, 0.30, 0.30, 0.27);
  dataset2.num_fish = 2;
  dataset2.cameras = {
      {"front", {0.30, -0.55, 0.135}, {0.30, 0.15, 0.135}, down, 1720.0, ViewThrough::kFront},
      {"top", {0.30, 0.15, 0.87}, {0.30, 0.15, 0.0}, -Eigen::Vector3d::UnitY(), 1750.0, ViewThrough::kWaterSurface},
  };
  // Dataset 2's tank and cameras with two fish on paths of their own, apart
  // most of the time (each fish's own shape, track --estimate-shape, needs
  // frames where no other fish touches it).
  DatasetPreset apart = dataset2;
  apart.name = "paper-dataset-2-apart";
  apart.description = "dataset 2 tank and cameras, two 5 cm female sailfin mollies swimming apart";
  apart.interaction = Interaction::kIndependent;
  apart.default_frames = 200;
  // Dataset 2's tank and cameras with two fish that meet head to head and
  // turn back, again and again (the case where the motion alone would swap
  // their ids).
  DatasetPreset meeting = dataset2;
  meeting.name = "paper-dataset-2-meeting";
  meeting.description =
      "dataset 2 tank and cameras, two 5 cm female sailfin mollies that meet head to head and turn back";
  meeting.interaction = Interaction::kMeeting;
  meeting.default_frames = 400;
  // Dataset 1 with the second camera looking obliquely through the right window.
  DatasetPreset side = dataset1;
  side.name = "side-window";
  side.description = "dataset 1 tank, front camera + a camera looking obliquely through the right window";
  // It stands within the right wall's extent (0 < y < D), so it sees the water
  // through the right window only, about 20 degrees off its normal.
  side.cameras[1] = {"side", {0.50, 0.17, 0.09}, {0.08, 0.03, 0.075}, down, 1500.0, ViewThrough::kRight};
  // A shoal seen from one camera above a wide, shallow, evenly lit arena
  // (1 m across, 5 cm of water): guppy-sized fish of 2 to 3 cm, about 40 to
  // 60 px, swimming side by side in a school that touches.
  DatasetPreset shoal;
  shoal.name = "shoal-top";
  shoal.description = "one top camera (2048x2048) above a 1 m arena with 5 cm of water, 12 guppies of 2-3 cm schooling";
  shoal.tank = MakeTank(1.0, 1.0, 0.08, 0.05);
  shoal.width = shoal.height = 2048;
  shoal.cameras = {{"top", {0.5, 0.5, 2.05}, {0.5, 0.5, 0.0}, -Eigen::Vector3d::UnitY(), 3800.0,
                    ViewThrough::kWaterSurface}};
  shoal.species = "guppy";
  shoal.num_fish = 12;
  shoal.fish_length = 0.025;
  shoal.fish_length_spread = 0.2;
  shoal.interaction = Interaction::kSchooling;
  shoal.gravel = false;
  shoal.room_half_size = 3.0;
  shoal.default_frames = 200;
  DatasetPreset shoal40 = shoal;
  shoal40.name = "shoal-top-40";
  shoal40.description = "shoal-top with 40 guppies";
  shoal40.num_fish = 40;
  return {dataset1, dataset2, side, Small(dataset1), Small(dataset2), Small(side), shoal, shoal40, apart, meeting};
}

}  // namespace

const std::vector<DatasetPreset>& DatasetPresets() {
  static const std::vector<DatasetPreset> presets = MakePresets();
  return presets;
}

const DatasetPreset& FindDatasetPreset(const std::string& name) {
  std::string names;
  for (const DatasetPreset& preset : DatasetPresets()) {
    if (preset.name == name) return preset;
    names += (names.empty() ? "" : ", ") + preset.name;
  }
  FISHMOCAP_THROW("unknown dataset preset '" << name << "' (presets: " << names << ")");
}

Scene PresetScene(const DatasetPreset& preset) {
  Scene scene;
  scene.tank = preset.tank;
  for (const CameraPlacement& placement : preset.cameras) {
    Eigen::Matrix3d rows;  // camera x, y, z axes in the world frame
    rows.row(2) = (placement.look_at - placement.center).normalized();
    const Eigen::Vector3d z = rows.row(2).transpose();
    rows.row(1) = (placement.image_down - placement.image_down.dot(z) * z).normalized();
    rows.row(0) = rows.row(1).cross(rows.row(2));
    SceneCamera camera;
    camera.name = placement.name;
    camera.pinhole = PinholeCamera(preset.width, preset.height, placement.focal_px, placement.focal_px,
                                   0.5 * (preset.width - 1), 0.5 * (preset.height - 1));
    const Eigen::Quaterniond rotation(rows);
    camera.cam_from_world = Rigid3d(rotation, -(rotation * placement.center));
    camera.view_through = placement.view_through;
    scene.cameras.push_back(camera);
  }
  return scene;
}

FishModel PresetFishModel(const DatasetPreset& preset) {
  FishModel model = MakeSpeciesModel(preset.species);
  ScaleModel(preset.fish_length / FishLength(model), &model);
  return model;
}

}  // namespace fishmocap
