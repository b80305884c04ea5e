// Writes the generated part of the seed corpora: files the project itself
// writes, one folder per fuzzer under the output folder. The hand-made seeds
// live in fuzz/seeds/<target>/; scripts/fuzz.sh runs this program and merges
// both. Usage: fuzz_make_seeds OUTDIR [MODEL.gltf]
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "fishmocap/imaging/marker_layout.h"
#include "fishmocap/io/calibration_files.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/model/gltf_io.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/scene/tank_points.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream stream(path, std::ios::binary);
  if (!(stream << text)) FISHMOCAP_THROW(path.string() << ": cannot write");
}

void WriteSeeds(const std::filesystem::path& out, const std::filesystem::path& model) {
  // Scenes of every dataset preset, and their tanks' marker layouts and
  // picked corners (each corner projected into the preset's first camera).
  for (const DatasetPreset& preset : DatasetPresets()) {
    const Scene scene = PresetScene(preset);
    WriteText(out / "scene_json" / (preset.name + ".json"), SceneToJson(scene));
    WriteText(out / "marker_layout" / (preset.name + ".json"),
              MarkerLayoutToJson(DefaultMarkerLayout(scene.tank, 0.02)));
    if (scene.cameras.empty()) continue;
    const RefractiveCamera camera = scene.MakeRefractiveCamera(0);
    const PinholeCamera& pinhole = scene.cameras[0].pinhole;
    TankPointPicks picks;
    picks.image = preset.name + ".png";
    picks.width = pinhole.width();
    picks.height = pinhole.height();
    // Where a corner does not project (in air, off the image), a made-up pixel.
    int index = 0;
    for (const TankCorner& corner : TankCorners(scene.tank)) {
      Eigen::Vector2d pixel(50.0 + 40.0 * index, 0.25 * pinhole.height() + 7.5 * index);
      camera.Project(corner.point_in_world, RefractionMethod::kExact, &pixel);
      if (!pixel.allFinite()) pixel = Eigen::Vector2d(10.0 * index, 20.0 * index);
      picks.points.push_back({corner.name, pixel});
      ++index;
    }
    WriteText(out / "tank_points" / (preset.name + ".json"), TankPointPicksToJson(picks));
  }
  // A small model as the project writes it, .glb and .gltf (the built-in
  // species' files, 77 to 107 KB, fuzz at a hundredth of the speed).
  if (!model.empty()) {
    const FishModel fish = ReadGltf(model);
    std::filesystem::create_directories(out / "glb");
    std::filesystem::create_directories(out / "gltf");
    WriteGltf(fish, out / "glb" / "written.glb");
    WriteGltf(fish, out / "gltf" / "written.gltf");
  }
  // params.csv and joints.csv: two fish, a few frames, statuses and σ.
  std::vector<FishFrameParams> rows;
  std::vector<JointPosition> joints;
  for (int frame = 0; frame < 4; ++frame) {
    for (int fish = 0; fish < 2; ++fish) {
      FishFrameParams row;
      row.frame = frame;
      row.fish = fish;
      row.pose.root_position = Eigen::Vector3d(0.1 + 0.01 * fish, 0.05, 0.02 * frame);
      row.pose.bend = {0.1, -0.2, 0.05};
      row.status = frame == 2 ? TrackStatus::kDepthUncertain : TrackStatus::kOk;
      row.rms_px = 0.4;
      row.iterations = 12;
      if (frame != 3) row.sigma.position = Eigen::Vector3d::Constant(1e-4);
      rows.push_back(row);
      joints.push_back({frame, fish, "head", row.pose.root_position});
      joints.push_back({frame, fish, "caudal_3", row.pose.root_position + Eigen::Vector3d(-0.03, 0, 0)});
    }
  }
  std::filesystem::create_directories(out / "params_csv");
  std::filesystem::create_directories(out / "joints_csv");
  WriteParamsCsv(out / "params_csv" / "params.csv", rows);
  WriteJointsCsv(out / "joints_csv" / "joints.csv", joints);
}

}  // namespace
}  // namespace fishmocap

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) {
    std::fprintf(stderr, "usage: %s OUTDIR [MODEL.gltf]\n", argv[0]);
    return 2;
  }
  try {
    fishmocap::WriteSeeds(argv[1], argc == 3 ? argv[2] : "");
  } catch (const fishmocap::Error& error) {
    std::fprintf(stderr, "%s\n", error.what());
    return 1;
  }
  return 0;
}
