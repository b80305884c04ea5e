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
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using ::testing::AllOf;
using ::testing::AnyOf;
using ::testing::HasSubstr;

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

// Images of dataset 1's front camera (by default the 640×360 variant) for the
// bad-input tests: 3 board views in air and the marker image.
struct SmallDataset {
  testing::TempDir dir;
  SyntheticCalibration data;
  explicit SmallDataset(double blur_sigma = 0.7, const char* preset = "paper-dataset-1-small") {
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
  std::vector<std::filesystem::path> IntrinsicsImages() const {
    std::vector<std::filesystem::path> paths;
    for (const auto& entry : std::filesystem::directory_iterator(dir / "intrinsics" / "front")) paths.push_back(entry.path());
    std::sort(paths.begin(), paths.end());
    return paths;
  }
};

IntrinsicsCalibrationOptions ThreeViewOptions(const BoardSpec& board) {
  IntrinsicsCalibrationOptions options;
  options.board = board;
  options.min_views = 3;
  options.min_corners = 8;
  return options;
}

TEST(Calibration, SmallImagesCalibrate) {
  // The bad-input tests below change one thing of this working set-up.
  const SmallDataset dataset;
  const IntrinsicsCalibration intrinsics =
      CalibrateIntrinsicsFromImages(dataset.IntrinsicsImages(), ThreeViewOptions(dataset.data.options.air_board));
  EXPECT_LT(std::abs(intrinsics.estimate.camera.fx() / dataset.data.truth.cameras[0].pinhole.fx() - 1), 0.01);
  TankCameraInput input{"front", dataset.data.truth.cameras[0].pinhole, dataset.dir / "markers" / "front.png", {}, {}};
  const TankCalibration tank = CalibrateTank(dataset.data.truth.tank, dataset.data.layout, {input}, {});
  EXPECT_LT((tank.scene.cameras[0].cam_from_world.Inverse().translation -
             dataset.data.truth.cameras[0].cam_from_world.Inverse().translation)
                .norm(),
            2e-3);
}

TEST(Calibration, BlurredBoardImagesAreRejected) {
  // Full resolution: the markers stay readable under a blur that softens the corners.
  const SmallDataset dataset(/*blur_sigma=*/3.0, "paper-dataset-1");
  const std::string message = ErrorOf([&] {
    CalibrateIntrinsicsFromImages(dataset.IntrinsicsImages(), ThreeViewOptions(dataset.data.options.air_board));
  });
  EXPECT_THAT(message, AllOf(HasSubstr("too few views"), HasSubstr("view_00.png: blurred (sharpness")));
  EXPECT_EQ(message.find('\n'), std::string::npos);
}

TEST(Calibration, WrongBoardDescriptionIsReported) {
  const SmallDataset dataset;
  BoardSpec wrong_dictionary = dataset.data.options.air_board;
  wrong_dictionary.dictionary = "DICT_6X6_250";
  EXPECT_THAT(ErrorOf([&] { CalibrateIntrinsicsFromImages(dataset.IntrinsicsImages(), ThreeViewOptions(wrong_dictionary)); }),
              HasSubstr("view_01.png: board not found (charuco:9x6:0.03:0.022:DICT_6X6_250)"));
  BoardSpec wrong_squares = dataset.data.options.air_board;
  wrong_squares.squares_x = 7;
  wrong_squares.squares_y = 5;
  EXPECT_THAT(ErrorOf([&] { CalibrateIntrinsicsFromImages(dataset.IntrinsicsImages(), ThreeViewOptions(wrong_squares)); }),
              AnyOf(HasSubstr("match the printed board"), HasSubstr("too few views")));
}

TEST(Calibration, TooFewViewsAreReported) {
  const SmallDataset dataset;
  IntrinsicsCalibrationOptions options = ThreeViewOptions(dataset.data.options.air_board);
  options.min_views = 5;
  EXPECT_THAT(ErrorOf([&] { CalibrateIntrinsicsFromImages(dataset.IntrinsicsImages(), options); }),
              HasSubstr("too few views: 3 of 3 board images are usable, need 5"));
}

TEST(Calibration, MissingMarkerIsReported) {
  const SmallDataset dataset;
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

TEST(Calibration, DegenerateMarkerLayoutIsReported) {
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

TEST(Calibration, CamerasThatSeeNoCommonMarkersAreReportedWhenRequired) {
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

TEST(Calibration, BoardPosesSeenByOneCameraAreUsedAndReported) {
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

// Row of the strongest vertical intensity step in a column, near `row`.
int StrongestStepRow(const Image8& image, int column, int row, int radius) {
  int best_row = row;
  int best = -1;
  for (int v = row - radius; v <= row + radius; ++v) {
    const int step = std::abs(image.At(column, v + 1) - image.At(column, v - 1));
    if (step > best) {
      best = step;
      best_row = v;
    }
  }
  return best_row;
}

TEST(Calibration, CheckDrawingMatchesTheRayTracedWaterLine) {
  const SmallDataset dataset;
  const Image8& photo = dataset.data.marker_images[0];
  const Image8 drawn = DrawSceneCheck(dataset.data.truth, 0, photo);
  ASSERT_EQ(drawn.channels, 3);
  // The topmost cyan line (0, 230, 255) in the middle column, the water line
  // on the front window, lies on the ray-traced edge between the water and
  // the air above it.
  const int column = photo.width / 2;
  std::vector<int> cyan_rows;
  for (int v = 0; v < drawn.height; ++v) {
    const bool cyan = drawn.At(column, v, 0) < 80 && drawn.At(column, v, 1) > 150 && drawn.At(column, v, 2) > 180;
    if (cyan && (cyan_rows.empty() || cyan_rows.back() == v - 1)) cyan_rows.push_back(v);
    if (!cyan && !cyan_rows.empty()) break;
  }
  ASSERT_FALSE(cyan_rows.empty());
  const double line_row = 0.5 * (cyan_rows.front() + cyan_rows.back());
  const int edge_row = StrongestStepRow(photo, column, static_cast<int>(line_row), 10);
  EXPECT_NEAR(line_row, edge_row, 1.5);
}

TEST(Calibration, MarkerSheetHoldsDetectableMarkers) {
  const Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1"));
  const MarkerLayout layout = DefaultMarkerLayout(scene.tank, 0.02);
  const Image8 sheet = DrawMarkerSheet(layout, 150);
  std::vector<int> ids;
  for (const MarkerDetection& marker : DetectMarkers(sheet, layout.dictionary)) ids.push_back(marker.id);
  EXPECT_EQ(ids.size(), layout.markers.size());
}

}  // namespace
}  // namespace fishmocap
