// Pose parameters of a fish and linear blend skinning.
//
// A FishPose places the model's body frame (fish_model.h: origin at the root
// joint, +x forward, +y left, +z up) in the world (tank) frame and bends the
// spine-and-tail chain:
//
//   world_from_body = [R · diag(scale) | root_position],
//   R = Rz(yaw) · Ry(−pitch) · Rx(roll)
//
// so the forward axis points to (cos pitch cos yaw, cos pitch sin yaw, sin pitch)
// in the world: yaw is the heading in the world x–y plane from +x towards +y,
// pitch the forward axis's angle above horizontal (nose up positive), roll the
// right-handed rotation about the forward axis (positive lifts the left side).
//
// The chain runs from the root joint to the deepest descendant (most joints
// below the root; ties go to the one farthest away in the rest pose) or to a
// joint named in RigOptions::chain_end. Chain joint c = 1 … n−1 (the root,
// c = 0, is not bent: its rotation is the orientation) gets
//   lateral angle  θ_c = Σ_k B(c−1, k) · bend[k]          (K = bend.size())
//   dorso-ventral  φ_c = Σ_k D(c−1, k) · dorsoventral[k]  (M values)
// applied in the joint's frame after its rest transform:
//   parent_from_joint = rest_local · Rot(up_c, θ_c) · Rot(left_c, φ_c),
// where up_c and left_c are the body frame's +z and +y axes expressed in the
// joint's rest frame (so the bend is about the fish's local up axis whatever
// the joint's own axes). A positive lateral bend swings the tail towards the
// fish's right (−y); a positive dorso-ventral bend lifts the tail (+z).
//
// Weight profile B (BendProfile, and D the same with M): let s_c ∈ (0, 1] be the
// rest arc length along the chain from the root to joint c, as a fraction of
// the chain's length. Joint c stands for the stretch [a_c, a_{c+1}) with
// a_1 = 0, a_c = (s_{c−1} + s_c) / 2, a_n = 1. With K = n − 1 the profile is the
// identity (one value per joint). Otherwise the chain is split into K equal
// stretches of arc length; value k is the total turning angle of stretch k,
// spread with constant curvature over it: B(c−1, k) = K · |[a_c, a_{c+1}) ∩
// [k/K, (k+1)/K)|. Thus K = 1 bends the whole fish into a circular arc whose
// tangent turns by bend[0] (the reference method's single bending value),
// K = 3 gives front body, rear body and tail, and every column of B sums to 1.
//
// The flat parameter vector (PoseLayout) used by the fitter, in this order:
//   [0..2]  x, y, z        root position, world frame, metres
//   [3]     yaw            radians
//   [4]     pitch          radians
//   [5]     roll           radians
//   [6 .. 6+K−1]           lateral bend values, radians
//   [6+K .. 6+K+M−1]       dorso-ventral bend values, radians
//   [6+K+M .. 6+K+M+2]     scale along length (body x), width (y), height (z); unitless
// It matches the column order of params.csv. Parameters a fit holds fixed
// (roll, scale) stay in the vector and are held constant by the solver.
//
// Skinning is glTF's linear blend skinning: a vertex v in bind space becomes
//   Σ_i w_i · world_from_joint[j_i] · inverse_bind[j_i] · v.
// The templated functions take T = double or ceres::Jet and never allocate:
// the caller provides every buffer. The rig also owns the derivatives of
// skinning, d vertex / d pose parameters (FishRig::ComputeSkinningJacobian,
// then FishRig::VertexJacobian per vertex), which the contour Jacobian uses.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "fishmocap/model/fish_model.h"

namespace fishmocap {

// The rotation of world_from_body, R = Rz(yaw) · Ry(−pitch) · Rx(roll)
// (radians): its columns are the body's forward, left and up axes in the world.
Eigen::Matrix3d BodyRotation(double yaw, double pitch, double roll);
// The body's forward axis in the world, (cos pitch cos yaw, cos pitch sin yaw, sin pitch).
Eigen::Vector3d ForwardAxis(double yaw, double pitch);

// The pose of one fish (see the top of this file for frames and signs).
struct FishPose {
  Eigen::Vector3d root_position = Eigen::Vector3d::Zero();  // world, metres
  double yaw = 0.0;                                         // radians, heading from world +x towards +y
  double pitch = 0.0;                                       // radians, nose up positive
  double roll = 0.0;                                        // radians, about the forward axis, left side up positive
  std::vector<double> bend;                                 // K lateral bend values, radians
  std::vector<double> dorsoventral;                         // M dorso-ventral bend values, radians
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();          // along length, width, height
};

// Index map of the flat parameter vector (see the top of this file).
struct PoseLayout {
  static constexpr int kX = 0;
  static constexpr int kY = 1;
  static constexpr int kZ = 2;
  static constexpr int kYaw = 3;
  static constexpr int kPitch = 4;
  static constexpr int kRoll = 5;
  static constexpr int kBend = 6;

  int num_bend = 1;          // K >= 0
  int num_dorsoventral = 0;  // M >= 0

  int DorsoventralIndex() const { return kBend + num_bend; }
  int ScaleIndex() const { return kBend + num_bend + num_dorsoventral; }
  int Size() const { return ScaleIndex() + 3; }
  // Throws fishmocap::Error for negative counts.
  void Check() const;
  // Parameter names in order: x, y, z, yaw, pitch, roll, bend_0 …, dv_0 …,
  // scale_x, scale_y, scale_z.
  std::vector<std::string> Names() const;
  // Throws unless pose.bend.size() == K and pose.dorsoventral.size() == M.
  std::vector<double> Pack(const FishPose& pose) const;
  // Throws unless params.size() == Size().
  FishPose Unpack(const std::vector<double>& params) const;
};

// How a FishModel is rigged for posing.
struct RigOptions {
  int num_bend = 1;          // K lateral bend values, 0 … number of bendable chain joints
  int num_dorsoventral = 0;  // M dorso-ventral bend values, same range; 0 = off
  // Name of the last joint of the chain; empty = the deepest descendant of the root.
  std::string chain_end;
  // Throws fishmocap::Error for negative counts.
  void Check() const;
};

// A 3×4 affine transform [linear | translation].
template <typename T>
using Affine34 = Eigen::Matrix<T, 3, 4>;

// d skinning matrices / d pose parameters at one pose, for the parameters a
// caller differentiates (FishRig::ComputeSkinningJacobian), and the buffers
// that compute them: reused across calls, it does not allocate once grown to
// the rig's size. One per thread.
class SkinningJacobian {
 public:
  SkinningJacobian();
  ~SkinningJacobian();
  SkinningJacobian(const SkinningJacobian&) = delete;
  SkinningJacobian& operator=(const SkinningJacobian&) = delete;

  // The differentiated parameters (PoseLayout indices, ascending); A of them.
  const std::vector<int>& active() const { return active_; }
  int num_active() const { return int(active_.size()); }

 private:
  friend class FishRig;
  struct Jets;  // forward-mode automatic differentiation buffers
  std::unique_ptr<Jets> jets_;
  std::vector<int> active_;
  // d skinning[j](r, c) / d params[active_[q]] at [(12 j + 4 r + c) · A + q].
  std::vector<double> dskinning_;
};

// Poses and skins one FishModel. Built once per model; the const methods are
// thread-safe.
class FishRig {
 public:
  // Throws fishmocap::Error when the model fails FishModel::Check(), when
  // chain_end names no joint, or when K or M exceed the number of bendable
  // chain joints.
  explicit FishRig(const FishModel& model, const RigOptions& options = {});

  // The same rig with one lateral bend value per bendable chain joint
  // (K = n−1, B = I): each chain joint's lateral angle on its own, the
  // dorso-ventral values unchanged. A pose of this rig with
  // bend = bend_profile() · b is the pose of this one with bend b.
  FishRig WithJointBends() const;

  const PoseLayout& layout() const { return layout_; }
  int num_joints() const { return int(parents_.size()); }
  int num_vertices() const { return int(rest_positions_.size()); }
  // Joint indices of the chain, root first.
  const std::vector<int>& chain() const { return chain_; }
  // (n−1)×K lateral profile B (rows: chain joints 1 … n−1).
  const Eigen::MatrixXd& bend_profile() const { return bend_profile_; }
  // (n−1)×M dorso-ventral profile D.
  const Eigen::MatrixXd& dorsoventral_profile() const { return dorsoventral_profile_; }
  // Rest positions of the vertices (bind space = body frame), metres.
  const std::vector<Eigen::Vector3d>& rest_positions() const { return rest_positions_; }

  // world_from_joint for every joint: params has layout().Size() entries,
  // world_from_joint has num_joints() entries.
  template <typename T>
  void WorldFromJoint(const T* params, Affine34<T>* world_from_joint) const;
  // world_from_joint · inverse_bind for every joint (num_joints() entries).
  template <typename T>
  void SkinningMatrices(const T* params, Affine34<T>* skinning) const;
  // Skinned world positions of all vertices (num_vertices() entries), metres,
  // from the matrices of SkinningMatrices().
  template <typename T>
  void SkinVertices(const Affine34<T>* skinning, Eigen::Matrix<T, 3, 1>* positions) const;

  // d SkinningMatrices / d params at `params` (layout().Size() values) for
  // the parameters `active` (PoseLayout indices, ascending, each below
  // layout().Size()), by forward-mode automatic differentiation of
  // SkinningMatrices, into *jacobian. Throws fishmocap::Error for invalid
  // `active`.
  void ComputeSkinningJacobian(const double* params, const std::vector<int>& active, SkinningJacobian* jacobian) const;
  // d position of vertex v / d params at the pose of `jacobian` (computed by
  // ComputeSkinningJacobian of this rig): 3×A row-major, dposition[r·A + q] =
  // d position(r) / d params[jacobian.active()[q]], metres per parameter unit
  // (A = jacobian.num_active()). The derivative of SkinVertices' position,
  // Σ_i w_i · d skinning[j_i] · (rest_v, 1).
  void VertexJacobian(const SkinningJacobian& jacobian, int v, double* dposition) const;

  // Convenience for double: skinned world positions at a pose (resizes
  // *positions; allocates). Throws when the pose does not fit layout().
  void PoseVertices(const FishPose& pose, std::vector<Eigen::Vector3d>* positions) const;
  // World positions of all joints at a pose (num_joints() entries), metres.
  std::vector<Eigen::Vector3d> JointPositions(const FishPose& pose) const;

 private:
  // One skin influence of a vertex.
  struct Influence {
    int joint;
    double weight;
  };

  PoseLayout layout_;
  std::vector<int> parents_;                    // per joint
  std::vector<Affine34<double>> rest_local_;    // parent_from_joint, per joint
  std::vector<Affine34<double>> inverse_bind_;  // joint_from_bind, per joint
  std::vector<int> chain_index_;                // per joint: index in chain_, or -1
  std::vector<int> chain_;
  std::vector<Eigen::Vector3d> up_in_joint_;    // per chain joint
  std::vector<Eigen::Vector3d> left_in_joint_;  // per chain joint
  Eigen::MatrixXd bend_profile_;
  Eigen::MatrixXd dorsoventral_profile_;
  std::vector<Eigen::Vector3d> rest_positions_;  // per vertex
  std::vector<int> influence_begin_;             // per vertex + 1: offsets into influences_
  std::vector<Influence> influences_;            // non-zero weights only
};

// The bend profile of the top of this file: (n−1)×K, for chain joints whose
// arc-length fractions are arc_length[1 … n−1] (arc_length[0] = 0 is the root,
// increasing, last = 1). Throws unless 0 <= K <= n−1.
Eigen::MatrixXd BendProfile(const std::vector<double>& arc_length, int num_values);

// ---------------------------------------------------------------------------
// Implementation of the templates.

namespace internal {

// Rotation by angle about a fixed unit axis (Rodrigues).
template <typename T>
Eigen::Matrix<T, 3, 3> AxisRotation(const Eigen::Vector3d& axis, const T& angle) {
  using std::cos;
  using std::sin;
  Eigen::Matrix3d cross;
  cross << 0.0, -axis.z(), axis.y(), axis.z(), 0.0, -axis.x(), -axis.y(), axis.x(), 0.0;
  const Eigen::Matrix3d cross2 = cross * cross;
  const T s = sin(angle);
  const T one_minus_c = T(1.0) - cos(angle);
  Eigen::Matrix<T, 3, 3> rotation;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      rotation(r, c) = T(r == c ? 1.0 : 0.0) + s * cross(r, c) + one_minus_c * cross2(r, c);
    }
  }
  return rotation;
}

// a ∘ b for affine 3×4 transforms.
template <typename T, typename U>
Affine34<T> Compose(const Affine34<T>& a, const Affine34<U>& b) {
  Affine34<T> result;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      T sum = c == 3 ? a(r, 3) : T(0.0);
      for (int k = 0; k < 3; ++k) sum += a(r, k) * b(k, c);
      result(r, c) = sum;
    }
  }
  return result;
}

}  // namespace internal

template <typename T>
void FishRig::WorldFromJoint(const T* params, Affine34<T>* world_from_joint) const {
  using std::cos;
  using std::sin;
  const T cy = cos(params[PoseLayout::kYaw]), sy = sin(params[PoseLayout::kYaw]);
  const T cp = cos(params[PoseLayout::kPitch]), sp = sin(params[PoseLayout::kPitch]);
  const T cr = cos(params[PoseLayout::kRoll]), sr = sin(params[PoseLayout::kRoll]);
  // R = Rz(yaw) · Ry(−pitch) · Rx(roll).
  Eigen::Matrix<T, 3, 3> rotation;
  rotation << cy * cp, -cy * sp * sr - sy * cr, -cy * sp * cr + sy * sr, sy * cp, -sy * sp * sr + cy * cr,
      -sy * sp * cr - cy * sr, sp, cp * sr, cp * cr;
  Affine34<T> world_from_body;
  const T* scale = params + layout_.ScaleIndex();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) world_from_body(r, c) = rotation(r, c) * scale[c];
    world_from_body(r, 3) = params[PoseLayout::kX + r];
  }
  const T* bend = params + PoseLayout::kBend;
  const T* dorsoventral = params + layout_.DorsoventralIndex();
  for (int j = 0; j < num_joints(); ++j) {
    const Affine34<T>& parent = parents_[j] < 0 ? world_from_body : world_from_joint[parents_[j]];
    const int c = chain_index_[j];
    if (c <= 0) {
      world_from_joint[j] = internal::Compose(parent, rest_local_[j]);
      continue;
    }
    T lateral(0.0);
    for (int k = 0; k < layout_.num_bend; ++k) lateral += bend_profile_(c - 1, k) * bend[k];
    T vertical(0.0);
    for (int k = 0; k < layout_.num_dorsoventral; ++k) {
      vertical += dorsoventral_profile_(c - 1, k) * dorsoventral[k];
    }
    const Eigen::Matrix<T, 3, 3> bend_rotation =
        internal::AxisRotation(up_in_joint_[c], lateral) * internal::AxisRotation(left_in_joint_[c], vertical);
    Affine34<T> local;
    for (int r = 0; r < 3; ++r) {
      for (int col = 0; col < 3; ++col) {
        T sum(0.0);
        for (int k = 0; k < 3; ++k) sum += rest_local_[j](r, k) * bend_rotation(k, col);
        local(r, col) = sum;
      }
      local(r, 3) = T(rest_local_[j](r, 3));
    }
    world_from_joint[j] = internal::Compose(parent, local);
  }
}

template <typename T>
void FishRig::SkinningMatrices(const T* params, Affine34<T>* skinning) const {
  WorldFromJoint(params, skinning);
  for (int j = 0; j < num_joints(); ++j) {
    skinning[j] = internal::Compose(Affine34<T>(skinning[j]), inverse_bind_[j]);
  }
}

template <typename T>
void FishRig::SkinVertices(const Affine34<T>* skinning, Eigen::Matrix<T, 3, 1>* positions) const {
  const Influence* influences = influences_.data();
  const int* influence_begin = influence_begin_.data();
  const Eigen::Vector3d* rest = rest_positions_.data();
  const int count = num_vertices();
  for (int v = 0; v < count; ++v) {
    const Influence* first = influences + influence_begin[v];
    const Influence* last = influences + influence_begin[v + 1];
    Affine34<T> blended = skinning[first->joint] * first->weight;
    for (const Influence* influence = first + 1; influence != last; ++influence) {
      blended += skinning[influence->joint] * influence->weight;
    }
    positions[v] = blended.template leftCols<3>() * rest[v].template cast<T>() + blended.col(3);
  }
}

}  // namespace fishmocap
