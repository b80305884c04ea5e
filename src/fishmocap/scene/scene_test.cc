#include "fishmocap/scene/scene.h"

#include <algorithm>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using Json = nlohmann::json;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr double kWidth = 0.26, kDepth = 0.18, kHeight = 0.17;  // inner box, metres
constexpr double kGlass = 0.004;
constexpr double kWaterLevel = 0.15;

// Rows: the camera's x (right), y (down) and z (forward) axes in the world
// frame, for a camera looking along `forward` with the world's +z up in the
// image (forward must not be vertical) or, for a vertical view, the given
// image-right axis.
Eigen::Matrix3d CamFromWorldRotation(const Eigen::Vector3d& forward,
                                     const Eigen::Vector3d& right_hint = Eigen::Vector3d::Zero()) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x =
      right_hint.isZero() ? z.cross(Eigen::Vector3d::UnitZ()).normalized() : right_hint.normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d rotation;
  rotation.row(0) = x.transpose();
  rotation.row(1) = y.transpose();
  rotation.row(2) = z.transpose();
  return rotation;
}

std::vector<double> RowMajor(const Eigen::Matrix3d& matrix) {
  std::vector<double> values;
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) values.push_back(matrix(row, col));
  }
  return values;
}

// A camera object for the JSON text: centre in the world frame, t = -R c.
Json CameraJson(const std::string& name, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& center) {
  const Eigen::Vector3d t = -rotation * center;
  return {{"name", name},
          {"width", 1920},
          {"height", 1080},
          {"K", {1400.0, 0.0, 959.5, 0.0, 1400.0, 539.5, 0.0, 0.0, 1.0}},
          {"distortion", {-0.05, 0.01, 0.0, 0.0, 0.0}},
          {"R", RowMajor(rotation)},
          {"t", {t.x(), t.y(), t.z()}}};
}

const Eigen::Vector3d kFrontCenter(0.13, -0.31, 0.085);
const Eigen::Vector3d kTopCenter(0.13, 0.09, 0.60);

Eigen::Matrix3d FrontRotation() { return CamFromWorldRotation(Eigen::Vector3d::UnitY()); }
Eigen::Matrix3d TopRotation() { return CamFromWorldRotation(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX()); }

// The tank of DESIGN.md's example with a front and a top camera.
Json ValidSceneJson() {
  Json front = CameraJson("front", FrontRotation(), kFrontCenter);
  front["view_through"] = "front";
  Json top = CameraJson("top", TopRotation(), kTopCenter);
  top["view_through"] = "water_surface";
  return {{"format", "fishmocap-scene/1"},
          {"units", "metre"},
          {"tank",
           {{"inner_size", {kWidth, kDepth, kHeight}},
            {"glass_thickness", kGlass},
            {"refractive_index", {{"air", 1.0}, {"glass", 1.49}, {"water", 1.333}}},
            {"water_level", kWaterLevel}}},
          {"cameras", {front, top}}};
}

// The message of the error that parsing `json` throws; fails the test when it parses.
std::string ParseErrorOf(const std::string& text) {
  try {
    ParseScene(text, "test.json");
  } catch (const Error& error) {
    return error.what();
  }
  ADD_FAILURE() << "the scene parsed without error:\n" << text;
  return "";
}
std::string ParseErrorOf(const Json& json) { return ParseErrorOf(json.dump(2)); }

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream stream(text);
  for (std::string line; std::getline(stream, line);) lines.push_back(line);
  return lines;
}

// Row-major R of a parsed camera.
Eigen::Matrix3d RotationOf(const SceneCamera& camera) { return camera.cam_from_world.rotation.toRotationMatrix(); }

TEST(Scene, Nominal) {
  const Scene scene = ParseScene(ValidSceneJson().dump(), "test.json");
  EXPECT_EQ(scene.tank.inner_size, Eigen::Vector3d(kWidth, kDepth, kHeight));
  EXPECT_EQ(scene.tank.glass_thickness, kGlass);
  EXPECT_EQ(scene.tank.n_air, 1.0);
  EXPECT_EQ(scene.tank.n_glass, 1.49);
  EXPECT_EQ(scene.tank.n_water, 1.333);
  EXPECT_EQ(scene.tank.water_level, kWaterLevel);
  ASSERT_EQ(scene.cameras.size(), 2u);
  const SceneCamera& front = scene.cameras[0];
  EXPECT_EQ(front.name, "front");
  EXPECT_EQ(front.pinhole.width(), 1920);
  EXPECT_EQ(front.pinhole.height(), 1080);
  EXPECT_EQ(front.pinhole.fx(), 1400.0);
  EXPECT_EQ(front.pinhole.cx(), 959.5);
  EXPECT_EQ(front.pinhole.cy(), 539.5);
  EXPECT_EQ(front.pinhole.distortion()[0], -0.05);
  EXPECT_EQ(front.pinhole.distortion()[1], 0.01);
  EXPECT_EQ(front.view_through, ViewThrough::kFront);
  EXPECT_TRUE(front.view_through_given);
  // R is world -> camera, row-major: the front camera's optical axis (row 2) is +y.
  EXPECT_TRUE(RotationOf(front).isApprox(FrontRotation(), 1e-12));
  EXPECT_TRUE((RotationOf(front).row(2).transpose() - Eigen::Vector3d::UnitY()).norm() < 1e-12);
  // Its centre, -R^T t, is where it was put.
  EXPECT_LT((front.cam_from_world.Inverse().translation - kFrontCenter).norm(), 1e-12);
  EXPECT_EQ(scene.cameras[1].name, "top");
  EXPECT_EQ(scene.cameras[1].view_through, ViewThrough::kWaterSurface);
  EXPECT_EQ(scene.CameraIndex("top"), 1);
}

TEST(Scene, RoundTripsThroughJson) {
  // The same set-up as pipeline's DefaultScene(), plus a side camera with the
  // rational distortion model.
  Scene scene;
  auto add_camera = [&scene](const std::string& name, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& center,
                             ViewThrough view_through, const PinholeCamera::Distortion& distortion) {
    SceneCamera camera;
    camera.name = name;
    camera.pinhole = PinholeCamera(1920, 1080, 1400.0, 1410.0, 959.5, 539.5, distortion);
    const Eigen::Quaterniond rotation_q(rotation);
    camera.cam_from_world = Rigid3d(rotation_q, -(rotation_q * center));
    camera.view_through = view_through;
    scene.cameras.push_back(camera);
  };
  add_camera("front", FrontRotation(), kFrontCenter, ViewThrough::kFront, {-0.05, 0.01, 0.0, 0.0, 0.0, 0, 0, 0});
  add_camera("top", TopRotation(), kTopCenter, ViewThrough::kWaterSurface, {-0.05, 0.01, 0.0, 0.0, 0.0, 0, 0, 0});
  add_camera("right", CamFromWorldRotation(-Eigen::Vector3d::UnitX()), {kWidth + 0.3, 0.09, 0.08},
             ViewThrough::kRight, {0.1, -0.02, 0.001, -0.002, 0.003, 0.05, -0.01, 0.002});

  testing::TempDir dir;
  WriteScene(scene, dir / "scene.json");
  const Scene read = ReadScene(dir / "scene.json");
  const Scene parsed = ParseScene(SceneToJson(scene), "round trip");
  for (const Scene* copy : {&read, &parsed}) {
    EXPECT_EQ(copy->tank.inner_size, scene.tank.inner_size);
    EXPECT_EQ(copy->tank.glass_thickness, scene.tank.glass_thickness);
    EXPECT_EQ(copy->tank.n_glass, scene.tank.n_glass);
    EXPECT_EQ(copy->tank.n_water, scene.tank.n_water);
    EXPECT_EQ(copy->tank.water_level, scene.tank.water_level);
    ASSERT_EQ(copy->cameras.size(), scene.cameras.size());
    for (size_t i = 0; i < scene.cameras.size(); ++i) {
      const SceneCamera& expected = scene.cameras[i];
      const SceneCamera& actual = copy->cameras[i];
      EXPECT_EQ(actual.name, expected.name);
      EXPECT_EQ(actual.pinhole.width(), expected.pinhole.width());
      EXPECT_EQ(actual.pinhole.height(), expected.pinhole.height());
      EXPECT_EQ(actual.pinhole.fx(), expected.pinhole.fx());
      EXPECT_EQ(actual.pinhole.fy(), expected.pinhole.fy());
      EXPECT_EQ(actual.pinhole.cx(), expected.pinhole.cx());
      EXPECT_EQ(actual.pinhole.cy(), expected.pinhole.cy());
      EXPECT_EQ(actual.pinhole.distortion(), expected.pinhole.distortion()) << actual.name;
      EXPECT_TRUE(RotationOf(actual).isApprox(RotationOf(expected), 1e-12)) << actual.name;
      EXPECT_LT((actual.cam_from_world.translation - expected.cam_from_world.translation).norm(), 1e-12);
      EXPECT_EQ(actual.view_through, expected.view_through) << actual.name;
    }
  }
  // view_through is always written, so nothing is chosen on reading.
  EXPECT_TRUE(std::all_of(read.cameras.begin(), read.cameras.end(),
                          [](const SceneCamera& camera) { return camera.view_through_given; }));
  // The file is fishmocap-scene/1 with R row-major world -> camera.
  const Json json = Json::parse(SceneToJson(scene));
  EXPECT_EQ(json["format"], "fishmocap-scene/1");
  EXPECT_EQ(json["cameras"][1]["view_through"], "water_surface");
  EXPECT_NEAR(json["cameras"][0]["R"][5].get<double>(), -1.0, 1e-12);  // row 1 = camera y = world -z
  EXPECT_NEAR(json["cameras"][0]["R"][7].get<double>(), 1.0, 1e-12);   // row 2 = camera z = world +y
  EXPECT_EQ(json["cameras"][0]["distortion"].size(), 5u);
  EXPECT_EQ(json["cameras"][2]["distortion"].size(), 8u);
}

TEST(Scene, ReadsFourFiveAndEightDistortionCoefficients) {
  const std::vector<std::vector<double>> cases = {
      {-0.1, 0.02, 0.001, -0.001},
      {-0.1, 0.02, 0.001, -0.001, 0.003},
      {-0.1, 0.02, 0.001, -0.001, 0.003, 0.2, -0.03, 0.004},
  };
  for (const std::vector<double>& coefficients : cases) {
    Json json = ValidSceneJson();
    json["cameras"][0]["distortion"] = coefficients;
    const Scene scene = ParseScene(json.dump(), "test.json");
    // OpenCV order k1, k2, p1, p2, k3, k4, k5, k6; missing ones are zero.
    PinholeCamera::Distortion expected{};
    std::copy(coefficients.begin(), coefficients.end(), expected.begin());
    EXPECT_EQ(scene.cameras[0].pinhole.distortion(), expected) << coefficients.size() << " coefficients";
  }
  // Without "distortion" the lens is ideal.
  Json json = ValidSceneJson();
  json["cameras"][0].erase("distortion");
  EXPECT_EQ(ParseScene(json.dump(), "test.json").cameras[0].pinhole.distortion(), PinholeCamera::Distortion{});
}

TEST(Scene, RejectsOtherDistortionLengths) {
  for (int length : {0, 3, 6, 7, 9}) {
    Json json = ValidSceneJson();
    json["cameras"][0]["distortion"] = std::vector<double>(length, 0.0);
    const std::string message = ParseErrorOf(json);
    EXPECT_THAT(message, HasSubstr("test.json: cameras[0].distortion: expected 4 or 5 or 8 numbers, found " +
                                   std::to_string(length)));
  }
}

TEST(Scene, MalformedJsonNamesLineAndColumn) {
  // The stray comma is on line 3, column 21.
  const std::string text =
      "{\n"
      "  \"format\": \"fishmocap-scene/1\",\n"
      "  \"units\": \"metre\", , \"tank\": {}\n"
      "}\n";
  const std::string message = ParseErrorOf(text);
  EXPECT_THAT(message, HasSubstr("test.json: malformed JSON at line 3, column 21"));
  EXPECT_THAT(ParseErrorOf(std::string("")), HasSubstr("malformed JSON at line 1"));
  EXPECT_THAT(ParseErrorOf(std::string("{\"format\": \"fishmocap-scene/1\"")), HasSubstr("malformed JSON"));
  EXPECT_THAT(ParseErrorOf(std::string("[1, 2]")), HasSubstr("test.json: (top level): expected an object"));
}

TEST(Scene, MissingKeysAreNamed) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"format"}, "test.json: format: missing"},
      {{"units"}, "test.json: units: missing"},
      {{"tank"}, "test.json: tank: missing"},
      {{"cameras"}, "test.json: cameras: missing"},
      {{"tank", "inner_size"}, "test.json: tank.inner_size: missing"},
      {{"tank", "glass_thickness"}, "test.json: tank.glass_thickness: missing"},
      {{"tank", "refractive_index"}, "test.json: tank.refractive_index: missing"},
      {{"tank", "refractive_index", "glass"}, "test.json: tank.refractive_index.glass: missing"},
      {{"tank", "water_level"}, "test.json: tank.water_level: missing"},
      {{"cameras", "0", "name"}, "test.json: cameras[0].name: missing"},
      {{"cameras", "0", "width"}, "test.json: cameras[0].width: missing"},
      {{"cameras", "0", "height"}, "test.json: cameras[0].height: missing"},
      {{"cameras", "0", "K"}, "test.json: cameras[0].K: missing"},
      {{"cameras", "1", "R"}, "test.json: cameras[1].R: missing"},
      {{"cameras", "1", "t"}, "test.json: cameras[1].t: missing"},
  };
  for (const auto& [path, expected] : cases) {
    Json json = ValidSceneJson();
    Json* parent = &json;
    for (size_t i = 0; i + 1 < path.size(); ++i) {
      parent = parent->is_array() ? &(*parent)[std::stoul(path[i])] : &(*parent)[path[i]];
    }
    ASSERT_EQ(parent->erase(path.back()), 1u);
    EXPECT_THAT(ParseErrorOf(json), HasSubstr(expected));
  }
}

TEST(Scene, WrongTypedKeysAreNamed) {
  auto error_with = [](const std::function<void(Json*)>& change) {
    Json json = ValidSceneJson();
    change(&json);
    return ParseErrorOf(json);
  };
  EXPECT_THAT(error_with([](Json* j) { (*j)["format"] = 1; }), HasSubstr("format: expected a string, found number"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["tank"] = "big"; }), HasSubstr("tank: expected an object, found string"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["tank"]["glass_thickness"] = "4 mm"; }),
              HasSubstr("tank.glass_thickness: expected a number, found string"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["tank"]["water_level"] = true; }),
              HasSubstr("tank.water_level: expected a number, found boolean"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["tank"]["inner_size"] = 0.26; }),
              HasSubstr("tank.inner_size: expected an array, found number"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["tank"]["refractive_index"]["water"] = nullptr; }),
              HasSubstr("tank.refractive_index.water: expected a number, found null"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"] = Json::object(); }),
              HasSubstr("cameras: expected an array, found object"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][1] = "top"; }),
              HasSubstr("cameras[1]: expected an object, found string"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][0]["name"] = 3; }),
              HasSubstr("cameras[0].name: expected a string, found number"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][0]["width"] = "1920"; }),
              HasSubstr("cameras[0].width: expected a number, found string"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][0]["K"][2] = "959.5"; }),
              HasSubstr("cameras[0].K[2]: expected a number, found string"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][0]["R"] = {1, 0, 0}; }),
              HasSubstr("cameras[0].R: expected 9 numbers, found 3"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][1]["t"] = {0.1, 0.2}; }),
              HasSubstr("cameras[1].t: expected 3 numbers, found 2"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][0]["view_through"] = 0; }),
              HasSubstr("cameras[0].view_through: expected a string, found number"));
}

TEST(Scene, WrongFormatIsNamed) {
  Json json = ValidSceneJson();
  json["format"] = "fishmocap-scene/2";
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: format: 'fishmocap-scene/2', expected 'fishmocap-scene/1'"));
  json = ValidSceneJson();
  json["units"] = "millimetre";
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: units: 'millimetre', expected 'metre'"));
}

TEST(Scene, RejectsNonOrthonormalR) {
  Json json = ValidSceneJson();
  json["cameras"][0]["R"] = RowMajor(1.01 * FrontRotation());  // scaled
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: cameras[0].R: not a rotation"));
  json = ValidSceneJson();
  Eigen::Matrix3d sheared = FrontRotation();
  sheared(0, 1) = 0.01;
  json["cameras"][1]["R"] = RowMajor(sheared);
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: cameras[1].R: not a rotation"));
  json = ValidSceneJson();
  Eigen::Matrix3d reflection = FrontRotation();
  reflection.row(0) *= -1.0;  // orthonormal, but det = -1
  json["cameras"][0]["R"] = RowMajor(reflection);
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: cameras[0].R: not a rotation"));
  // Rounding at 1e-9 is accepted.
  json = ValidSceneJson();
  Eigen::Matrix3d rounded = CamFromWorldRotation(Eigen::Vector3d(0.1, 1.0, -0.2));
  rounded = (rounded * 1e9).array().round() / 1e9;
  json["cameras"][0]["R"] = RowMajor(rounded);
  EXPECT_NO_THROW(ParseScene(json.dump(), "test.json"));
}

TEST(Scene, RejectsNonPositiveSizes) {
  auto error_with = [](const std::function<void(Json*)>& change) {
    Json json = ValidSceneJson();
    change(&json);
    return ParseErrorOf(json);
  };
  EXPECT_THAT(error_with([](Json* j) { (*j)["tank"]["inner_size"][1] = 0.0; }), HasSubstr("tank.inner_size: "));
  EXPECT_THAT(error_with([](Json* j) { (*j)["tank"]["inner_size"][0] = -0.26; }), HasSubstr("tank.inner_size: "));
  EXPECT_THAT(error_with([](Json* j) { (*j)["tank"]["glass_thickness"] = 0.0; }),
              HasSubstr("tank.glass_thickness: must be > 0"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["tank"]["water_level"] = 0.0; }),
              HasSubstr("tank.water_level: must be > 0"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][0]["width"] = 0; }), HasSubstr("cameras[0].width: "));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][0]["height"] = -1080; }), HasSubstr("cameras[0].height: "));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][0]["width"] = 1919.5; }),
              HasSubstr("cameras[0].width: must be a"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][0]["width"] = 1e12; }), HasSubstr("cameras[0].width: "));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][1]["K"][0] = 0.0; }), HasSubstr("cameras[1].K: focal"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][1]["K"][4] = -1400.0; }), HasSubstr("cameras[1].K: focal"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][0]["K"][1] = 0.5; }), HasSubstr("cameras[0].K: skew"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["cameras"][0]["K"][8] = 2.0; }), HasSubstr("cameras[0].K: must have"));
  EXPECT_THAT(error_with([](Json* j) { (*j)["tank"]["refractive_index"]["glass"] = 0.9; }),
              HasSubstr("tank.refractive_index: every index must be >= 1"));
}

TEST(Scene, RejectsWaterAboveTheWalls) {
  Json json = ValidSceneJson();
  json["tank"]["water_level"] = kHeight + 0.001;
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: tank.water_level: 0.171 m is above the walls"));
  json["tank"]["water_level"] = kHeight;  // full to the brim is allowed
  EXPECT_NO_THROW(ParseScene(json.dump(), "test.json"));
}

TEST(Tank, ProblemsNameTheFieldInTheOrderOfTheFile) {
  using Problem = std::pair<std::string, std::string>;
  EXPECT_TRUE(Tank().Problems().empty());
  Tank tank;
  tank.inner_size.y() = 0.0;
  tank.glass_thickness = std::numeric_limits<double>::quiet_NaN();
  tank.n_water = 0.9;
  tank.water_level = 0.5;  // not compared with walls of no valid size
  EXPECT_EQ(tank.Problems(), (std::vector<Problem>{{"tank.inner_size", "every size must be > 0 metres"},
                                                   {"tank.glass_thickness", "must be > 0 metres"},
                                                   {"tank.refractive_index", "every index must be >= 1"}}));
  tank = Tank();
  tank.n_air = 1.4;
  tank.water_level = 0.2;
  EXPECT_EQ(tank.Problems(),
            (std::vector<Problem>{{"tank.refractive_index.air", "must not exceed the glass and water indices"},
                                  {"tank.water_level", "0.2 m is above the walls (inner height 0.17 m)"}}));
  tank = Tank();
  tank.water_level = -0.01;
  EXPECT_EQ(tank.Problems(), (std::vector<Problem>{{"tank.water_level", "must be > 0 metres"}}));
  tank.water_level = tank.inner_size.z();  // full to the brim
  EXPECT_TRUE(tank.Problems().empty());
}

TEST(Scene, ComparesTheWaterLevelWithWallsItRead) {
  Json json = ValidSceneJson();
  json["tank"].erase("inner_size");
  json["tank"]["water_level"] = kHeight + 0.001;  // above the default walls, which were not read
  const std::string error = ParseErrorOf(json);
  EXPECT_THAT(error, HasSubstr("test.json: tank.inner_size: missing"));
  EXPECT_THAT(error, Not(HasSubstr("tank.water_level")));
}

TEST(Scene, RejectsCameraInsideTheWater) {
  Json json = ValidSceneJson();
  json["cameras"][1] = CameraJson("top", TopRotation(), {0.13, 0.09, kWaterLevel - 0.01});
  const std::string message = ParseErrorOf(json);
  EXPECT_THAT(message, HasSubstr("test.json: cameras[1].t: cameras[1] (top) is inside the water"));
  EXPECT_EQ(Lines(message).size(), 1u) << message;
}

TEST(Scene, RejectsCameraInsideTheGlass) {
  // In the front window (y in [-t, 0]), in the right wall and in the bottom.
  for (const Eigen::Vector3d& center :
       {Eigen::Vector3d(0.13, -kGlass / 2, 0.085), Eigen::Vector3d(kWidth + kGlass / 2, 0.09, 0.16),
        Eigen::Vector3d(0.13, 0.09, -kGlass / 2)}) {
    Json json = ValidSceneJson();
    json["cameras"][0] = CameraJson("front", FrontRotation(), center);
    EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: cameras[0].t: cameras[0] (front) is inside the glass"))
        << center.transpose();
  }
  // Just outside the front window's outer face is fine.
  Json json = ValidSceneJson();
  json["cameras"][0] = CameraJson("front", FrontRotation(), {0.13, -kGlass - 1e-4, 0.085});
  json["cameras"][0]["view_through"] = "front";
  EXPECT_NO_THROW(ParseScene(json.dump(), "test.json"));
}

TEST(Scene, RejectsViewThroughTheCameraCannotSeeThrough) {
  // The front camera claims to look through the back window: it is on the wrong side.
  Json json = ValidSceneJson();
  json["cameras"][0]["view_through"] = "back";
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: cameras[0].view_through: the camera is not outside the back"));
  // The top camera claims the bottom.
  json = ValidSceneJson();
  json["cameras"][1]["view_through"] = "bottom";
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: cameras[1].view_through: the camera is not outside the bottom"));
  // In front of the front window, but looking away from the tank.
  json = ValidSceneJson();
  json["cameras"][0] = CameraJson("front", CamFromWorldRotation(-Eigen::Vector3d::UnitY()), kFrontCenter);
  json["cameras"][0]["view_through"] = "front";
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: cameras[0].view_through: the camera looks away from the front"));
  // Looking away with no view_through: no interface faces it.
  json["cameras"][0].erase("view_through");
  EXPECT_THAT(ParseErrorOf(json),
              HasSubstr("test.json: cameras[0].view_through: missing, and no interface faces the camera"));
}

TEST(Scene, RejectsUnknownViewThroughWord) {
  Json json = ValidSceneJson();
  json["cameras"][1]["view_through"] = "top";
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: cameras[1].view_through: 'top' is not one of front, back, "
                                            "left, right, bottom, water_surface"));
}

TEST(Scene, RejectsDuplicateCameraNames) {
  Json json = ValidSceneJson();
  json["cameras"][1]["name"] = "front";
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: cameras[1].name: 'front' is used twice"));
  // Also when the first camera with the name has problems of its own.
  json["cameras"][0]["R"] = RowMajor(2.0 * FrontRotation());
  const std::string message = ParseErrorOf(json);
  EXPECT_THAT(message, HasSubstr("cameras[0].R: not a rotation"));
  EXPECT_THAT(message, HasSubstr("cameras[1].name: 'front' is used twice"));
  // And when the tank is invalid.
  json = ValidSceneJson();
  json["cameras"][1]["name"] = "front";
  json["tank"]["glass_thickness"] = -1.0;
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("cameras[1].name: 'front' is used twice"));
}

TEST(Scene, RejectsEmptyCameras) {
  Json json = ValidSceneJson();
  json["cameras"] = Json::array();
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: cameras: must hold at least one camera"));
  json = ValidSceneJson();
  json["cameras"][0]["name"] = "";
  EXPECT_THAT(ParseErrorOf(json), HasSubstr("test.json: cameras[0].name: must not be empty"));
}

TEST(Scene, ReportsSeveralProblemsTogether) {
  Json json = ValidSceneJson();
  json["tank"]["glass_thickness"] = -0.004;
  json["cameras"][0]["width"] = 0;
  json["cameras"][1]["R"] = RowMajor(1.1 * TopRotation());
  json["cameras"][1]["view_through"] = "lid";
  const std::vector<std::string> lines = Lines(ParseErrorOf(json));
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_THAT(lines[0], HasSubstr("test.json: tank.glass_thickness: "));
  EXPECT_THAT(lines[1], HasSubstr("test.json: cameras[0].width: "));
  EXPECT_THAT(lines[2], HasSubstr("test.json: cameras[1].R: "));
  EXPECT_THAT(lines[3], HasSubstr("test.json: cameras[1].view_through: 'lid'"));
}

TEST(Scene, ChoosesViewThroughFromTheGeometry) {
  Json json = ValidSceneJson();
  json["cameras"][0].erase("view_through");
  json["cameras"][1].erase("view_through");
  // Beside the right wall, looking in -x, slightly down.
  json["cameras"].push_back(
      CameraJson("right", CamFromWorldRotation(Eigen::Vector3d(-1.0, 0.05, -0.1)), {kWidth + 0.25, 0.09, 0.10}));
  // Below the tank looking up, tilted towards +y.
  json["cameras"].push_back(CameraJson("below", CamFromWorldRotation(Eigen::Vector3d(0.0, 0.3, 1.0)), {0.13, 0.0, -0.3}));
  // In front of the tank and above the water level, looking down into it at 40°:
  // the front window is met more squarely than the water surface.
  json["cameras"].push_back(
      CameraJson("front_high", CamFromWorldRotation(Eigen::Vector3d(0.0, 1.0, -0.84)), {0.13, -0.30, 0.30}));
  const Scene scene = ParseScene(json.dump(), "test.json");
  ASSERT_EQ(scene.cameras.size(), 5u);
  EXPECT_EQ(scene.cameras[0].view_through, ViewThrough::kFront);
  EXPECT_EQ(scene.cameras[1].view_through, ViewThrough::kWaterSurface);
  EXPECT_EQ(scene.cameras[2].view_through, ViewThrough::kRight);
  EXPECT_EQ(scene.cameras[3].view_through, ViewThrough::kBottom);
  EXPECT_EQ(scene.cameras[4].view_through, ViewThrough::kFront);
  for (const SceneCamera& camera : scene.cameras) EXPECT_FALSE(camera.view_through_given) << camera.name;
  // The summary says it was chosen.
  EXPECT_THAT(DescribeScene(scene), HasSubstr("camera 'right'"));
  EXPECT_THAT(DescribeScene(scene), HasSubstr("through the right (chosen from the geometry)"));
}

TEST(Scene, ChooseViewThroughPicksTheSquarestFaceTheCameraIsOutside) {
  Tank tank;
  // Above the water, inside the tank's footprint: only the water surface faces down.
  EXPECT_EQ(ChooseViewThrough(tank, {0.1, 0.1, 0.5}, -Eigen::Vector3d::UnitZ()), ViewThrough::kWaterSurface);
  // Off the back-left corner, looking diagonally: the face met more squarely wins.
  const Eigen::Vector3d corner(-0.2, kDepth + 0.2, 0.08);
  EXPECT_EQ(ChooseViewThrough(tank, corner, Eigen::Vector3d(1.0, -0.5, 0.0)), ViewThrough::kLeft);
  EXPECT_EQ(ChooseViewThrough(tank, corner, Eigen::Vector3d(0.5, -1.0, 0.0)), ViewThrough::kBack);
  // The axis need not be unit.
  EXPECT_EQ(ChooseViewThrough(tank, {0.13, -0.3, 0.08}, Eigen::Vector3d(0.0, 5.0, 0.0)), ViewThrough::kFront);
  // Looking away from every face it is outside of.
  EXPECT_EQ(ChooseViewThrough(tank, {0.13, -0.3, 0.08}, -Eigen::Vector3d::UnitY()), std::nullopt);
}

TEST(Scene, ViewThroughNamesRoundTrip) {
  const std::vector<std::pair<ViewThrough, std::string>> names = {
      {ViewThrough::kFront, "front"}, {ViewThrough::kBack, "back"},     {ViewThrough::kLeft, "left"},
      {ViewThrough::kRight, "right"}, {ViewThrough::kBottom, "bottom"}, {ViewThrough::kWaterSurface, "water_surface"}};
  for (const auto& [view_through, name] : names) {
    EXPECT_EQ(ViewThroughName(view_through), name);
    EXPECT_EQ(ParseViewThrough(name), view_through);
  }
  EXPECT_EQ(ParseViewThrough("Front"), std::nullopt);
  EXPECT_EQ(ParseViewThrough("top"), std::nullopt);
}

TEST(Scene, UnknownCameraNameListsTheCameras) {
  const Scene scene = ParseScene(ValidSceneJson().dump(), "test.json");
  try {
    scene.CameraIndex("side");
    FAIL() << "no error";
  } catch (const Error& error) {
    EXPECT_THAT(error.what(), HasSubstr("'side'"));
    EXPECT_THAT(error.what(), HasSubstr("front, top"));
  }
}

TEST(Scene, ReadSceneNamesAMissingFile) {
  testing::TempDir dir;
  try {
    ReadScene(dir / "absent.json");
    FAIL() << "no error";
  } catch (const Error& error) {
    EXPECT_THAT(error.what(), HasSubstr("absent.json: cannot open"));
  }
  // Problems in a file are prefixed with its path.
  testing::WriteFile(dir / "bad.json", "{}");
  try {
    ReadScene(dir / "bad.json");
    FAIL() << "no error";
  } catch (const Error& error) {
    EXPECT_THAT(error.what(), HasSubstr((dir / "bad.json").string() + ": format: missing"));
  }
}

TEST(Scene, DescribesTheTankAndEachCamera) {
  const std::string summary = DescribeScene(ParseScene(ValidSceneJson().dump(), "test.json"));
  EXPECT_THAT(summary, HasSubstr("inner 26.0 x 18.0 x 17.0 cm, glass 4.0 mm, water level 15.0 cm"));
  // Camera centres in the tank frame, in centimetres.
  EXPECT_THAT(summary, HasSubstr("camera 'front': 1920x1080 px, f = 1400.0 px, centre at (13.0, -31.0, 8.5) cm, "
                                 "through the front\n"));
  EXPECT_THAT(summary, HasSubstr("camera 'top': 1920x1080 px, f = 1400.0 px, centre at (13.0, 9.0, 60.0) cm, "
                                 "through the water_surface\n"));
  // Both cameras of the replica set-up see the whole water volume.
  EXPECT_EQ(Lines(summary).size(), 6u) << summary;
  EXPECT_THAT(Lines(summary)[3], HasSubstr("sees 100.0 % of the water volume"));
  EXPECT_THAT(Lines(summary)[5], HasSubstr("sees 100.0 % of the water volume"));
}

// MakeInterface against DESIGN.md's tank frame: glass of thickness t outside
// the inner box [0,W]×[0,D]×[0,H], water up to the water level, no lid.

// Whether the interface has an aperture at `height` that contains `point`.
bool ApertureAt(const FlatInterface& face, double height, const Eigen::Vector3d& point) {
  for (int i = 0; i < face.num_apertures; ++i) {
    if (std::abs(face.apertures[i].height - height) < 1e-12) return face.apertures[i].Contains(point);
  }
  ADD_FAILURE() << "no aperture at height " << height;
  return false;
}

// Signed distance of a point from the interface's inner face, along the normal.
double AboveInnerFace(const FlatInterface& face, const Eigen::Vector3d& point) {
  return face.normal.dot(point) - face.inner_offset;
}

TEST(MakeInterface, FrontWindowIsThePaneInFrontOfTheWater) {
  Tank tank;
  const FlatInterface face = MakeInterface(tank, ViewThrough::kFront);
  EXPECT_EQ(face.normal, -Eigen::Vector3d::UnitY());  // outward, towards the front camera
  EXPECT_EQ(face.glass_thickness, kGlass);
  EXPECT_EQ(face.n_glass, 1.49);
  EXPECT_EQ(face.n_water, 1.333);
  // The inner face is the plane y = 0, the outer face y = -t.
  EXPECT_NEAR(AboveInnerFace(face, {0.1, 0.0, 0.1}), 0.0, 1e-15);
  EXPECT_NEAR(AboveInnerFace(face, {0.1, -kGlass, 0.1}), kGlass, 1e-15);
  EXPECT_GT(AboveInnerFace(face, {0.1, -0.3, 0.1}), kGlass);  // a camera in front is above it
  EXPECT_LT(AboveInnerFace(face, {0.1, 0.1, 0.1}), 0.0);      // the water is below it
  // At the inner face light enters the water: x in [0, W], z in [0, water level].
  EXPECT_TRUE(ApertureAt(face, 0.0, {0.001, 0.0, 0.001}));
  EXPECT_TRUE(ApertureAt(face, 0.0, {kWidth, 0.0, kWaterLevel}));
  EXPECT_FALSE(ApertureAt(face, 0.0, {0.1, 0.0, kWaterLevel + 0.001}));
  EXPECT_FALSE(ApertureAt(face, 0.0, {-0.001, 0.0, 0.1}));
  EXPECT_FALSE(ApertureAt(face, 0.0, {kWidth + 0.001, 0.0, 0.1}));
  // The outer pane: x in [-t, W + t], z from the bottom's underside -t up to the wall top H.
  EXPECT_TRUE(ApertureAt(face, kGlass, {-kGlass, -kGlass, kHeight}));
  EXPECT_TRUE(ApertureAt(face, kGlass, {kWidth + kGlass, -kGlass, -kGlass}));
  EXPECT_FALSE(ApertureAt(face, kGlass, {0.1, -kGlass, kHeight + 0.001}));
  EXPECT_FALSE(ApertureAt(face, kGlass, {-kGlass - 0.001, -kGlass, 0.1}));
  // The water volume is [0,W]×[0,D]×[0,water level].
  EXPECT_EQ(face.water_volume.min(), Eigen::Vector3d::Zero());
  EXPECT_EQ(face.water_volume.max(), Eigen::Vector3d(kWidth, kDepth, kWaterLevel));
}

TEST(MakeInterface, EveryWallHasItsInnerAndOuterFaceWhereDesignPutsThem) {
  Tank tank;
  const Eigen::Vector3d water_center(kWidth / 2, kDepth / 2, kWaterLevel / 2);
  struct Expected {
    ViewThrough view_through;
    Eigen::Vector3d on_inner_face;  // a point of the inner face of the glass, inside the water
    Eigen::Vector3d on_outer_face;  // the point t further out
    Eigen::Vector3d outside_pane;   // on the outer face plane but beyond the pane
    Eigen::Vector3d outward;        // the normal, from the water out through the wall
  };
  const std::vector<Expected> cases = {
      {ViewThrough::kFront, {0.1, 0.0, 0.1}, {0.1, -kGlass, 0.1}, {0.1, -kGlass, kHeight + 0.01}, -Eigen::Vector3d::UnitY()},
      {ViewThrough::kBack, {0.1, kDepth, 0.1}, {0.1, kDepth + kGlass, 0.1}, {-0.01, kDepth + kGlass, 0.1}, Eigen::Vector3d::UnitY()},
      {ViewThrough::kLeft, {0.0, 0.1, 0.1}, {-kGlass, 0.1, 0.1}, {-kGlass, kDepth + 0.01, 0.1}, -Eigen::Vector3d::UnitX()},
      {ViewThrough::kRight, {kWidth, 0.1, 0.1}, {kWidth + kGlass, 0.1, 0.1}, {kWidth + kGlass, 0.1, kHeight + 0.01}, Eigen::Vector3d::UnitX()},
      {ViewThrough::kBottom, {0.1, 0.1, 0.0}, {0.1, 0.1, -kGlass}, {kWidth + 0.01, 0.1, -kGlass}, -Eigen::Vector3d::UnitZ()},
  };
  for (const Expected& expected : cases) {
    const FlatInterface face = MakeInterface(tank, expected.view_through);
    SCOPED_TRACE(ViewThroughName(expected.view_through));
    EXPECT_EQ(face.normal, expected.outward);
    // Outward: the water centre lies below the inner face.
    EXPECT_GT(face.normal.dot(expected.on_inner_face - water_center), 0.0);
    EXPECT_EQ(face.glass_thickness, kGlass);
    EXPECT_NEAR(AboveInnerFace(face, expected.on_inner_face), 0.0, 1e-15);
    EXPECT_NEAR(AboveInnerFace(face, expected.on_outer_face), kGlass, 1e-15);
    EXPECT_TRUE(ApertureAt(face, 0.0, expected.on_inner_face));
    EXPECT_TRUE(ApertureAt(face, kGlass, expected.on_outer_face));
    EXPECT_FALSE(ApertureAt(face, kGlass, expected.outside_pane));
  }
}

TEST(MakeInterface, WaterSurfaceIsOpenToTheTopOfTheWalls) {
  Tank tank;
  const FlatInterface face = MakeInterface(tank, ViewThrough::kWaterSurface);
  EXPECT_EQ(face.normal, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(face.glass_thickness, 0.0);  // air straight onto water
  EXPECT_NEAR(AboveInnerFace(face, {0.1, 0.1, kWaterLevel}), 0.0, 1e-15);
  // The surface itself spans the inner box.
  EXPECT_TRUE(ApertureAt(face, 0.0, {0.0, 0.0, kWaterLevel}));
  EXPECT_TRUE(ApertureAt(face, 0.0, {kWidth, kDepth, kWaterLevel}));
  EXPECT_FALSE(ApertureAt(face, 0.0, {kWidth + 0.001, 0.1, kWaterLevel}));
  // Light must also pass the tank's open top, between the walls at z = H.
  const double rim = kHeight - kWaterLevel;
  EXPECT_TRUE(ApertureAt(face, rim, {0.1, 0.1, kHeight}));
  EXPECT_FALSE(ApertureAt(face, rim, {-0.001, 0.1, kHeight}));
  EXPECT_FALSE(ApertureAt(face, rim, {0.1, kDepth + 0.001, kHeight}));
  // Full to the brim, there is no separate opening.
  tank.water_level = kHeight;
  const FlatInterface brim = MakeInterface(tank, ViewThrough::kWaterSurface);
  for (int i = 0; i < brim.num_apertures; ++i) EXPECT_EQ(brim.apertures[i].height, 0.0);
}

}  // namespace
}  // namespace fishmocap
