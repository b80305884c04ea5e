#include "fishmocap/io/export_runs.h"

#include <algorithm>
#include <map>
#include <optional>

#include "fishmocap/io/bvh_writer.h"
#include "fishmocap/io/gltf_animation.h"
#include "fishmocap/io/result_folder.h"
#include "fishmocap/io/viewer_page.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/model/model_info.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {
namespace {

FishModel RequiredModel(const std::filesystem::path& result_dir, const std::string& model, const AxisConvention& axes) {
  std::optional<FishModel> loaded = OptionalModel(result_dir, model, axes);
  if (!loaded) {
    FISHMOCAP_THROW(result_dir.string() << ": no model.glb here or in the parent folder (track writes one into its "
                                           "output folder); give the fitted model with --model");
  }
  return *loaded;
}

// The own models (fish_<id>.glb) of the fish of `tracks` that have one in
// result_dir, unless a model is given (`model`, which then carries every fish).
std::map<int, FishModel> OwnModels(const std::filesystem::path& result_dir, const std::string& model,
                                   const std::vector<FishTrack>& tracks) {
  std::map<int, FishModel> own;
  if (!model.empty()) return own;
  for (const FishTrack& track : tracks) {
    if (const std::optional<std::filesystem::path> found = FindFishModel(result_dir, track.fish)) {
      LogInfo("fish {}: its own model {}", track.fish, found->string());
      own.emplace(track.fish, LoadModel(found->string()));
    }
  }
  return own;
}

std::vector<FishTrack> ReadTracks(const std::filesystem::path& result_dir) {
  std::vector<FishTrack> tracks = GroupFishTracks(ReadParamsCsv(result_dir / "params.csv"));
  FISHMOCAP_REQUIRE(!tracks.empty()) << (result_dir / "params.csv").string() << ": no frame with a pose";
  return tracks;
}

}  // namespace

std::optional<FishModel> OptionalModel(const std::filesystem::path& result_dir, const std::string& model,
                                       const AxisConvention& axes) {
  GltfReadOptions read;
  read.axes = axes;
  if (!model.empty()) return LoadModel(model, read);
  if (const std::optional<std::filesystem::path> found = FindResultModel(result_dir)) {
    LogInfo("model: {}", found->string());
    return LoadModel(found->string());
  }
  return std::nullopt;
}

std::vector<ViewerFish> ReadViewerFish(const std::filesystem::path& dir, const std::optional<FishModel>& model,
                                       bool own_models) {
  std::vector<FishFrameParams> rows;
  if (std::filesystem::exists(dir / "params.csv")) rows = ReadParamsCsv(dir / "params.csv");
  std::stable_sort(rows.begin(), rows.end(),
                   [](const FishFrameParams& a, const FishFrameParams& b) { return a.frame < b.frame; });
  const std::vector<FishTrack> params = GroupFishTracks(rows);
  std::vector<ViewerFish> fish;
  for (JointTrack& joints : GroupJointTracks(ReadJointsCsv(dir / "joints.csv"))) {
    ViewerFish one;
    if (model) one.parents = ParentsFromModel(*model, joints.joint_names);
    for (const FishTrack& track : params) {
      if (track.fish == joints.fish) one.params = track;
    }
    for (const FishFrameParams& row : rows) {
      if (row.fish == joints.fish) one.rows.push_back(row);
    }
    if (own_models) {
      if (const std::optional<std::filesystem::path> found = FindFishModel(dir, joints.fish)) {
        LogInfo("fish {}: its own model {}", joints.fish, found->string());
        one.own_model = LoadModel(found->string());
      }
    }
    one.joints = std::move(joints);
    fish.push_back(std::move(one));
  }
  return fish;
}

void RunExportGltf(const ExportGltfRun& run) {
  const FishModel fitted = RequiredModel(run.result_dir, run.model, run.model_axes);
  const std::vector<FishTrack> tracks = ReadTracks(run.result_dir);
  GltfAnimationOptions options;
  options.fps = run.fps;
  if (run.retarget.empty()) {
    WriteGltfAnimation(fitted, tracks, options, run.output, OwnModels(run.result_dir, run.model, tracks));
  } else {
    const FishModel target = LoadModel(run.retarget);
    CheckRetargetCompatible(fitted, target);
    WriteGltfAnimation(target, tracks, options, run.output);
  }
  LogInfo("wrote {} fish, {} frames of the first, to {}", tracks.size(), tracks[0].frames.size(), run.output.string());
}

void RunExportBvh(const ExportBvhRun& run) {
  const FishModel model = RequiredModel(run.result_dir, run.model, run.model_axes);
  const std::vector<FishTrack> tracks = ReadTracks(run.result_dir);
  const FishTrack* chosen = run.fish < 0 ? &tracks[0] : nullptr;
  for (const FishTrack& track : tracks) {
    if (track.fish == run.fish) chosen = &track;
  }
  FISHMOCAP_REQUIRE(chosen) << (run.result_dir / "params.csv").string() << ": no fish " << run.fish;
  BvhOptions options;
  options.fps = run.fps;
  const std::map<int, FishModel> own = OwnModels(run.result_dir, run.model, {*chosen});
  WriteBvh(own.empty() ? model : own.begin()->second, *chosen, options, run.output);
  LogInfo("wrote fish {} ({} frames) to {}", chosen->fish, chosen->frames.size(), run.output.string());
}

void RunExportKinematics(const ExportKinematicsRun& run) {
  const std::optional<FishModel> model = OptionalModel(run.result_dir, run.model, run.model_axes);
  const std::vector<std::string> chain = KinematicsChain(model ? &*model : nullptr);
  std::vector<KinematicsRow> rows;
  for (const JointTrack& track : GroupJointTracks(ReadJointsCsv(run.result_dir / "joints.csv"))) {
    const std::vector<KinematicsRow> fish = ComputeKinematics(track, chain, run.kinematics);
    rows.insert(rows.end(), fish.begin(), fish.end());
  }
  std::stable_sort(rows.begin(), rows.end(), [](const KinematicsRow& a, const KinematicsRow& b) {
    return a.frame != b.frame ? a.frame < b.frame : a.fish < b.fish;
  });
  WriteKinematicsCsv(run.output, rows);
  LogInfo("wrote {} rows to {}", rows.size(), run.output.string());
}

void RunView(const ViewRun& run) {
  std::filesystem::path scene_path = run.scene;
  if (scene_path.empty()) {
    const std::optional<std::filesystem::path> found = FindResultScene(run.result_dir);
    FISHMOCAP_REQUIRE(found) << run.result_dir.string() << ": no scene.json here or in the parent folder; give --scene";
    scene_path = *found;
  }
  const Scene scene = ReadScene(scene_path);
  const std::optional<FishModel> model = OptionalModel(run.result_dir, run.model, run.model_axes);
  // Each fish's own model, unless --model gives one for all.
  const bool own_models = run.model.empty();
  const std::vector<ViewerFish> fish = ReadViewerFish(run.result_dir, model, own_models);
  const std::vector<ViewerFish> ground_truth =
      run.gt_dir.empty() ? std::vector<ViewerFish>{} : ReadViewerFish(run.gt_dir, model, own_models);
  ViewerOptions options;
  options.fps = run.fps;
  options.three_build_dir = run.three_build_dir.empty() ? DefaultThreeBuildDir() : run.three_build_dir;
  options.title = "fishmocap: " + run.result_dir.lexically_normal().string();
  WriteViewerPage(scene, fish, ground_truth, options, run.output, model ? &*model : nullptr);
  LogInfo("wrote {} fish{} to {}", fish.size(), ground_truth.empty() ? "" : " with ground truth", run.output.string());
}

}  // namespace fishmocap
