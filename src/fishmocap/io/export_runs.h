// The export and view runs behind `fishmocap export …` and `fishmocap view`:
// each reads a result folder (params.csv, joints.csv; result_folder.h) and
// writes one file. The CLI only fills these structs.
//
// Model: `model` is a glTF file or a built-in species name; empty = the
// folder's model.glb or ../model.glb (FindResultModel), and for `export
// gltf`, `export bvh` and `view` each fish's own fish_<id>.glb in the folder
// where there is one (FindFishModel; track --estimate-shape writes them). Scene: likewise
// scene.json or ../scene.json (FindResultScene). Every run throws
// fishmocap::Error for a missing input or option, with a message that says
// what to give.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "fishmocap/io/kinematics.h"
#include "fishmocap/io/viewer_page.h"
#include "fishmocap/model/fish_model.h"

namespace fishmocap {

// The model named by `model` (a glTF file in `axes`, or a built-in species),
// else result_dir's (FindResultModel: track writes the model it fitted there,
// in glTF's axes); nullopt when neither. Throws fishmocap::Error for a model
// that cannot be loaded.
std::optional<FishModel> OptionalModel(const std::filesystem::path& result_dir, const std::string& model,
                                       const AxisConvention& axes = {});

// The fish of a folder as the viewer and the report show them: per fish of
// dir/joints.csv, its joints, bones (from `model`, when given), posed track,
// every params.csv row (when dir/params.csv exists) and, with
// `own_models`, its own model where dir has one (FindFishModel). Throws
// fishmocap::Error naming a missing or malformed file.
std::vector<ViewerFish> ReadViewerFish(const std::filesystem::path& dir, const std::optional<FishModel>& model,
                                       bool own_models = false);

// `export gltf`: gltf_animation.h.
struct ExportGltfRun {
  std::filesystem::path result_dir;
  std::filesystem::path output;  // .glb or .gltf
  std::string model;             // the fitted model; empty = the folder's
  std::string retarget;          // another model with the same joint names to carry the motion; empty = none
  double fps = 57.0;             // frames per second of the video
  AxisConvention model_axes = {};  // of a given model file (--model-forward, --model-up)
};
void RunExportGltf(const ExportGltfRun& run);

// `export bvh`: bvh_writer.h, one fish.
struct ExportBvhRun {
  std::filesystem::path result_dir;
  std::filesystem::path output;  // .bvh
  std::string model;             // empty = the folder's
  int fish = -1;                 // fish id; −1 = the lowest id in params.csv
  double fps = 57.0;
  AxisConvention model_axes = {};  // of a given model file (--model-forward, --model-up)
};
void RunExportBvh(const ExportBvhRun& run);

// `export kinematics`: kinematics.h, every fish, from joints.csv. The chain
// is the model's (root to tail end) when a model is given or found, else
// the joints in their joints.csv order.
struct ExportKinematicsRun {
  std::filesystem::path result_dir;
  std::filesystem::path output;  // .csv
  std::string model;             // empty = the folder's, when there is one
  KinematicsOptions kinematics;
  AxisConvention model_axes = {};  // of a given model file (--model-forward, --model-up)
};
void RunExportKinematics(const ExportKinematicsRun& run);

// `view`: viewer_page.h. With a model (given or found) the fish are drawn
// as its animated skinned mesh and the skeleton's bones come from it; else
// skeletons only, with bones as a chain in joints.csv order.
struct ViewRun {
  std::filesystem::path result_dir;
  std::filesystem::path output;           // .html
  std::filesystem::path scene;            // empty = the folder's
  std::string model;                      // empty = the folder's, when there is one
  std::filesystem::path gt_dir;           // a folder with params.csv and joints.csv drawn as ghosts; empty = none
  std::filesystem::path three_build_dir;  // empty = DefaultThreeBuildDir()
  double fps = 57.0;
  AxisConvention model_axes = {};  // of a given model file (--model-forward, --model-up)
};
void RunView(const ViewRun& run);

}  // namespace fishmocap
