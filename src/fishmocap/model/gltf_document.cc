#include "fishmocap/model/gltf_document.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cctype>
#include <cstdint>
#include <fstream>
#include <limits>
#include <map>
#include <string>

#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {
namespace {

std::string LowerExtension(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

// tinygltf's multi-line messages on one line.
std::string OneLine(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  std::replace(text.begin(), text.end(), '\n', ';');
  return text;
}

// Zero bytes at the end of buffer 0 up to a multiple of 4 bytes.
void PadBuffer(tinygltf::Model* document) {
  std::vector<unsigned char>& data = document->buffers[0].data;
  while (data.size() % 4 != 0) data.push_back(0);
}

// Sets a node's transform from an affine matrix: translation/rotation/scale
// when it decomposes without shear, the matrix otherwise.
void SetNodeTransform(const Eigen::Matrix4d& matrix, tinygltf::Node* node) {
  const Eigen::Affine3d affine(matrix);
  Eigen::Matrix3d rotation;
  Eigen::Matrix3d scaling;
  affine.computeRotationScaling(&rotation, &scaling);
  const Eigen::Vector3d scale = scaling.diagonal();
  if ((scaling - Eigen::Matrix3d(scale.asDiagonal())).norm() > 1e-9) {
    node->matrix.assign(matrix.data(), matrix.data() + 16);
    return;
  }
  const Eigen::Vector3d translation = matrix.topRightCorner<3, 1>();
  if (translation.norm() > 0.0) node->translation = {translation.x(), translation.y(), translation.z()};
  const Eigen::Quaterniond quaternion(rotation);
  if (!rotation.isIdentity(1e-15)) {
    node->rotation = {quaternion.x(), quaternion.y(), quaternion.z(), quaternion.w()};
  }
  if (!scale.isOnes(1e-15)) node->scale = {scale.x(), scale.y(), scale.z()};
}

// Appends the joint nodes (node j = joint j) and skin 0 with its inverse
// bind matrices, in the file frame.
void AppendSkeleton(const FishModel& model, const Eigen::Matrix4d& file_from_body, tinygltf::Model* gltf) {
  const Eigen::Matrix4d body_from_file = file_from_body.inverse();
  tinygltf::Skin skin;
  skin.name = model.name;
  skin.skeleton = 0;
  std::vector<float> inverse_bind;
  for (int j = 0; j < int(model.joints.size()); ++j) {
    const Joint& joint = model.joints[j];
    tinygltf::Node node;
    node.name = joint.name;
    SetNodeTransform(joint.parent < 0 ? Eigen::Matrix4d(file_from_body * joint.rest_local) : joint.rest_local, &node);
    gltf->nodes.push_back(node);
    if (joint.parent >= 0) gltf->nodes[joint.parent].children.push_back(j);
    skin.joints.push_back(j);
    Eigen::Matrix4d matrix = joint.inverse_bind * body_from_file;
    matrix.row(3) << 0.0, 0.0, 0.0, 1.0;
    inverse_bind.insert(inverse_bind.end(), matrix.data(), matrix.data() + 16);
  }
  skin.inverseBindMatrices =
      AppendAccessor(inverse_bind, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 0, /*with_bounds=*/false, gltf);
  gltf->skins.push_back(skin);
}

// One group's primitive data as written: the group's vertices in model
// order, in the file frame, and its triangles in those local indices.
struct GroupAttributes {
  std::vector<float> positions, normals, weights;  // 3, 3 and 4 per vertex
  std::vector<uint8_t> joints_u8;                  // 4 per vertex
  std::vector<uint16_t> joints_u16;                // the same joints, 4 per vertex
  std::vector<uint32_t> indices;                   // 3 per triangle
};

// `linear`: the rotation file_from_body.
GroupAttributes PackGroup(const FishModel& model, const MeshGroup& group, const Eigen::Matrix3d& linear) {
  std::vector<int> used;
  for (const Eigen::Vector3i& triangle : group.triangles) used.insert(used.end(), triangle.data(), triangle.data() + 3);
  std::sort(used.begin(), used.end());
  used.erase(std::unique(used.begin(), used.end()), used.end());
  std::map<int, uint32_t> local_index;
  GroupAttributes attributes;
  for (int v : used) {
    local_index[v] = uint32_t(local_index.size());
    const Vertex& vertex = model.vertices[v];
    const Eigen::Vector3f position = (linear * vertex.position).cast<float>();
    const Eigen::Vector3f normal = (linear * vertex.normal).normalized().cast<float>();
    attributes.positions.insert(attributes.positions.end(), position.data(), position.data() + 3);
    attributes.normals.insert(attributes.normals.end(), normal.data(), normal.data() + 3);
    // Influences with weight first; unused slots get joint 0 and weight 0.
    std::array<int, 4> order = {0, 1, 2, 3};
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return vertex.weights[a] > vertex.weights[b]; });
    std::array<float, 4> slot_weights{};
    std::array<int, 4> slot_joints{};
    float sum = 0.0f;
    for (int i = 0; i < 4; ++i) {
      const double weight = vertex.weights[order[i]];
      slot_joints[i] = weight > 0.0 ? vertex.joints[order[i]] : 0;
      slot_weights[i] = i == 0 ? 0.0f : float(weight);
      sum += slot_weights[i];
    }
    slot_weights[0] = 1.0f - sum;  // the float weights sum to 1 as exactly as float allows
    for (int i = 0; i < 4; ++i) {
      attributes.weights.push_back(slot_weights[i]);
      attributes.joints_u8.push_back(uint8_t(slot_joints[i]));
      attributes.joints_u16.push_back(uint16_t(slot_joints[i]));
    }
  }
  for (const Eigen::Vector3i& triangle : group.triangles) {
    for (int i = 0; i < 3; ++i) attributes.indices.push_back(local_index[triangle[i]]);
  }
  return attributes;
}

// Appends the mesh of one group (one primitive) and its node at the scene root.
void AppendGroup(const std::string& name, const GroupAttributes& attributes, int num_joints, tinygltf::Model* gltf,
                 tinygltf::Scene* scene) {
  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.attributes["POSITION"] = AppendAccessor(attributes.positions, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                    TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER,
                                                    /*with_bounds=*/true, gltf);
  primitive.attributes["NORMAL"] = AppendAccessor(attributes.normals, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                  TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER,
                                                  /*with_bounds=*/false, gltf);
  primitive.attributes["JOINTS_0"] =
      num_joints <= 256 ? AppendAccessor(attributes.joints_u8, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                         TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER, /*with_bounds=*/false, gltf)
                        : AppendAccessor(attributes.joints_u16, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                         TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER, /*with_bounds=*/false, gltf);
  primitive.attributes["WEIGHTS_0"] = AppendAccessor(attributes.weights, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                     TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER,
                                                     /*with_bounds=*/false, gltf);
  primitive.indices = AppendAccessor(attributes.indices, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                                     TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER, /*with_bounds=*/false, gltf);
  tinygltf::Mesh mesh;
  mesh.name = name;
  mesh.primitives.push_back(primitive);
  gltf->meshes.push_back(mesh);

  tinygltf::Node node;
  node.name = name;
  node.mesh = int(gltf->meshes.size()) - 1;
  node.skin = 0;
  gltf->nodes.push_back(node);
  scene->nodes.push_back(int(gltf->nodes.size()) - 1);
}

}  // namespace

bool IsBinaryGltfPath(const std::filesystem::path& path) {
  const std::string extension = LowerExtension(path);
  if (extension != ".gltf" && extension != ".glb") {
    FISHMOCAP_THROW(path.string() << ": cannot write: the extension must be .glb or .gltf");
  }
  return extension == ".glb";
}

tinygltf::Model ReadGltfDocument(const std::filesystem::path& path) {
  const std::string file = path.string();
  const std::string extension = LowerExtension(path);
  if (extension != ".gltf" && extension != ".glb") {
    FISHMOCAP_THROW(file << ": not a glTF file (expected the extension .gltf or .glb)");
  }
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) FISHMOCAP_THROW(file << ": cannot read: no such file");

  tinygltf::TinyGLTF loader;
  tinygltf::Model document;
  std::string load_error;
  std::string load_warning;
  const bool loaded = extension == ".glb" ? loader.LoadBinaryFromFile(&document, &load_error, &load_warning, file)
                                          : loader.LoadASCIIFromFile(&document, &load_error, &load_warning, file);
  if (!loaded) FISHMOCAP_THROW(file << ": cannot read glTF: " << OneLine(load_error));
  if (!load_warning.empty()) LogWarning("{}: {}", file, OneLine(load_warning));
  return document;
}

void WriteGltfDocument(tinygltf::Model* document, const std::filesystem::path& path) {
  const std::string file = path.string();
  const bool binary = IsBinaryGltfPath(path);
  if (!document->buffers.empty()) PadBuffer(document);
  std::ofstream stream(path, binary ? std::ios::binary : std::ios::out);
  if (!stream) FISHMOCAP_THROW(file << ": cannot open the file for writing");
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(document, stream, /*prettyPrint=*/!binary, /*writeBinary=*/binary) ||
      !stream.flush()) {
    FISHMOCAP_THROW(file << ": cannot write the glTF file");
  }
}

tinygltf::Model GltfDocumentOf(const FishModel& model, const AxisConvention& axes) {
  model.Check();
  axes.Check();
  Eigen::Matrix4d file_from_body = Eigen::Matrix4d::Identity();
  file_from_body.topLeftCorner<3, 3>() = axes.BodyFromFile().transpose();
  const Eigen::Matrix3d linear = file_from_body.topLeftCorner<3, 3>();

  tinygltf::Model gltf;
  gltf.asset.version = "2.0";
  gltf.asset.generator = "fishmocap";
  gltf.buffers.resize(1);
  AppendSkeleton(model, file_from_body, &gltf);
  tinygltf::Scene scene;
  scene.name = model.name;
  scene.nodes.push_back(0);
  for (const MeshGroup& group : model.groups) {
    AppendGroup(group.name, PackGroup(model, group, linear), int(model.joints.size()), &gltf, &scene);
  }
  gltf.scenes.push_back(scene);
  gltf.defaultScene = 0;
  return gltf;
}

template <typename Scalar>
int AppendAccessor(const std::vector<Scalar>& values, int component_type, int type, int target, bool with_bounds,
                   tinygltf::Model* document) {
  if (document->buffers.empty()) document->buffers.resize(1);
  PadBuffer(document);
  std::vector<unsigned char>& data = document->buffers[0].data;
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = values.size() * sizeof(Scalar);
  view.target = target;
  const unsigned char* bytes = reinterpret_cast<const unsigned char*>(values.data());
  data.insert(data.end(), bytes, bytes + view.byteLength);
  document->bufferViews.push_back(view);

  const int components = tinygltf::GetNumComponentsInType(type);
  tinygltf::Accessor accessor;
  accessor.bufferView = int(document->bufferViews.size()) - 1;
  accessor.componentType = component_type;
  accessor.type = type;
  accessor.count = values.size() / size_t(components);
  if (with_bounds) {
    accessor.minValues.assign(components, std::numeric_limits<double>::infinity());
    accessor.maxValues.assign(components, -std::numeric_limits<double>::infinity());
    for (size_t i = 0; i < values.size(); ++i) {
      accessor.minValues[i % components] = std::min(accessor.minValues[i % components], double(values[i]));
      accessor.maxValues[i % components] = std::max(accessor.maxValues[i % components], double(values[i]));
    }
  }
  document->accessors.push_back(accessor);
  return int(document->accessors.size()) - 1;
}

template int AppendAccessor(const std::vector<float>&, int, int, int, bool, tinygltf::Model*);
template int AppendAccessor(const std::vector<uint8_t>&, int, int, int, bool, tinygltf::Model*);
template int AppendAccessor(const std::vector<uint16_t>&, int, int, int, bool, tinygltf::Model*);
template int AppendAccessor(const std::vector<uint32_t>&, int, int, int, bool, tinygltf::Model*);

}  // namespace fishmocap
