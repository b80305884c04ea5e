#include "fishmocap/model/gltf_io.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "fishmocap/model/gltf_document.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {
namespace {

// Required extensions the reader handles (quantised attributes are read
// through the generic accessor path).
const std::set<std::string> kSupportedRequiredExtensions = {"KHR_mesh_quantization"};

// Weight sums farther than this from 1 are reported before renormalising.
constexpr double kWeightSumTolerance = 1e-3;
// A triangle is degenerate when twice its area is below this fraction of its
// longest edge squared (or when it repeats a vertex).
constexpr double kDegenerateRelativeArea = 1e-10;

Eigen::Matrix4d NodeLocalMatrix(const tinygltf::Node& node) {
  if (node.matrix.size() == 16) return Eigen::Map<const Eigen::Matrix4d>(node.matrix.data());
  Eigen::Affine3d local = Eigen::Affine3d::Identity();
  if (node.translation.size() == 3) {
    local.translate(Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]));
  }
  if (node.rotation.size() == 4) {
    local.rotate(
        Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]).normalized());
  }
  if (node.scale.size() == 3) {
    local.scale(Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]));
  }
  return local.matrix();
}

// Reads an accessor into doubles, element after element. Normalised integer
// components are mapped to [0, 1] or [-1, 1] as glTF specifies; other integer
// components keep their values.
class AccessorReader {
 public:
  AccessorReader(const tinygltf::Model& gltf, const std::string& file) : gltf_(gltf), file_(file) {}

  // *num_components receives the components per element (3 for VEC3, 16 for MAT4).
  std::vector<double> Read(int index, const std::string& what, int* num_components) const {
    if (index < 0 || index >= int(gltf_.accessors.size())) {
      FISHMOCAP_THROW(file_ << ": " << what << " refers to accessor " << index << ", which does not exist");
    }
    const tinygltf::Accessor& accessor = gltf_.accessors[index];
    if (accessor.sparse.isSparse) {
      FISHMOCAP_THROW(file_ << ": " << what << " uses a sparse accessor, which is not supported");
    }
    if (accessor.bufferView < 0 || accessor.bufferView >= int(gltf_.bufferViews.size())) {
      FISHMOCAP_THROW(file_ << ": " << what << " (accessor " << index
                            << ") has no buffer view (compressed data is not supported)");
    }
    const tinygltf::BufferView& view = gltf_.bufferViews[accessor.bufferView];
    if (view.buffer < 0 || view.buffer >= int(gltf_.buffers.size())) {
      FISHMOCAP_THROW(file_ << ": " << what << ": buffer view " << accessor.bufferView
                            << " refers to a missing buffer");
    }
    const std::vector<unsigned char>& data = gltf_.buffers[view.buffer].data;
    const int component_size = tinygltf::GetComponentSizeInBytes(accessor.componentType);
    const int components = tinygltf::GetNumComponentsInType(accessor.type);
    const int stride = accessor.ByteStride(view);
    if (component_size <= 0 || components <= 0 || stride <= 0) {
      FISHMOCAP_THROW(file_ << ": " << what << " (accessor " << index
                            << ") has an invalid component type, type or stride");
    }
    const size_t element_size = size_t(component_size) * size_t(components);
    const size_t begin = view.byteOffset + accessor.byteOffset;
    if (accessor.count > 0 &&
        (accessor.byteOffset + (accessor.count - 1) * size_t(stride) + element_size > view.byteLength ||
         view.byteOffset + view.byteLength > data.size())) {
      FISHMOCAP_THROW(file_ << ": " << what << " (accessor " << index << ") reads past the end of its buffer");
    }
    std::vector<double> values(accessor.count * size_t(components));
    for (size_t e = 0; e < accessor.count; ++e) {
      const unsigned char* element = data.data() + begin + e * size_t(stride);
      for (int c = 0; c < components; ++c) {
        values[e * components + c] =
            Component(element + c * component_size, accessor.componentType, accessor.normalized);
      }
    }
    *num_components = components;
    return values;
  }

 private:
  static double Component(const unsigned char* bytes, int type, bool normalized) {
    switch (type) {
      case TINYGLTF_COMPONENT_TYPE_BYTE: {
        int8_t value;
        std::memcpy(&value, bytes, sizeof value);
        return normalized ? std::max(value / 127.0, -1.0) : value;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
        uint8_t value;
        std::memcpy(&value, bytes, sizeof value);
        return normalized ? value / 255.0 : value;
      }
      case TINYGLTF_COMPONENT_TYPE_SHORT: {
        int16_t value;
        std::memcpy(&value, bytes, sizeof value);
        return normalized ? std::max(value / 32767.0, -1.0) : value;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        uint16_t value;
        std::memcpy(&value, bytes, sizeof value);
        return normalized ? value / 65535.0 : value;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
        uint32_t value;
        std::memcpy(&value, bytes, sizeof value);
        return normalized ? value / 4294967295.0 : value;
      }
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        float value;
        std::memcpy(&value, bytes, sizeof value);
        return value;
      }
      default: {
        int32_t value;
        std::memcpy(&value, bytes, sizeof value);
        return value;
      }
    }
  }

  const tinygltf::Model& gltf_;
  const std::string& file_;
};

// The skeleton of the chosen skin: joints in topological order (depth-first
// from the root, children in glTF order), their nodes, and the map from skin
// joint index to our index.
struct Skeleton {
  std::vector<int> nodes;            // our joint index -> glTF node
  std::vector<int> from_skin_index;  // skin joint index -> our joint index
  std::vector<int> parents;          // our joint index -> parent, -1 for the root
};

Skeleton BuildSkeleton(const tinygltf::Model& gltf, const tinygltf::Skin& skin, const std::vector<int>& node_parent,
                       const std::string& file) {
  const int num_nodes = int(gltf.nodes.size());
  std::map<int, int> skin_index_of_node;
  for (size_t s = 0; s < skin.joints.size(); ++s) {
    const int node = skin.joints[s];
    if (node < 0 || node >= num_nodes) {
      FISHMOCAP_THROW(file << ": skin joint " << s << " refers to node " << node << ", which does not exist");
    }
    if (!skin_index_of_node.emplace(node, int(s)).second) {
      FISHMOCAP_THROW(file << ": joints are not a tree: node " << node << " ('" << gltf.nodes[node].name
                           << "') is listed twice in the skin");
    }
  }
  if (skin.joints.empty()) FISHMOCAP_THROW(file << ": the skin has no joints");
  std::vector<std::string> roots;
  int root_node = -1;
  for (int node : skin.joints) {
    int ancestor = node_parent[node];
    while (ancestor >= 0 && !skin_index_of_node.count(ancestor)) ancestor = node_parent[ancestor];
    if (ancestor < 0) {
      roots.push_back("'" + gltf.nodes[node].name + "'");
      root_node = node;
    }
  }
  if (roots.size() != 1) {
    std::string names;
    for (const std::string& name : roots) names += (names.empty() ? "" : ", ") + name;
    FISHMOCAP_THROW(file << ": joints are not a tree: the skin's joints have " << roots.size() << " roots (" << names
                         << "); one root joint is required");
  }
  Skeleton skeleton;
  skeleton.from_skin_index.assign(skin.joints.size(), -1);
  // Depth-first over the node tree from the root joint; the parent joint of a
  // joint is its nearest joint ancestor.
  std::function<void(int, int)> visit = [&](int node, int parent_joint) {
    const auto found = skin_index_of_node.find(node);
    if (found != skin_index_of_node.end()) {
      skeleton.from_skin_index[found->second] = int(skeleton.nodes.size());
      skeleton.nodes.push_back(node);
      skeleton.parents.push_back(parent_joint);
      parent_joint = int(skeleton.nodes.size()) - 1;
    }
    for (int child : gltf.nodes[node].children) visit(child, parent_joint);
  };
  visit(root_node, -1);
  return skeleton;
}

// Parent of every node (-1 for scene roots); throws unless the node graph is a forest.
std::vector<int> NodeParents(const tinygltf::Model& gltf, const std::string& file) {
  const int num_nodes = int(gltf.nodes.size());
  std::vector<int> parent(num_nodes, -1);
  for (int n = 0; n < num_nodes; ++n) {
    for (int child : gltf.nodes[n].children) {
      if (child < 0 || child >= num_nodes) {
        FISHMOCAP_THROW(file << ": node " << n << " has child " << child << ", which does not exist");
      }
      if (parent[child] >= 0 || child == n) {
        FISHMOCAP_THROW(file << ": joints are not a tree: node " << child << " ('" << gltf.nodes[child].name
                             << "') has more than one parent");
      }
      parent[child] = n;
    }
  }
  for (int n = 0; n < num_nodes; ++n) {
    int steps = 0;
    for (int ancestor = parent[n]; ancestor >= 0; ancestor = parent[ancestor]) {
      if (++steps > num_nodes) {
        FISHMOCAP_THROW(file << ": joints are not a tree: the node hierarchy has a cycle through node " << n << " ('"
                             << gltf.nodes[n].name << "')");
      }
    }
  }
  return parent;
}

std::vector<Eigen::Matrix4d> NodeWorldMatrices(const tinygltf::Model& gltf, const std::vector<int>& node_parent) {
  const int num_nodes = int(gltf.nodes.size());
  std::vector<Eigen::Matrix4d> world(num_nodes);
  std::vector<bool> done(num_nodes, false);
  std::function<const Eigen::Matrix4d&(int)> compute = [&](int n) -> const Eigen::Matrix4d& {
    if (!done[n]) {
      const Eigen::Matrix4d local = NodeLocalMatrix(gltf.nodes[n]);
      world[n] = node_parent[n] < 0 ? local : Eigen::Matrix4d(compute(node_parent[n]) * local);
      done[n] = true;
    }
    return world[n];
  };
  for (int n = 0; n < num_nodes; ++n) compute(n);
  return world;
}

// What ReadPrimitive repaired.
struct PrimitiveStats {
  int renormalised = 0;  // vertices whose weight sum was off by more than the tolerance
  int degenerate = 0;    // triangles dropped
};

// Reads one triangle primitive into the model: appends its vertices (skin
// joints mapped to our joint order) and one group named `what`. Marks in
// *needs_normal the vertices that came without a normal.

PrimitiveStats ReadPrimitive(const tinygltf::Primitive& primitive, const std::string& what,
                             const AccessorReader& reader, const Skeleton& skeleton, const std::string& file,
                             FishModel* model, std::vector<bool>* needs_normal) {
  PrimitiveStats stats;
  if (primitive.mode != TINYGLTF_MODE_TRIANGLES && primitive.mode != -1) {
    FISHMOCAP_THROW(file << ": " << what << " has primitive mode " << primitive.mode
                         << "; only triangles (mode 4) are supported");
  }
  auto attribute = [&](const char* name) {
    const auto found = primitive.attributes.find(name);
    return found == primitive.attributes.end() ? -1 : found->second;
  };
  if (attribute("POSITION") < 0) FISHMOCAP_THROW(file << ": " << what << " has no POSITION attribute");
  if (attribute("JOINTS_0") < 0 || attribute("WEIGHTS_0") < 0) {
    FISHMOCAP_THROW(file << ": " << what << " has no skin weights (JOINTS_0 and WEIGHTS_0 are required)");
  }
  if (attribute("JOINTS_1") >= 0) {
    LogWarning("{}: {} has more than 4 influences per vertex; only JOINTS_0/WEIGHTS_0 are used", file, what);
  }
  int components = 0;
  const std::vector<double> positions = reader.Read(attribute("POSITION"), what + " POSITION", &components);
  const size_t count = positions.size() / 3;
  if (components != 3) FISHMOCAP_THROW(file << ": " << what << " POSITION is not VEC3");
  auto read_vec4 = [&](const char* name) {
    int n = 0;
    std::vector<double> values = reader.Read(attribute(name), what + " " + name, &n);
    if (n != 4 || values.size() != 4 * count) {
      FISHMOCAP_THROW(file << ": " << what << " " << name << " must be VEC4 with one element per vertex");
    }
    return values;
  };
  const std::vector<double> joints = read_vec4("JOINTS_0");
  const std::vector<double> weights = read_vec4("WEIGHTS_0");
  std::vector<double> normals;
  if (attribute("NORMAL") >= 0) {
    normals = reader.Read(attribute("NORMAL"), what + " NORMAL", &components);
    if (components != 3 || normals.size() != 3 * count) {
      FISHMOCAP_THROW(file << ": " << what << " NORMAL must be VEC3 with one element per vertex");
    }
  }

  const int first_vertex = int(model->vertices.size());
  const int num_skin_joints = int(skeleton.from_skin_index.size());
  for (size_t v = 0; v < count; ++v) {
    Vertex vertex;
    vertex.position = Eigen::Vector3d(positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]);
    if (!normals.empty()) {
      const Eigen::Vector3d normal(normals[3 * v], normals[3 * v + 1], normals[3 * v + 2]);
      if (normal.norm() > 0.0) vertex.normal = normal.normalized();
    }
    vertex.weights = {0.0, 0.0, 0.0, 0.0};
    double sum = 0.0;
    for (int i = 0; i < 4; ++i) {
      const double weight = weights[4 * v + i];
      const double joint_value = joints[4 * v + i];  // NaN or beyond int's range in a float accessor
      if (std::isnan(weight))
        FISHMOCAP_THROW(file << ": " << what << " vertex " << v << " has a weight that is not a number");
      if (weight < 0.0) FISHMOCAP_THROW(file << ": " << what << " vertex " << v << " has a negative weight");
      if (!(joint_value >= 0 && joint_value < num_skin_joints)) {
        if (weight == 0.0) continue;
        FISHMOCAP_THROW(file << ": " << what << " vertex " << v << " uses joint " << joint_value << " but the skin has "
                             << num_skin_joints);
      }
      const int joint = int(joint_value);
      vertex.joints[i] = skeleton.from_skin_index[joint];
      vertex.weights[i] = weight;
      sum += weight;
    }
    if (!(sum > 0.0)) FISHMOCAP_THROW(file << ": " << what << " vertex " << v << " has all skin weights zero");
    if (std::abs(sum - 1.0) > kWeightSumTolerance) ++stats.renormalised;
    for (double& weight : vertex.weights) weight /= sum;
    model->vertices.push_back(vertex);
    needs_normal->push_back(normals.empty());
  }

  std::vector<double> indices;
  if (primitive.indices >= 0) {
    indices = reader.Read(primitive.indices, what + " indices", &components);
    if (components != 1) FISHMOCAP_THROW(file << ": " << what << " indices are not SCALAR");
  } else {
    for (size_t v = 0; v < count; ++v) indices.push_back(double(v));
  }
  if (indices.size() % 3 != 0) {
    FISHMOCAP_THROW(file << ": " << what << " has " << indices.size() << " indices, not a multiple of 3");
  }
  MeshGroup group;
  group.name = what;
  for (size_t t = 0; t < indices.size(); t += 3) {
    Eigen::Vector3i triangle;
    for (int i = 0; i < 3; ++i) {
      const double index = indices[t + i];
      if (!(index >= 0 && index < double(count))) {  // NaN too
        FISHMOCAP_THROW(file << ": " << what << " index " << index << " is out of range (" << count << " vertices)");
      }
      triangle[i] = first_vertex + int(index);
    }
    const Eigen::Vector3d& a = model->vertices[triangle[0]].position;
    const Eigen::Vector3d& b = model->vertices[triangle[1]].position;
    const Eigen::Vector3d& c = model->vertices[triangle[2]].position;
    const double longest = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    if (triangle[0] == triangle[1] || triangle[1] == triangle[2] || triangle[2] == triangle[0] ||
        (b - a).cross(c - a).norm() <= kDegenerateRelativeArea * longest) {
      ++stats.degenerate;
      continue;
    }
    group.triangles.push_back(triangle);
  }
  model->groups.push_back(std::move(group));
  return stats;
}

void CheckRequiredExtensions(const tinygltf::Model& gltf, const std::string& file) {
  for (const std::string& extension : gltf.extensionsRequired) {
    if (kSupportedRequiredExtensions.count(extension)) continue;
    if (extension == "KHR_draco_mesh_compression" || extension == "EXT_meshopt_compression") {
      FISHMOCAP_THROW(file << ": requires the compression extension " << extension
                           << ", which is not supported; export the model without mesh compression");
    }
    FISHMOCAP_THROW(file << ": requires the glTF extension " << extension << ", which is not supported");
  }
}

// The skin to read: `skin_index`, or the only one when it is −1.
int ChooseSkin(const tinygltf::Model& gltf, int skin_index, const std::string& file) {
  if (gltf.skins.empty()) FISHMOCAP_THROW(file << ": has no skin; a skinned mesh is required");
  if (skin_index < 0) {
    if (gltf.skins.size() > 1) {
      FISHMOCAP_THROW(file << ": has " << gltf.skins.size() << " skins; choose one with the skin index option");
    }
    skin_index = 0;
  }
  if (skin_index >= int(gltf.skins.size())) {
    FISHMOCAP_THROW(file << ": has no skin " << skin_index << " (it has " << gltf.skins.size() << ")");
  }
  return skin_index;
}

// The skin's inverse bind matrices by skin joint index, in the file frame
// (identity without the accessor); throws unless each is affine.
std::vector<Eigen::Matrix4d> ReadInverseBindMatrices(const tinygltf::Skin& skin, const AccessorReader& reader,
                                                     const std::string& file) {
  std::vector<Eigen::Matrix4d> inverse_bind(skin.joints.size(), Eigen::Matrix4d::Identity());
  if (skin.inverseBindMatrices < 0) return inverse_bind;
  int components = 0;
  const std::vector<double> values = reader.Read(skin.inverseBindMatrices, "skin inverseBindMatrices", &components);
  if (components != 16 || values.size() != 16 * skin.joints.size()) {
    FISHMOCAP_THROW(file << ": inverseBindMatrices must hold one MAT4 per joint (" << skin.joints.size() << ")");
  }
  for (size_t s = 0; s < skin.joints.size(); ++s) {
    inverse_bind[s] = Eigen::Map<const Eigen::Matrix4d>(values.data() + 16 * s);
    if (!inverse_bind[s].row(3).isApprox(Eigen::RowVector4d(0.0, 0.0, 0.0, 1.0), 1e-6)) {
      FISHMOCAP_THROW(file << ": inverse bind matrix " << s << " is not affine (last row must be 0, 0, 0, 1)");
    }
    inverse_bind[s].row(3) << 0.0, 0.0, 0.0, 1.0;
  }
  return inverse_bind;
}

// body_from_file: the axis rotation, then the root joint (at root_in_file)
// moved to the origin.
Eigen::Matrix4d ModelBodyFromFile(const AxisConvention& axes, const Eigen::Vector3d& root_in_file) {
  Eigen::Matrix4d body_from_file = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d rotation = axes.BodyFromFile();
  body_from_file.topLeftCorner<3, 3>() = rotation;
  body_from_file.topRightCorner<3, 1>() = -(rotation * root_in_file);
  return body_from_file;
}

// The joints of the skeleton in our order, their rest and inverse bind
// matrices in the body frame.
std::vector<Joint> ReadJoints(const tinygltf::Model& gltf, const tinygltf::Skin& skin, const Skeleton& skeleton,
                              const std::vector<Eigen::Matrix4d>& node_world,
                              const std::vector<Eigen::Matrix4d>& inverse_bind, const Eigen::Matrix4d& body_from_file) {
  const Eigen::Matrix4d file_from_body = body_from_file.inverse();
  std::vector<Joint> joints;
  for (size_t j = 0; j < skeleton.nodes.size(); ++j) {
    Joint joint;
    const int node = skeleton.nodes[j];
    joint.name = gltf.nodes[node].name.empty() ? "node_" + std::to_string(node) : gltf.nodes[node].name;
    joint.parent = skeleton.parents[j];
    joint.rest_local = joint.parent < 0
                           ? Eigen::Matrix4d(body_from_file * node_world[node])
                           : Eigen::Matrix4d(node_world[skeleton.nodes[joint.parent]].inverse() * node_world[node]);
    joints.push_back(joint);
  }
  for (size_t s = 0; s < skin.joints.size(); ++s) {
    joints[skeleton.from_skin_index[s]].inverse_bind = inverse_bind[s] * file_from_body;
  }
  return joints;
}

// Reads every primitive of the meshes on nodes bound to skin `skin_index`
// into groups (named as the top of gltf_io.h says), vertices still in the
// file frame; warns about meshes on other skins.
PrimitiveStats ReadMeshGroups(const tinygltf::Model& gltf, int skin_index, const AccessorReader& reader,
                              const Skeleton& skeleton, const std::string& file, FishModel* model,
                              std::vector<bool>* needs_normal) {
  PrimitiveStats total;
  std::set<std::string> group_names;
  for (size_t n = 0; n < gltf.nodes.size(); ++n) {
    const tinygltf::Node& node = gltf.nodes[n];
    if (node.mesh < 0) continue;
    if (node.mesh >= int(gltf.meshes.size())) {
      FISHMOCAP_THROW(file << ": node " << n << " refers to mesh " << node.mesh << ", which does not exist");
    }
    const tinygltf::Mesh& mesh = gltf.meshes[node.mesh];
    const std::string mesh_name = mesh.name.empty() ? "mesh_" + std::to_string(node.mesh) : mesh.name;
    if (node.skin != skin_index) {
      LogWarning("{}: mesh '{}' is not bound to skin {}; it is ignored", file, mesh_name, skin_index);
      continue;
    }
    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      std::string name = mesh.primitives.size() == 1 ? mesh_name : mesh_name + "_" + std::to_string(p);
      for (int copy = 2; group_names.count(name); ++copy) {
        name = mesh_name + "_" + std::to_string(p) + "_" + std::to_string(copy);
      }
      group_names.insert(name);
      const PrimitiveStats stats = ReadPrimitive(mesh.primitives[p], name, reader, skeleton, file, model, needs_normal);
      total.renormalised += stats.renormalised;
      total.degenerate += stats.degenerate;
    }
  }
  if (model->groups.empty()) FISHMOCAP_THROW(file << ": no mesh is bound to the skin");
  return total;
}

// Moves the vertices from the file frame into the body frame and gives the
// vertices marked in needs_normal the normals of their triangles.
void MoveVerticesToBodyFrame(const Eigen::Matrix4d& body_from_file, const std::vector<bool>& needs_normal,
                             FishModel* model) {
  const Eigen::Matrix3d linear = body_from_file.topLeftCorner<3, 3>();
  for (Vertex& vertex : model->vertices) {
    vertex.position = linear * vertex.position + body_from_file.topRightCorner<3, 1>();
    vertex.normal = linear * vertex.normal;
  }
  if (std::find(needs_normal.begin(), needs_normal.end(), true) != needs_normal.end()) {
    FishModel with_normals = *model;
    ComputeVertexNormals(&with_normals);
    for (size_t v = 0; v < model->vertices.size(); ++v) {
      if (needs_normal[v]) model->vertices[v].normal = with_normals.vertices[v].normal;
    }
  }
}

// Warns about the repairs and about groups that are not closed.
void ReportRepairs(const std::string& file, const PrimitiveStats& stats, const FishModel& model) {
  if (stats.renormalised > 0) {
    LogWarning("{}: the skin weights of {} vertices did not sum to 1 and were renormalised", file, stats.renormalised);
  }
  if (stats.degenerate > 0) LogWarning("{}: dropped {} degenerate triangles", file, stats.degenerate);
  for (const MeshGroup& group : model.groups) {
    const MeshTopology topology = AnalyseTopology(group.triangles);
    if (!topology.IsClosed()) {
      LogWarning(
          "{}: mesh group '{}' is not closed: {} boundary, {} non-manifold and {} "
          "inconsistently wound edges",
          file, group.name, topology.boundary_edges, topology.non_manifold_edges, topology.inconsistent_edges);
    }
  }
}

}  // namespace

FishModel ReadGltf(const std::filesystem::path& path, const GltfReadOptions& options) {
  options.Check();
  const std::string file = path.string();
  const tinygltf::Model gltf = ReadGltfDocument(path);
  CheckRequiredExtensions(gltf, file);
  const int skin_index = ChooseSkin(gltf, options.skin_index, file);
  const tinygltf::Skin& skin = gltf.skins[skin_index];

  const std::vector<int> node_parent = NodeParents(gltf, file);
  const std::vector<Eigen::Matrix4d> node_world = NodeWorldMatrices(gltf, node_parent);
  const Skeleton skeleton = BuildSkeleton(gltf, skin, node_parent, file);
  const AccessorReader reader(gltf, file);
  const Eigen::Matrix4d body_from_file =
      ModelBodyFromFile(options.axes, node_world[skeleton.nodes[0]].topRightCorner<3, 1>());

  FishModel model;
  model.name = path.stem().string();
  model.source_axes = options.axes.ToString();
  model.joints =
      ReadJoints(gltf, skin, skeleton, node_world, ReadInverseBindMatrices(skin, reader, file), body_from_file);
  std::vector<bool> needs_normal;
  const PrimitiveStats stats = ReadMeshGroups(gltf, skin_index, reader, skeleton, file, &model, &needs_normal);
  MoveVerticesToBodyFrame(body_from_file, needs_normal, &model);
  ReportRepairs(file, stats, model);
  model.Check();
  return model;
}

void WriteGltf(const FishModel& model, const std::filesystem::path& path, const AxisConvention& axes) {
  IsBinaryGltfPath(path);  // throws for another extension before any work
  tinygltf::Model document = GltfDocumentOf(model, axes);
  WriteGltfDocument(&document, path);
}

}  // namespace fishmocap
