// The refinement run, and the whole calibration chain (intrinsics, tank,
// refinement), against the ground truth of ray-traced calibration images
// (synth/calibration_renderer.h): front, top and side-window cameras at
// 1920×1080 with blur and sensor noise.
#include "fishmocap/pipeline/calibration_refinement.h"

#include <cmath>
#include <cstdio>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fishmocap/pipeline/calibration_test_data.h"
#include "fishmocap/pipeline/intrinsics_calibration.h"
#include "fishmocap/pipeline/tank_calibration.h"
#include "fishmocap/util/angles.h"

namespace fishmocap {
namespace {

using ::testing::HasSubstr;

// Dataset 1's front and top cameras plus the side-window preset's camera.
Scene ThreeCameraScene() {
  Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1"));
  const Scene side = PresetScene(FindDatasetPreset("side-window"));
  scene.cameras.push_back(side.cameras.at(side.CameraIndex("side")));
  return scene;
}

// Rendered once for the test, written as PNG files.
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
    return testing::SortedFiles(dir / "intrinsics" / camera);
  }
};

TEST(Calibration, Nominal) {
  const Dataset dataset;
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
  TankCalibrationOptions tank_options;
  tank_options.detect_water_level = true;
  const TankCalibration tank = CalibrateTank(given, dataset.data.layout, inputs, tank_options);
  ASSERT_TRUE(tank.detected_water_level.has_value());
  std::printf("water level detected in the front view: error %.3f mm\n",
              (*tank.detected_water_level - truth.tank.water_level) * 1000);
  EXPECT_LT(std::abs(*tank.detected_water_level - truth.tank.water_level), 0.5e-3);
  for (size_t i = 0; i < truth.cameras.size(); ++i) {
    const Rigid3d& expected = truth.cameras[i].cam_from_world;
    const Rigid3d& found = tank.scene.cameras[i].cam_from_world;
    std::printf("%s markers: centre error %.3f mm, rotation error %.4f deg, RMS %.3f px\n",
                truth.cameras[i].name.c_str(),
                (found.Inverse().translation - expected.Inverse().translation).norm() * 1000,
                Degrees(found.rotation.angularDistance(expected.rotation)), tank.refinement.marker_rms_px[i]);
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
    const double rotation_error = Degrees(found.rotation.angularDistance(expected.rotation));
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

TEST(CalibrationRefinement, BoardPosesSeenByOneCameraAreUsedAndReported) {
  // Both cameras see boards under water, but in no common pose (their files
  // have different names): every view is used, each by its own camera, and
  // the tank values, which such views leave open, are kept and said so.
  testing::TempDir dir;
  SyntheticCalibrationOptions options;
  options.intrinsics_views = 3;
  options.underwater_views = 3;
  options.water_board = ParseBoardSpec("charuco:5x4:0.02:0.015:DICT_4X4_50");
  options.num_threads = 2;
  const SyntheticCalibration data = RenderSyntheticCalibration(PresetScene(FindDatasetPreset("paper-dataset-1-small")), options);
  std::vector<std::pair<std::string, std::filesystem::path>> dirs;
  for (size_t c = 0; c < data.truth.cameras.size(); ++c) {
    const std::string& name = data.truth.cameras[c].name;
    std::filesystem::create_directories(dir / name);
    for (size_t view = 0; view < data.underwater_images[c].size(); ++view) {
      WriteImage(dir / name / (name + "_" + std::to_string(view) + ".png"), data.underwater_images[c][view]);
    }
    dirs.emplace_back(name, dir / name);
  }
  RefineCalibrationOptions refine;
  refine.board = options.water_board;
  refine.refinement.refine_water_level = refine.refinement.refine_glass_thickness = true;
  const RefineCalibration result = RefineCalibrationFromImages(data.truth, /*markers=*/{}, dirs, refine);
  EXPECT_EQ(result.board_views_of_kind[0], 0);
  EXPECT_EQ(result.board_views_of_kind[1], result.num_board_views);
  EXPECT_GE(result.num_board_views, 2);
  EXPECT_GT(result.board_corners_of_kind[1], 0);
  EXPECT_LT(result.board_rms_px_of_kind[1], 0.5);
  EXPECT_EQ(result.refined.tank.water_level, data.truth.tank.water_level);
  EXPECT_EQ(result.refined.tank.glass_thickness, data.truth.tank.glass_thickness);
  std::string notes;
  for (const std::string& note : result.refinement.notes) notes += note + "\n";
  EXPECT_THAT(notes, HasSubstr("glass thickness kept: no board pose is seen by two cameras"));
  // Without marker corners nothing but its own boards places a camera: it is kept.
  EXPECT_THAT(notes, HasSubstr("kept: it has no marker corner and shares no board pose"));
  for (size_t c = 0; c < data.truth.cameras.size(); ++c) {
    const Eigen::Vector3d moved = result.refined.cameras[c].cam_from_world.Inverse().translation -
                                  data.truth.cameras[c].cam_from_world.Inverse().translation;
    EXPECT_LT(moved.norm(), 1e-12) << data.truth.cameras[c].name;  // the pose's parameter round trip
  }
}

}  // namespace
}  // namespace fishmocap
