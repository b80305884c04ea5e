#include "fishmocap/io/export_runs.h"

#include <gtest/gtest.h>

#include <fstream>

#include "fishmocap/io/export_test_support.h"
#include "fishmocap/io/viewer_page.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

int CountLines(const std::filesystem::path& path) {
  std::ifstream stream(path);
  int lines = 0;
  for (std::string line; std::getline(stream, line);) ++lines;
  return lines;
}

// A dataset folder as `synth` writes it: scene.json and model.glb, and the
// result files in gt/ (two fish, 30 frames from frame 2).
class ResultFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    std::filesystem::copy_file(testing::SourceDir() / "tests/data/valid-two-cameras.json", dir_ / "scene.json");
    WriteGltf(MakeSpeciesModel("sailfin_molly_female"), dir_ / "model.glb");
    const FishModel model = ReadGltf(dir_ / "model.glb");
    const FishRig rig(model, RigOptions{int(FishRig(model).chain().size()) - 1, 0, ""});
    std::vector<FishFrameParams> params;
    std::vector<JointPosition> joints;
    for (const FishTrack& track : testing::SwimTracks(model, 2, 30, 2, Eigen::Vector3d::Constant(1.1))) {
      for (size_t f = 0; f < track.frames.size(); ++f) {
        params.push_back({track.frames[f], track.fish, track.poses[f], 0.0, 0, TrackStatus::kGroundTruth});
        const std::vector<Eigen::Vector3d> positions = rig.JointPositions(track.poses[f]);
        for (size_t j = 0; j < positions.size(); ++j) {
          joints.push_back({track.frames[f], track.fish, model.joints[j].name, positions[j]});
        }
      }
    }
    std::filesystem::create_directory(dir_ / "gt");
    WriteParamsCsv(dir_ / "gt" / "params.csv", params);
    WriteJointsCsv(dir_ / "gt" / "joints.csv", joints);
  }
  testing::TempDir dir_;
};

TEST_F(ResultFolder, Nominal) {
  const std::filesystem::path result = dir_ / "gt";
  RunExportGltf({result, dir_ / "anim.glb", "", "", 57.0});
  EXPECT_GT(std::filesystem::file_size(dir_ / "anim.glb"), 10000u);
  RunExportGltf({result, dir_ / "retargeted.gltf", "", "sailfin_molly_male", 57.0});
  EXPECT_TRUE(std::filesystem::exists(dir_ / "retargeted.gltf"));
  RunExportBvh({result, dir_ / "anim.bvh", "", 1, 57.0});
  EXPECT_TRUE(std::filesystem::exists(dir_ / "anim.bvh"));
  RunExportKinematics({result, dir_ / "kinematics.csv", "", {}});
  EXPECT_EQ(CountLines(dir_ / "kinematics.csv"), 1 + 2 * 30);
  if (std::filesystem::exists(DefaultThreeBuildDir() / "three.module.js")) {
    RunView({result, dir_ / "view.html", "", "", result, "", 57.0});
    EXPECT_GT(std::filesystem::file_size(dir_ / "view.html"), 1000000u);
  }
}

// A model file written snout +x, up +z exports, with its axes given, the
// same animation as the same model in glTF's axes; without them, another.
TEST_F(ResultFolder, ModelAxesAreRead) {
  const std::filesystem::path result = dir_ / "gt";
  const FishModel model = ReadGltf(dir_ / "model.glb");
  std::filesystem::create_directories(dir_ / "default");
  std::filesystem::create_directories(dir_ / "xz");
  WriteGltf(model, dir_ / "default" / "fish.glb");
  const AxisConvention x_forward_z_up{"+x", "+z"};
  WriteGltf(model, dir_ / "xz" / "fish.glb", x_forward_z_up);
  ExportGltfRun reference{result, dir_ / "reference.glb", (dir_ / "default" / "fish.glb").string(), "", 57.0};
  RunExportGltf(reference);
  ExportGltfRun with_axes{result, dir_ / "with_axes.glb", (dir_ / "xz" / "fish.glb").string(), "", 57.0};
  with_axes.model_axes = x_forward_z_up;
  RunExportGltf(with_axes);
  ExportGltfRun without_axes = with_axes;
  without_axes.output = dir_ / "without_axes.glb";
  without_axes.model_axes = AxisConvention();
  RunExportGltf(without_axes);
  EXPECT_EQ(testing::ReadText(dir_ / "reference.glb"), testing::ReadText(dir_ / "with_axes.glb"));
  EXPECT_NE(testing::ReadText(dir_ / "reference.glb"), testing::ReadText(dir_ / "without_axes.glb"));
}

// The offsets (joint rest positions, metres) of a BVH file's joints, in file order.
std::vector<Eigen::Vector3d> BvhOffsets(const std::filesystem::path& path) {
  std::ifstream stream(path);
  std::vector<Eigen::Vector3d> offsets;
  for (std::string word; stream >> word;) {
    if (word != "OFFSET") continue;
    Eigen::Vector3d offset;
    stream >> offset.x() >> offset.y() >> offset.z();
    offsets.push_back(offset);
  }
  return offsets;
}

// A fish with its own model in the folder (gt/fish_1.glb, here the model at
// 1.5 times its size) is exported on it, unless --model names another.
TEST_F(ResultFolder, AFishWithItsOwnModelIsExportedOnIt) {
  const std::filesystem::path result = dir_ / "gt";
  RunExportGltf({result, dir_ / "shared.glb", "", "", 57.0});
  RunExportBvh({result, dir_ / "shared.bvh", "", 1, 57.0});
  FishModel own = ReadGltf(dir_ / "model.glb");
  ScaleModel(1.5, &own);
  WriteGltf(own, result / "fish_1.glb");
  RunExportGltf({result, dir_ / "own.glb", "", "", 57.0});
  RunExportBvh({result, dir_ / "own.bvh", "", 1, 57.0});
  RunExportBvh({result, dir_ / "given.bvh", (dir_ / "model.glb").string(), 1, 57.0});
  RunExportBvh({result, dir_ / "fish0.bvh", "", 0, 57.0});
  EXPECT_GT(std::filesystem::file_size(dir_ / "own.glb"), std::filesystem::file_size(dir_ / "shared.glb") + 10000u);
  const std::vector<Eigen::Vector3d> shared = BvhOffsets(dir_ / "shared.bvh"), mine = BvhOffsets(dir_ / "own.bvh");
  ASSERT_EQ(shared.size(), mine.size());
  ASSERT_GT(shared.size(), 2u);
  for (size_t j = 1; j < shared.size(); ++j) EXPECT_LT((mine[j] - 1.5 * shared[j]).norm(), 1e-5) << "joint " << j;
  EXPECT_EQ(testing::ReadText(dir_ / "given.bvh"), testing::ReadText(dir_ / "shared.bvh"));
  EXPECT_EQ(BvhOffsets(dir_ / "fish0.bvh"), shared);
}

TEST_F(ResultFolder, MissingInputsAreErrors) {
  const std::filesystem::path result = dir_ / "gt";
  EXPECT_THROW(RunExportBvh({result, dir_ / "anim.bvh", "", 7, 57.0}), Error);  // no fish 7
  std::filesystem::remove(dir_ / "model.glb");
  EXPECT_THROW(RunExportGltf({result, dir_ / "anim.glb", "", "", 57.0}), Error);
  EXPECT_NO_THROW(RunExportKinematics({result, dir_ / "kinematics.csv", "", {}}));  // file order
  std::filesystem::remove(dir_ / "scene.json");
  EXPECT_THROW(RunView({result, dir_ / "view.html", "", "", "", "", 57.0}), Error);
}

}  // namespace
}  // namespace fishmocap
