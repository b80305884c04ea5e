#include "fishmocap/pipeline/synth_dataset.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>

#include "fishmocap/imaging/image_io.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/model/fish_shape.h"
#include "fishmocap/model/model_info.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

SynthOptions SmallOptions(int frames) {
  SynthOptions options;
  options.preset = "paper-dataset-1-small";
  options.frames = frames;
  options.images = false;
  options.quiet = true;
  return options;
}

// Ground-truth consistency: every joint of the ground truth projects (by the
// exact forward model) inside, or within 1 px of, its fish's ray-traced mask in
// every camera that sees it. The mask and the projection are computed
// independently, so this checks the dataset writer end to end.
TEST(WriteSyntheticDataset, Nominal) {
  testing::TempDir dir;
  const SynthSummary summary = WriteSyntheticDataset(SmallOptions(12), dir.path());
  EXPECT_EQ(summary.num_frames, 12);
  const Scene scene = ReadScene(dir / "scene.json");
  const std::vector<JointPosition> joints = ReadJointsCsv(dir / "gt" / "joints.csv");
  const std::vector<FishFrameParams> params = ReadParamsCsv(dir / "gt" / "params.csv");
  ASSERT_FALSE(joints.empty());
  EXPECT_EQ(params.front().frame, 3) << "the small preset starts with 3 fish-free frames";
  EXPECT_EQ(params.size(), 9u);
  int checked = 0;
  for (int index = 0; index < static_cast<int>(scene.cameras.size()); ++index) {
    const RefractiveCamera camera = scene.MakeRefractiveCamera(index);
    std::map<int, Image8> masks;
    for (const JointPosition& joint : joints) {
      Eigen::Vector2d pixel;
      if (camera.Project(joint.position, RefractionMethod::kExact, &pixel) != Visibility::kOk) continue;
      char name[32];
      std::snprintf(name, sizeof(name), "%06d.png", joint.frame);
      if (!masks.count(joint.frame)) {
        masks[joint.frame] =
            ReadImage(dir / "masks_per_fish" / scene.cameras[index].name / std::to_string(joint.fish) / name, 1);
      }
      const Image8& mask = masks[joint.frame];
      // Inside, or a mask pixel within 1 px.
      bool near = false;
      for (int dv = -1; dv <= 1 && !near; ++dv) {
        for (int du = -1; du <= 1 && !near; ++du) {
          const int u = static_cast<int>(std::round(pixel.x())) + du, v = static_cast<int>(std::round(pixel.y())) + dv;
          near = u >= 0 && v >= 0 && u < mask.width && v < mask.height && mask.At(u, v) > 0 &&
                 (Eigen::Vector2d(u, v) - pixel).norm() <= 1.0 + 0.5 * std::sqrt(2.0);
        }
      }
      EXPECT_TRUE(near) << scene.cameras[index].name << " frame " << joint.frame << " joint " << joint.joint;
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
  // Fish-free leading frames have empty masks.
  const Image8 empty = ReadImage(dir / "masks" / "front" / "000000.png", 1);
  for (uint8_t value : empty.data) ASSERT_EQ(value, 0);
}

// --fish-shape: fish 1 of paper-dataset-2-small is an individual, written as
// gt/fish_1.glb, whose body profile and fins measured over model.glb's are
// the factors given; the ground truth's joints of each fish are its own
// model's (the skeleton is the template's: they coincide at one pose), and
// fish 1's masks, with a thicker body and larger fins, cover more pixels.
TEST(WriteSyntheticDataset, FishShapesMakeIndividuals) {
  testing::TempDir plain, shaped;
  SynthOptions options = SmallOptions(6);
  options.preset = "paper-dataset-2-small";
  WriteSyntheticDataset(options, plain.path());
  options.fish_shapes[1] = {1.2, 1.1, 1.3};
  WriteSyntheticDataset(options, shaped.path());
  EXPECT_FALSE(std::filesystem::exists(shaped / "gt" / "fish_0.glb"));
  const FishModel model = LoadModel((shaped / "model.glb").string());
  const FishModel individual = LoadModel((shaped / "gt" / "fish_1.glb").string());
  const BodyProfile template_profile = MeasureBodyProfile(model), profile = MeasureBodyProfile(individual);
  for (int k = 0; k < kShapeStations; ++k) {
    EXPECT_NEAR(profile.height[size_t(k)] / template_profile.height[size_t(k)], 1.2, 0.02) << "station " << k;
    EXPECT_NEAR(profile.width[size_t(k)] / template_profile.width[size_t(k)], 1.1, 0.02) << "station " << k;
  }
  for (const std::string& fin : FishShape::Identity(model).fin_groups) {
    EXPECT_NEAR(FinExtent(individual, fin) / FinExtent(model, fin), 1.3, 0.02) << fin;
  }
  EXPECT_EQ(testing::ReadText(plain / "gt" / "joints.csv"), testing::ReadText(shaped / "gt" / "joints.csv"));
  auto covered = [](const testing::TempDir& dir, int fish) {
    const Image8 mask = ReadImage(dir / "masks_per_fish" / "top" / std::to_string(fish) / "000005.png", 1);
    return std::count_if(mask.data.begin(), mask.data.end(), [](uint8_t value) { return value != 0; });
  };
  EXPECT_EQ(covered(plain, 0), covered(shaped, 0));
  EXPECT_GT(covered(shaped, 1), covered(plain, 1) * 1.05);
  options.fish_shapes[2] = {1.0, 1.0, 1.0};
  testing::TempDir beyond;
  EXPECT_THROW(WriteSyntheticDataset(options, beyond.path()), fishmocap::Error);  // the preset has 2 fish
  options.fish_shapes.erase(2);
  options.fish_shapes[1].width = 0.0;
  EXPECT_THROW(WriteSyntheticDataset(options, beyond.path()), fishmocap::Error);
}

TEST(WriteSyntheticDataset, DeterministicForASeedAndThreadCount) {
  testing::TempDir a, b;
  SynthOptions options = SmallOptions(6);
  WriteSyntheticDataset(options, a.path());
  options.num_threads = 1;
  WriteSyntheticDataset(options, b.path());
  EXPECT_EQ(testing::ReadText(a / "gt" / "params.csv"), testing::ReadText(b / "gt" / "params.csv"));
  EXPECT_EQ(testing::ReadText(a / "masks" / "top" / "000005.png"), testing::ReadText(b / "masks" / "top" / "000005.png"));
  options.seed = 2;
  testing::TempDir c;
  WriteSyntheticDataset(options, c.path());
  EXPECT_NE(testing::ReadText(a / "gt" / "params.csv"), testing::ReadText(c / "gt" / "params.csv"));
}

// shoal-top: each fish has its own size (scale 1 ± 20 %, the same in every
// frame) and a blob of about its length in the mask; 12 fish.
TEST(WriteSyntheticDataset, ShoalFishHaveTheirOwnSizes) {
  testing::TempDir dir;
  SynthOptions options;
  options.preset = "shoal-top";
  options.frames = 12;  // 10 fish-free, 2 with the shoal
  options.images = false;
  options.quiet = true;
  WriteSyntheticDataset(options, dir.path());
  const std::vector<FishFrameParams> params = ReadParamsCsv(dir / "gt" / "params.csv");
  ASSERT_EQ(params.size(), 24u);
  std::map<int, double> scale_of;
  double smallest = 10.0, largest = 0.0;
  for (const FishFrameParams& row : params) {
    EXPECT_NEAR(row.pose.scale.x(), row.pose.scale.y(), 1e-12);
    if (scale_of.count(row.fish)) EXPECT_EQ(scale_of[row.fish], row.pose.scale.x()) << "fish " << row.fish;
    scale_of[row.fish] = row.pose.scale.x();
    smallest = std::min(smallest, row.pose.scale.x());
    largest = std::max(largest, row.pose.scale.x());
  }
  EXPECT_EQ(scale_of.size(), 12u);
  EXPECT_GE(smallest, 0.8);
  EXPECT_LE(largest, 1.2);
  EXPECT_GT(largest - smallest, 0.1);
}

TEST(WriteSyntheticDataset, UnknownPresetIsAnError) {
  testing::TempDir dir;
  SynthOptions options = SmallOptions(2);
  options.preset = "no-such-preset";
  EXPECT_THROW(WriteSyntheticDataset(options, dir.path()), Error);
}

}  // namespace
}  // namespace fishmocap
