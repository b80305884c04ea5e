// The silhouette agreement of a result with a dataset: its ground truth as the
// result covers its masks (IoU near 1), the fish shifted by a fifth of its
// length does not.
#include "fishmocap/pipeline/silhouette_agreement.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "fishmocap/io/results_csv.h"
#include "fishmocap/model/gltf_io.h"
#include "fishmocap/pipeline/synth_dataset.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

TEST(SilhouetteAgreement, TheGroundTruthCoversItsMasks) {
  testing::TempDir dataset, exact, shifted;
  SynthOptions options;
  options.preset = "paper-dataset-1-small";
  options.frames = 8;
  options.images = false;
  options.quiet = true;
  WriteSyntheticDataset(options, dataset.path());
  std::vector<FishFrameParams> rows = ReadParamsCsv(dataset / "gt" / "params.csv");
  for (FishFrameParams& row : rows) row.status = TrackStatus::kOk;
  WriteParamsCsv(exact / "params.csv", rows);
  for (FishFrameParams& row : rows) row.pose.root_position.x() += 0.01;  // 10 mm of a 50 mm fish
  WriteParamsCsv(shifted / "params.csv", rows);
  const FishModel model = ReadGltf(dataset / "model.glb");
  const SilhouetteAgreement same = MeasureSilhouetteAgreement(dataset.path(), exact.path(), model);
  const SilhouetteAgreement off = MeasureSilhouetteAgreement(dataset.path(), shifted.path(), model);
  ASSERT_FALSE(same.iou.empty());
  ASSERT_EQ(same.iou.size(), off.iou.size());
  for (size_t i = 0; i < same.iou.size(); ++i) {
    std::printf("[ figures ] pair %zu: IoU %.4f exact, %.4f shifted 10 mm\n", i, same.iou[i], off.iou[i]);
    EXPECT_GT(same.iou[i], 0.99) << i;
    EXPECT_LT(off.iou[i], 0.9) << i;
  }
  EXPECT_THROW(MeasureSilhouetteAgreement(dataset / "none", exact.path(), model), Error);
}


// A fish with its own model in the result (fish_<id>.glb; here the dataset's
// gt/ individual) is drawn with it: the ground truth of a dataset whose fish 1
// is 30 % higher and wider covers its masks; with the template for fish 1 it
// does not.
TEST(SilhouetteAgreement, AFishWithItsOwnModelIsDrawnWithIt) {
  testing::TempDir dataset, result;
  SynthOptions options;
  options.preset = "paper-dataset-2-small";
  options.frames = 6;
  options.images = false;
  options.quiet = true;
  options.fish_shapes[1] = {1.3, 1.3, 1.3};
  WriteSyntheticDataset(options, dataset.path());
  std::vector<FishFrameParams> rows = ReadParamsCsv(dataset / "gt" / "params.csv");
  for (FishFrameParams& row : rows) row.status = TrackStatus::kOk;
  WriteParamsCsv(result / "params.csv", rows);
  const FishModel model = ReadGltf(dataset / "model.glb");
  const SilhouetteAgreement template_only = MeasureSilhouetteAgreement(dataset.path(), result.path(), model);
  std::filesystem::copy_file(dataset / "gt" / "fish_1.glb", result / "fish_1.glb");
  const SilhouetteAgreement own = MeasureSilhouetteAgreement(dataset.path(), result.path(), model);
  ASSERT_FALSE(own.iou.empty());
  ASSERT_EQ(own.iou.size(), template_only.iou.size());
  for (size_t i = 0; i < own.iou.size(); ++i) {
    std::printf("[ figures ] pair %zu: IoU %.4f with fish 1's own model, %.4f with the template\n", i, own.iou[i],
                template_only.iou[i]);
    EXPECT_GT(own.iou[i], 0.99) << i;
    EXPECT_LT(template_only.iou[i], own.iou[i] - 0.03) << i;
  }
}

}  // namespace
}  // namespace fishmocap
