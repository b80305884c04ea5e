// The calibration files against hand-written files and against the JSON the
// writers produce, read back field by field (docs/file-formats.md,
// "Calibration files").
#include "fishmocap/io/calibration_files.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using ::testing::HasSubstr;
using Json = nlohmann::json;

// The message of the fishmocap::Error that reading `text` with `read` throws.
template <typename Read>
std::string ErrorReading(const std::string& text, Read read) {
  testing::TempDir dir;
  testing::WriteFile(dir / "file.json", text);
  try {
    read(dir / "file.json");
  } catch (const Error& error) {
    return error.what();
  }
  return "no error";
}

TEST(CalibrationFiles, Nominal) {
  // An intrinsics file written, read back as JSON and as a camera.
  testing::TempDir dir;
  IntrinsicsCalibration calibration;
  PinholeCamera::Distortion distortion{};
  distortion[0] = -0.1;
  distortion[4] = 0.02;
  calibration.estimate.camera = PinholeCamera(640, 360, 500.0, 501.0, 320.5, 180.5, distortion);
  calibration.estimate.rms_px = 0.12;
  calibration.views = {{"view_00.png", 40, 0.37, "", 0.1}, {"view_01.png", 0, 0.0, "board not found", 0.0}};
  calibration.uncovered_regions = {"bottom-right"};
  const BoardSpec board = ParseBoardSpec("charuco:9x6:0.03:0.022:DICT_5X5_100");
  WriteIntrinsics(calibration, board, dir / "intrinsics.json");
  const Json json = Json::parse(testing::ReadText(dir / "intrinsics.json"));
  EXPECT_EQ(json["format"], "fishmocap-intrinsics/1");
  EXPECT_EQ(json["K"], Json({500.0, 0.0, 320.5, 0.0, 501.0, 180.5, 0.0, 0.0, 1.0}));
  EXPECT_EQ(json["distortion"], Json({-0.1, 0.0, 0.0, 0.0, 0.02}));  // 5: no rational terms
  EXPECT_EQ(json["board"], board.ToString());
  EXPECT_EQ(json["views"][0]["rms_px"], 0.1);
  EXPECT_EQ(json["views"][1]["rejected"], "board not found");
  EXPECT_FALSE(json["views"][1].contains("rms_px"));
  EXPECT_EQ(json["uncovered_regions"], Json({"bottom-right"}));
  const PinholeCamera read = ReadIntrinsics(dir / "intrinsics.json");
  EXPECT_EQ(read.width(), 640);
  EXPECT_EQ(read.height(), 360);
  EXPECT_EQ(read.fx(), 500.0);
  EXPECT_EQ(read.fy(), 501.0);
  EXPECT_EQ(read.cx(), 320.5);
  EXPECT_EQ(read.cy(), 180.5);
  EXPECT_EQ(read.distortion(), distortion);
}

TEST(CalibrationFiles, HandWrittenFilesAreRead) {
  testing::TempDir dir;
  testing::WriteFile(dir / "intrinsics.json",
                     R"({"format": "fishmocap-intrinsics/1", "width": 1920, "height": 1080,
                         "K": [1600, 0, 960, 0, 1601, 540, 0, 0, 1], "distortion": [1, 2, 3, 4, 5, 6, 7, 8]})");
  const PinholeCamera camera = ReadIntrinsics(dir / "intrinsics.json");
  EXPECT_EQ(camera.fy(), 1601.0);
  EXPECT_EQ(camera.distortion(), (PinholeCamera::Distortion{1, 2, 3, 4, 5, 6, 7, 8}));
  testing::WriteFile(dir / "markers.json",
                     R"({"format": "fishmocap-markers/1", "dictionary": "DICT_5X5_100", "marker_size": 0.03,
                         "markers": [{"id": 7, "corners": [[0, 0, 1], [0.03, 0, 1], [0.03, 0, 0.97], [0, 0, 0.97]]}]})");
  const MarkerLayout layout = ReadMarkerLayout(dir / "markers.json");
  EXPECT_EQ(layout.dictionary, "DICT_5X5_100");
  EXPECT_EQ(layout.marker_size, 0.03);
  ASSERT_EQ(layout.markers.size(), 1u);
  EXPECT_EQ(layout.markers[0].id, 7);
  EXPECT_EQ(layout.markers[0].corners[2], Eigen::Vector3d(0.03, 0, 0.97));
  testing::WriteFile(dir / "points.json",
                     R"({"points": [{"world": [0.1, -0.004, 0.02], "pixel": [100.5, 200.25]},
                                    {"world": [0.2, -0.004, 0.02], "pixel": [300, 200]}]})");
  const std::vector<ClickedPoint> points = ReadClickedPoints(dir / "points.json");
  ASSERT_EQ(points.size(), 2u);
  EXPECT_EQ(points[0].world, Eigen::Vector3d(0.1, -0.004, 0.02));
  EXPECT_EQ(points[0].pixel, Eigen::Vector2d(100.5, 200.25));
  EXPECT_EQ(points[1].pixel, Eigen::Vector2d(300, 200));
}

TEST(CalibrationFiles, MarkerLayoutRoundTrips) {
  MarkerLayout layout;
  layout.dictionary = "DICT_4X4_50";
  layout.marker_size = 0.025;
  layout.markers = {{3, {Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0.125, 0.2, 0.3),
                         Eigen::Vector3d(0.125, 0.2, 0.275), Eigen::Vector3d(0.1, 0.2, 0.275)}}};
  testing::TempDir dir;
  testing::WriteFile(dir / "markers.json", MarkerLayoutToJson(layout));
  const MarkerLayout read = ReadMarkerLayout(dir / "markers.json");
  EXPECT_EQ(read.dictionary, layout.dictionary);
  EXPECT_EQ(read.marker_size, layout.marker_size);
  ASSERT_EQ(read.markers.size(), 1u);
  EXPECT_EQ(read.markers[0].id, 3);
  EXPECT_EQ(read.markers[0].corners, layout.markers[0].corners);
}

TEST(CalibrationFiles, ReportObservationsRoundTrip) {
  // The marker observations that `calibrate tank` writes are those that
  // `calibrate refine` reads, their cameras found by name.
  TankCalibration calibration;
  calibration.scene.cameras.resize(2);
  calibration.scene.cameras[0].name = "front";
  calibration.scene.cameras[1].name = "top";
  calibration.refinement.marker_rms_px = {0.1, 0.2};
  calibration.refinement.camera_uncertainty.resize(2);
  calibration.residuals = {{{0, 1, Eigen::Vector2d(0.5, -0.25)}}, {}};
  calibration.sources = {"front.png", "top.json"};
  calibration.observations = {{1, Eigen::Vector3d(0.1, 0.2, 0.17), Eigen::Vector2d(10.5, 20.25)},
                              {0, Eigen::Vector3d(-0.004, -0.004, 0.0), Eigen::Vector2d(300, 400)}};
  const std::string text = TankCalibrationReportJson(calibration);
  const Json json = Json::parse(text);
  EXPECT_EQ(json["format"], "fishmocap-calibration/1");
  EXPECT_EQ(json["tank"]["water_level_source"], "given");
  EXPECT_EQ(json["cameras"][0]["corner_residuals_px"][0], Json({{"marker", 0}, {"corner", 1}, {"du", 0.5}, {"dv", -0.25}}));
  EXPECT_EQ(json["marker_observations"][0]["camera"], "top");
  testing::TempDir dir;
  testing::WriteFile(dir / "calibration.json", text);
  Scene reordered = calibration.scene;  // the cameras in another order
  std::swap(reordered.cameras[0], reordered.cameras[1]);
  const std::vector<MarkerCornerObservation> read = ReadMarkerObservations(dir / "calibration.json", reordered);
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read[0].camera, 0);  // "top"
  EXPECT_EQ(read[0].point_in_world, calibration.observations[0].point_in_world);
  EXPECT_EQ(read[0].pixel, calibration.observations[0].pixel);
  EXPECT_EQ(read[1].camera, 1);  // "front"
}

TEST(CalibrationFiles, ErrorsNameTheFileAndTheField) {
  const auto clicked = [](const std::filesystem::path& path) { ReadClickedPoints(path); };
  EXPECT_THAT(ErrorReading("[]", clicked), HasSubstr("file.json: the points file must be a JSON object"));
  EXPECT_THAT(ErrorReading(R"({"points": 3})", clicked), HasSubstr("file.json: points: expected an array of {"));
  EXPECT_THAT(ErrorReading(R"({"points": [{"world": [0, 0, 0], "pixel": [1, 2]}, 5]})", clicked),
              HasSubstr("file.json: points[1]: expected {"));
  EXPECT_THAT(ErrorReading(R"({"points": [{"world": [0, 0], "pixel": [1, 2]}]})", clicked),
              HasSubstr("file.json: points[0].world: expected [x, y, z] (metres)"));
  EXPECT_THAT(ErrorReading(R"({"points": [{"world": [0, 0, 0], "pixel": "1, 2"}]})", clicked),
              HasSubstr("file.json: points[0].pixel: expected [u, v]"));
  const auto intrinsics = [](const std::filesystem::path& path) { ReadIntrinsics(path); };
  EXPECT_THAT(ErrorReading(R"({"format": "fishmocap-scene/1"})", intrinsics),
              HasSubstr("file.json: format: expected \"fishmocap-intrinsics/1\""));
  EXPECT_THAT(ErrorReading(R"({"format": "fishmocap-intrinsics/1", "width": 640, "height": 360, "K": [1, 2],
                               "distortion": [0, 0, 0, 0, 0]})",
                           intrinsics),
              HasSubstr("file.json: K: expected 9 numbers"));
  const auto layout = [](const std::filesystem::path& path) { ReadMarkerLayout(path); };
  const std::string marker = R"({"id": 1, "corners": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]})";
  EXPECT_THAT(ErrorReading(R"({"format": "fishmocap-markers/1", "marker_size": 0.02, "markers": [)" + marker + ", " +
                               marker + "]}",
                           layout),
              HasSubstr("file.json: markers[1].id: 1 appears twice"));
}

}  // namespace
}  // namespace fishmocap
