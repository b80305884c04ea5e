// Calibration against the ground truth of ray-traced calibration images
// (synth/calibration_renderer.h): front, top and side-window cameras at
// 1920×1080 with blur and sensor noise.
#include "fishmocap/pipeline/calibration.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fishmocap/pipeline/synth_calibration.h"
#include "fishmocap/synth/calibration_renderer.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/tank_tracer.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

constexpr double kRadToDeg = 180.0 / M_PI;

// Dataset 1's front and top cameras plus the side-window preset's camera.
Scene ThreeCameraScene() {
  Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1"));
  const Scene side = PresetScene(FindDatasetPreset("side-window"));
  scene.cameras.push_back(side.cameras.at(side.CameraIndex("side")));
  return scene;
}

// Rendered once for all tests of this file, written as PNG files.
struct Dataset {
  testing::TempDir dir;
  SyntheticCalibration data;
  Dataset() {
    SyntheticCalibrationOptions options;
    options.intrinsics_views = 6;
    options.underwater_views = 3;
    options.num_threads = 2;
    data = RenderSyntheticCalibration(ThreeCameraScene(), options);
    WriteSyntheticCalibration(data, dir.path());
  }
  std::vector<std::filesystem::path> IntrinsicsImages(const std::string& camera) const {
    std::vector<std::filesystem::path> paths;
    for (const auto& entry : std::filesystem::directory_iterator(dir / "intrinsics" / camera)) paths.push_back(entry.path());
    std::sort(paths.begin(), paths.end());
    return paths;
  }
};

const Dataset& SharedDataset() {
  static const Dataset* dataset = new Dataset();
  return *dataset;
}

// Throws unless `run` throws a fishmocap::Error; returns its message.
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

TEST(Calibration, Nominal) {
  const Dataset& dataset = SharedDataset();
  const Scene& truth = dataset.data.truth;
  IntrinsicsCalibrationOptions intrinsics_options;
  intrinsics_options.board = dataset.data.options.air_board;
  std::vector<TankCameraInput> inputs;
  for (const SceneCamera& camera : truth.cameras) {
    const IntrinsicsCalibration intrinsics =
        CalibrateIntrinsicsFromImages(dataset.IntrinsicsImages(camera.name), intrinsics_options);
    const PinholeCamera& found = intrinsics.estimate.camera;
    std::printf("%s intrinsics: RMS %.3f px, fx error %.4f %%, fy error %.4f %%, cx %+.2f px, cy %+.2f px\n",
                camera.name.c_str(), intrinsics.estimate.rms_px, 100 * (found.fx() / camera.pinhole.fx() - 1),
                100 * (found.fy() / camera.pinhole.fy() - 1), found.cx() - camera.pinhole.cx(),
                found.cy() - camera.pinhole.cy());
    EXPECT_LT(intrinsics.estimate.rms_px, 0.3) << camera.name;
    EXPECT_LT(std::abs(found.fx() / camera.pinhole.fx() - 1), 1e-3) << camera.name;
    EXPECT_LT(std::abs(found.fy() / camera.pinhole.fy() - 1), 1e-3) << camera.name;
    TankCameraInput input;
    input.name = camera.name;
    input.intrinsics = found;
    input.marker_image = dataset.dir / "markers" / (camera.name + ".png");
    inputs.push_back(input);
  }
  Tank given = truth.tank;
  given.water_level += 0.003;  // a user's first guess, 3 mm off
  const TankCalibration tank = CalibrateTank(given, dataset.data.layout, inputs, TankCalibrationOptions{});
  for (size_t i = 0; i < truth.cameras.size(); ++i) {
    const Rigid3d& expected = truth.cameras[i].cam_from_world;
    const Rigid3d& found = tank.scene.cameras[i].cam_from_world;
    std::printf("%s markers: centre error %.3f mm, rotation error %.4f deg, RMS %.3f px\n", truth.cameras[i].name.c_str(),
                (found.Inverse().translation - expected.Inverse().translation).norm() * 1000,
                found.rotation.angularDistance(expected.rotation) * kRadToDeg, tank.refinement.marker_rms_px[i]);
    EXPECT_EQ(tank.scene.cameras[i].view_through, truth.cameras[i].view_through);
  }

  RefineCalibrationOptions refine_options;
  refine_options.board = dataset.data.options.water_board;
  refine_options.refinement.refine_water_level = true;
  refine_options.refinement.refine_glass_thickness = true;
  std::vector<std::pair<std::string, std::filesystem::path>> dirs;
  for (const SceneCamera& camera : truth.cameras) dirs.emplace_back(camera.name, dataset.dir / "underwater" / camera.name);
  const RefineCalibration refined = RefineCalibrationFromImages(tank.scene, tank.observations, dirs, refine_options);
  for (const std::string& line : refined.changes) std::printf("  %s\n", line.c_str());
  for (size_t i = 0; i < truth.cameras.size(); ++i) {
    const Rigid3d& expected = truth.cameras[i].cam_from_world;
    const Rigid3d& found = refined.refined.cameras[i].cam_from_world;
    const double centre_error = (found.Inverse().translation - expected.Inverse().translation).norm();
    const double rotation_error = found.rotation.angularDistance(expected.rotation) * kRadToDeg;
    std::printf("%s refined: centre error %.3f mm, rotation error %.4f deg\n", truth.cameras[i].name.c_str(),
                centre_error * 1000, rotation_error);
    EXPECT_LT(centre_error, 0.5e-3) << truth.cameras[i].name;
    EXPECT_LT(rotation_error, 0.05) << truth.cameras[i].name;
  }
  const double level_error = refined.refined.tank.water_level - truth.tank.water_level;
  std::printf("water level error %.3f mm, glass thickness error %.3f mm\n", level_error * 1000,
              (refined.refined.tank.glass_thickness - truth.tank.glass_thickness) * 1000);
  EXPECT_LT(std::abs(level_error), 0.5e-3);
}

}  // namespace
}  // namespace fishmocap
