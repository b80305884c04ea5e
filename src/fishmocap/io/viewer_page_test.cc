#include "fishmocap/io/viewer_page.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "fishmocap/io/export_test_support.h"
#include "fishmocap/io/kinematics.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/model/fish_shape.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// The text between `open` and the next "</script>".
std::string ScriptAfter(const std::string& page, const std::string& open) {
  const size_t begin = page.find(open);
  if (begin == std::string::npos) return "";
  const size_t start = begin + open.size();
  return page.substr(start, page.find("</script>", start) - start);
}

// The JSON chunk of a base64 .glb (RFC 4648 base64; glTF 2.0's binary
// layout: a 12-byte header, then the JSON chunk's length, type and text).
nlohmann::json GlbJson(const std::string& base64) {
  const std::string alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string bytes;
  unsigned bits = 0;
  int count = 0;
  for (const char c : base64) {
    const size_t value = alphabet.find(c);
    if (value == std::string::npos) continue;  // padding
    bits = (bits << 6) | unsigned(value);
    count += 6;
    if (count >= 8) {
      count -= 8;
      bytes.push_back(char((bits >> count) & 0xff));
    }
  }
  if (bytes.size() < 20) return nullptr;
  uint32_t length = 0;
  for (int i = 3; i >= 0; --i) length = (length << 8) | uint8_t(bytes[size_t(12 + i)]);
  return nlohmann::json::parse(bytes.substr(20, length));
}

ViewerOptions Options() {
  ViewerOptions options;
  options.three_build_dir = DefaultThreeBuildDir();
  return options;
}

TEST(DefaultThreeBuildDir, IsTheBuildFoldersLinkToTheSourceTreesThreeJs) {
  const std::filesystem::path package = testing::SourceDir() / "node_modules/three/build";
  if (!std::filesystem::exists(package / "three.module.js")) GTEST_SKIP() << "three.js is not installed";
  const char* given = std::getenv("FISHMOCAP_THREE_DIR");
  const std::string saved = given ? given : "";
  unsetenv("FISHMOCAP_THREE_DIR");
  const std::filesystem::path found = DefaultThreeBuildDir();
  if (given) setenv("FISHMOCAP_THREE_DIR", saved.c_str(), 1);
  // This test runs from the build folder, whose share/fishmocap/three links to node_modules/three.
  ASSERT_FALSE(found.empty());
  EXPECT_EQ(std::filesystem::canonical(found), std::filesystem::canonical(package));
}

TEST(DefaultThreeBuildDir, TheEnvironmentVariableComesFirst) {
  const char* given = std::getenv("FISHMOCAP_THREE_DIR");
  const std::string saved = given ? given : "";
  setenv("FISHMOCAP_THREE_DIR", "/some/three/build", 1);
  const std::filesystem::path found = DefaultThreeBuildDir();
  if (given) {
    setenv("FISHMOCAP_THREE_DIR", saved.c_str(), 1);
  } else {
    unsetenv("FISHMOCAP_THREE_DIR");
  }
  EXPECT_EQ(found, std::filesystem::path("/some/three/build"));
}

TEST(WriteViewerPage, Nominal) {
  if (!std::filesystem::exists(DefaultThreeBuildDir() / "three.module.js")) GTEST_SKIP() << "three.js is not installed";
  testing::TempDir dir;
  const FishModel model = MakeSpeciesModel("guppy");
  const Scene scene = ReadScene(testing::SourceDir() / "tests/data/valid-two-cameras.json");
  WriteViewerPage(scene, testing::ViewerFishWithRows(model, 2, 12), testing::ViewerFishWithRows(model, 1, 12),
                  Options(), dir / "view.html", &model);
  const std::string page = testing::ReadText(dir / "view.html");
  // The animated meshes: GLTFLoader is inline and the fish and ground truth are embedded .glb files.
  EXPECT_NE(ScriptAfter(page, "<script id=\"three-gltf-loader\" type=\"text/plain\">").find("class GLTFLoader"),
            std::string::npos);
  EXPECT_EQ(ScriptAfter(page, "<script id=\"fish-glb\" type=\"application/octet-stream\">").substr(0, 6),
            "Z2xURg");  // base64 of "glTF"
  EXPECT_EQ(ScriptAfter(page, "<script id=\"ground-truth-glb\" type=\"application/octet-stream\">").substr(0, 6),
            "Z2xURg");
  // Self-contained: three.js is inline and nothing is loaded from elsewhere.
  EXPECT_NE(ScriptAfter(page, "<script id=\"three-core\" type=\"text/plain\">").find("Three.js Authors"),
            std::string::npos);
  EXPECT_NE(ScriptAfter(page, "<script id=\"three-module\" type=\"text/plain\">").find("WebGLRenderer"),
            std::string::npos);
  EXPECT_EQ(page.find(" src="), std::string::npos);
  EXPECT_EQ(page.find(" href="), std::string::npos);
  const nlohmann::json data =
      nlohmann::json::parse(ScriptAfter(page, "<script id=\"fishmocap-data\" type=\"application/json\">"));
  EXPECT_DOUBLE_EQ(data["scene"]["water_level"].get<double>(), scene.tank.water_level);
  ASSERT_EQ(data["scene"]["cameras"].size(), 2u);
  ASSERT_EQ(data["fish"].size(), 2u);
  EXPECT_EQ(data["ground_truth"].size(), 1u);
  EXPECT_EQ(data["fish"][1]["frames"][0], 5);
  EXPECT_EQ(data["fish"][0]["parents"][1], 0);
  EXPECT_EQ(data["fish"][0]["status"]["5"][0], "gt");
  EXPECT_TRUE(data["mesh"].get<bool>());
  EXPECT_TRUE(data["fish"][1]["mesh"].get<bool>());
  EXPECT_TRUE(data["ground_truth"][0]["mesh"].get<bool>());
  // The front camera's centre is at (0.13, −0.31, 0.085) m (docs/file-formats.md).
  const std::vector<double> centre = data["scene"]["cameras"][0]["centre"];
  EXPECT_NEAR(centre[0], 0.13, 1e-9);
  EXPECT_NEAR(centre[1], -0.31, 1e-9);
  EXPECT_NEAR(centre[2], 0.085, 1e-9);
}

// A fish with its own model (track --estimate-shape's fish_<id>.glb) is
// drawn with that model's mesh: the embedded animation holds it beside the
// page model's, which the other fish is drawn with.
TEST(WriteViewerPage, DrawsAFishWithItsOwnModel) {
  if (!std::filesystem::exists(DefaultThreeBuildDir() / "three.module.js")) GTEST_SKIP() << "three.js is not installed";
  testing::TempDir dir;
  const FishModel model = MakeSpeciesModel("guppy");
  const Scene scene = ReadScene(testing::SourceDir() / "tests/data/valid-two-cameras.json");
  std::vector<ViewerFish> fish = testing::ViewerFishWithRows(model, 2, 12);
  const auto meshes_of_page = [&] {
    WriteViewerPage(scene, fish, {}, Options(), dir / "view.html", &model);
    const nlohmann::json glb = GlbJson(ScriptAfter(testing::ReadText(dir / "view.html"),
                                                   "<script id=\"fish-glb\" type=\"application/octet-stream\">"));
    return glb.is_object() ? glb["meshes"].size() : size_t(0);
  };
  const size_t one_model = meshes_of_page();  // a mesh per mesh group
  ASSERT_GT(one_model, 0u);
  FishShape narrower = FishShape::Identity(model);
  narrower.width.assign(kShapeStations, 0.8);
  fish[1].own_model = ApplyShape(model, narrower);
  EXPECT_EQ(meshes_of_page(), 2 * one_model);
}

// Without a model, or with poses that do not fit it, the page draws
// skeletons and says why.
TEST(WriteViewerPage, FallsBackToSkeletons) {
  if (!std::filesystem::exists(DefaultThreeBuildDir() / "three.module.js")) GTEST_SKIP() << "three.js is not installed";
  testing::TempDir dir;
  const FishModel model = MakeSpeciesModel("guppy");
  const std::string data_open = "<script id=\"fishmocap-data\" type=\"application/json\">";
  WriteViewerPage(Scene{}, testing::ViewerFishWithRows(model, 1, 12), {}, Options(), dir / "view.html");
  std::string page = testing::ReadText(dir / "view.html");
  nlohmann::json data = nlohmann::json::parse(ScriptAfter(page, data_open));
  EXPECT_FALSE(data["mesh"].get<bool>());
  EXPECT_FALSE(data["fish"][0]["mesh"].get<bool>());
  EXPECT_NE(data["drawing_note"].get<std::string>().find("no model"), std::string::npos);
  EXPECT_EQ(page.find("id=\"fish-glb\""), std::string::npos);
  EXPECT_EQ(page.find("id=\"three-gltf-loader\""), std::string::npos);

  std::vector<ViewerFish> fish = testing::ViewerFishWithRows(model, 1, 12);
  fish[0].params.poses[0].bend.push_back(0.0);  // one bend value more than the other frames
  WriteViewerPage(Scene{}, fish, {}, Options(), dir / "view.html", &model);
  page = testing::ReadText(dir / "view.html");
  data = nlohmann::json::parse(ScriptAfter(page, data_open));
  EXPECT_FALSE(data["mesh"].get<bool>());
  EXPECT_NE(data["drawing_note"].get<std::string>().find("do not fit"), std::string::npos);
  EXPECT_EQ(page.find("id=\"fish-glb\""), std::string::npos);
}

// The page's own module script and the plots' module are valid JavaScript (node --check). Skipped
// without node.
TEST(WriteViewerPage, ScriptParses) {
  if (!std::filesystem::exists(DefaultThreeBuildDir() / "three.module.js")) GTEST_SKIP() << "three.js is not installed";
  if (std::system("node --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "node is not installed";
  testing::TempDir dir;
  const FishModel model = MakeSpeciesModel("guppy");
  WriteViewerPage(Scene{}, testing::ViewerFishWithRows(model, 1, 12), {}, Options(), dir / "view.html");
  const std::string page = testing::ReadText(dir / "view.html");
  testing::WriteFile(dir / "page.mjs", ScriptAfter(page, "<script type=\"module\">"));
  EXPECT_EQ(std::system(("node --check '" + (dir / "page.mjs").string() + "'").c_str()), 0);
  testing::WriteFile(dir / "plots.mjs", ScriptAfter(page, "<script id=\"fishmocap-plots\" type=\"text/plain\">"));
  EXPECT_EQ(std::system(("node --check '" + (dir / "plots.mjs").string() + "'").c_str()), 0);
}

// Headless Chromium (npm playwright-core driving the system's chromium) loads
// the page with no console error, draws the fish as animated meshes, and
// fish 0's mesh is drawn where the scene puts it: with the skeleton overlay
// off, around the head's projection through the page's camera there are
// fish-coloured pixels at that frame, more than when the page shows a frame
// at which the fish is elsewhere (the mesh follows the animation). Skipped without node,
// playwright-core or chromium.
TEST(WriteViewerPage, LoadsInHeadlessChromium) {
  if (!std::filesystem::exists(DefaultThreeBuildDir() / "three.module.js")) GTEST_SKIP() << "three.js is not installed";
  testing::TempDir dir;
  const FishModel model = MakeSpeciesModel("sailfin_molly_female");
  const Scene scene = ReadScene(testing::SourceDir() / "tests/data/valid-two-cameras.json");
  std::vector<ViewerFish> fish = testing::ViewerFishWithRows(model, 2, 12);
  // Fish 0 jumps 4 cm along +x from its fifth frame on, so its first and last frames put the head apart.
  const int jump_index = 4;
  for (size_t f = jump_index; f < fish[0].joints.positions.size(); ++f) {
    for (Eigen::Vector3d& joint : fish[0].joints.positions[f]) joint.x() += 0.04;
    fish[0].params.poses[f].root_position.x() += 0.04;
  }
  WriteViewerPage(scene, fish, {}, Options(), dir / "view.html", &model);
  const int frame = fish[0].joints.frames[0];
  const Eigen::Vector3d head = fish[0].joints.positions[0][0];
  const nlohmann::json request = {{"page", (dir / "view.html").string()},
                                  {"point", {head.x(), head.y(), head.z()}},
                                  {"frame", frame},
                                  {"other_frame", fish[0].joints.frames.back()},
                                  {"screenshot", (dir / "view.png").string()}};
  testing::WriteFile(dir / "request.json", request.dump());
  const std::optional<int> status = testing::RunNodeScript(
      "src/fishmocap/io/view_page_chromium.mjs",
      "'" + (dir / "request.json").string() + "' '" + (dir / "result.json").string() + "'", dir / "log.txt");
  if (!status) GTEST_SKIP() << "node, playwright-core or chromium is not installed";
  ASSERT_EQ(*status, 0) << testing::ReadText(dir / "log.txt");
  const nlohmann::json result = nlohmann::json::parse(testing::ReadText(dir / "result.json"));
  std::cout << "chromium: " << result.dump() << "\n";
  if (const char* keep = std::getenv("FISHMOCAP_KEEP_SCREENSHOT")) {
    std::filesystem::copy_file(dir / "view.png", keep, std::filesystem::copy_options::overwrite_existing);
  }
  EXPECT_TRUE(result["errors"].empty()) << result["errors"].dump();
  EXPECT_EQ(result["drawing"], "mesh");
  EXPECT_GE(result["mesh_count"].get<int>(), 1);
  const double u = result["pixel"][0], v = result["pixel"][1];
  EXPECT_GT(u, 0.0);
  EXPECT_LT(u, result["size"][0].get<double>());
  EXPECT_GT(v, 0.0);
  EXPECT_LT(v, result["size"][1].get<double>());
  EXPECT_GE(result["near"][0].get<int>(), 20);
  EXPECT_GE(result["near"][0].get<int>(), result["near"][1].get<int>() + 10);
}

// The motion plots in headless Chromium: no request leaves the page, the
// plotted kinematics are kinematics.csv's (the same ComputeKinematics at the
// page's rate on the model's chain) to its print precision, the slider, the
// plots' cursor and the page agree on a frame set by the page's controls and
// on the frame of a click on a plot, and the trails reach 2 s around the
// shown frame. Skipped without node, playwright-core or chromium.
TEST(WriteViewerPage, PlotsInHeadlessChromium) {
  if (!std::filesystem::exists(DefaultThreeBuildDir() / "three.module.js")) GTEST_SKIP() << "three.js is not installed";
  testing::TempDir dir;
  const FishModel model = MakeSpeciesModel("sailfin_molly_female");
  const Scene scene = ReadScene(testing::SourceDir() / "tests/data/valid-two-cameras.json");
  const std::vector<ViewerFish> fish = testing::ViewerFishWithRows(model, 2, 300);
  WriteViewerPage(scene, fish, {}, Options(), dir / "view.html", &model);
  const std::optional<nlohmann::json> result = testing::CheckPlotsPage(dir / "view.html", fish, KinematicsChain(&model),
                                                                       scene.tank.water_level, 150, 40, dir.path());
  if (!result) GTEST_SKIP() << "node, playwright-core or chromium is not installed";
  if (result->empty()) return;
  // Frame 150 is index 145; 2 s at 57 frames/s is 114 frames.
  const nlohmann::json& trail = (*result)["trails"][0];
  EXPECT_EQ(trail["past"], nlohmann::json::array({31, 115}));
  EXPECT_EQ(trail["future"], nlohmann::json::array({145, 115}));
  // The σ rows hold params.csv's σ in mm.
  for (const nlohmann::json& row : (*result)["rows"]) {
    if (row["key"] != "sigma_x_mm,sigma_y_mm,sigma_z_mm") continue;
    EXPECT_DOUBLE_EQ(row["series"][2]["value"][20].get<double>(), 3.0 * (1 + 20 % 3));
    EXPECT_TRUE(row["series"][2]["value"][21].is_null());
  }
}

TEST(WriteViewerPage, RejectsBadInput) {
  testing::TempDir dir;
  const FishModel model = MakeSpeciesModel("guppy");
  ViewerOptions options;
  options.three_build_dir = dir.path();
  EXPECT_THROW(WriteViewerPage(Scene{}, testing::ViewerFishWithRows(model, 1, 12), {}, options, dir / "view.html"),
               Error);
  if (!std::filesystem::exists(DefaultThreeBuildDir() / "three.module.js")) return;
  EXPECT_THROW(WriteViewerPage(Scene{}, {}, {}, Options(), dir / "view.html"), Error);
  ViewerOptions bad_fps = Options();
  bad_fps.fps = 0.0;
  EXPECT_THROW(WriteViewerPage(Scene{}, testing::ViewerFishWithRows(model, 1, 12), {}, bad_fps, dir / "view.html"),
               Error);
}

TEST(ParentsFromModel, MapsNamesToFileOrder) {
  const FishModel model = MakeSpeciesModel("guppy");
  const std::vector<std::string> names = {model.joints[2].name, model.joints[0].name, "fin", model.joints[1].name};
  EXPECT_EQ(ParentsFromModel(model, names), (std::vector<int>{3, -1, -1, 1}));
}

}  // namespace
}  // namespace fishmocap
