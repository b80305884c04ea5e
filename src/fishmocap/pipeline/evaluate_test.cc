#include "fishmocap/pipeline/evaluate.h"

#include <sstream>

#include <gtest/gtest.h>

#include "fishmocap/io/results_csv.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

FishFrameParams Row(int frame, double x, double yaw, std::vector<double> bend, const char* status = "ok") {
  FishFrameParams row;
  row.frame = frame;
  row.pose.root_position = Eigen::Vector3d(x, 0.05, 0.05);
  row.pose.yaw = yaw;
  row.pose.bend = std::move(bend);
  row.status = status;
  return row;
}

TEST(Evaluate, Nominal) {
  testing::TempDir gt, result;
  // Ground truth with 3 bend values, result with 1: bending compares the totals.
  WriteParamsCsv(gt / "params.csv", {Row(0, 0.10, 3.1, {0.1, 0.1, 0.1}), Row(1, 0.11, 0.0, {0, 0, 0}),
                                     Row(2, 0.12, 0.0, {0, 0, 0})});
  WriteJointsCsv(gt / "joints.csv", {{0, 0, "head", {0.10, 0.05, 0.05}}, {0, 0, "tail", {0.06, 0.05, 0.05}}});
  WriteParamsCsv(result / "params.csv",
                 {Row(0, 0.102, -3.1, {0.4}), Row(2, 0.12, 0.0, {0.0}, "lost")});
  WriteJointsCsv(result / "joints.csv", {{0, 0, "head", {0.102, 0.05, 0.05}}, {0, 0, "tail", {0.06, 0.054, 0.05}}});
  const EvaluationResult evaluation = Evaluate(gt.path(), result.path());
  EXPECT_EQ(evaluation.num_gt, 3);
  EXPECT_EQ(evaluation.num_missing, 1);
  EXPECT_EQ(evaluation.num_lost, 1);
  ASSERT_EQ(evaluation.position_mm.size(), 1u);
  EXPECT_NEAR(evaluation.position_mm[0], 2.0, 1e-6);
  // Yaw 3.1 vs −3.1 rad wraps to 2π − 6.2 rad.
  EXPECT_NEAR(evaluation.yaw_deg[0], (2 * M_PI - 6.2) * 180 / M_PI, 1e-4);
  EXPECT_NEAR(evaluation.bending_deg[0], 0.1 * 180 / M_PI, 1e-4);
  EXPECT_NEAR(evaluation.joint_mm[0], 3.0, 1e-6);
  EXPECT_NEAR(evaluation.tail_mm[0], 4.0, 1e-6);
  std::ostringstream table;
  PrintEvaluation({evaluation}, table);
  EXPECT_NE(table.str().find("position (mm)"), std::string::npos);
  WriteEvaluationPlots({evaluation, evaluation}, gt / "plots");
  EXPECT_TRUE(std::filesystem::exists(gt / "plots" / "position.svg"));
}

TEST(Evaluate, PositionBiasIsTheMeanOffset) {
  testing::TempDir gt, result;
  WriteParamsCsv(gt / "params.csv", {Row(0, 0.10, 0.0, {0}), Row(1, 0.11, 0.0, {0}), Row(2, 0.12, 0.0, {0})});
  WriteJointsCsv(gt / "joints.csv", {});
  // Offsets (+1, −2, 0) mm and (+3, 0, 0) mm; frame 2 is lost and not counted.
  std::vector<FishFrameParams> rows = {Row(0, 0.101, 0.0, {0}), Row(1, 0.113, 0.0, {0}),
                                       Row(2, 0.5, 0.0, {0}, "lost")};
  rows[0].pose.root_position.y() -= 0.002;
  WriteParamsCsv(result / "params.csv", rows);
  WriteJointsCsv(result / "joints.csv", {});
  const EvaluationResult evaluation = Evaluate(gt.path(), result.path());
  ASSERT_EQ(evaluation.position_offset_mm.size(), 2u);
  const PositionBias bias = ComputePositionBias(evaluation);
  // Mean (2, −1, 0) mm; the offsets lie (∓1, ∓1, 0) mm from it.
  EXPECT_NEAR((bias.mean_offset_mm - Eigen::Vector3d(2, -1, 0)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(bias.mean_error_about_it_mm, std::sqrt(2.0), 1e-9);
  std::ostringstream table;
  PrintEvaluation({evaluation}, table);
  EXPECT_NE(table.str().find("mean offset (mm) x +2.000, y -1.000, z +0.000 (length 2.236); "
                             "about it, mean position error 1.414"),
            std::string::npos)
      << table.str();
  EXPECT_EQ(ComputePositionBias(EvaluationResult{}).mean_offset_mm, Eigen::Vector3d::Zero());
}

TEST(Evaluate, MissingFilesNameThePath) {
  testing::TempDir gt, result;
  EXPECT_THROW(Evaluate(gt.path(), result.path()), Error);
}

}  // namespace
}  // namespace fishmocap
