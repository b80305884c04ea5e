// `fishmocap view`: one self-contained HTML page that shows a result in 3-D
// and works offline (three.js is embedded in the page).
//
// The page draws, in the tank (world) frame of docs/conventions.md (z up,
// metres, to scale):
//   - the tank's inner box and the water up to the water level;
//   - the camera frusta as pinholes (no distortion, no refraction), each
//     reaching halfway from the camera centre to the tank's centre;
//   - every fish as its skeleton (joints and bones from joints.csv) and its
//     root trajectory as a line; ground truth, when given, as a grey ghost;
//   - a timeline with play/pause and a scrub bar, and for the shown frame
//     each fish's status word and rms error (pixels) from params.csv.
// The browser needs WebGL and ES modules; three.js is loaded from the page
// itself through blob: URLs, so nothing is fetched.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "fishmocap/io/result_folder.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

// One fish as the page shows it.
struct ViewerFish {
  JointTrack joints;         // world positions per frame
  // Per joint of joints.joint_names: index of its parent there, −1 for none
  // (the root, or a parent not in the file). Empty = a chain in file order.
  std::vector<int> parents;
  FishTrack params;          // status and rms per frame; may be empty
};

struct ViewerOptions {
  double fps = 57.0;  // playback frame rate, frames per second; > 0
  // The directory holding three.js's build (three.module.js and
  // three.core.js), e.g. <source>/node_modules/three/build.
  std::filesystem::path three_build_dir;
  std::string title = "fishmocap";  // page title
  // Throws fishmocap::Error for a bad frame rate or when the three.js files
  // are missing from three_build_dir.
  void Check() const;
};

// Writes the page. `ground_truth` may be empty. Throws fishmocap::Error for
// invalid options, no fish, or a file that cannot be read or written.
void WriteViewerPage(const Scene& scene, const std::vector<ViewerFish>& fish,
                     const std::vector<ViewerFish>& ground_truth, const ViewerOptions& options,
                     const std::filesystem::path& path);

// Per joint of `names`, the index in `names` of its parent in `model`
// (−1 for the root or a parent not in `names`); a name that is not a joint
// of the model gets −1.
std::vector<int> ParentsFromModel(const FishModel& model, const std::vector<std::string>& names);

// The default three.js build directory: $FISHMOCAP_THREE_DIR when set, else
// <source tree>/node_modules/three/build of this build's source tree.
std::filesystem::path DefaultThreeBuildDir();

}  // namespace fishmocap
