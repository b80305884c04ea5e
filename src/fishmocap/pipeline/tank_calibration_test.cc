// The tank run against the ground truth of ray-traced marker images
// (synth/calibration_renderer.h) and of exactly projected clicked points; the
// whole chain at 1920×1080, with the water level detected, is
// Calibration.Nominal (calibration_refinement_test.cc).
#include "fishmocap/pipeline/tank_calibration.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fishmocap/pipeline/calibration_test_data.h"

namespace fishmocap {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using testing::ErrorOf;
using testing::SmallCalibrationDataset;

TEST(TankCalibration, SmallImagesCalibrate) {
  // The bad-input tests below change one thing of this working set-up.
  const SmallCalibrationDataset dataset;
  TankCameraInput input{"front", dataset.data.truth.cameras[0].pinhole, dataset.dir / "markers" / "front.png", {}, {}};
  const TankCalibration tank = CalibrateTank(dataset.data.truth.tank, dataset.data.layout, {input}, {});
  EXPECT_LT((tank.scene.cameras[0].cam_from_world.Inverse().translation -
             dataset.data.truth.cameras[0].cam_from_world.Inverse().translation)
                .norm(),
            2e-3);
}

TEST(TankCalibration, MissingMarkerIsReported) {
  const SmallCalibrationDataset dataset;
  // The front view shows markers 0-3; a layout that expects other ids there
  // (stands for markers that fell off) leaves one known marker.
  MarkerLayout layout = dataset.data.layout;
  for (TankMarker& marker : layout.markers) {
    if (marker.id >= 1 && marker.id <= 3) marker.id += 100;
  }
  TankCameraInput input{"front", dataset.data.truth.cameras[0].pinhole, dataset.dir / "markers" / "front.png", {}, {}};
  const std::string message = ErrorOf([&] { CalibrateTank(dataset.data.truth.tank, layout, {input}, {}); });
  EXPECT_THAT(message, AllOf(HasSubstr("markers/front.png: camera 'front' sees 1 marker(s) of the layout (ids 0)"),
                             HasSubstr("need at least 2"), HasSubstr("ids not in the layout: 1, 2, 3")));
}

TEST(TankCalibration, DegenerateMarkerLayoutIsReported) {
  testing::TempDir dir;
  // Clicked points all on one line along the front window's bottom edge.
  testing::WriteFile(dir / "points.json",
                     R"({"points": [{"world": [0.00, -0.004, 0.0], "pixel": [100, 300]},
                                    {"world": [0.05, -0.004, 0.0], "pixel": [200, 300]},
                                    {"world": [0.10, -0.004, 0.0], "pixel": [300, 300]},
                                    {"world": [0.15, -0.004, 0.0], "pixel": [400, 300]},
                                    {"world": [0.20, -0.004, 0.0], "pixel": [500, 300]}]})");
  const Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1-small"));
  TankCameraInput input{"front", scene.cameras[0].pinhole, {}, dir / "points.json", {}};
  EXPECT_THAT(ErrorOf([&] { CalibrateTank(scene.tank, DefaultMarkerLayout(scene.tank, 0.02), {input}, {}); }),
              AllOf(HasSubstr("points.json: camera 'front': degenerate marker layout"), HasSubstr("collinear")));
}

// Clicked points of `corners` as camera `index` of `scene` sees them, exactly.
std::string ClickedPointsJson(const Scene& scene, int index, const std::vector<Eigen::Vector3d>& corners) {
  const SceneCamera& camera = scene.cameras.at(index);
  std::string json = R"({"points": [)";
  for (size_t i = 0; i < corners.size(); ++i) {
    const Eigen::Vector2d pixel = camera.pinhole.ProjectDirection(camera.cam_from_world * corners[i]);
    json += (i ? ", " : "") + std::string(R"({"world": [)") + std::to_string(corners[i].x()) + ", " +
            std::to_string(corners[i].y()) + ", " + std::to_string(corners[i].z()) + R"(], "pixel": [)" +
            std::to_string(pixel.x()) + ", " + std::to_string(pixel.y()) + "]}";
  }
  return json + "]}";
}

TEST(TankCalibration, CamerasThatSeeNoCommonMarkersAreReportedWhenRequired) {
  testing::TempDir dir;
  const Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1-small"));
  const double t = scene.tank.glass_thickness, w = scene.tank.inner_size.x(), h = scene.tank.inner_size.z();
  // The front camera clicks the front pane's outer corners, the top camera
  // points on the rim: first none of the front ones, then two of them.
  const std::vector<Eigen::Vector3d> front = {{-t, -t, -t}, {w + t, -t, -t}, {w + t, -t, h}, {-t, -t, h}};
  const std::vector<Eigen::Vector3d> rim_apart = {{w + t, 0.05, h}, {-t, 0.05, h}, {w / 2, 0.05, h}, {w / 2, -t, h}};
  const std::vector<Eigen::Vector3d> rim_shared = {{-t, -t, h}, {w + t, -t, h}, {w + t, 0.05, h}, {-t, 0.05, h}};
  const int front_index = scene.CameraIndex("front"), top_index = scene.CameraIndex("top");
  testing::WriteFile(dir / "front.json", ClickedPointsJson(scene, front_index, front));
  testing::WriteFile(dir / "top.json", ClickedPointsJson(scene, top_index, rim_apart));
  testing::WriteFile(dir / "top_shared.json", ClickedPointsJson(scene, top_index, rim_shared));
  const PinholeCamera& front_camera = scene.cameras[front_index].pinhole;
  const PinholeCamera& top_camera = scene.cameras[top_index].pinhole;
  const std::vector<TankCameraInput> disjoint = {{"front", front_camera, {}, dir / "front.json", {}},
                                                 {"top", top_camera, {}, dir / "top.json", {}}};
  const std::vector<TankCameraInput> linked = {{"front", front_camera, {}, dir / "front.json", {}},
                                               {"top", top_camera, {}, dir / "top_shared.json", {}}};
  const MarkerLayout layout = DefaultMarkerLayout(scene.tank, 0.02);
  TankCalibrationOptions options;
  options.require_common_markers = true;
  EXPECT_THAT(ErrorOf([&] { CalibrateTank(scene.tank, layout, disjoint, options); }),
              AllOf(HasSubstr("cameras that see no common markers"), HasSubstr("front.json: camera 'front'"),
                    HasSubstr("top.json: camera 'top'")));
  // Linked cameras calibrate under the requirement, and the disjoint pair
  // without it, each camera on its own points.
  for (const auto& [inputs, require] : {std::pair{linked, true}, std::pair{disjoint, false}}) {
    options.require_common_markers = require;
    const TankCalibration calibration = CalibrateTank(scene.tank, layout, inputs, options);
    for (int c = 0; c < 2; ++c) {
      const Eigen::Vector3d truth = scene.cameras[c == 0 ? front_index : top_index].cam_from_world.Inverse().translation;
      EXPECT_LT((calibration.scene.cameras[c].cam_from_world.Inverse().translation - truth).norm(), 1e-4);
    }
  }
}

}  // namespace
}  // namespace fishmocap
