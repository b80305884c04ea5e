#include "fishmocap/io/gltf_animation.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>

#include "fishmocap/io/export_test_support.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/model/fish_shape.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

TEST(WriteGltfAnimation, Nominal) {
  testing::TempDir dir;
  const FishModel model = testing::ExportedSpecies(dir.path());
  const std::vector<FishTrack> tracks = testing::SwimTracks(model, 2, 10, 3, Eigen::Vector3d::Constant(1.2));
  WriteGltfAnimation(model, tracks, {}, dir / "anim.gltf");
  std::ifstream stream(dir / "anim.gltf");
  const nlohmann::json gltf = nlohmann::json::parse(stream);
  ASSERT_EQ(gltf["animations"].size(), 2u);
  EXPECT_EQ(gltf["animations"][1]["name"], "fish_1");
  EXPECT_EQ(gltf["skins"].size(), 2u);
  EXPECT_EQ(gltf["nodes"][0]["name"], "tank");
  // One key per frame at frame / 57 s.
  const int input = gltf["animations"][0]["samplers"][0]["input"];
  EXPECT_EQ(gltf["accessors"][input]["count"], 10);
  EXPECT_NEAR(gltf["accessors"][input]["min"][0].get<double>(), 3.0 / 57.0, 1e-7);
  EXPECT_NEAR(gltf["accessors"][input]["max"][0].get<double>(), 12.0 / 57.0, 1e-7);
}

TEST(WriteGltfAnimation, RejectsBadInput) {
  testing::TempDir dir;
  const FishModel model = testing::ExportedSpecies(dir.path());
  const std::vector<FishTrack> tracks = testing::SwimTracks(model, 1, 3, 0, Eigen::Vector3d::Ones());
  EXPECT_THROW(WriteGltfAnimation(model, tracks, {}, dir / "anim.fbx"), Error);
  EXPECT_THROW(WriteGltfAnimation(model, {}, {}, dir / "anim.glb"), Error);
  EXPECT_THROW(WriteGltfAnimation(model, tracks, GltfAnimationOptions{0.0}, dir / "anim.glb"), Error);
  std::vector<FishTrack> wrong_bends = tracks;
  for (FishPose& pose : wrong_bends[0].poses) pose.bend.resize(50, 0.0);
  EXPECT_THROW(WriteGltfAnimation(model, wrong_bends, {}, dir / "anim.glb"), Error);
}

TEST(CheckRetargetCompatible, SameNamesOnly) {
  const FishModel molly = MakeSpeciesModel("sailfin_molly_male");
  EXPECT_NO_THROW(CheckRetargetCompatible(MakeSpeciesModel("sailfin_molly_female"), molly));
  FishModel renamed = molly;
  renamed.joints[2].name = "vertebra";
  EXPECT_THROW(CheckRetargetCompatible(molly, renamed), Error);
}

// The Khronos validator (npm gltf-validator) reports no error and no warning
// on one-fish and two-fish exports, binary and JSON, and on two fish of
// which one has its own shape. Skipped without node or the package.
TEST(WriteGltfAnimation, PassesKhronosValidatorWithoutWarnings) {
  testing::TempDir dir;
  const FishModel model = testing::ExportedSpecies(dir.path());
  std::string files;
  std::vector<std::string> names;
  const FishModel male = testing::ExportedSpecies(dir.path(), "sailfin_molly_male");
  for (int num_fish : {1, 2}) {
    const std::vector<FishTrack> tracks = testing::SwimTracks(model, num_fish, 30, 0, Eigen::Vector3d(1.1, 0.9, 1.05));
    for (const char* extension : {".glb", ".gltf"}) {
      const std::string path = (dir / ("anim" + std::to_string(num_fish) + extension)).string();
      WriteGltfAnimation(model, tracks, {}, path);
      files += " '" + path + "'";
      names.push_back(path);
    }
    const std::string retargeted = (dir / ("retargeted" + std::to_string(num_fish) + ".glb")).string();
    WriteGltfAnimation(male, tracks, {}, retargeted);
    files += " '" + retargeted + "'";
    names.push_back(retargeted);
  }
  FishShape shape = FishShape::Identity(model);
  shape.width.assign(kShapeStations, 0.8);
  const std::string own = (dir / "own_shape.glb").string();
  WriteGltfAnimation(model, testing::SwimTracks(model, 2, 30, 0, Eigen::Vector3d::Ones()), {}, own,
                     {{1, ApplyShape(model, shape)}});
  files += " '" + own + "'";
  names.push_back(own);
  // Every fish with its own model: the model's mesh is left out (no unused object).
  const std::string all_own = (dir / "all_own_shapes.glb").string();
  WriteGltfAnimation(model, testing::SwimTracks(model, 2, 30, 0, Eigen::Vector3d::Ones()), {}, all_own,
                     {{0, ApplyShape(model, shape)}, {1, model}});
  files += " '" + all_own + "'";
  const std::optional<int> status =
      testing::RunNodeScript("src/fishmocap/model/validate_gltf.cjs", files, dir / "report.txt");
  if (!status) GTEST_SKIP() << "node or gltf-validator is not installed";
  const std::string report = testing::ReadText(dir / "report.txt");
  std::cout << report;
  EXPECT_EQ(*status, 0) << report;
  EXPECT_NE(report.find(all_own + ": 0 errors, 0 warnings, 0 infos"), std::string::npos) << report;
  for (const std::string& name : names) {
    EXPECT_NE(report.find(name + ": 0 errors, 0 warnings"), std::string::npos) << name << "\n" << report;
  }
}

// three.js (GLTFLoader + AnimationMixer) plays the export back: skinned
// vertices at every fifth frame equal FishRig::PoseVertices at that frame's
// pose, mapped into the glTF frame, to 1e-5 m; for one and two fish, and for
// the motion retargeted onto another model with the same joints. Skipped
// without node or three.
TEST(WriteGltfAnimation, ThreeJsPlaybackMatchesRig) {
  testing::TempDir dir;
  const FishModel fitted = testing::ExportedSpecies(dir.path());
  const FishModel male = testing::ExportedSpecies(dir.path(), "sailfin_molly_male");
  // An individual's shape (track --estimate-shape's fish_0.glb).
  FishShape shape = FishShape::Identity(fitted);
  shape.height = {1.3, 1.2, 1.1, 1.0, 0.9};
  shape.width.assign(kShapeStations, 0.8);
  shape.fins.assign(shape.fins.size(), 1.25);
  const FishModel individual = ApplyShape(fitted, shape);
  // −2: two fish retargeted onto the male; −1: one fish on the individual's
  // shape; 3: three fish, fish 1 on its own model (the individual's shape).
  for (int num_fish : {1, 2, -2, -1, 3}) {
    const FishModel& model = num_fish > 0 ? fitted : num_fish == -2 ? male : individual;
    const std::map<int, FishModel> own_models =
        num_fish == 3 ? std::map<int, FishModel>{{1, individual}} : std::map<int, FishModel>{};
    const std::vector<FishTrack> tracks =
        testing::SwimTracks(fitted, std::abs(num_fish), 40, 7, Eigen::Vector3d(1.1, 0.9, 1.05));
    const std::string path = (dir / ("anim" + std::to_string(num_fish) + ".glb")).string();
    WriteGltfAnimation(model, tracks, {}, path, own_models);
    const RigOptions rig_options{int(tracks[0].poses[0].bend.size()), 0, ""};
    const FishRig model_rig(model, rig_options), individual_rig(individual, rig_options);
    nlohmann::json request = {{"model", path}, {"times", nlohmann::json::array()}};
    std::vector<int> sampled;
    for (size_t f = 0; f < tracks[0].frames.size(); f += 5) {
      sampled.push_back(int(f));
      request["times"].push_back(tracks[0].frames[f] / 57.0);
    }
    testing::WriteFile(dir / "request.json", request.dump());
    const std::optional<int> status = testing::RunNodeScript(
        "src/fishmocap/io/three_animation.mjs",
        "'" + (dir / "request.json").string() + "' '" + (dir / "result.json").string() + "'", dir / "log.txt");
    if (!status) GTEST_SKIP() << "node or three.js is not installed";
    ASSERT_EQ(*status, 0) << testing::ReadText(dir / "log.txt");
    std::ifstream stream(dir / "result.json");
    const nlohmann::json result = nlohmann::json::parse(stream);
    ASSERT_EQ(result["clips"].size(), tracks.size());
    double worst = 0.0;
    int compared = 0;
    for (size_t s = 0; s < sampled.size(); ++s) {
      for (const FishTrack& track : tracks) {
        const FishRig& rig = own_models.count(track.fish) ? individual_rig : model_rig;
        std::vector<Eigen::Vector3d> expected;
        rig.PoseVertices(track.poses[sampled[s]], &expected);
        int offset = 0;  // the groups' vertices follow each other in the model
        for (const MeshGroup& group : model.groups) {
          const std::string node = group.name + "_fish_" + std::to_string(track.fish);
          ASSERT_TRUE(result["samples"][s].contains(node)) << node;
          const std::vector<double> three = result["samples"][s][node].get<std::vector<double>>();
          for (size_t v = 0; v < three.size() / 3; ++v) {
            const Eigen::Vector3d in_world =
                GltfFromWorld().transpose() * Eigen::Vector3d(three[3 * v], three[3 * v + 1], three[3 * v + 2]);
            worst = std::max(worst, (in_world - expected[offset + v]).norm());
            ++compared;
          }
          offset += int(three.size() / 3);
        }
        EXPECT_EQ(offset, rig.num_vertices());
      }
    }
    std::cout << tracks.size() << " fish" << (num_fish < 0 ? ", retargeted" : "")
              << (own_models.empty() ? "" : ", one on its own model")
              << ": three.js AnimationMixer vs FishRig: " << compared << " vertices, max difference " << worst
              << " m\n";
    EXPECT_LT(worst, 1e-5);
  }
}

}  // namespace
}  // namespace fishmocap
