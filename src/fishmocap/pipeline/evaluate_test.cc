#include "fishmocap/pipeline/evaluate.h"

#include <sstream>

#include <gtest/gtest.h>

#include "fishmocap/geometry/ray.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/pipeline/demo.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

FishFrameParams Row(int frame, double x, double yaw, std::vector<double> bend, TrackStatus status = TrackStatus::kOk) {
  FishFrameParams row;
  row.frame = frame;
  row.pose.root_position = Eigen::Vector3d(x, 0.05, 0.05);
  row.pose.yaw = yaw;
  row.pose.bend = std::move(bend);
  row.status = status;
  return row;
}

// A posed row of one fish at a root position (metres).
FishFrameParams FishRow(int frame, int fish, const Eigen::Vector3d& root, double yaw = 0.0, TrackStatus status = TrackStatus::kOk) {
  FishFrameParams row = Row(frame, 0.0, yaw, {0.0}, status);
  row.fish = fish;
  row.pose.root_position = root;
  return row;
}

// Ground-truth fish k at frame f: 40 mm from fish k ± 1, moving a little.
Eigen::Vector3d GtRoot(int fish, int frame) { return {0.10 + 0.04 * fish + 0.001 * frame, 0.05, 0.05 + 0.002 * frame}; }

// Writes the rows to params.csv and joints.csv of a ground-truth and a result
// folder and evaluates the result.
EvaluationResult EvaluateRows(const std::vector<FishFrameParams>& gt_rows,
                              const std::vector<FishFrameParams>& result_rows,
                              const std::vector<JointPosition>& gt_joints = {},
                              const std::vector<JointPosition>& result_joints = {}) {
  testing::TempDir gt, result;
  WriteParamsCsv(gt / "params.csv", gt_rows);
  WriteJointsCsv(gt / "joints.csv", gt_joints);
  WriteParamsCsv(result / "params.csv", result_rows);
  WriteJointsCsv(result / "joints.csv", result_joints);
  return Evaluate(gt.path(), result.path());
}

// The printed table of one evaluation.
std::string Table(const EvaluationResult& evaluation) {
  std::ostringstream table;
  PrintEvaluation({evaluation}, table);
  return table.str();
}

// Expects the printed table of one evaluation to contain the text.
void ExpectPrinted(const EvaluationResult& evaluation, const std::string& text) {
  const std::string table = Table(evaluation);
  EXPECT_NE(table.find(text), std::string::npos) << table;
}

using Matches = std::vector<std::pair<int, int>>;

// Expects the fish matching and the row counts of an evaluation.
void ExpectMatching(const EvaluationResult& evaluation, const Matches& matches, int num_gt, int num_missing,
                    int num_lost, int num_unmatched_rows) {
  EXPECT_EQ(evaluation.fish_matches, matches);
  EXPECT_EQ(evaluation.num_gt, num_gt);
  EXPECT_EQ(evaluation.num_missing, num_missing);
  EXPECT_EQ(evaluation.num_lost, num_lost);
  EXPECT_EQ(evaluation.num_unmatched_rows, num_unmatched_rows);
}

// Expects `count` compared rows, each with this position error.
void ExpectPositionErrors(const EvaluationResult& evaluation, size_t count, double error_mm) {
  ASSERT_EQ(evaluation.position_mm.size(), count);
  for (double error : evaluation.position_mm) EXPECT_NEAR(error, error_mm, 1e-9);
}

TEST(Evaluate, Nominal) {
  testing::TempDir gt, result;
  // Ground truth with 3 bend values, result with 1: bending compares the totals.
  WriteParamsCsv(gt / "params.csv", {Row(0, 0.10, 3.1, {0.1, 0.1, 0.1}), Row(1, 0.11, 0.0, {0, 0, 0}),
                                     Row(2, 0.12, 0.0, {0, 0, 0})});
  WriteJointsCsv(gt / "joints.csv", {{0, 0, "head", {0.10, 0.05, 0.05}}, {0, 0, "tail", {0.06, 0.05, 0.05}}});
  WriteParamsCsv(result / "params.csv",
                 {Row(0, 0.102, -3.1, {0.4}), Row(2, 0.12, 0.0, {0.0}, TrackStatus::kLost)});
  WriteJointsCsv(result / "joints.csv", {{0, 0, "head", {0.102, 0.05, 0.05}}, {0, 0, "tail", {0.06, 0.054, 0.05}}});
  const EvaluationResult evaluation = Evaluate(gt.path(), result.path());
  EXPECT_EQ(evaluation.num_gt, 3);
  EXPECT_EQ(evaluation.num_missing, 1);
  EXPECT_EQ(evaluation.num_lost, 1);
  ASSERT_EQ(evaluation.position_mm.size(), 1u);
  EXPECT_NEAR(evaluation.position_mm[0], 2.0, 1e-6);
  // Yaw 3.1 vs −3.1 rad wraps to 2π − 6.2 rad.
  EXPECT_NEAR(evaluation.yaw_deg[0], Degrees(2 * kPi - 6.2), 1e-4);
  EXPECT_NEAR(evaluation.bending_deg[0], Degrees(0.1), 1e-4);
  EXPECT_NEAR(evaluation.joint_mm[0], 3.0, 1e-6);
  EXPECT_NEAR(evaluation.tail_mm[0], 4.0, 1e-6);
  // One fish on each side with the same id: matched to itself, and no matching line.
  EXPECT_EQ(evaluation.fish_matches, (Matches{{0, 0}}));
  EXPECT_EQ(evaluation.num_unmatched_rows, 0);
  std::ostringstream table;
  PrintEvaluation({evaluation}, table);
  EXPECT_NE(table.str().find("position (mm)"), std::string::npos);
  EXPECT_EQ(table.str().find("fish ids matched"), std::string::npos) << table.str();
  WriteEvaluationPlots({evaluation, evaluation}, gt / "plots");
  EXPECT_TRUE(std::filesystem::exists(gt / "plots" / "position.svg"));
}

TEST(Evaluate, PositionBiasIsTheMeanOffset) {
  testing::TempDir gt, result;
  WriteParamsCsv(gt / "params.csv", {Row(0, 0.10, 0.0, {0}), Row(1, 0.11, 0.0, {0}), Row(2, 0.12, 0.0, {0})});
  WriteJointsCsv(gt / "joints.csv", {});
  // Offsets (+1, −2, 0) mm and (+3, 0, 0) mm; frame 2 is lost and not counted.
  std::vector<FishFrameParams> rows = {Row(0, 0.101, 0.0, {0}), Row(1, 0.113, 0.0, {0}),
                                       Row(2, 0.5, 0.0, {0}, TrackStatus::kLost)};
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

TEST(Evaluate, SwappedFishIdsAreMatched) {
  // Result fish 0 follows gt fish 1 (2 mm off in y, yaw 0.1 rad more), result
  // fish 1 follows gt fish 0 (1 mm off in z): the ids are swapped.
  std::vector<FishFrameParams> gt_rows, result_rows;
  std::vector<JointPosition> gt_joints, result_joints;
  const Eigen::Vector3d offsets[2] = {{0, 0, 0.001}, {0, 0.002, 0}};  // by gt fish, metres
  const double yaws[2] = {0.0, 1.0};                                   // by gt fish
  for (int fish = 0; fish < 2; ++fish) {
    for (int frame = 0; frame < 5; ++frame) {
      gt_rows.push_back(FishRow(frame, fish, GtRoot(fish, frame), yaws[fish], TrackStatus::kGroundTruth));
      gt_joints.push_back({frame, fish, "head", GtRoot(fish, frame)});
      const int result_fish = 1 - fish;
      const Eigen::Vector3d root = GtRoot(fish, frame) + offsets[fish];
      result_rows.push_back(FishRow(frame, result_fish, root, yaws[fish] + 0.1));
      result_joints.push_back({frame, result_fish, "head", root});
    }
  }
  const EvaluationResult evaluation = EvaluateRows(gt_rows, result_rows, gt_joints, result_joints);
  ExpectMatching(evaluation, {{0, 1}, {1, 0}}, 10, 0, 0, 0);
  EXPECT_EQ(evaluation.num_result_fish, 2);
  EXPECT_EQ(evaluation.num_gt_fish, 2);
  // In the order of the ground truth's rows: fish 0's five, then fish 1's.
  ASSERT_EQ(evaluation.position_offset_mm.size(), 10u);
  ASSERT_EQ(evaluation.joint_mm.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    const int fish = i / 5;
    EXPECT_NEAR((evaluation.position_offset_mm[i] - 1000.0 * offsets[fish]).norm(), 0.0, 1e-9) << i;
    EXPECT_NEAR(evaluation.position_mm[i], fish == 0 ? 1.0 : 2.0, 1e-9) << i;
    EXPECT_NEAR(evaluation.joint_mm[i], fish == 0 ? 1.0 : 2.0, 1e-9) << i;
    EXPECT_NEAR(evaluation.yaw_deg[i], Degrees(0.1), 1e-6) << i;
  }
  ExpectPrinted(evaluation, "10 of 10 ground-truth rows compared, 0 missing, 0 lost\n"
                            "  fish ids matched (result -> gt): 0->1, 1->0\n"
                            "  error ");
  EXPECT_EQ(Table(evaluation).find("unmatched"), std::string::npos) << Table(evaluation);
}

TEST(Evaluate, OneResultFishIsComparedWithTheGtFishItFollows) {
  // Two fish in the ground truth; the result's only fish (id 0) follows gt
  // fish 1, 3 mm off in x, and is lost at frame 3.
  std::vector<FishFrameParams> gt_rows, result_rows;
  for (int fish = 0; fish < 2; ++fish) {
    for (int frame = 0; frame < 4; ++frame) gt_rows.push_back(FishRow(frame, fish, GtRoot(fish, frame), 0.0, TrackStatus::kGroundTruth));
  }
  for (int frame = 0; frame < 4; ++frame) {
    result_rows.push_back(
        FishRow(frame, 0, GtRoot(1, frame) + Eigen::Vector3d(0.003, 0, 0), 0.0, frame == 3 ? TrackStatus::kLost : TrackStatus::kOk));
  }
  const EvaluationResult evaluation = EvaluateRows(gt_rows, result_rows);
  ExpectMatching(evaluation, {{0, 1}}, 8, 4, 1, 0);  // gt fish 0's 4 rows are missing
  ExpectPositionErrors(evaluation, 3, 3.0);
  ExpectPrinted(evaluation, "3 of 8 ground-truth rows compared, 4 missing, 1 lost\n"
                            "  fish ids matched (result -> gt): 0->1\n");
}

TEST(Evaluate, RowsOfUnmatchedResultFishAreCounted) {
  // One gt fish (id 0); result fish 1 follows it 1 mm off in y. Result fish 0
  // (5 posed rows) is 50 mm off and fish 2 (3 posed rows, 1 lost) 20 mm off:
  // both are left unmatched.
  std::vector<FishFrameParams> gt_rows, result_rows;
  for (int frame = 0; frame < 5; ++frame) {
    gt_rows.push_back(FishRow(frame, 0, GtRoot(0, frame), 0.0, TrackStatus::kGroundTruth));
    result_rows.push_back(FishRow(frame, 0, GtRoot(0, frame) + Eigen::Vector3d(0.05, 0, 0)));
    result_rows.push_back(FishRow(frame, 1, GtRoot(0, frame) + Eigen::Vector3d(0, 0.001, 0)));
    if (frame < 4) {
      result_rows.push_back(
          FishRow(frame, 2, GtRoot(0, frame) + Eigen::Vector3d(0, 0, 0.02), 0.0, frame == 1 ? TrackStatus::kLost : TrackStatus::kOk));
    }
  }
  const EvaluationResult evaluation = EvaluateRows(gt_rows, result_rows);
  ExpectMatching(evaluation, {{1, 0}}, 5, 0, 1, 8);
  EXPECT_EQ(evaluation.num_result_fish, 3);
  ExpectPositionErrors(evaluation, 5, 1.0);
  ExpectPrinted(evaluation, "  fish ids matched (result -> gt): 1->0\n"
                            "  8 posed rows of unmatched result fish not compared\n");
}

TEST(Evaluate, MatchingMinimisesTheTotalCost) {
  // Gt fish 0 only in frame 0, gt fish 1 only in frame 1, so that each pair's
  // cost is one distance: result 0 is 1 mm from gt 0 and 2 mm from gt 1,
  // result 1 is 2 mm from gt 0 and 100 mm from gt 1. Taking the cheapest pair
  // first (0->0, then 1->1) totals 101 mm; the best matching, 4 mm.
  const Eigen::Vector3d origin(0.1, 0.05, 0.05), x(0.001, 0, 0);
  const EvaluationResult evaluation =
      EvaluateRows({FishRow(0, 0, origin, 0.0, TrackStatus::kGroundTruth), FishRow(1, 1, origin, 0.0, TrackStatus::kGroundTruth)},
                   {FishRow(0, 0, origin + x), FishRow(0, 1, origin + 2 * x), FishRow(1, 0, origin + 2 * x),
                    FishRow(1, 1, origin + 100 * x)});
  ExpectMatching(evaluation, {{0, 1}, {1, 0}}, 2, 0, 0, 0);
  ExpectPositionErrors(evaluation, 2, 2.0);
}

TEST(Evaluate, ManyFishAreMatched) {
  // Nine gt fish, more than kMaxExactFishMatching: result fish i follows gt
  // fish (i + 4) % 9, 1 mm off. With all nine result fish the matching is
  // greedy; with the first two, exact (over the result's side).
  static_assert(kMaxExactFishMatching < 9);
  std::vector<FishFrameParams> gt_rows;
  for (int fish = 0; fish < 9; ++fish) {
    for (int frame = 0; frame < 3; ++frame) gt_rows.push_back(FishRow(frame, fish, GtRoot(fish, frame), 0.0, TrackStatus::kGroundTruth));
  }
  for (const int num_result_fish : {9, 2}) {
    std::vector<FishFrameParams> result_rows;
    Matches expected;
    for (int fish = 0; fish < num_result_fish; ++fish) {
      expected.emplace_back(fish, (fish + 4) % 9);
      for (int frame = 0; frame < 3; ++frame) {
        result_rows.push_back(FishRow(frame, fish, GtRoot((fish + 4) % 9, frame) + Eigen::Vector3d(0, 0.001, 0)));
      }
    }
    const EvaluationResult evaluation = EvaluateRows(gt_rows, result_rows);
    SCOPED_TRACE(std::to_string(num_result_fish) + " result fish");
    ExpectMatching(evaluation, expected, 27, 3 * (9 - num_result_fish), 0, 0);
    ExpectPositionErrors(evaluation, 3 * num_result_fish, 1.0);
  }
}

TEST(Evaluate, ALostFishKeepsItsId) {
  // No common posed frame: the single fish is still compared by its id, so
  // its rows count lost (frames 0, 1) and missing (frame 2), as before ids
  // were matched.
  const EvaluationResult evaluation = EvaluateRows(
      {FishRow(0, 0, GtRoot(0, 0), 0.0, TrackStatus::kGroundTruth), FishRow(1, 0, GtRoot(0, 1), 0.0, TrackStatus::kGroundTruth),
       FishRow(2, 0, GtRoot(0, 2), 0.0, TrackStatus::kGroundTruth)},
      {FishRow(0, 0, GtRoot(0, 0), 0.0, TrackStatus::kLost), FishRow(1, 0, GtRoot(0, 1), 0.0, TrackStatus::kNoSilhouette)});
  ExpectMatching(evaluation, {{0, 0}}, 3, 1, 2, 0);
  EXPECT_TRUE(evaluation.position_mm.empty());
}

TEST(Evaluate, MissingFilesNameThePath) {
  testing::TempDir gt, result;
  EXPECT_THROW(Evaluate(gt.path(), result.path()), Error);
}

// The share of rows within 2σ, per axis, from the rows' own σ, and the rows
// far off: four rows 1, 2, 3 and 8 mm off along x with σ_x = 1 mm: 1 and 2
// mm are within 2σ, 3 and 8 mm not; one row is more than 5 mm off. A row
// without σ is not counted on that axis.
TEST(Evaluate, SharesWithinTwoSigmaAndRowsFarOff) {
  std::vector<FishFrameParams> gt, result;
  const double offsets_mm[] = {1.0, 2.0, 3.0, 8.0};
  for (int frame = 0; frame < 5; ++frame) {
    gt.push_back(FishRow(frame, 0, GtRoot(0, frame), 0.0, TrackStatus::kGroundTruth));
    FishFrameParams row = FishRow(frame, 0, GtRoot(0, frame) + Eigen::Vector3d(frame < 4 ? 1e-3 * offsets_mm[frame] : 0.0, 0, 0));
    if (frame < 4) {
      row.sigma.position = Eigen::Vector3d::Constant(1e-3);
      row.sigma.yaw = row.sigma.pitch = 0.01;
    }
    result.push_back(row);
  }
  // An uncertain row (position left open by the views) is counted, not compared.
  gt.push_back(FishRow(5, 0, GtRoot(0, 5), 0.0, TrackStatus::kGroundTruth));
  result.push_back(FishRow(5, 0, GtRoot(0, 5) + Eigen::Vector3d(0.02, 0, 0), 0.0, TrackStatus::kUncertain));
  const EvaluationResult evaluation = EvaluateRows(gt, result);
  EXPECT_EQ(evaluation.num_uncertain, 1);
  EXPECT_EQ(evaluation.num_lost, 0);
  ExpectPrinted(evaluation, "5 of 6 ground-truth rows compared, 0 missing, 0 lost, 1 uncertain");
  EXPECT_EQ(evaluation.num_with_sigma[0], 4);
  EXPECT_EQ(evaluation.num_within_two_sigma[0], 2);
  EXPECT_EQ(evaluation.num_within_two_sigma[1], 4);
  EXPECT_EQ(evaluation.num_far_off, 1);
  ExpectPrinted(evaluation, "rows more than 5 mm off: 1");
  ExpectPrinted(evaluation, "within 2 sigma: x 50.0 %, y 100.0 %, z 100.0 %, yaw 100.0 %, pitch 100.0 % (of 4 rows");
}

// The tracking figures of the per-frame matching. Without a model, a gt
// fish's length is that of its joint chain: here head (at the root) and tail
// 20 mm behind it along −x, so the gate is 10 mm.

// A gt row and its two joints, head at the root.
void AddGtFish(int frame, int fish, const Eigen::Vector3d& root, std::vector<FishFrameParams>* rows,
               std::vector<JointPosition>* joints) {
  rows->push_back(FishRow(frame, fish, root, 0.0, TrackStatus::kGroundTruth));
  joints->push_back({frame, fish, "head", root});
  joints->push_back({frame, fish, "tail", root - Eigen::Vector3d(0.02, 0, 0)});
}

// A result row at a root position and its two joints, head at the root.
void AddResultFish(int frame, int fish, const Eigen::Vector3d& root, std::vector<FishFrameParams>* rows,
                   std::vector<JointPosition>* joints, TrackStatus status = TrackStatus::kOk) {
  rows->push_back(FishRow(frame, fish, root, 0.0, status));
  joints->push_back({frame, fish, "head", root});
  joints->push_back({frame, fish, "tail", root - Eigen::Vector3d(0.02, 0, 0)});
}

TEST(EvaluateTracking, SwappedIdsCountOneSwitchPerGtFish) {
  // Gt fish 0 and 1, 40 mm apart; result fish 0 and 1 follow them 1 mm off
  // in frames 0-4 and each other's from frame 5 on: at frame 5 each gt fish
  // changes its result id once, so 2 switches in 20 gt rows. Result fish 1 is
  // uncertain at frame 7: matched (no further switch, and its head error
  // counted), but not fitted.
  std::vector<FishFrameParams> gt, result;
  std::vector<JointPosition> gt_joints, result_joints;
  const Eigen::Vector3d offset(0, 0.001, 0);
  for (int frame = 0; frame < 10; ++frame) {
    for (int fish = 0; fish < 2; ++fish) {
      AddGtFish(frame, fish, GtRoot(fish, frame), &gt, &gt_joints);
      const int followed = frame < 5 ? fish : 1 - fish;
      AddResultFish(frame, fish, GtRoot(followed, frame) + offset, &result, &result_joints,
                    frame == 7 && fish == 1 ? TrackStatus::kUncertain : TrackStatus::kOk);
    }
  }
  const EvaluationResult evaluation = EvaluateRows(gt, result, gt_joints, result_joints);
  ASSERT_EQ(evaluation.fish_length_mm.size(), 2u);
  for (const auto& [fish, length_mm] : evaluation.fish_length_mm) EXPECT_NEAR(length_mm, 20.0, 1e-9) << fish;
  EXPECT_FALSE(evaluation.fish_length_from_model);
  EXPECT_EQ(evaluation.num_id_switches, 2);
  EXPECT_EQ(evaluation.num_matched, 20);
  EXPECT_EQ(evaluation.num_fitted, 19);
  EXPECT_EQ(evaluation.num_duplicate_rows, 0);
  ASSERT_EQ(evaluation.head_mm.size(), 20u);
  for (double error : evaluation.head_mm) EXPECT_NEAR(error, 1.0, 1e-9);
  EXPECT_EQ(evaluation.frame_pitch_deg.size(), 20u);
  EXPECT_FALSE(evaluation.has_scene);
  ExpectPrinted(evaluation,
                "  per-frame matching, gated at half a fish length (20.0 to "
                "20.0 mm, from the joint chains):\n"
                "    gt rows matched: 20 of 20 (100.0 %); fitted (a trusted "
                "pose): 19 (95.0 %)\n"
                "    identity switches: 2 (100.000 per 1000 gt rows)\n"
                "    duplicate tracks: 0 rows; frames with one while a gt fish "
                "had no match: 0\n"
                "    no scene.json in or above the ground-truth folder: no "
                "head pixels, no water check\n"
                "  head (mm)             1.000");
}

TEST(EvaluateTracking, APairWithinTheGateIsKeptAndAReturningFishSwitches) {
  // Gt fish 0 at x = 100 mm, gt fish 1 at 106 mm. Frame 0: result fish 0 and
  // 1 on them. Frame 1: result 0 at 104 mm, result 1 at 102 mm: crossing
  // would cost 4 mm in total, keeping 8 mm, but both pairs stay within the
  // 10 mm gate, so they are kept (no switch). Frame 2: result 0 is lost and
  // result 2 (posed) takes gt fish 0; frame 3: result 0 is back on it, and
  // result 2 gone: two switches of gt fish 0.
  const Eigen::Vector3d origin(0.1, 0.05, 0.05), mm(0.001, 0, 0);
  std::vector<FishFrameParams> gt, result;
  std::vector<JointPosition> gt_joints, result_joints;
  for (int frame = 0; frame < 4; ++frame) {
    AddGtFish(frame, 0, origin, &gt, &gt_joints);
    AddGtFish(frame, 1, origin + 6 * mm, &gt, &gt_joints);
  }
  AddResultFish(0, 0, origin, &result, &result_joints);
  AddResultFish(0, 1, origin + 6 * mm, &result, &result_joints);
  AddResultFish(1, 0, origin + 4 * mm, &result, &result_joints);
  AddResultFish(1, 1, origin + 2 * mm, &result, &result_joints);
  AddResultFish(2, 0, origin, &result, &result_joints, TrackStatus::kLost);
  AddResultFish(2, 1, origin + 6 * mm, &result, &result_joints);
  AddResultFish(2, 2, origin, &result, &result_joints);
  AddResultFish(3, 0, origin, &result, &result_joints);
  AddResultFish(3, 1, origin + 6 * mm, &result, &result_joints);
  const EvaluationResult evaluation = EvaluateRows(gt, result, gt_joints, result_joints);
  EXPECT_EQ(evaluation.num_id_switches, 2);
  EXPECT_EQ(evaluation.num_fitted, 8);
  ASSERT_EQ(evaluation.head_mm.size(), 8u);
  EXPECT_NEAR(evaluation.head_mm[2], 4.0,
              1e-9);  // frame 1, gt fish 0 with result 0
  EXPECT_NEAR(evaluation.head_mm[3], 4.0, 1e-9);
}

TEST(EvaluateTracking, TwoTracksOnOneFishAreDuplicates) {
  // Gt fish 0 and 1, 40 mm apart. Frames 0-2: result fish 0 and 1 both on gt
  // fish 0 (1 and 2 mm off), none on gt fish 1: one duplicate per frame, in
  // a frame with a gt fish without a match. Frame 3: result 0 on gt 0, 1 on
  // gt 1, and result 2 (uncertain) 3 mm from gt 0: a duplicate, but every gt
  // fish has its match. Result 3, 30 mm from both, is no duplicate.
  std::vector<FishFrameParams> gt, result;
  std::vector<JointPosition> gt_joints, result_joints;
  const Eigen::Vector3d mm(0, 0.001, 0);
  for (int frame = 0; frame < 4; ++frame) {
    for (int fish = 0; fish < 2; ++fish) AddGtFish(frame, fish, GtRoot(fish, frame), &gt, &gt_joints);
    AddResultFish(frame, 0, GtRoot(0, frame) + mm, &result, &result_joints);
    AddResultFish(frame, 1, GtRoot(frame < 3 ? 0 : 1, frame) + 2 * mm, &result, &result_joints);
  }
  AddResultFish(3, 2, GtRoot(0, 3) + 3 * mm, &result, &result_joints, TrackStatus::kUncertain);
  AddResultFish(3, 3, GtRoot(0, 3) + 30 * mm, &result, &result_joints);
  const EvaluationResult evaluation = EvaluateRows(gt, result, gt_joints, result_joints);
  EXPECT_EQ(evaluation.num_duplicate_rows, 4);
  EXPECT_EQ(evaluation.num_duplicate_frames_with_a_miss, 3);
  EXPECT_EQ(evaluation.num_fitted, 5);
  EXPECT_EQ(evaluation.num_id_switches, 0);
  ExpectPrinted(evaluation,
                "    duplicate tracks: 4 rows; frames with one "
                "while a gt fish had no match: 3\n");
}

TEST(EvaluateTracking, HeadPixelsAndJointsOutsideTheWater) {
  // With the default scene (water 0.15 m deep) next to the ground truth: two
  // gt fish, result fish 0 with its root (the head point) 3 mm off in x,
  // result fish 1 exact. Frame 1: result fish 1's tail is 1 cm above the
  // water; in frame 2 also, but the row is lost and not counted.
  testing::TempDir dataset;
  const Scene scene = DefaultScene();
  WriteScene(scene, dataset / "scene.json");
  std::filesystem::create_directories(dataset / "gt");
  std::vector<FishFrameParams> gt, result;
  std::vector<JointPosition> gt_joints, result_joints;
  for (int frame = 0; frame < 3; ++frame) {
    for (int fish = 0; fish < 2; ++fish) AddGtFish(frame, fish, GtRoot(fish, frame), &gt, &gt_joints);
    AddResultFish(frame, 0, GtRoot(0, frame) + Eigen::Vector3d(0.003, 0, 0), &result, &result_joints);
    AddResultFish(frame, 1, GtRoot(1, frame), &result, &result_joints, frame == 2 ? TrackStatus::kLost : TrackStatus::kOk);
    if (frame > 0) result_joints.back().position.z() = scene.tank.water_level + 0.01;
  }
  WriteParamsCsv(dataset / "gt" / "params.csv", gt);
  WriteJointsCsv(dataset / "gt" / "joints.csv", gt_joints);
  testing::TempDir fitted;
  WriteParamsCsv(fitted / "params.csv", result);
  WriteJointsCsv(fitted / "joints.csv", result_joints);
  const EvaluationResult evaluation = Evaluate(dataset.path(), fitted.path());
  EXPECT_TRUE(evaluation.has_scene);
  EXPECT_EQ(evaluation.num_rows_out_of_water, 1);
  // Head pixels: each pair's two roots projected by the first camera.
  const RefractiveCamera camera = scene.MakeRefractiveCamera(0);
  std::vector<double> expected_px;
  for (int frame = 0; frame < 3; ++frame) {
    for (int fish = 0; fish < 2; ++fish) {
      if (frame == 2 && fish == 1) continue;
      Eigen::Vector2d truth, pixel;
      ASSERT_EQ(camera.Project(GtRoot(fish, frame), RefractionMethod::kExact, &truth), Visibility::kOk);
      const Eigen::Vector3d head = GtRoot(fish, frame) + Eigen::Vector3d(fish == 0 ? 0.003 : 0.0, 0, 0);
      ASSERT_EQ(camera.Project(head, RefractionMethod::kExact, &pixel), Visibility::kOk);
      expected_px.push_back((pixel - truth).norm());
    }
  }
  ASSERT_EQ(evaluation.head_px.size(), expected_px.size());
  for (size_t i = 0; i < expected_px.size(); ++i) EXPECT_NEAR(evaluation.head_px[i], expected_px[i], 1e-9) << i;
  EXPECT_GT(evaluation.head_px[0], 1.0);  // 3 mm is several pixels
  EXPECT_NEAR(evaluation.head_mm[0], 3.0, 1e-9);
  ExpectPrinted(evaluation, "    rows with a joint outside the water: 1\n");
  ExpectPrinted(evaluation, "  head (px) ");
}

TEST(EvaluateTracking, AnUncertainRowIsMatchedByItsViewingRay) {
  // Gt fish 0 and 1, 40 mm apart, with the default scene. Result fish 0 sits
  // 30 mm further along the first camera's ray through gt fish 0's root: as
  // uncertain it matches (its pixel is right), as ok it does not (30 mm is
  // beyond the 10 mm gate).
  testing::TempDir dataset;
  const Scene scene = DefaultScene();
  WriteScene(scene, dataset / "scene.json");
  const RefractiveCamera camera = scene.MakeRefractiveCamera(0);
  Eigen::Vector2d pixel;
  Ray3d ray;
  ASSERT_EQ(camera.Project(GtRoot(0, 0), RefractionMethod::kExact, &pixel), Visibility::kOk);
  ASSERT_EQ(camera.BackProject(pixel, RefractionMethod::kExact, &ray), Visibility::kOk);
  const Eigen::Vector3d along_ray = ray.At((GtRoot(0, 0) - ray.origin).dot(ray.direction) + 0.03);
  for (TrackStatus status : {TrackStatus::kUncertain, TrackStatus::kOk}) {
    std::vector<FishFrameParams> gt, result;
    std::vector<JointPosition> gt_joints, result_joints;
    for (int fish = 0; fish < 2; ++fish) AddGtFish(0, fish, GtRoot(fish, 0), &gt, &gt_joints);
    AddResultFish(0, 0, along_ray, &result, &result_joints, status);
    WriteParamsCsv(dataset / "params.csv", gt);
    WriteJointsCsv(dataset / "joints.csv", gt_joints);
    testing::TempDir fitted;
    WriteParamsCsv(fitted / "params.csv", result);
    WriteJointsCsv(fitted / "joints.csv", result_joints);
    const EvaluationResult evaluation = Evaluate(dataset.path(), fitted.path());
    EXPECT_EQ(evaluation.num_matched, status == TrackStatus::kUncertain ? 1 : 0) << TrackStatusName(status);
  }
}

TEST(EvaluateTracking, NotPrintedForOneFish) {
  std::vector<FishFrameParams> gt, result;
  std::vector<JointPosition> gt_joints, result_joints;
  AddGtFish(0, 0, GtRoot(0, 0), &gt, &gt_joints);
  AddResultFish(0, 0, GtRoot(0, 0), &result, &result_joints);
  const EvaluationResult evaluation = EvaluateRows(gt, result, gt_joints, result_joints);
  EXPECT_EQ(evaluation.num_fitted, 1);
  EXPECT_EQ(Table(evaluation).find("per-frame matching"), std::string::npos) << Table(evaluation);
}

}  // namespace
}  // namespace fishmocap
