#include "fishmocap/model/fish_rig.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include <ceres/jet.h>

#include "fishmocap/util/check.h"

namespace fishmocap {

Eigen::Matrix3d BodyRotation(double yaw, double pitch, double roll) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d ForwardAxis(double yaw, double pitch) {
  return {std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch)};
}
namespace {

// Forward-mode derivative lanes per skinning pass (ComputeSkinningJacobian).
constexpr int kJetLanes = 4;
using Jet = ceres::Jet<double, kJetLanes>;

Affine34<double> TopRows(const Eigen::Matrix4d& matrix) { return matrix.topRows<3>(); }

// The deepest descendant of the root: most joints below the root; ties go to
// the largest rest distance from the root, then to the lowest index.
int DeepestJoint(const FishModel& model, const std::vector<Eigen::Matrix4d>& rest_world) {
  std::vector<int> depth(model.joints.size(), 0);
  int best = 0;
  for (size_t j = 1; j < model.joints.size(); ++j) {
    depth[j] = depth[model.joints[j].parent] + 1;
    const double distance = rest_world[j].topRightCorner<3, 1>().norm();
    const double best_distance = rest_world[best].topRightCorner<3, 1>().norm();
    if (depth[j] > depth[best] || (depth[j] == depth[best] && distance > best_distance)) {
      best = int(j);
    }
  }
  return best;
}

}  // namespace

void PoseLayout::Check() const {
  FISHMOCAP_CHECK(num_bend >= 0 && num_dorsoventral >= 0)
      << "pose layout: negative bend counts " << num_bend << ", " << num_dorsoventral;
}

std::vector<std::string> PoseLayout::Names() const {
  std::vector<std::string> names = {"x", "y", "z", "yaw", "pitch", "roll"};
  for (int k = 0; k < num_bend; ++k) names.push_back("bend_" + std::to_string(k));
  for (int k = 0; k < num_dorsoventral; ++k) names.push_back("dv_" + std::to_string(k));
  for (const char* axis : {"scale_x", "scale_y", "scale_z"}) names.push_back(axis);
  return names;
}

std::vector<double> PoseLayout::Pack(const FishPose& pose) const {
  Check();
  FISHMOCAP_CHECK(int(pose.bend.size()) == num_bend && int(pose.dorsoventral.size()) == num_dorsoventral)
      << "pose has " << pose.bend.size() << " bend and " << pose.dorsoventral.size()
      << " dorso-ventral values; the layout expects " << num_bend << " and " << num_dorsoventral;
  std::vector<double> params(Size());
  for (int i = 0; i < 3; ++i) params[kX + i] = pose.root_position[i];
  params[kYaw] = pose.yaw;
  params[kPitch] = pose.pitch;
  params[kRoll] = pose.roll;
  std::copy(pose.bend.begin(), pose.bend.end(), params.begin() + kBend);
  std::copy(pose.dorsoventral.begin(), pose.dorsoventral.end(), params.begin() + DorsoventralIndex());
  for (int i = 0; i < 3; ++i) params[ScaleIndex() + i] = pose.scale[i];
  return params;
}

FishPose PoseLayout::Unpack(const std::vector<double>& params) const {
  Check();
  FISHMOCAP_CHECK_EQ(int(params.size()), Size()) << "pose parameter vector has the wrong size";
  FishPose pose;
  pose.root_position = Eigen::Vector3d(params[kX], params[kY], params[kZ]);
  pose.yaw = params[kYaw];
  pose.pitch = params[kPitch];
  pose.roll = params[kRoll];
  pose.bend.assign(params.begin() + kBend, params.begin() + DorsoventralIndex());
  pose.dorsoventral.assign(params.begin() + DorsoventralIndex(), params.begin() + ScaleIndex());
  pose.scale = Eigen::Vector3d(params[ScaleIndex()], params[ScaleIndex() + 1], params[ScaleIndex() + 2]);
  return pose;
}

void RigOptions::Check() const {
  FISHMOCAP_CHECK(num_bend >= 0 && num_dorsoventral >= 0)
      << "rig options: negative bend counts " << num_bend << ", " << num_dorsoventral;
}

Eigen::MatrixXd BendProfile(const std::vector<double>& arc_length, int num_values) {
  const int num_bent = int(arc_length.size()) - 1;
  FISHMOCAP_CHECK(num_values >= 0 && num_values <= num_bent)
      << "cannot map " << num_values << " bend values onto " << num_bent << " chain joints";
  if (num_values == num_bent) return Eigen::MatrixXd::Identity(num_bent, num_bent);
  Eigen::MatrixXd profile = Eigen::MatrixXd::Zero(num_bent, num_values);
  for (int c = 1; c <= num_bent; ++c) {
    const double begin = c == 1 ? 0.0 : 0.5 * (arc_length[c - 1] + arc_length[c]);
    const double end = c == num_bent ? 1.0 : 0.5 * (arc_length[c] + arc_length[c + 1]);
    for (int k = 0; k < num_values; ++k) {
      const double overlap = std::min(end, double(k + 1) / num_values) - std::max(begin, double(k) / num_values);
      profile(c - 1, k) = num_values * std::max(overlap, 0.0);
    }
  }
  return profile;
}

FishRig FishRig::WithJointBends() const {
  FishRig rig = *this;
  const int num_bent = int(chain_.size()) - 1;
  rig.bend_profile_ = Eigen::MatrixXd::Identity(num_bent, num_bent);
  rig.layout_.num_bend = num_bent;
  return rig;
}

FishRig::FishRig(const FishModel& model, const RigOptions& options) {
  model.Check();
  options.Check();
  const int num_joints = int(model.joints.size());
  const std::vector<Eigen::Matrix4d> rest_world = model.RestWorldFromJoint();
  for (const Joint& joint : model.joints) {
    parents_.push_back(joint.parent);
    rest_local_.push_back(TopRows(joint.rest_local));
    inverse_bind_.push_back(TopRows(joint.inverse_bind));
  }

  int end = DeepestJoint(model, rest_world);
  if (!options.chain_end.empty()) {
    end = model.FindJoint(options.chain_end);
    FISHMOCAP_CHECK(end >= 0) << "model '" << model.name << "' has no joint '" << options.chain_end
                              << "' to end the bending chain";
  }
  for (int j = end; j >= 0; j = model.joints[j].parent) chain_.push_back(j);
  std::reverse(chain_.begin(), chain_.end());
  chain_index_.assign(num_joints, -1);
  for (size_t c = 0; c < chain_.size(); ++c) chain_index_[chain_[c]] = int(c);

  // Arc-length fractions of the chain joints in the rest pose; equal steps
  // when all joints coincide.
  std::vector<double> arc_length(chain_.size(), 0.0);
  for (size_t c = 1; c < chain_.size(); ++c) {
    arc_length[c] =
        arc_length[c - 1] +
        (rest_world[chain_[c]].topRightCorner<3, 1>() - rest_world[chain_[c - 1]].topRightCorner<3, 1>()).norm();
  }
  for (size_t c = 1; c < chain_.size(); ++c) {
    arc_length[c] = arc_length.back() > 0.0 ? arc_length[c] / arc_length.back() : double(c) / double(chain_.size() - 1);
  }
  const int num_bent = int(chain_.size()) - 1;
  FISHMOCAP_CHECK(options.num_bend <= num_bent && options.num_dorsoventral <= num_bent)
      << "model '" << model.name << "': the bending chain has " << num_bent << " bendable joints, fewer than the "
      << options.num_bend << " lateral or " << options.num_dorsoventral << " dorso-ventral bend values asked for";
  bend_profile_ = BendProfile(arc_length, options.num_bend);
  dorsoventral_profile_ = BendProfile(arc_length, options.num_dorsoventral);
  layout_.num_bend = options.num_bend;
  layout_.num_dorsoventral = options.num_dorsoventral;

  // The body frame's up and left axes in each chain joint's rest frame.
  for (int j : chain_) {
    const Eigen::Matrix3d joint_from_body = rest_world[j].topLeftCorner<3, 3>().inverse();
    up_in_joint_.push_back((joint_from_body * Eigen::Vector3d::UnitZ()).normalized());
    left_in_joint_.push_back((joint_from_body * Eigen::Vector3d::UnitY()).normalized());
  }

  influence_begin_.push_back(0);
  for (const Vertex& vertex : model.vertices) {
    rest_positions_.push_back(vertex.position);
    for (int i = 0; i < 4; ++i) {
      if (vertex.weights[i] > 0.0) influences_.push_back({vertex.joints[i], vertex.weights[i]});
    }
    influence_begin_.push_back(int(influences_.size()));
  }
}

struct SkinningJacobian::Jets {
  std::vector<Jet> params;              // per pose parameter
  std::vector<Affine34<Jet>> skinning;  // per joint
};

SkinningJacobian::SkinningJacobian() : jets_(std::make_unique<Jets>()) {}
SkinningJacobian::~SkinningJacobian() = default;

void FishRig::ComputeSkinningJacobian(const double* params, const std::vector<int>& active,
                                      SkinningJacobian* jacobian) const {
  const int num_params = layout_.Size();
  for (size_t q = 0; q < active.size(); ++q) {
    FISHMOCAP_CHECK(active[q] >= 0 && active[q] < num_params && (q == 0 || active[q] > active[q - 1]))
        << "the differentiated pose parameters must be ascending indices below " << num_params;
  }
  jacobian->active_ = active;
  const int num_active = int(active.size());
  const int joints = num_joints();
  std::vector<Jet>& params_jet = jacobian->jets_->params;
  std::vector<Affine34<Jet>>& skinning_jet = jacobian->jets_->skinning;
  params_jet.resize(num_params);
  skinning_jet.resize(joints);
  jacobian->dskinning_.resize(size_t(joints) * 12 * num_active);
  // kJetLanes parameters per pass.
  for (int first = 0; first < num_active; first += kJetLanes) {
    for (int p = 0; p < num_params; ++p) params_jet[p] = Jet(params[p]);
    const int lanes = std::min(kJetLanes, num_active - first);
    for (int lane = 0; lane < lanes; ++lane) {
      params_jet[size_t(active[size_t(first + lane)])] = Jet(params[size_t(active[size_t(first + lane)])], lane);
    }
    SkinningMatrices(params_jet.data(), skinning_jet.data());
    for (int j = 0; j < joints; ++j) {
      for (int entry = 0; entry < 12; ++entry) {
        const Jet& value = skinning_jet[j](entry / 4, entry % 4);
        double* row = jacobian->dskinning_.data() + (size_t(j) * 12 + entry) * num_active + first;
        for (int lane = 0; lane < lanes; ++lane) row[lane] = value.v[lane];
      }
    }
  }
}

void FishRig::VertexJacobian(const SkinningJacobian& jacobian, int v, double* dposition) const {
  const int num_active = jacobian.num_active();
  std::fill(dposition, dposition + 3 * num_active, 0.0);
  const Eigen::Vector3d& rest = rest_positions_[v];
  const double homogeneous[4] = {rest.x(), rest.y(), rest.z(), 1.0};
  for (int i = influence_begin_[v]; i < influence_begin_[v + 1]; ++i) {
    const Influence& influence = influences_[i];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        const double* d = jacobian.dskinning_.data() + (size_t(influence.joint) * 12 + r * 4 + c) * num_active;
        const double factor = influence.weight * homogeneous[c];
        for (int p = 0; p < num_active; ++p) dposition[r * num_active + p] += factor * d[p];
      }
    }
  }
}

void FishRig::PoseVertices(const FishPose& pose, std::vector<Eigen::Vector3d>* positions) const {
  const std::vector<double> params = layout_.Pack(pose);
  std::vector<Affine34<double>> skinning(num_joints());
  SkinningMatrices(params.data(), skinning.data());
  positions->resize(num_vertices());
  SkinVertices(skinning.data(), positions->data());
}

std::vector<Eigen::Vector3d> FishRig::JointPositions(const FishPose& pose) const {
  const std::vector<double> params = layout_.Pack(pose);
  std::vector<Affine34<double>> world_from_joint(num_joints());
  WorldFromJoint(params.data(), world_from_joint.data());
  std::vector<Eigen::Vector3d> positions;
  for (const Affine34<double>& transform : world_from_joint) positions.push_back(transform.col(3));
  return positions;
}

}  // namespace fishmocap
