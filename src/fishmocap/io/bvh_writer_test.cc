#include "fishmocap/io/bvh_writer.h"

#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "fishmocap/io/export_test_support.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// An independent BVH reader: the hierarchy and every frame's joint world
// positions, composing each joint as translate(position channels, or OFFSET
// when it has none) · the rotation channels in their listed order.
struct ParsedBvh {
  struct Node {
    std::string name;
    int parent = -1;
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    std::vector<std::string> channels;
  };
  std::vector<Node> nodes;  // joints only, in file order
  int num_frames = 0;
  double frame_time = 0.0;
  std::vector<std::vector<double>> frames;

  static ParsedBvh Read(const std::filesystem::path& path) {
    std::ifstream stream(path);
    ParsedBvh bvh;
    std::string token;
    std::vector<int> stack;  // open joints; -2 for an End Site
    stream >> token;
    EXPECT_EQ(token, "HIERARCHY");
    while (stream >> token && token != "MOTION") {
      if (token == "ROOT" || token == "JOINT") {
        Node node;
        stream >> node.name;
        node.parent = stack.empty() ? -1 : stack.back();
        bvh.nodes.push_back(node);
        stream >> token;  // {
        stack.push_back(int(bvh.nodes.size()) - 1);
      } else if (token == "End") {
        stream >> token >> token;  // Site {
        stack.push_back(-2);
      } else if (token == "OFFSET") {
        Eigen::Vector3d offset;
        stream >> offset.x() >> offset.y() >> offset.z();
        if (stack.back() >= 0) bvh.nodes[stack.back()].offset = offset;
      } else if (token == "CHANNELS") {
        int count = 0;
        stream >> count;
        bvh.nodes[stack.back()].channels.resize(count);
        for (std::string& channel : bvh.nodes[stack.back()].channels) stream >> channel;
      } else if (token == "}") {
        stack.pop_back();
      }
    }
    stream >> token >> bvh.num_frames >> token >> token >> bvh.frame_time;
    size_t num_channels = 0;
    for (const Node& node : bvh.nodes) num_channels += node.channels.size();
    for (int f = 0; f < bvh.num_frames; ++f) {
      std::vector<double> values(num_channels);
      for (double& value : values) stream >> value;
      bvh.frames.push_back(values);
    }
    EXPECT_TRUE(bool(stream));
    return bvh;
  }

  // World positions (BVH frame) of every joint at a frame.
  std::vector<Eigen::Vector3d> Positions(int frame) const {
    std::vector<Eigen::Affine3d> world(nodes.size());
    size_t value = 0;
    for (size_t n = 0; n < nodes.size(); ++n) {
      Eigen::Vector3d translation = nodes[n].offset;
      Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
      for (const std::string& channel : nodes[n].channels) {
        const double v = frames[frame][value++];
        const int axis = channel[0] - 'X';
        if (channel.substr(1) == "position") {
          translation[axis] = v;
        } else {
          rotation = rotation * Eigen::AngleAxisd(Radians(v), Eigen::Vector3d::Unit(axis)).toRotationMatrix();
        }
      }
      Eigen::Affine3d local = Eigen::Affine3d::Identity();
      local.translate(translation).rotate(rotation);
      world[n] = nodes[n].parent < 0 ? local : world[nodes[n].parent] * local;
    }
    std::vector<Eigen::Vector3d> positions;
    for (const Eigen::Affine3d& transform : world) positions.push_back(transform.translation());
    return positions;
  }
};

TEST(WriteBvh, Nominal) {
  testing::TempDir dir;
  const FishModel model = testing::ExportedSpecies(dir.path());
  const FishTrack track = testing::SwimTracks(model, 1, 5, 10, Eigen::Vector3d::Ones())[0];
  WriteBvh(model, track, {}, dir / "anim.bvh");
  const ParsedBvh bvh = ParsedBvh::Read(dir / "anim.bvh");
  ASSERT_EQ(bvh.nodes.size(), model.joints.size());
  EXPECT_EQ(bvh.nodes[0].name, model.joints[0].name);
  EXPECT_EQ(bvh.num_frames, 5);
  EXPECT_NEAR(bvh.frame_time, 1.0 / 57.0, 1e-12);
  // The rest offsets of the chain point backwards (−X), the fish facing +X.
  EXPECT_LT(bvh.nodes[1].offset.x(), 0.0);
  EXPECT_NEAR(bvh.nodes[1].offset.y(), 0.0, 1e-3);
}

TEST(WriteBvh, RejectsBadInput) {
  testing::TempDir dir;
  const FishModel model = testing::ExportedSpecies(dir.path());
  EXPECT_THROW(WriteBvh(model, FishTrack{}, {}, dir / "anim.bvh"), Error);
  const FishTrack track = testing::SwimTracks(model, 1, 2, 0, Eigen::Vector3d::Ones())[0];
  EXPECT_THROW(WriteBvh(model, track, BvhOptions{-1.0}, dir / "anim.bvh"), Error);
  EXPECT_THROW(WriteBvh(model, track, {}, dir / "no_dir" / "anim.bvh"), Error);
}

// Parsed back independently, the BVH's joint world positions equal joints.csv
// (written from FishRig::JointPositions) to 1e-4 m, with a non-uniform scale
// and a frame missing from the track (the BVH holds the previous pose).
TEST(WriteBvh, JointPositionsMatchJointsCsv) {
  testing::TempDir dir;
  const FishModel model = testing::ExportedSpecies(dir.path());
  FishTrack track = testing::SwimTracks(model, 1, 60, 4, Eigen::Vector3d(1.1, 0.9, 1.05))[0];
  const int missing = 20;
  track.frames.erase(track.frames.begin() + missing);
  track.poses.erase(track.poses.begin() + missing);
  const FishRig rig(model, RigOptions{int(track.poses[0].bend.size()), 0, ""});
  std::vector<JointPosition> rows;
  for (size_t f = 0; f < track.frames.size(); ++f) {
    const std::vector<Eigen::Vector3d> positions = rig.JointPositions(track.poses[f]);
    for (size_t j = 0; j < positions.size(); ++j) {
      rows.push_back({track.frames[f], 0, model.joints[j].name, positions[j]});
    }
  }
  WriteJointsCsv(dir / "joints.csv", rows);
  WriteBvh(model, track, {}, dir / "anim.bvh");

  const ParsedBvh bvh = ParsedBvh::Read(dir / "anim.bvh");
  ASSERT_EQ(bvh.num_frames, track.frames.back() - track.frames.front() + 1);
  std::map<std::pair<int, std::string>, Eigen::Vector3d> expected;
  for (const JointPosition& row : ReadJointsCsv(dir / "joints.csv")) expected[{row.frame, row.joint}] = row.position;
  double worst = 0.0;
  int compared = 0;
  for (int f = 0; f < bvh.num_frames; ++f) {
    const int frame = track.frames.front() + f;
    const int source = frame == track.frames.front() + missing ? frame - 1 : frame;  // held pose
    const std::vector<Eigen::Vector3d> positions = bvh.Positions(f);
    for (size_t n = 0; n < bvh.nodes.size(); ++n) {
      // BVH (X, Y, Z) = world (x, z, −y).
      const Eigen::Vector3d in_world(positions[n].x(), -positions[n].z(), positions[n].y());
      worst = std::max(worst, (in_world - expected.at({source, bvh.nodes[n].name})).norm());
      ++compared;
    }
  }
  std::cout << "BVH vs joints.csv: " << compared << " joint positions, max difference " << worst << " m\n";
  EXPECT_LT(worst, 1e-4);
}

}  // namespace
}  // namespace fishmocap
