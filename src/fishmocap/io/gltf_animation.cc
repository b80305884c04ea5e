#include "fishmocap/io/gltf_animation.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

#include <Eigen/Geometry>

#include "fishmocap/model/fish_rig.h"
#include "fishmocap/model/gltf_document.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// A joint transform is taken to have shear when its stretch matrix differs
// from a diagonal one by more than this.
constexpr double kShearTolerance = 1e-9;
// A root scale that changes by more than this over a track gets a scale channel.
constexpr double kScaleChangeTolerance = 1e-12;

struct Trs {
  Eigen::Vector3d translation;
  Eigen::Quaterniond rotation;
  Eigen::Vector3d scale;
};

Trs Decompose(const Affine34<double>& transform, const std::string& what) {
  const Eigen::Affine3d affine(Eigen::Matrix4d(
      (Eigen::Matrix4d() << transform, 0.0, 0.0, 0.0, 1.0).finished()));
  Eigen::Matrix3d rotation, stretch;
  affine.computeRotationScaling(&rotation, &stretch);
  const Eigen::Vector3d scale = stretch.diagonal();
  FISHMOCAP_CHECK((stretch - Eigen::Matrix3d(scale.asDiagonal())).norm() <= kShearTolerance)
      << what << ": the joint transform has shear, which glTF nodes cannot hold";
  return {transform.col(3), Eigen::Quaterniond(rotation).normalized(), scale};
}

void SetNodeTrs(const Trs& trs, tinygltf::Node* node) {
  node->matrix.clear();
  node->translation = {trs.translation.x(), trs.translation.y(), trs.translation.z()};
  node->rotation = {trs.rotation.x(), trs.rotation.y(), trs.rotation.z(), trs.rotation.w()};
  if (trs.scale.isOnes(kScaleChangeTolerance)) {
    node->scale.clear();
  } else {
    node->scale = {trs.scale.x(), trs.scale.y(), trs.scale.z()};
  }
}

// The joints an animation moves: the root and the bent chain joints.
std::vector<int> AnimatedJoints(const FishRig& rig) {
  std::vector<int> animated = {0};
  for (size_t c = 1; c < rig.chain().size(); ++c) animated.push_back(rig.chain()[c]);
  return animated;
}

// The keys of a track: keys[a][f] is the local transform (parent_from_joint;
// world_from_joint for the root) of joint animated[a] at frame f, rotations
// on the hemisphere of the previous key. `what` names the fish in errors.
std::vector<std::vector<Trs>> PoseKeys(const FishModel& model, const FishRig& rig, const std::vector<int>& animated,
                                       const FishTrack& track, const std::string& what) {
  std::vector<std::vector<Trs>> keys(animated.size());
  std::vector<Affine34<double>> world_from_joint(model.joints.size());
  for (size_t f = 0; f < track.poses.size(); ++f) {
    const std::vector<double> params = rig.layout().Pack(track.poses[f]);
    rig.WorldFromJoint(params.data(), world_from_joint.data());
    for (size_t a = 0; a < animated.size(); ++a) {
      const int j = animated[a];
      const int parent = model.joints[j].parent;
      Affine34<double> local = world_from_joint[j];
      if (parent >= 0) {
        Eigen::Matrix4d parent_matrix = Eigen::Matrix4d::Identity();
        parent_matrix.topRows<3>() = world_from_joint[parent];
        Eigen::Matrix4d joint_matrix = Eigen::Matrix4d::Identity();
        joint_matrix.topRows<3>() = world_from_joint[j];
        local = (parent_matrix.inverse() * joint_matrix).topRows<3>();
      }
      Trs trs = Decompose(local, what + " joint '" + model.joints[j].name + "'");
      if (f > 0 && trs.rotation.dot(keys[a].back().rotation) < 0.0) trs.rotation.coeffs() *= -1.0;
      keys[a].push_back(trs);
    }
  }
  return keys;
}

// Appends one fish's nodes to `gltf`: "fish_<id>" under the tank (node 0),
// copies of the model document's joint nodes under it (same order), its skin,
// and its mesh nodes at the scene root. Returns the node of its root joint.
int AppendFishNodes(const tinygltf::Model& base, int num_joints, int num_groups, const std::string& fish_name,
                    tinygltf::Model* gltf, tinygltf::Scene* scene) {
  const int fish_node = int(gltf->nodes.size());
  tinygltf::Node fish;
  fish.name = fish_name;
  fish.children.push_back(fish_node + 1);
  gltf->nodes.push_back(fish);
  gltf->nodes[0].children.push_back(fish_node);
  const int first_joint = fish_node + 1;
  for (int j = 0; j < num_joints; ++j) {
    tinygltf::Node node = base.nodes[j];
    for (int& child : node.children) child += first_joint;
    gltf->nodes.push_back(node);
  }
  tinygltf::Skin skin = base.skins[0];
  for (int& joint : skin.joints) joint += first_joint;
  skin.skeleton = first_joint;
  skin.name = fish_name;
  gltf->skins.push_back(skin);
  for (int g = 0; g < num_groups; ++g) {
    tinygltf::Node node = base.nodes[num_joints + g];
    node.name += "_" + fish_name;
    node.skin = int(gltf->skins.size()) - 1;
    gltf->nodes.push_back(node);
    scene->nodes.push_back(int(gltf->nodes.size()) - 1);
  }
  return first_joint;
}

// Appends `other`'s mesh data to *gltf: its buffer's bytes after buffer 0's
// (4-byte aligned), its buffer views, accessors and meshes renumbered.
// Returns `other` with its nodes and skins pointing at them (a base for
// AppendFishNodes).
tinygltf::Model AppendMeshData(tinygltf::Model other, tinygltf::Model* gltf) {
  FISHMOCAP_CHECK(other.buffers.size() == 1 && gltf->buffers.size() == 1) << "one buffer per document";
  std::vector<unsigned char>& data = gltf->buffers[0].data;
  data.resize((data.size() + 3) / 4 * 4, 0);
  const size_t byte_offset = data.size();
  data.insert(data.end(), other.buffers[0].data.begin(), other.buffers[0].data.end());
  const int first_view = int(gltf->bufferViews.size()), first_accessor = int(gltf->accessors.size());
  const int first_mesh = int(gltf->meshes.size());
  for (tinygltf::BufferView view : other.bufferViews) {
    view.buffer = 0;
    view.byteOffset += byte_offset;
    gltf->bufferViews.push_back(view);
  }
  for (tinygltf::Accessor accessor : other.accessors) {
    if (accessor.bufferView >= 0) accessor.bufferView += first_view;
    gltf->accessors.push_back(accessor);
  }
  for (tinygltf::Mesh mesh : other.meshes) {
    for (tinygltf::Primitive& primitive : mesh.primitives) {
      for (auto& attribute : primitive.attributes) attribute.second += first_accessor;
      if (primitive.indices >= 0) primitive.indices += first_accessor;
    }
    gltf->meshes.push_back(mesh);
  }
  for (tinygltf::Node& node : other.nodes) {
    if (node.mesh >= 0) node.mesh += first_mesh;
  }
  for (tinygltf::Skin& skin : other.skins) {
    if (skin.inverseBindMatrices >= 0) skin.inverseBindMatrices += first_accessor;
  }
  return other;
}

// Appends the animation of one fish: one shared time accessor (frame / fps
// seconds), then translation and rotation channels of every animated joint
// and the root's scale channel when its scale changes. `what` names the fish
// in errors.
void AppendFishAnimation(const FishModel& model, const FishTrack& track, const std::vector<int>& animated,
                         const std::vector<std::vector<Trs>>& keys, int first_joint, double fps,
                         const std::string& fish_name, const std::string& what, tinygltf::Model* gltf) {
  std::vector<float> times;
  for (int frame : track.frames) times.push_back(float(frame / fps));
  FISHMOCAP_CHECK(std::adjacent_find(times.begin(), times.end(), std::greater_equal<float>()) == times.end())
      << what << ": key times are not increasing";
  const int input =
      AppendAccessor(times, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, 0, /*with_bounds=*/true, gltf);
  tinygltf::Animation animation;
  animation.name = fish_name;
  auto add_channel = [&](int node, const std::string& property, const std::vector<float>& values, int type) {
    tinygltf::AnimationSampler sampler;
    sampler.input = input;
    sampler.output = AppendAccessor(values, TINYGLTF_COMPONENT_TYPE_FLOAT, type, 0, /*with_bounds=*/false, gltf);
    sampler.interpolation = "LINEAR";
    animation.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = int(animation.samplers.size()) - 1;
    channel.target_node = node;
    channel.target_path = property;
    animation.channels.push_back(channel);
  };
  for (size_t a = 0; a < animated.size(); ++a) {
    std::vector<float> translations, rotations, scales;
    bool scale_changes = false;
    for (const Trs& trs : keys[a]) {
      translations.insert(translations.end(), {float(trs.translation.x()), float(trs.translation.y()),
                                               float(trs.translation.z())});
      rotations.insert(rotations.end(), {float(trs.rotation.x()), float(trs.rotation.y()),
                                         float(trs.rotation.z()), float(trs.rotation.w())});
      scales.insert(scales.end(), {float(trs.scale.x()), float(trs.scale.y()), float(trs.scale.z())});
      scale_changes |= !trs.scale.isApprox(keys[a][0].scale, kScaleChangeTolerance);
    }
    const int node = first_joint + animated[a];
    add_channel(node, "translation", translations, TINYGLTF_TYPE_VEC3);
    add_channel(node, "rotation", rotations, TINYGLTF_TYPE_VEC4);
    if (a == 0 && scale_changes) add_channel(node, "scale", scales, TINYGLTF_TYPE_VEC3);
    FISHMOCAP_CHECK(a == 0 || !scale_changes)
        << what << " joint '" << model.joints[animated[a]].name << "' changes its scale, which only the root may do";
  }
  gltf->animations.push_back(animation);
}

}  // namespace

void GltfAnimationOptions::Check() const {
  FISHMOCAP_CHECK(std::isfinite(fps) && fps > 0.0) << "the frame rate must be > 0, got " << fps;
}

Eigen::Matrix3d GltfFromWorld() {
  Eigen::Matrix3d gltf_from_world;
  gltf_from_world << 1.0, 0.0, 0.0,
                     0.0, 0.0, 1.0,
                     0.0, -1.0, 0.0;
  return gltf_from_world;
}

void WriteGltfAnimation(const FishModel& model, const std::vector<FishTrack>& tracks,
                        const GltfAnimationOptions& options, const std::filesystem::path& path,
                        const std::map<int, FishModel>& own_models) {
  options.Check();
  const std::string file = path.string();
  IsBinaryGltfPath(path);  // throws for another extension before any work
  FISHMOCAP_CHECK(!tracks.empty()) << file << ": no fish to export";
  const tinygltf::Model base = GltfDocumentOf(model);
  const int num_joints = int(model.joints.size());
  const int num_groups = int(model.groups.size());

  tinygltf::Model gltf;
  gltf.asset = base.asset;
  // The model's mesh, unless every fish has its own (an unused mesh).
  const bool shared = std::any_of(tracks.begin(), tracks.end(),
                                  [&](const FishTrack& track) { return own_models.count(track.fish) == 0; });
  gltf.buffers = shared ? base.buffers : std::vector<tinygltf::Buffer>(1);
  if (shared) {
    gltf.bufferViews = base.bufferViews;
    gltf.accessors = base.accessors;
    gltf.meshes = base.meshes;
  }

  tinygltf::Node tank;
  tank.name = "tank";
  const Eigen::Quaterniond gltf_from_world(GltfFromWorld());
  tank.rotation = {gltf_from_world.x(), gltf_from_world.y(), gltf_from_world.z(), gltf_from_world.w()};
  gltf.nodes.push_back(tank);
  tinygltf::Scene scene;
  scene.name = "fishmocap";
  scene.nodes.push_back(0);

  for (const FishTrack& track : tracks) {
    const std::string fish_name = "fish_" + std::to_string(track.fish);
    const std::string what = file + ": " + fish_name;
    FISHMOCAP_CHECK(!track.frames.empty() && track.frames.size() == track.poses.size()) << what << " has no frames";
    const auto own = own_models.find(track.fish);
    const FishModel& fish_model = own == own_models.end() ? model : own->second;
    FISHMOCAP_CHECK(int(fish_model.joints.size()) == num_joints && int(fish_model.groups.size()) == num_groups)
        << what << ": its own model has other joints or mesh groups than the model";
    RigOptions rig_options;
    rig_options.num_bend = int(track.poses[0].bend.size());
    rig_options.num_dorsoventral = int(track.poses[0].dorsoventral.size());
    const FishRig rig(fish_model, rig_options);
    const std::vector<int> animated = AnimatedJoints(rig);
    const std::vector<std::vector<Trs>> keys = PoseKeys(fish_model, rig, animated, track, what);
    const int first_joint =
        AppendFishNodes(own == own_models.end() ? base : AppendMeshData(GltfDocumentOf(fish_model), &gltf), num_joints,
                        num_groups, fish_name, &gltf, &scene);
    for (size_t a = 0; a < animated.size(); ++a) {
      SetNodeTrs(keys[a][0], &gltf.nodes[first_joint + animated[a]]);
    }
    AppendFishAnimation(fish_model, track, animated, keys, first_joint, options.fps, fish_name, what, &gltf);
  }
  gltf.scenes.push_back(scene);
  gltf.defaultScene = 0;
  WriteGltfDocument(&gltf, path);
}

void CheckRetargetCompatible(const FishModel& fitted, const FishModel& target) {
  auto parent_name = [](const FishModel& model, const Joint& joint) {
    return joint.parent < 0 ? std::string("(none)") : model.joints[joint.parent].name;
  };
  FISHMOCAP_CHECK(fitted.joints.size() == target.joints.size())
      << "retarget: the models have " << fitted.joints.size() << " and " << target.joints.size()
      << " joints";
  for (const Joint& joint : fitted.joints) {
    const int index = target.FindJoint(joint.name);
    FISHMOCAP_CHECK(index >= 0) << "retarget: the target model has no joint '" << joint.name << "'";
    const std::string fitted_parent = parent_name(fitted, joint);
    const std::string target_parent = parent_name(target, target.joints[index]);
    FISHMOCAP_CHECK(fitted_parent == target_parent)
        << "retarget: joint '" << joint.name << "' has parent '" << fitted_parent << "' in the fitted model and '"
        << target_parent << "' in the target model";
  }
}

}  // namespace fishmocap
