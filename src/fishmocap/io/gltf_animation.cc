#include "fishmocap/io/gltf_animation.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <string>

#include <Eigen/Geometry>
#include <tiny_gltf.h>

#include "fishmocap/model/fish_rig.h"
#include "fishmocap/model/gltf_io.h"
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

// Appends float data as one buffer view (no target, as animation data
// requires) and one accessor; with_bounds adds min and max.
int AppendFloatAccessor(const std::vector<float>& values, int type, bool with_bounds,
                        tinygltf::Model* gltf) {
  std::vector<unsigned char>& data = gltf->buffers[0].data;
  data.resize((data.size() + 3) / 4 * 4, 0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = values.size() * sizeof(float);
  const unsigned char* bytes = reinterpret_cast<const unsigned char*>(values.data());
  data.insert(data.end(), bytes, bytes + view.byteLength);
  gltf->bufferViews.push_back(view);

  const int components = tinygltf::GetNumComponentsInType(type);
  tinygltf::Accessor accessor;
  accessor.bufferView = int(gltf->bufferViews.size()) - 1;
  accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  accessor.type = type;
  accessor.count = values.size() / size_t(components);
  if (with_bounds) {
    accessor.minValues.assign(components, std::numeric_limits<double>::infinity());
    accessor.maxValues.assign(components, -std::numeric_limits<double>::infinity());
    for (size_t i = 0; i < values.size(); ++i) {
      double& low = accessor.minValues[i % components];
      double& high = accessor.maxValues[i % components];
      low = std::min(low, double(values[i]));
      high = std::max(high, double(values[i]));
    }
  }
  gltf->accessors.push_back(accessor);
  return int(gltf->accessors.size()) - 1;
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

// The model as WriteGltf writes it (nodes 0 … J−1 are the joints, then one
// node per mesh group), read back through a temporary file.
tinygltf::Model ModelAsGltf(const FishModel& model) {
  static std::atomic<int> counter{0};
  const std::filesystem::path temporary =
      std::filesystem::temp_directory_path() /
      ("fishmocap-export-" + std::to_string(getpid()) + "-" + std::to_string(counter++) + ".glb");
  WriteGltf(model, temporary);
  tinygltf::Model gltf;
  std::string error, warning;
  tinygltf::TinyGLTF loader;
  const bool loaded = loader.LoadBinaryFromFile(&gltf, &error, &warning, temporary.string());
  std::filesystem::remove(temporary);
  FISHMOCAP_CHECK(loaded) << "cannot read back the model written for the animation: " << error;
  FISHMOCAP_CHECK(gltf.skins.size() == 1 && gltf.buffers.size() == 1 &&
                  gltf.nodes.size() == model.joints.size() + model.groups.size())
      << "unexpected layout of the written model";
  return gltf;
}

std::string LowerExtension(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  for (char& c : extension) c = char(std::tolower(static_cast<unsigned char>(c)));
  return extension;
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
                        const GltfAnimationOptions& options, const std::filesystem::path& path) {
  options.Check();
  const std::string file = path.string();
  const std::string extension = LowerExtension(path);
  FISHMOCAP_CHECK(extension == ".glb" || extension == ".gltf")
      << file << ": cannot write: the extension must be .glb or .gltf";
  FISHMOCAP_CHECK(!tracks.empty()) << file << ": no fish to export";
  const tinygltf::Model base = ModelAsGltf(model);
  const int num_joints = int(model.joints.size());
  const int num_groups = int(model.groups.size());

  tinygltf::Model gltf;
  gltf.asset = base.asset;
  gltf.buffers = base.buffers;
  gltf.bufferViews = base.bufferViews;
  gltf.accessors = base.accessors;
  gltf.meshes = base.meshes;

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
    FISHMOCAP_CHECK(!track.frames.empty() && track.frames.size() == track.poses.size())
        << file << ": " << fish_name << " has no frames";
    RigOptions rig_options;
    rig_options.num_bend = int(track.poses[0].bend.size());
    rig_options.num_dorsoventral = int(track.poses[0].dorsoventral.size());
    const FishRig rig(model, rig_options);

    // Local transforms (parent_from_joint; world_from_joint for the root) per
    // frame, for the joints that move: the root and the bent chain joints.
    std::vector<int> animated = {0};
    for (size_t c = 1; c < rig.chain().size(); ++c) animated.push_back(rig.chain()[c]);
    std::vector<std::vector<Trs>> keys(animated.size());
    std::vector<Affine34<double>> world_from_joint(num_joints);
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
        Trs trs = Decompose(local, file + ": " + fish_name + " joint '" + model.joints[j].name + "'");
        if (f > 0 && trs.rotation.dot(keys[a].back().rotation) < 0.0) trs.rotation.coeffs() *= -1.0;
        keys[a].push_back(trs);
      }
    }

    // Nodes: fish_<id>, then the joints (same order as the model), then the meshes.
    const int fish_node = int(gltf.nodes.size());
    tinygltf::Node fish;
    fish.name = fish_name;
    fish.children.push_back(fish_node + 1);
    gltf.nodes.push_back(fish);
    gltf.nodes[0].children.push_back(fish_node);
    const int first_joint = fish_node + 1;
    for (int j = 0; j < num_joints; ++j) {
      tinygltf::Node node = base.nodes[j];
      for (int& child : node.children) child += first_joint;
      gltf.nodes.push_back(node);
    }
    for (size_t a = 0; a < animated.size(); ++a) {
      SetNodeTrs(keys[a][0], &gltf.nodes[first_joint + animated[a]]);
    }
    tinygltf::Skin skin = base.skins[0];
    for (int& joint : skin.joints) joint += first_joint;
    skin.skeleton = first_joint;
    skin.name = fish_name;
    gltf.skins.push_back(skin);
    for (int g = 0; g < num_groups; ++g) {
      tinygltf::Node node = base.nodes[num_joints + g];
      node.name += "_" + fish_name;
      node.skin = int(gltf.skins.size()) - 1;
      gltf.nodes.push_back(node);
      scene.nodes.push_back(int(gltf.nodes.size()) - 1);
    }

    // The animation: one shared time accessor, then the channels.
    std::vector<float> times;
    for (int frame : track.frames) times.push_back(float(frame / options.fps));
    FISHMOCAP_CHECK(std::adjacent_find(times.begin(), times.end(), std::greater_equal<float>()) == times.end())
        << file << ": " << fish_name << ": key times are not increasing";
    const int input = AppendFloatAccessor(times, TINYGLTF_TYPE_SCALAR, /*with_bounds=*/true, &gltf);
    tinygltf::Animation animation;
    animation.name = fish_name;
    auto add_channel = [&](int node, const std::string& property, const std::vector<float>& values, int type) {
      tinygltf::AnimationSampler sampler;
      sampler.input = input;
      sampler.output = AppendFloatAccessor(values, type, /*with_bounds=*/false, &gltf);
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
          << file << ": " << fish_name << " joint '" << model.joints[animated[a]].name
          << "' changes its scale, which only the root may do";
    }
    gltf.animations.push_back(animation);
  }
  gltf.buffers[0].data.resize((gltf.buffers[0].data.size() + 3) / 4 * 4, 0);
  gltf.buffers[0].uri.clear();
  gltf.scenes.push_back(scene);
  gltf.defaultScene = 0;

  const bool binary = extension == ".glb";
  std::ofstream stream(path, binary ? std::ios::binary : std::ios::out);
  FISHMOCAP_CHECK(bool(stream)) << file << ": cannot open the file for writing";
  tinygltf::TinyGLTF writer;
  FISHMOCAP_CHECK(writer.WriteGltfSceneToStream(&gltf, stream, /*prettyPrint=*/!binary,
                                                /*writeBinary=*/binary) &&
                  bool(stream.flush()))
      << file << ": cannot write the glTF file";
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
