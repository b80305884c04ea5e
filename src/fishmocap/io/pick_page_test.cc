#include "fishmocap/io/pick_page.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "fishmocap/io/export_test_support.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// A gray ramp, so that any image of the right size will do.
Image8 Ramp(int width, int height) {
  Image8 image(width, height, 1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) image.At(x, y) = static_cast<uint8_t>((x + 2 * y) % 256);
  }
  return image;
}

// Headless Chromium picks six corners at fractional pixels, zoomed to 8
// screen pixels per image pixel, and saves the file: it is a valid
// fishmocap-tank-points/1 file of the image's size holding each corner
// within 1/16 px (a screen pixel at that zoom is 1/8 px) of where it was
// clicked, and the page logs no error. Skipped without node, playwright-core
// or chromium.
TEST(WritePickPage, PicksCornersInHeadlessChromium) {
  testing::TempDir dir;
  Tank tank;
  WritePickPage(Ramp(640, 480), "frame.png", TankCorners(tank), {}, dir / "pick.html");
  const std::vector<std::pair<std::string, Eigen::Vector2d>> clicks = {
      {"floor_front_left", {12.3, 400.7}}, {"floor_front_right", {610.55, 401.2}}, {"floor_back_right", {590.1, 30.9}},
      {"rim_front_left", {2.4, 470.35}},   {"rim_back_right", {630.8, 5.05}},      {"rim_back_left", {0.2, 3.6}}};
  nlohmann::json click_list = nlohmann::json::array();
  for (const auto& [name, pixel] : clicks) click_list.push_back({{"name", name}, {"pixel", {pixel.x(), pixel.y()}}});
  const nlohmann::json request = {{"page", (dir / "pick.html").string()},
                                  {"zoom", 8.0},
                                  {"clicks", click_list},
                                  {"download", (dir / "points.json").string()}};
  testing::WriteFile(dir / "request.json", request.dump());
  const std::optional<int> status = testing::RunNodeScript(
      "src/fishmocap/io/pick_page_chromium.mjs",
      "'" + (dir / "request.json").string() + "' '" + (dir / "result.json").string() + "'", dir / "log.txt");
  if (!status) GTEST_SKIP() << "node, playwright-core or chromium is not installed";
  ASSERT_EQ(*status, 0) << testing::ReadText(dir / "log.txt");
  const nlohmann::json result = nlohmann::json::parse(testing::ReadText(dir / "result.json"));
  EXPECT_TRUE(result["errors"].empty()) << result["errors"].dump();
  ASSERT_TRUE(result["saved"].get<bool>());
  const TankPointPicks picks = ReadTankPointPicks(dir / "points.json");
  EXPECT_EQ(picks.image, "frame.png");
  EXPECT_EQ(picks.width, 640);
  EXPECT_EQ(picks.height, 480);
  ASSERT_EQ(picks.points.size(), clicks.size());
  for (const auto& [name, pixel] : clicks) {
    const auto found = std::find_if(picks.points.begin(), picks.points.end(),
                                    [&](const TankPointPick& pick) { return pick.name == name; });
    ASSERT_NE(found, picks.points.end()) << name;
    EXPECT_LT((found->pixel - pixel).cwiseAbs().maxCoeff(), 1.0 / 16) << name << ": " << found->pixel.transpose();
  }
}

// The page embeds the image and the corner list, and starts from given picks.
TEST(WritePickPage, EmbedsImageCornersAndStartingPicks) {
  testing::TempDir dir;
  TankPointPicks start;
  start.points = {{"rim_front_left", {3.5, 4.25}}};
  WritePickPage(Ramp(64, 48), "a</script>.png", TankCorners(Tank{}), start, dir / "pick.html");
  const std::string page = testing::ReadText(dir / "pick.html");
  EXPECT_NE(page.find("data:image/png;base64,iVBORw0KGgo"), std::string::npos);  // the PNG signature
  EXPECT_NE(page.find("\"floor_back_left\""), std::string::npos);
  EXPECT_NE(page.find("\"rim_front_left\":[3.5,4.25]"), std::string::npos);
  EXPECT_EQ(page.find("a</script>"), std::string::npos);  // a name cannot end the script element
  EXPECT_THROW(WritePickPage(Image8(), "x", TankCorners(Tank{}), {}, dir / "empty.html"), Error);
}

}  // namespace
}  // namespace fishmocap
