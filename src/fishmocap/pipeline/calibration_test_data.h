// Test data of the calibration runs' tests (intrinsics_calibration_test.cc,
// tank_calibration_test.cc, calibration_refinement_test.cc): ray-traced
// calibration images with ground truth (pipeline/synth_calibration.h) written
// as PNG files, and a helper that catches an expected error. Tests only.
#pragma once

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fishmocap/pipeline/synth_calibration.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap::testing {

// The files of `folder`, sorted by name.
inline std::vector<std::filesystem::path> SortedFiles(const std::filesystem::path& folder) {
  std::vector<std::filesystem::path> paths;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) paths.push_back(entry.path());
  std::sort(paths.begin(), paths.end());
  return paths;
}

// Images of a preset's front camera (by default dataset 1's 640×360 variant)
// for the bad-input tests: 3 board views in air (intrinsics/front/) and the
// marker image (markers/front.png), no board under water.
struct SmallCalibrationDataset {
  TempDir dir;
  SyntheticCalibration data;
  explicit SmallCalibrationDataset(double blur_sigma = 0.7, const char* preset = "paper-dataset-1-small") {
    SyntheticCalibrationOptions options;
    options.intrinsics_views = 3;
    options.underwater_views = 0;
    options.blur_sigma = blur_sigma;
    options.num_threads = 2;
    Scene scene = PresetScene(FindDatasetPreset(preset));
    scene.cameras.resize(1);  // front
    data = RenderSyntheticCalibration(scene, options);
    WriteSyntheticCalibration(data, dir.path());
  }
  std::vector<std::filesystem::path> IntrinsicsImages() const { return SortedFiles(dir / "intrinsics" / "front"); }
};

// The message of the fishmocap::Error that `run` throws; a test failure (and
// "") when it throws none.
template <typename Run>
std::string ErrorOf(Run run) {
  try {
    run();
  } catch (const Error& error) {
    return error.what();
  }
  ADD_FAILURE() << "no error";
  return "";
}

}  // namespace fishmocap::testing
