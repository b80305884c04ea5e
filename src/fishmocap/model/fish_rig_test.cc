#include "fishmocap/model/fish_rig.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>

#include <sys/wait.h>

#include <ceres/jet.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <Eigen/Geometry>

#include "fishmocap/model/gltf_io.h"
#include "fishmocap/model/species.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using testing::Uniform;

FishPose RandomPose(const PoseLayout& layout) {
  FishPose pose;
  pose.root_position = Eigen::Vector3d(Uniform(0.0, 0.26), Uniform(0.0, 0.18), Uniform(0.0, 0.15));
  pose.yaw = Uniform(-kPi, kPi);
  pose.pitch = Uniform(-1.2, 1.2);
  pose.roll = Uniform(-0.5, 0.5);
  for (int k = 0; k < layout.num_bend; ++k) pose.bend.push_back(Uniform(-0.7, 0.7));
  for (int k = 0; k < layout.num_dorsoventral; ++k) pose.dorsoventral.push_back(Uniform(-0.3, 0.3));
  pose.scale = Eigen::Vector3d(Uniform(0.8, 1.2), Uniform(0.8, 1.2), Uniform(0.8, 1.2));
  return pose;
}

// Turning angle of the chain at joint c (between the segments c−1 → c and c → c+1).
double TurningAngle(const std::vector<Eigen::Vector3d>& joints, const std::vector<int>& chain, int c) {
  const Eigen::Vector3d in = joints[chain[c]] - joints[chain[c - 1]];
  const Eigen::Vector3d out = joints[chain[c + 1]] - joints[chain[c]];
  return std::atan2(in.cross(out).norm(), in.dot(out));
}

TEST(PoseLayout, Nominal) {
  PoseLayout layout;
  layout.num_bend = 3;
  layout.num_dorsoventral = 1;
  EXPECT_EQ(layout.Size(), 13);
  const std::vector<std::string> names = layout.Names();
  ASSERT_EQ(int(names.size()), layout.Size());
  EXPECT_EQ(names[0], "x");
  EXPECT_EQ(names[3], "yaw");
  EXPECT_EQ(names[5], "roll");
  EXPECT_EQ(names[6], "bend_0");
  EXPECT_EQ(names[9], "dv_0");
  EXPECT_EQ(names[10], "scale_x");
  const FishPose pose = RandomPose(layout);
  const std::vector<double> params = layout.Pack(pose);
  EXPECT_EQ(params[PoseLayout::kPitch], pose.pitch);
  EXPECT_EQ(params[PoseLayout::kBend + 2], pose.bend[2]);
  EXPECT_EQ(params[layout.ScaleIndex() + 2], pose.scale.z());
  EXPECT_EQ(layout.Pack(layout.Unpack(params)), params);
  EXPECT_THROW(layout.Unpack({1.0, 2.0}), Error);
  FishPose wrong = pose;
  wrong.bend.pop_back();
  EXPECT_THROW(layout.Pack(wrong), Error);
}

TEST(FishRig, OrientationMatchesAngleAxis) {
  const FishModel model = MakeSpeciesModel("guppy");
  const FishRig rig(model, RigOptions{/*num_bend=*/1, /*num_dorsoventral=*/0, ""});
  const std::vector<Eigen::Matrix4d> rest = model.RestWorldFromJoint();
  for (int trial = 0; trial < 20; ++trial) {
    FishPose pose = RandomPose(rig.layout());
    pose.bend = {0.0};
    // Independent: yaw about world z, then pitch (nose up = negative about y), then roll about x.
    const Eigen::Matrix3d rotation =
        (Eigen::AngleAxisd(pose.yaw, Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(-pose.pitch, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(pose.roll, Eigen::Vector3d::UnitX())).toRotationMatrix();
    const std::vector<Eigen::Vector3d> joints = rig.JointPositions(pose);
    for (int j = 0; j < rig.num_joints(); ++j) {
      const Eigen::Vector3d expected =
          pose.root_position + rotation * pose.scale.asDiagonal() * rest[j].topRightCorner<3, 1>();
      EXPECT_LT((joints[j] - expected).norm(), 1e-12);
    }
    // The forward axis as DESIGN.md defines yaw and pitch.
    const Eigen::Vector3d forward(std::cos(pose.pitch) * std::cos(pose.yaw),
                                  std::cos(pose.pitch) * std::sin(pose.yaw), std::sin(pose.pitch));
    const Eigen::Vector3d head_to_spine = (joints[0] - joints[1]).normalized();
    EXPECT_LT((head_to_spine - forward).norm(), 1e-12);
  }
}

TEST(FishRig, SignsOfPitchRollAndBend) {
  const FishModel model = MakeSpeciesModel("three_spined_stickleback");
  const FishRig rig(model, RigOptions{1, 1, ""});
  std::vector<Eigen::Vector3d> positions;
  const int snout = 0;  // the first body vertex is the snout tip
  const int tail = rig.chain().back();

  FishPose pose;
  pose.bend = {0.0};
  pose.dorsoventral = {0.0};
  pose.pitch = 0.3;
  rig.PoseVertices(pose, &positions);
  EXPECT_GT(positions[snout].z(), 0.0);  // nose up

  pose.pitch = 0.0;
  pose.roll = 0.4;
  rig.PoseVertices(pose, &positions);
  // The left pectoral fin's tip (most +y rest vertex) rises with positive roll.
  int left = 0;
  for (int v = 0; v < rig.num_vertices(); ++v) {
    if (rig.rest_positions()[v].y() > rig.rest_positions()[left].y()) left = v;
  }
  EXPECT_GT(positions[left].z(), rig.rest_positions()[left].z());

  pose.roll = 0.0;
  pose.bend = {0.5};
  EXPECT_LT(rig.JointPositions(pose)[tail].y(), -1e-3);  // tail to the right
  pose.bend = {0.0};
  pose.dorsoventral = {0.5};
  EXPECT_GT(rig.JointPositions(pose)[tail].z(), 1e-3);  // tail up
}

TEST(FishRig, SingleBendIsConstantCurvature) {
  const FishModel model = MakeSpeciesModel("sailfin_molly_female");
  const FishRig rig(model, RigOptions{1, 0, ""});
  const std::vector<int>& chain = rig.chain();
  ASSERT_EQ(chain.size(), 8u);
  EXPECT_EQ(model.joints[chain.back()].name, "caudal_3");
  // Arc-length shares from the rest joint positions.
  const std::vector<Eigen::Matrix4d> rest = model.RestWorldFromJoint();
  std::vector<double> s = {0.0};
  for (size_t c = 1; c < chain.size(); ++c) {
    s.push_back(s.back() + (rest[chain[c]].topRightCorner<3, 1>() - rest[chain[c - 1]].topRightCorner<3, 1>()).norm());
  }
  for (double& value : s) value /= s.back();
  const int n = int(chain.size());
  FishPose pose;
  pose.bend = {0.8};
  const std::vector<Eigen::Vector3d> joints = rig.JointPositions(pose);
  for (int c = 1; c < n - 1; ++c) {
    const double begin = c == 1 ? 0.0 : 0.5 * (s[c - 1] + s[c]);
    const double end = 0.5 * (s[c] + s[c + 1]);
    EXPECT_NEAR(TurningAngle(joints, chain, c), 0.8 * (end - begin), 1e-12) << "joint " << c;
  }
  // The total turning including the last joint is the bend value.
  EXPECT_NEAR(rig.bend_profile().sum(), 1.0, 1e-12);
}

TEST(FishRig, OneValuePerJointAndThreeParts) {
  const FishModel model = MakeSpeciesModel("guppy");
  const FishRig per_joint(model, RigOptions{7, 0, ""});
  FishPose pose;
  for (int k = 0; k < 7; ++k) pose.bend.push_back(0.05 * (k + 1));
  const std::vector<Eigen::Vector3d> joints = per_joint.JointPositions(pose);
  for (int c = 1; c < 7; ++c) {
    EXPECT_NEAR(TurningAngle(joints, per_joint.chain(), c), pose.bend[c - 1], 1e-12);
  }

  const FishRig three(model, RigOptions{3, 0, ""});
  const Eigen::MatrixXd& profile = three.bend_profile();
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(profile.col(k).sum(), 1.0, 1e-12);
  // Front-body bending leaves the tail straight, tail bending the front.
  FishPose front;
  front.bend = {0.6, 0.0, 0.0};
  const std::vector<Eigen::Vector3d> front_joints = three.JointPositions(front);
  EXPECT_GT(TurningAngle(front_joints, three.chain(), 1), 0.05);
  EXPECT_NEAR(TurningAngle(front_joints, three.chain(), 6), 0.0, 1e-12);
  FishPose tail;
  tail.bend = {0.0, 0.0, 0.6};
  const std::vector<Eigen::Vector3d> tail_joints = three.JointPositions(tail);
  EXPECT_NEAR(TurningAngle(tail_joints, three.chain(), 1), 0.0, 1e-12);
  EXPECT_GT(TurningAngle(tail_joints, three.chain(), 6), 0.05);

  EXPECT_THROW(FishRig(model, RigOptions{8, 0, ""}), Error);
}

// WithJointBends: the rig built with one value per joint, and the pose of
// the three-value rig with its bends mapped through the profile.
TEST(FishRig, WithJointBendsPosesWhatTheProfilePoses) {
  const FishModel model = MakeSpeciesModel("guppy");
  const FishRig three(model, RigOptions{3, 1, ""});
  const FishRig joints = three.WithJointBends();
  const FishRig per_joint(model, RigOptions{7, 1, ""});
  ASSERT_EQ(joints.layout().num_bend, 7);
  EXPECT_EQ(joints.layout().num_dorsoventral, 1);
  EXPECT_TRUE(joints.bend_profile().isApprox(per_joint.bend_profile()));
  FishPose pose;
  pose.root_position = Eigen::Vector3d(0.01, -0.02, 0.03);
  pose.yaw = 0.4;
  pose.pitch = -0.2;
  pose.bend = {0.3, -0.2, 0.5};
  pose.dorsoventral = {0.1};
  FishPose mapped = pose;
  const Eigen::VectorXd bends = three.bend_profile() * Eigen::Vector3d(pose.bend.data());
  mapped.bend.assign(bends.data(), bends.data() + bends.size());
  std::vector<Eigen::Vector3d> expected, from_joints, from_per_joint;
  three.PoseVertices(pose, &expected);
  joints.PoseVertices(mapped, &from_joints);
  per_joint.PoseVertices(mapped, &from_per_joint);
  ASSERT_EQ(from_joints.size(), expected.size());
  for (size_t v = 0; v < expected.size(); ++v) {
    EXPECT_LT((from_joints[v] - expected[v]).norm(), 1e-12);
    EXPECT_LT((from_per_joint[v] - from_joints[v]).norm(), 1e-12);
  }
}

TEST(FishRig, NamedChainEnd) {
  const FishModel model = MakeSpeciesModel("guppy");
  const FishRig rig(model, RigOptions{1, 0, "spine_3"});
  ASSERT_EQ(rig.chain().size(), 4u);
  EXPECT_EQ(model.joints[rig.chain().back()].name, "spine_3");
  EXPECT_THROW(FishRig(model, RigOptions{1, 0, "fin_ray_9"}), Error);
}

TEST(FishRig, ScaleIsAlongBodyAxes) {
  const FishModel model = MakeSpeciesModel("sailfin_molly_male");
  const FishRig rig(model, RigOptions{1, 0, ""});
  FishPose pose;
  pose.bend = {0.0};
  pose.scale = Eigen::Vector3d(1.2, 0.7, 1.5);
  pose.root_position = Eigen::Vector3d(0.1, 0.05, 0.07);
  std::vector<Eigen::Vector3d> positions;
  rig.PoseVertices(pose, &positions);
  for (int v = 0; v < rig.num_vertices(); ++v) {
    const Eigen::Vector3d expected =
        pose.root_position + pose.scale.cwiseProduct(model.vertices[v].position);
    EXPECT_LT((positions[v] - expected).norm(), 1e-12);
  }
}

// Brute force: every vertex as Σ w · (4×4 world) · (4×4 inverse bind) · v.
TEST(FishRig, SkinningMatchesPerVertexMatrices) {
  const FishModel model = MakeSpeciesModel("three_spined_stickleback");
  const FishRig rig(model, RigOptions{3, 1, ""});
  const FishPose pose = RandomPose(rig.layout());
  const std::vector<double> params = rig.layout().Pack(pose);
  std::vector<Affine34<double>> world(rig.num_joints());
  rig.WorldFromJoint(params.data(), world.data());
  std::vector<Eigen::Vector3d> positions;
  rig.PoseVertices(pose, &positions);
  for (int v = 0; v < rig.num_vertices(); ++v) {
    const Vertex& vertex = model.vertices[v];
    Eigen::Vector4d sum = Eigen::Vector4d::Zero();
    for (int i = 0; i < 4; ++i) {
      Eigen::Matrix4d world4 = Eigen::Matrix4d::Identity();
      world4.topRows<3>() = world[vertex.joints[i]];
      sum += vertex.weights[i] * world4 * model.joints[vertex.joints[i]].inverse_bind *
             vertex.position.homogeneous();
    }
    EXPECT_LT((positions[v] - sum.head<3>()).norm(), 1e-12);
  }
}

// Skinned vertex positions at flat parameters, in double.
std::vector<Eigen::Vector3d> Skin(const FishRig& rig, const std::vector<double>& params) {
  std::vector<Affine34<double>> skinning(rig.num_joints());
  std::vector<Eigen::Vector3d> positions(rig.num_vertices());
  rig.SkinningMatrices(params.data(), skinning.data());
  rig.SkinVertices(skinning.data(), positions.data());
  return positions;
}

TEST(FishRig, JetDerivativesMatchCentralDifferences) {
  constexpr int kParams = 11;  // K = 1, M = 1
  using Jet = ceres::Jet<double, kParams>;
  const FishModel model = MakeSpeciesModel("guppy");
  const FishRig rig(model, RigOptions{1, 1, ""});
  ASSERT_EQ(rig.layout().Size(), kParams);
  const std::vector<double> params = rig.layout().Pack(RandomPose(rig.layout()));
  std::vector<Jet> jet_params(kParams);
  for (int i = 0; i < kParams; ++i) jet_params[i] = Jet(params[i], i);
  std::vector<Affine34<Jet>> jet_skinning(rig.num_joints());
  std::vector<Eigen::Matrix<Jet, 3, 1>> jet_positions(rig.num_vertices());
  rig.SkinningMatrices(jet_params.data(), jet_skinning.data());
  rig.SkinVertices(jet_skinning.data(), jet_positions.data());

  const std::vector<Eigen::Vector3d> value = Skin(rig, params);
  for (int v = 0; v < rig.num_vertices(); ++v) {
    for (int r = 0; r < 3; ++r) EXPECT_NEAR(jet_positions[v][r].a, value[v][r], 1e-15);
  }
  const double step = 1e-6;
  double worst = 0.0;
  for (int i = 0; i < kParams; ++i) {
    std::vector<double> plus = params, minus = params;
    plus[i] += step;
    minus[i] -= step;
    const std::vector<Eigen::Vector3d> up = Skin(rig, plus), down = Skin(rig, minus);
    for (int v = 0; v < rig.num_vertices(); ++v) {
      for (int r = 0; r < 3; ++r) {
        const double numeric = (up[v][r] - down[v][r]) / (2 * step);
        worst = std::max(worst, std::abs(numeric - jet_positions[v][r].v[i]));
      }
    }
  }
  EXPECT_LT(worst, 1e-7);
}

// VertexJacobian against central differences of SkinVertices, for all
// parameters (more than one pass of derivative lanes) and for a subset in
// the middle of the vector.
TEST(FishRig, VertexJacobianMatchesCentralDifferences) {
  const FishModel model = MakeSpeciesModel("zebrafish");
  const FishRig rig(model, RigOptions{3, 1, ""});
  const std::vector<double> params = rig.layout().Pack(RandomPose(rig.layout()));
  std::vector<int> all(params.size());
  for (size_t p = 0; p < params.size(); ++p) all[p] = int(p);
  const std::vector<int> subset = {PoseLayout::kY, PoseLayout::kPitch, PoseLayout::kBend + 1,
                                   rig.layout().DorsoventralIndex(), rig.layout().ScaleIndex() + 2};
  SkinningJacobian jacobian;
  for (const std::vector<int>& active : {all, subset}) {
    rig.ComputeSkinningJacobian(params.data(), active, &jacobian);
    ASSERT_EQ(jacobian.active(), active);
    const int num_active = int(active.size());
    std::vector<double> dposition(3 * active.size());
    double worst = 0.0;
    for (int q = 0; q < num_active; ++q) {
      constexpr double kStep = 1e-6;
      std::vector<double> plus = params, minus = params;
      plus[active[q]] += kStep;
      minus[active[q]] -= kStep;
      const std::vector<Eigen::Vector3d> up = Skin(rig, plus), down = Skin(rig, minus);
      for (int v = 0; v < rig.num_vertices(); ++v) {
        rig.VertexJacobian(jacobian, v, dposition.data());
        for (int r = 0; r < 3; ++r) {
          const double numeric = (up[v][r] - down[v][r]) / (2.0 * kStep);
          worst = std::max(worst, std::abs(numeric - dposition[r * num_active + q]));
        }
      }
    }
    EXPECT_LT(worst, 1e-7) << num_active << " parameters";
  }
  EXPECT_THROW(rig.ComputeSkinningJacobian(params.data(), {PoseLayout::kY, PoseLayout::kX}, &jacobian), Error);
  EXPECT_THROW(rig.ComputeSkinningJacobian(params.data(), {rig.layout().Size()}, &jacobian), Error);
}

// three.js (npm `three`, GLTFLoader + SkinnedMesh) skins the exported file at
// random poses; our skinning of the same file must agree to 1e-6 m. Skipped
// when node or three.js is missing (NODE_PATH from FISHMOCAP_NODE_MODULES,
// default <source>/node_modules).
TEST(FishRig, MatchesThreeJsSkinnedMesh) {
  if (std::system("node --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "node is not installed";
  const char* modules = std::getenv("FISHMOCAP_NODE_MODULES");
  const std::string node_path = modules ? modules : (testing::SourceDir() / "node_modules").string();
  const std::string script = (testing::SourceDir() / "src/fishmocap/model/three_skinning.mjs").string();
  testing::TempDir dir;
  double worst = 0.0;
  int compared = 0;
  for (const SpeciesInfo& species : BuiltInSpecies()) {
    const std::string file = (dir / (species.name + ".glb")).string();
    WriteGltf(MakeSpeciesModel(species.name), file);
    const FishModel model = ReadGltf(file);  // the file's float data, as three.js sees it
    const FishRig rig(model, RigOptions{7, 0, ""});
    nlohmann::json request = {{"model", file}, {"poses", nlohmann::json::array()}};
    std::vector<std::vector<Eigen::Vector3d>> expected;
    for (int trial = 0; trial < 5; ++trial) {
      const FishPose pose = RandomPose(rig.layout());
      const std::vector<double> params = rig.layout().Pack(pose);
      std::vector<Affine34<double>> world(rig.num_joints());
      rig.WorldFromJoint(params.data(), world.data());
      nlohmann::json local;
      for (int j = 0; j < rig.num_joints(); ++j) {
        Eigen::Matrix4d world_j = Eigen::Matrix4d::Identity();
        world_j.topRows<3>() = world[j];
        Eigen::Matrix4d matrix = world_j;
        if (model.joints[j].parent >= 0) {
          Eigen::Matrix4d parent = Eigen::Matrix4d::Identity();
          parent.topRows<3>() = world[model.joints[j].parent];
          matrix = parent.inverse() * world_j;
        }
        local[model.joints[j].name] = std::vector<double>(matrix.data(), matrix.data() + 16);
      }
      request["poses"].push_back({{"local", local}});
      expected.emplace_back();
      rig.PoseVertices(pose, &expected.back());
    }
    const std::string request_file = (dir / "request.json").string();
    const std::string result_file = (dir / "result.json").string();
    testing::WriteFile(request_file, request.dump());
    const int status = std::system(("NODE_PATH='" + node_path + "' node '" + script + "' '" + request_file +
                                    "' '" + result_file + "'").c_str());
    if (WIFEXITED(status) && WEXITSTATUS(status) == 77) GTEST_SKIP() << "three.js is not installed";
    ASSERT_EQ(status, 0) << "three_skinning.mjs failed";
    std::ifstream stream(result_file);
    const nlohmann::json result = nlohmann::json::parse(stream);
    for (size_t p = 0; p < expected.size(); ++p) {
      int offset = 0;  // groups' vertices follow each other in the model
      for (const MeshGroup& group : model.groups) {
        const std::vector<double> three = result["poses"][p][group.name].get<std::vector<double>>();
        for (size_t v = 0; v < three.size() / 3; ++v) {
          const Eigen::Vector3d three_position(three[3 * v], three[3 * v + 1], three[3 * v + 2]);
          worst = std::max(worst, (three_position - expected[p][offset + v]).norm());
          ++compared;
        }
        offset += int(three.size() / 3);
      }
    }
  }
  std::cout << "three.js SkinnedMesh vs FishRig: " << compared << " vertices, max difference " << worst
            << " m\n";
  EXPECT_LT(worst, 1e-6);
}

TEST(ScaleModel, ScalesEveryPoseUniformly) {
  // Scaling the model by f and placing its root at r gives f times the
  // original placed at r / f, at any pose.
  const FishModel original = MakeSpeciesModel("guppy");
  FishModel scaled = original;
  constexpr double kFactor = 1.1;
  ScaleModel(kFactor, &scaled);
  RigOptions options;
  options.num_bend = 3;
  const FishRig rig(original, options), scaled_rig(scaled, options);
  FishPose pose;
  pose.root_position = Eigen::Vector3d(0.1, 0.08, 0.06);
  pose.yaw = 0.7;
  pose.pitch = -0.2;
  pose.bend = {0.3, -0.2, 0.4};
  std::vector<Eigen::Vector3d> a, b;
  scaled_rig.PoseVertices(pose, &a);
  pose.root_position /= kFactor;
  rig.PoseVertices(pose, &b);
  double worst = 0.0;
  for (size_t v = 0; v < a.size(); ++v) worst = std::max(worst, (a[v] - kFactor * b[v]).norm());
  EXPECT_LT(worst, 1e-12);
  EXPECT_THROW(ScaleModel(0.0, &scaled), Error);
}

}  // namespace
}  // namespace fishmocap
