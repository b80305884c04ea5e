// Synthetic calibration data with ground truth: for every camera of a scene,
// images of a board in air (intrinsics), an image of the tank's corner markers
// (poses), and images of a board held under water (refractive refinement),
// all ray traced by synth/calibration_renderer.h.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "fishmocap/geometry/rigid3.h"
#include "fishmocap/imaging/calibration_targets.h"
#include "fishmocap/imaging/image_io.h"
#include "fishmocap/imaging/marker_layout.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

struct SyntheticCalibrationOptions {
  int intrinsics_views = 12;  // board images in air per camera (>= 3)
  int underwater_views = 6;   // board poses under water, each seen by every camera (>= 0)
  BoardSpec air_board = {BoardType::kCharuco, 9, 6, 0.03, 0.022, "DICT_5X5_100"};
  BoardSpec water_board = {BoardType::kCharuco, 6, 5, 0.012, 0.009, "DICT_5X5_100"};
  double marker_size = 0.02;  // metres; the layout is DefaultMarkerLayout
  double blur_sigma = 0.7;    // pixels
  double noise_sigma = 2.0;   // grey levels
  uint64_t seed = 1;          // board poses and noise
  int num_threads = 1;
  bool quiet = false;         // no progress display on stderr
  void Check() const;
};

struct SyntheticCalibration {
  Scene truth;
  MarkerLayout layout;
  SyntheticCalibrationOptions options;
  std::vector<std::vector<Image8>> intrinsics_images;  // [camera][view]
  std::vector<std::vector<Rigid3d>> cam_from_air_board;  // [camera][view]
  std::vector<Image8> marker_images;                   // [camera]
  std::vector<std::vector<Image8>> underwater_images;  // [camera][board view]
  std::vector<Rigid3d> world_from_water_board;         // [board view]
};

// Renders the data set (reports progress). Throws fishmocap::Error on invalid
// options.
SyntheticCalibration RenderSyntheticCalibration(const Scene& truth, const SyntheticCalibrationOptions& options);

// Writes DIR/scene_true.json, DIR/markers.json (the layout), DIR/boards.txt
// (the two board descriptions), DIR/intrinsics/CAM/view_NN.png,
// DIR/markers/CAM.png and DIR/underwater/CAM/board_NN.png.
void WriteSyntheticCalibration(const SyntheticCalibration& data, const std::filesystem::path& dir);

}  // namespace fishmocap
