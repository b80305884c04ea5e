#include "fishmocap/scene/tank_points.h"

#include <gtest/gtest.h>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

std::string ErrorOf(const std::string& json) {
  try {
    ParseTankPointPicks(json, "points.json");
  } catch (const Error& error) {
    return error.what();
  }
  return "";
}

// The corners sit where docs/conventions.md puts the inner box, the floor's
// under water and the rim's in air.
TEST(TankCorners, AreTheInnerBoxCorners) {
  Tank tank;
  tank.inner_size = Eigen::Vector3d(0.3, 0.2, 0.1);
  tank.water_level = 0.08;
  const std::vector<TankCorner> corners = TankCorners(tank);
  ASSERT_EQ(corners.size(), 8u);
  EXPECT_EQ(corners[0].name, "floor_front_left");
  EXPECT_EQ(corners[0].point_in_world, Eigen::Vector3d(0, 0, 0));
  EXPECT_EQ(corners[2].name, "floor_back_right");
  EXPECT_EQ(corners[2].point_in_world, Eigen::Vector3d(0.3, 0.2, 0));
  EXPECT_EQ(corners[5].name, "rim_front_right");
  EXPECT_EQ(corners[5].point_in_world, Eigen::Vector3d(0.3, 0, 0.1));
  for (int i = 0; i < 8; ++i) EXPECT_EQ(corners[i].under_water, i < 4) << corners[i].name;
}

TEST(TankPointPicks, RoundTripsAndKeepsTheCornerOrder) {
  const TankPointPicks picks = ParseTankPointPicks(
      R"({"format": "fishmocap-tank-points/1", "image": "top.png", "width": 100, "height": 80,
          "points": {"rim_back_left": [3.25, 4], "floor_front_left": [10, 20.5]}})",
      "points.json");
  EXPECT_EQ(picks.image, "top.png");
  ASSERT_EQ(picks.points.size(), 2u);
  EXPECT_EQ(picks.points[0].name, "floor_front_left");
  EXPECT_EQ(picks.points[1].pixel, Eigen::Vector2d(3.25, 4));
  const TankPointPicks again = ParseTankPointPicks(TankPointPicksToJson(picks), "again");
  EXPECT_EQ(again.width, 100);
  EXPECT_EQ(again.points[0].pixel, picks.points[0].pixel);
}

TEST(TankPointPicks, NamesTheFieldOfEveryProblem) {
  const std::string head = R"({"format": "fishmocap-tank-points/1", "width": 100, "height": 80, "points": )";
  EXPECT_NE(ErrorOf("{").find("points.json: not JSON"), std::string::npos);
  EXPECT_NE(ErrorOf(R"({"format": "x"})").find("points.json: format"), std::string::npos);
  EXPECT_NE(ErrorOf(R"({"format": "fishmocap-tank-points/1", "width": 0, "height": 5, "points": {}})").find("width"),
            std::string::npos);
  EXPECT_NE(ErrorOf(head + R"({"floor_middle": [1, 2]}})").find("points.floor_middle: unknown tank point"),
            std::string::npos);
  EXPECT_NE(ErrorOf(head + R"({"rim_front_left": [1]}})").find("points.rim_front_left: expected [u, v]"),
            std::string::npos);
  EXPECT_NE(ErrorOf(head + R"({"rim_front_left": [100, 2]}})").find("outside the 100x80 image"), std::string::npos);
}

}  // namespace
}  // namespace fishmocap
