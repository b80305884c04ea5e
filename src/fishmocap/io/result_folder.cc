#include "fishmocap/io/result_folder.h"

#include <map>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

std::optional<std::filesystem::path> FindInFolderOrParent(const std::filesystem::path& dir,
                                                          const std::string& name) {
  for (const std::filesystem::path& candidate : {dir / name, dir / ".." / name}) {
    if (std::filesystem::is_regular_file(candidate)) return candidate.lexically_normal();
  }
  return std::nullopt;
}

}  // namespace

std::vector<FishTrack> GroupFishTracks(const std::vector<FishFrameParams>& rows) {
  std::map<int, std::map<int, const FishFrameParams*>> by_fish;
  for (const FishFrameParams& row : rows) {
    if (!HasTrustedPose(row.status)) continue;
    FISHMOCAP_CHECK(by_fish[row.fish].emplace(row.frame, &row).second)
        << "params: fish " << row.fish << " has two rows for frame " << row.frame;
  }
  std::vector<FishTrack> tracks;
  for (const auto& [fish, frames] : by_fish) {
    FishTrack track;
    track.fish = fish;
    for (const auto& [frame, row] : frames) {
      FISHMOCAP_CHECK(track.poses.empty() || row->pose.bend.size() == track.poses[0].bend.size())
          << "params: fish " << fish << " changes its number of bend values at frame " << frame;
      track.frames.push_back(frame);
      track.poses.push_back(row->pose);
      track.rms_px.push_back(row->rms_px);
      track.status.push_back(row->status);
    }
    tracks.push_back(std::move(track));
  }
  return tracks;
}

std::vector<JointTrack> GroupJointTracks(const std::vector<JointPosition>& rows) {
  struct Fish {
    std::vector<std::string> names;
    std::map<std::string, int> index;
    std::map<int, std::vector<std::optional<Eigen::Vector3d>>> frames;
  };
  std::map<int, Fish> by_fish;
  for (const JointPosition& row : rows) {
    Fish& fish = by_fish[row.fish];
    const auto [found, inserted] = fish.index.emplace(row.joint, int(fish.names.size()));
    if (inserted) fish.names.push_back(row.joint);
    std::vector<std::optional<Eigen::Vector3d>>& frame = fish.frames[row.frame];
    if (int(frame.size()) <= found->second) frame.resize(found->second + 1);
    FISHMOCAP_CHECK(!frame[found->second])
        << "joints: fish " << row.fish << " repeats joint '" << row.joint << "' in frame " << row.frame;
    frame[found->second] = row.position;
  }
  std::vector<JointTrack> tracks;
  for (const auto& [id, fish] : by_fish) {
    JointTrack track;
    track.fish = id;
    track.joint_names = fish.names;
    for (const auto& [frame, positions] : fish.frames) {
      std::vector<Eigen::Vector3d> row(fish.names.size());
      for (size_t j = 0; j < fish.names.size(); ++j) {
        FISHMOCAP_CHECK(j < positions.size() && positions[j])
            << "joints: fish " << id << " has no joint '" << fish.names[j] << "' in frame " << frame;
        row[j] = *positions[j];
      }
      track.frames.push_back(frame);
      track.positions.push_back(std::move(row));
    }
    tracks.push_back(std::move(track));
  }
  return tracks;
}

std::optional<std::filesystem::path> FindResultModel(const std::filesystem::path& dir) {
  return FindInFolderOrParent(dir, "model.glb");
}

std::optional<std::filesystem::path> FindFishModel(const std::filesystem::path& dir, int fish) {
  const std::filesystem::path path = dir / ("fish_" + std::to_string(fish) + ".glb");
  if (std::filesystem::exists(path)) return path;
  return std::nullopt;
}

std::optional<std::filesystem::path> FindResultScene(const std::filesystem::path& dir) {
  return FindInFolderOrParent(dir, "scene.json");
}

}  // namespace fishmocap
