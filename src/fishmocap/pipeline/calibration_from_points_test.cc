#include "fishmocap/pipeline/calibration_from_points.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <random>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/tank_corner_pixels.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// The top camera of the presets that have one, from its eight corners picked
// with 0.5 px of noise around their true pixels (Fermat's principle,
// synth): camera height and focal length within 1 %, and every floor
// corner reprojected by the estimated scene within 1 px of its true pixel.
TEST(CalibrateFromPickedPoints, RecoversThePresetsTopCameras) {
  for (const char* preset : {"shoal-top", "paper-dataset-1"}) {
    SCOPED_TRACE(preset);
    const Scene truth = PresetScene(FindDatasetPreset(preset));
    const int top = truth.CameraIndex("top");
    const TankPointPicks exact = TankCornerPicks(truth, top, "top.png");
    ASSERT_EQ(exact.points.size(), 8u);
    TankPointPicks picked = exact;
    std::normal_distribution<double> noise(0.0, 0.5);
    for (TankPointPick& pick : picked.points)
      pick.pixel += Eigen::Vector2d(noise(testing::Random()), noise(testing::Random()));
    const PickedCameraCalibration calibration =
        CalibrateFromPickedPoints(truth.tank, picked, "points.json", "top", CameraFromPointsOptions());
    const SceneCamera& camera = calibration.scene.cameras.at(0);
    const SceneCamera& true_camera = truth.cameras[top];
    const double height = camera.cam_from_world.Inverse().translation.z();
    const double true_height = true_camera.cam_from_world.Inverse().translation.z();
    for (const std::string& line : DescribePickedCalibration(calibration)) std::cout << line << "\n";
    std::cout << "true: focal " << true_camera.pinhole.fx() << " px, height " << true_height << " m\n";
    EXPECT_EQ(camera.name, "top");
    EXPECT_NEAR(height, true_height, 0.01 * true_height);
    EXPECT_NEAR(camera.pinhole.fx(), true_camera.pinhole.fx(), 0.01 * true_camera.pinhole.fx());
    const RefractiveCamera estimated = calibration.scene.MakeRefractiveCamera(0);
    for (size_t i = 0; i < 4; ++i) {  // the floor's corners
      Eigen::Vector3d direction;
      ASSERT_TRUE(
          estimated.AirRayDirection(TankCorners(truth.tank)[i].point_in_world, RefractionMethod::kExact, &direction));
      const Eigen::Vector2d pixel =
          camera.pinhole.ProjectDirection(Eigen::Vector3d(camera.cam_from_world.rotation * direction));
      EXPECT_LT((pixel - exact.points[i].pixel).norm(), 1.0) << exact.points[i].name;
    }
    const nlohmann::json report = nlohmann::json::parse(PickedCalibrationReportJson(calibration));
    EXPECT_EQ(report["format"], "fishmocap-points-calibration/1");
    EXPECT_EQ(report["points"].size(), 8u);
    EXPECT_NEAR(report["focal_px"].get<double>(), camera.pinhole.fx(), 1e-9);
  }
}

// An error of the estimate names the picks file.
TEST(CalibrateFromPickedPoints, NamesThePicksFileInErrors) {
  const Scene truth = PresetScene(FindDatasetPreset("shoal-top"));
  TankPointPicks picks = TankCornerPicks(truth, truth.CameraIndex("top"), "top.png");
  picks.points.resize(3);
  try {
    CalibrateFromPickedPoints(truth.tank, picks, "my-points.json", "top", CameraFromPointsOptions());
    FAIL() << "three points were accepted";
  } catch (const Error& error) {
    EXPECT_EQ(std::string(error.what()).rfind("my-points.json: 3 points give 6 equations", 0), 0u) << error.what();
  }
}

}  // namespace
}  // namespace fishmocap
