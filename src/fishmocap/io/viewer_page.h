// `fishmocap view`: one self-contained HTML page that shows a result in 3-D
// and works offline (three.js is embedded in the page).
//
// The page draws, in the tank (world) frame of docs/conventions.md (z up,
// metres, to scale):
//   - the tank's inner box and the water up to the water level;
//   - the camera frusta as pinholes (no distortion, no refraction), each
//     reaching halfway from the camera centre to the tank's centre;
//   - every fish as its skinned mesh animated over time, when a model is
//     given: the page embeds the glTF animation of WriteGltfAnimation
//     (gltf_animation.h) as a base64 .glb, loads it with three.js's
//     GLTFLoader and plays it with an AnimationMixer at time frame / fps,
//     hidden at frames without a pose. Without a model, or for a fish
//     without poses in params.csv, the fish is drawn as its skeleton (joints
//     and bones from joints.csv) and the page says so; a checkbox also
//     shows the skeletons over the meshes. Every fish's root trajectory is a
//     trail in its colour: the past 2 s opaque and the next 2 s faint around
//     the shown frame, or (a checkbox) the whole path; ground truth, when
//     given, is a grey ghost (mesh or skeleton). The view orbits the tank's
//     centre or follows a chosen fish's root;
//   - a timeline with play/pause and a scrub bar, and for the shown frame
//     each fish's status word and rms error (pixels) from params.csv;
//   - beside the 3-D view, the motion plots of motion_plots.h, their cursor
//     at the shown frame; a click on a plot shows the frame under it. The
//     kinematics are ComputeKinematics's at options.fps, with the model's
//     chain (KinematicsChain) and no smoothing, as `export kinematics`
//     computes them by default.
// The browser needs WebGL and ES modules; three.js (and, for meshes,
// GLTFLoader with the utilities it imports) is loaded from the page itself
// through blob: URLs, so nothing is fetched.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "fishmocap/io/result_folder.h"
#include "fishmocap/model/fish_model.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

// One fish as the page shows it.
struct ViewerFish {
  JointTrack joints;         // world positions per frame
  // Per joint of joints.joint_names: index of its parent there, −1 for none
  // (the root, or a parent not in the file). Empty = a chain in file order.
  std::vector<int> parents;
  FishTrack params;          // status, rms and pose per frame; may be empty
  // Every params.csv row of the fish, whatever its status, by increasing
  // frame: the plotted σ and statuses. May be empty.
  std::vector<FishFrameParams> rows;
  // The fish's own model (its own shape: track --estimate-shape's
  // fish_<id>.glb, with the page model's joints and mesh groups), drawn in
  // place of the page's model; nullopt = the page's.
  std::optional<FishModel> own_model;
};

struct ViewerOptions {
  double fps = 57.0;  // playback frame rate, frames per second; > 0
  // The directory holding three.js's build (three.module.js and
  // three.core.js), e.g. <source>/node_modules/three/build. Meshes also need
  // <three_build_dir>/../examples/jsm/ (loaders/GLTFLoader.js,
  // utils/BufferGeometryUtils.js, utils/SkeletonUtils.js), as npm installs it.
  std::filesystem::path three_build_dir;
  std::string title = "fishmocap";  // page title
  // Throws fishmocap::Error for a bad frame rate or when the three.js files
  // are missing from three_build_dir.
  void Check() const;
};

// Writes the page. `ground_truth` may be empty. `model` is the fitted model
// that the fish are drawn with as meshes (the poses of ViewerFish::params
// on it, or on the fish's ViewerFish::own_model); nullptr = skeletons only. When the poses do not fit the model the
// page falls back to skeletons and shows why. Throws fishmocap::Error for
// invalid options, no fish, missing GLTFLoader files when a model is given,
// or a file that cannot be read or written.
void WriteViewerPage(const Scene& scene, const std::vector<ViewerFish>& fish,
                     const std::vector<ViewerFish>& ground_truth, const ViewerOptions& options,
                     const std::filesystem::path& path, const FishModel* model = nullptr);

// Per joint of `names`, the index in `names` of its parent in `model`
// (−1 for the root or a parent not in `names`); a name that is not a joint
// of the model gets −1.
std::vector<int> ParentsFromModel(const FishModel& model, const std::vector<std::string>& names);

// The default three.js build directory: $FISHMOCAP_THREE_DIR when set, else
// share/fishmocap/three/build of the nearest folder above the running
// executable that holds three.module.js there: the install prefix
// (`cmake --install` puts three.js beside bin/fishmocap) or the build folder
// (a link to the source tree's node_modules/three). Empty when none is found.
std::filesystem::path DefaultThreeBuildDir();

}  // namespace fishmocap
