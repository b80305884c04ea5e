#include "fishmocap/io/bvh_writer.h"

#include <cmath>
#include <fstream>
#include <functional>
#include <iomanip>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "fishmocap/io/gltf_animation.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Rotation part of an affine transform's linear part (polar decomposition).
Eigen::Matrix3d RotationOf(const Eigen::Matrix3d& linear) {
  Eigen::Matrix3d rotation, stretch;
  Eigen::Affine3d(Eigen::Affine3d::LinearMatrixType(linear)).computeRotationScaling(&rotation, &stretch);
  return rotation;
}

// Angles (z, x, y) in radians with rotation = Rz(z) · Rx(x) · Ry(y).
Eigen::Vector3d EulerZxy(const Eigen::Matrix3d& rotation) {
  const double x = std::asin(std::clamp(rotation(2, 1), -1.0, 1.0));
  return {std::atan2(-rotation(0, 1), rotation(1, 1)), x, std::atan2(-rotation(2, 0), rotation(2, 2))};
}

}  // namespace

void BvhOptions::Check() const {
  FISHMOCAP_CHECK(std::isfinite(fps) && fps > 0.0) << "the frame rate must be > 0, got " << fps;
}

void WriteBvh(const FishModel& model, const FishTrack& track, const BvhOptions& options,
              const std::filesystem::path& path) {
  options.Check();
  const std::string file = path.string();
  FISHMOCAP_CHECK(!track.frames.empty() && track.frames.size() == track.poses.size())
      << file << ": fish " << track.fish << " has no frames";
  RigOptions rig_options;
  rig_options.num_bend = int(track.poses[0].bend.size());
  rig_options.num_dorsoventral = int(track.poses[0].dorsoventral.size());
  const FishRig rig(model, rig_options);
  const int num_joints = rig.num_joints();
  const Eigen::Matrix3d bvh_from_world = GltfFromWorld();
  const std::vector<Eigen::Matrix4d> rest = model.RestWorldFromJoint();
  std::vector<std::vector<int>> children(num_joints);
  for (int j = 1; j < num_joints; ++j) children[model.joints[j].parent].push_back(j);

  std::ofstream stream(path);
  FISHMOCAP_CHECK(bool(stream)) << file << ": cannot open the file for writing";
  stream << std::setprecision(10);
  stream << "HIERARCHY\n";
  std::vector<int> order;  // joints in the order of the hierarchy, which the channels follow
  std::function<void(int, int)> write_joint = [&](int j, int depth) {
    order.push_back(j);
    const std::string indent(2 * depth, ' ');
    const int parent = model.joints[j].parent;
    const Eigen::Vector3d offset =
        parent < 0 ? Eigen::Vector3d::Zero()
                   : Eigen::Vector3d(bvh_from_world * (rest[j].topRightCorner<3, 1>() -
                                                       rest[parent].topRightCorner<3, 1>()));
    stream << indent << (parent < 0 ? "ROOT " : "JOINT ") << model.joints[j].name << "\n" << indent << "{\n";
    stream << indent << "  OFFSET " << offset.x() << " " << offset.y() << " " << offset.z() << "\n";
    stream << indent << "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
    for (int child : children[j]) write_joint(child, depth + 1);
    if (children[j].empty()) {
      stream << indent << "  End Site\n" << indent << "  {\n" << indent << "    OFFSET 0 0 0\n" << indent << "  }\n";
    }
    stream << indent << "}\n";
  };
  write_joint(0, 0);

  const int first = track.frames.front();
  const int num_frames = track.frames.back() - first + 1;
  stream << "MOTION\nFrames: " << num_frames << "\nFrame Time: " << std::setprecision(17) << 1.0 / options.fps
         << "\n" << std::setprecision(10);
  std::vector<Affine34<double>> world_from_joint(num_joints);
  std::vector<Eigen::Matrix3d> orientation(num_joints);  // BVH-frame rotation of each joint, relative to rest
  size_t next = 0;
  for (int frame = first; frame <= track.frames.back(); ++frame) {
    if (next < track.frames.size() && track.frames[next] == frame) {
      const std::vector<double> params = rig.layout().Pack(track.poses[next]);
      rig.WorldFromJoint(params.data(), world_from_joint.data());
      ++next;
    }
    for (int j : order) {
      orientation[j] = bvh_from_world * RotationOf(world_from_joint[j].leftCols<3>()) *
                       RotationOf(rest[j].topLeftCorner<3, 3>()).transpose() * bvh_from_world.transpose();
      const int parent = model.joints[j].parent;
      const Eigen::Vector3d position_in_bvh = bvh_from_world * world_from_joint[j].col(3);
      Eigen::Vector3d translation = position_in_bvh;
      Eigen::Matrix3d local = orientation[j];
      if (parent >= 0) {
        translation = orientation[parent].transpose() *
                      (position_in_bvh - bvh_from_world * world_from_joint[parent].col(3));
        local = orientation[parent].transpose() * orientation[j];
      }
      const Eigen::Vector3d angles = EulerZxy(local).unaryExpr([](double radians) { return Degrees(radians); });
      stream << (parent < 0 ? "" : " ") << translation.x() << " " << translation.y() << " " << translation.z() << " "
             << angles.x() << " " << angles.y() << " " << angles.z();
    }
    stream << "\n";
  }
  FISHMOCAP_CHECK(bool(stream.flush())) << file << ": cannot write the BVH file";
}

}  // namespace fishmocap
