// A result folder as the exporters read it: params.csv and joints.csv
// (docs/file-formats.md), and where its model and scene are found.
//
// A result folder written by `track` and the gt/ folder of a synthetic
// dataset have the same files, so both can be exported.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/io/results_csv.h"

namespace fishmocap {

// The frames of one fish that have a pose, in increasing frame order.
struct FishTrack {
  int fish = 0;
  std::vector<int> frames;            // strictly increasing frame numbers
  std::vector<FishPose> poses;        // one per frame, radians, world frame, metres
  std::vector<double> rms_px;         // one per frame, comparator rms error, pixels
  std::vector<TrackStatus> status;    // one per frame
};

// The world positions of the joints of one fish, frame by frame.
struct JointTrack {
  int fish = 0;
  std::vector<std::string> joint_names;  // in the order of their first appearance in joints.csv
  std::vector<int> frames;               // strictly increasing frame numbers
  // positions[f][j]: world position (metres) of joint_names[j] at frames[f].
  std::vector<std::vector<Eigen::Vector3d>> positions;
};

// Groups params.csv rows by fish (increasing fish id), keeping the rows with
// a trusted pose (HasTrustedPose). Throws fishmocap::Error when a fish has two rows for one
// frame or the rows of one fish have different numbers of bend values.
std::vector<FishTrack> GroupFishTracks(const std::vector<FishFrameParams>& rows);

// Groups joints.csv rows by fish (increasing fish id). Throws fishmocap::Error
// when a frame of a fish misses a joint or repeats one.
std::vector<JointTrack> GroupJointTracks(const std::vector<JointPosition>& rows);

// The model of a result folder: dir/model.glb, else dir/../model.glb;
// nullopt when neither exists.
std::optional<std::filesystem::path> FindResultModel(const std::filesystem::path& dir);
// The own model of fish `fish` in a result folder (track --estimate-shape's,
// a synthetic dataset's gt/ individuals): dir/fish_<fish>.glb; nullopt when
// it does not exist (the fish's model is then the folder's).
std::optional<std::filesystem::path> FindFishModel(const std::filesystem::path& dir, int fish);
// The scene of a result folder: dir/scene.json, else dir/../scene.json;
// nullopt when neither exists.
std::optional<std::filesystem::path> FindResultScene(const std::filesystem::path& dir);

}  // namespace fishmocap
