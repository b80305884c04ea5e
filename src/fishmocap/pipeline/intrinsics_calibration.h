// Step 1 of the calibration (docs/calibration.md): one camera's intrinsics
// from images of a board held in air, with each view's verdict and the image
// regions that no board corner covers. The record and its file
// (fishmocap-intrinsics/1) are io/calibration_files.h's.
#pragma once

#include <filesystem>
#include <vector>

#include "fishmocap/imaging/calibration_targets.h"
#include "fishmocap/io/calibration_files.h"

namespace fishmocap {

struct IntrinsicsCalibrationOptions {
  BoardSpec board;
  IntrinsicsOptions solver;
  // A view is rejected with fewer board corners than this (>= 6).
  int min_corners = 12;
  // A view is rejected below this corner sharpness (BoardDetection::sharpness,
  // 1/pixels; a step blurred by a Gaussian of sigma s pixels has about
  // 0.4 / s). >= 0.
  double min_sharpness = 0.15;
  // Fewer accepted views than this is an error (>= 3).
  int min_views = 5;
  // A higher overall reprojection RMS (pixels) is an error: the board
  // description does not match the board (> 0).
  double max_rms_px = 1.0;
  // No progress display on stderr.
  bool quiet = false;
  // Throws fishmocap::Error naming the first invalid field.
  void Check() const;
};

// Calibrates one camera from board images (read as gray). Throws
// fishmocap::Error naming the folder and every rejected image when fewer than
// min_views images are usable, naming an image of another size than the
// first, or when the RMS exceeds max_rms_px.
IntrinsicsCalibration CalibrateIntrinsicsFromImages(const std::vector<std::filesystem::path>& images,
                                                    const IntrinsicsCalibrationOptions& options);

}  // namespace fishmocap
