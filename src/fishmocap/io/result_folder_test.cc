#include "fishmocap/io/result_folder.h"

#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

FishFrameParams Row(int frame, int fish, TrackStatus status, int num_bend = 1) {
  FishFrameParams row;
  row.frame = frame;
  row.fish = fish;
  row.status = status;
  row.pose.bend.assign(num_bend, 0.0);
  row.pose.root_position = Eigen::Vector3d(frame, fish, 0.0);
  return row;
}

TEST(GroupFishTracks, Nominal) {
  const std::vector<FishFrameParams> rows = {Row(3, 1, TrackStatus::kOk), Row(1, 1, TrackStatus::kGroundTruth), Row(2, 0, TrackStatus::kOk),
                                             Row(2, 1, TrackStatus::kLost), Row(4, 1, TrackStatus::kNoSilhouette),
                                             Row(5, 1, TrackStatus::kReinitialised)};
  const std::vector<FishTrack> tracks = GroupFishTracks(rows);
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_EQ(tracks[0].fish, 0);
  EXPECT_EQ(tracks[1].fish, 1);
  EXPECT_EQ(tracks[1].frames, (std::vector<int>{1, 3, 5}));
  EXPECT_EQ(tracks[1].status, (std::vector<TrackStatus>{TrackStatus::kGroundTruth, TrackStatus::kOk, TrackStatus::kReinitialised}));
  EXPECT_EQ(tracks[1].poses[1].root_position.x(), 3.0);
}

TEST(GroupFishTracks, RejectsDuplicatesAndChangingBends) {
  EXPECT_THROW(GroupFishTracks({Row(1, 0, TrackStatus::kOk), Row(1, 0, TrackStatus::kOk)}), Error);
  EXPECT_THROW(GroupFishTracks({Row(1, 0, TrackStatus::kOk, 1), Row(2, 0, TrackStatus::kOk, 3)}), Error);
}

TEST(GroupJointTracks, Nominal) {
  const std::vector<JointPosition> rows = {
      {0, 2, "head", {0, 0, 0}}, {0, 2, "tail", {1, 0, 0}}, {1, 2, "tail", {1, 1, 0}}, {1, 2, "head", {0, 1, 0}}};
  const std::vector<JointTrack> tracks = GroupJointTracks(rows);
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].fish, 2);
  EXPECT_EQ(tracks[0].joint_names, (std::vector<std::string>{"head", "tail"}));
  EXPECT_EQ(tracks[0].frames, (std::vector<int>{0, 1}));
  EXPECT_EQ(tracks[0].positions[1][0], Eigen::Vector3d(0, 1, 0));  // "head", whatever the row order
  EXPECT_THROW(GroupJointTracks({{0, 0, "head", {0, 0, 0}}, {0, 0, "head", {0, 0, 0}}}), Error);
  EXPECT_THROW(GroupJointTracks({{0, 0, "head", {0, 0, 0}}, {0, 0, "tail", {0, 0, 0}}, {1, 0, "head", {0, 0, 0}}}),
               Error);
}

TEST(FindResultModel, FolderThenParent) {
  testing::TempDir dir;
  std::filesystem::create_directory(dir / "gt");
  EXPECT_FALSE(FindResultModel(dir / "gt"));
  testing::WriteFile(dir / "model.glb", "");
  testing::WriteFile(dir / "scene.json", "");
  EXPECT_EQ(*FindResultModel(dir / "gt"), (dir / "model.glb").lexically_normal());
  EXPECT_EQ(*FindResultScene(dir / "gt"), (dir / "scene.json").lexically_normal());
  testing::WriteFile(dir / "gt" / "model.glb", "");
  EXPECT_EQ(*FindResultModel(dir / "gt"), (dir / "gt" / "model.glb").lexically_normal());
}

}  // namespace
}  // namespace fishmocap
