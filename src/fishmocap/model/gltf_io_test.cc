#include "fishmocap/model/gltf_io.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>

#include "fishmocap/model/fish_shape.h"
#include "fishmocap/model/species.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {
namespace {

using nlohmann::json;

// Collects the project logger's messages while alive.
class LogCapture {
 public:
  LogCapture() : sink_(std::make_shared<spdlog::sinks::ostream_sink_mt>(stream_)) { Logger().sinks().push_back(sink_); }
  ~LogCapture() {
    auto& sinks = Logger().sinks();
    sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
  }
  std::string Text() const { return stream_.str(); }

 private:
  std::ostringstream stream_;
  std::shared_ptr<spdlog::sinks::ostream_sink_mt> sink_;
};

std::string Base64(const std::vector<unsigned char>& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t chunk = (uint32_t(bytes[i]) << 16) | (i + 1 < bytes.size() ? uint32_t(bytes[i + 1]) << 8 : 0) |
                           (i + 2 < bytes.size() ? uint32_t(bytes[i + 2]) : 0);
    out += kAlphabet[(chunk >> 18) & 63];
    out += kAlphabet[(chunk >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(chunk >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[chunk & 63] : '=';
  }
  return out;
}

// A hand-built skinned glTF: a tetrahedron (glTF axes, snout along +Z) bound to
// a two-joint skeleton "root" → "tail". Variants are made by editing the JSON.
struct TestAsset {
  std::vector<unsigned char> bytes;
  json gltf;

  template <typename Scalar>
  int Add(const std::vector<Scalar>& values, int component_type, const char* type, int count, bool normalized = false) {
    while (bytes.size() % 4) bytes.push_back(0);
    const size_t offset = bytes.size();
    const unsigned char* data = reinterpret_cast<const unsigned char*>(values.data());
    bytes.insert(bytes.end(), data, data + values.size() * sizeof(Scalar));
    json view;
    view["buffer"] = 0;
    view["byteOffset"] = offset;
    view["byteLength"] = values.size() * sizeof(Scalar);
    gltf["bufferViews"].push_back(view);
    json accessor;
    accessor["bufferView"] = gltf["bufferViews"].size() - 1;
    accessor["componentType"] = component_type;
    accessor["type"] = type;
    accessor["count"] = count;
    if (normalized) accessor["normalized"] = true;
    gltf["accessors"].push_back(accessor);
    return int(gltf["accessors"].size()) - 1;
  }

  // The JSON with the buffer embedded as a data URI.
  std::string Embedded() const {
    json copy = gltf;
    json buffer;
    buffer["byteLength"] = bytes.size();
    buffer["uri"] = "data:application/octet-stream;base64," + Base64(bytes);
    copy["buffers"] = json::array({buffer});
    return copy.dump();
  }
};

// ushort_joints / ubyte_weights: the other allowed component types.
TestAsset MakeTetrahedronAsset(bool ushort_joints = false, bool ubyte_weights = false) {
  TestAsset asset;
  asset.gltf["asset"]["version"] = "2.0";
  asset.gltf["scene"] = 0;
  json scene;
  scene["nodes"] = {0, 2};
  asset.gltf["scenes"] = json::array({scene});
  json root, tail, fish;
  root["name"] = "root";
  root["translation"] = {0.0, 0.0, 0.01};
  root["children"] = {1};
  tail["name"] = "tail";
  tail["translation"] = {0.0, 0.0, -0.02};
  fish["name"] = "fish";
  fish["mesh"] = 0;
  fish["skin"] = 0;
  asset.gltf["nodes"] = json::array({root, tail, fish});
  const std::vector<float> positions = {0, 0, 0.02f, 0.01f, 0, -0.02f, -0.01f, 0.005f, -0.02f, 0, -0.005f, -0.02f};
  const std::vector<uint16_t> indices = {0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2};
  const int position = asset.Add(positions, 5126, "VEC3", 4);
  asset.gltf["accessors"][position]["min"] = {-0.01, -0.005, -0.02};
  asset.gltf["accessors"][position]["max"] = {0.01, 0.005, 0.02};
  const std::vector<int> joint_list = {0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  int joints;
  if (ushort_joints) {
    joints = asset.Add(std::vector<uint16_t>(joint_list.begin(), joint_list.end()), 5123, "VEC4", 4);
  } else {
    joints = asset.Add(std::vector<uint8_t>(joint_list.begin(), joint_list.end()), 5121, "VEC4", 4);
  }
  int weights;
  if (ubyte_weights) {
    weights = asset.Add(std::vector<uint8_t>{255, 0, 0, 0, 51, 204, 0, 0, 0, 255, 0, 0, 0, 255, 0, 0}, 5121, "VEC4", 4,
                        /*normalized=*/true);
  } else {
    weights = asset.Add(std::vector<float>{1, 0, 0, 0, 0.2f, 0.8f, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, 5126, "VEC4", 4);
  }
  const int index = asset.Add(indices, 5123, "SCALAR", 12);
  // joint_from_bind: the inverses of the rest world matrices.
  const std::vector<float> inverse_bind = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -0.01f, 1,
                                           1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0.01f,  1};
  const int ibm = asset.Add(inverse_bind, 5126, "MAT4", 2);
  json attributes;
  attributes["POSITION"] = position;
  attributes["JOINTS_0"] = joints;
  attributes["WEIGHTS_0"] = weights;
  json primitive;
  primitive["attributes"] = attributes;
  primitive["indices"] = index;
  json mesh;
  mesh["name"] = "fish";
  mesh["primitives"] = json::array({primitive});
  asset.gltf["meshes"] = json::array({mesh});
  json skin;
  skin["joints"] = {0, 1};
  skin["inverseBindMatrices"] = ibm;
  asset.gltf["skins"] = json::array({skin});
  return asset;
}

std::string WriteAsset(const testing::TempDir& dir, const std::string& name, const std::string& text) {
  const std::string path = (dir / name).string();
  testing::WriteFile(path, text);
  return path;
}

// Expects ReadGltf to throw an Error whose message contains every fragment.
void ExpectReadError(const std::string& path, const std::vector<std::string>& fragments,
                     const GltfReadOptions& options = {}) {
  try {
    ReadGltf(path, options);
    ADD_FAILURE() << "no error for " << path;
  } catch (const Error& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    for (const std::string& fragment : fragments) EXPECT_NE(message.find(fragment), std::string::npos) << message;
  }
}

void ExpectSameModel(const FishModel& a, const FishModel& b, double tolerance) {
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (size_t j = 0; j < a.joints.size(); ++j) {
    EXPECT_EQ(a.joints[j].name, b.joints[j].name);
    EXPECT_EQ(a.joints[j].parent, b.joints[j].parent);
    EXPECT_LT((a.joints[j].rest_local - b.joints[j].rest_local).cwiseAbs().maxCoeff(), tolerance);
    EXPECT_LT((a.joints[j].inverse_bind - b.joints[j].inverse_bind).cwiseAbs().maxCoeff(), tolerance);
  }
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (size_t v = 0; v < a.vertices.size(); ++v) {
    EXPECT_LT((a.vertices[v].position - b.vertices[v].position).norm(), tolerance) << v;
    EXPECT_LT((a.vertices[v].normal - b.vertices[v].normal).norm(), 1e-6) << v;
    for (int i = 0; i < 4; ++i) {
      // Compare the weight each vertex gives each joint (slot order may differ).
      double weight_a = 0.0, weight_b = 0.0;
      for (int k = 0; k < 4; ++k) {
        if (a.vertices[v].joints[k] == a.vertices[v].joints[i]) weight_a += a.vertices[v].weights[k];
        if (b.vertices[v].joints[k] == a.vertices[v].joints[i]) weight_b += b.vertices[v].weights[k];
      }
      EXPECT_NEAR(weight_a, weight_b, 1e-6);
    }
  }
  ASSERT_EQ(a.groups.size(), b.groups.size());
  for (size_t g = 0; g < a.groups.size(); ++g) {
    EXPECT_EQ(a.groups[g].name, b.groups[g].name);
    EXPECT_EQ(a.groups[g].triangles, b.groups[g].triangles);
  }
}

TEST(ReadGltf, Nominal) {
  testing::TempDir dir;
  const std::string path = WriteAsset(dir, "tetra.gltf", MakeTetrahedronAsset().Embedded());
  const FishModel model = ReadGltf(path);
  ASSERT_EQ(model.joints.size(), 2u);
  EXPECT_EQ(model.joints[0].name, "root");
  EXPECT_EQ(model.joints[1].name, "tail");
  EXPECT_EQ(model.joints[1].parent, 0);
  ASSERT_EQ(model.groups.size(), 1u);
  EXPECT_EQ(model.groups[0].name, "fish");
  EXPECT_EQ(model.groups[0].triangles.size(), 4u);
  // Body frame: file +Z (forward) → +x, file +X (left) → +y; root moved to the origin.
  EXPECT_LT((model.vertices[0].position - Eigen::Vector3d(0.01, 0, 0)).norm(), 1e-9);
  EXPECT_LT((model.vertices[1].position - Eigen::Vector3d(-0.03, 0.01, 0)).norm(), 1e-9);
  EXPECT_LT((model.RestWorldFromJoint()[1].topRightCorner<3, 1>() - Eigen::Vector3d(-0.02, 0, 0)).norm(), 1e-12);
  EXPECT_EQ(model.vertices[1].joints[0], 1);
  EXPECT_NEAR(model.vertices[1].weights[0], 0.2, 1e-7);
  EXPECT_NEAR(model.vertices[1].weights[1], 0.8, 1e-7);
  // Rest pose skinning reproduces the bind positions (inverse bind = inverse rest world).
  const std::vector<Eigen::Matrix4d> rest = model.RestWorldFromJoint();
  for (int j = 0; j < 2; ++j) {
    EXPECT_TRUE((rest[j] * model.joints[j].inverse_bind).isIdentity(1e-7));
  }
  EXPECT_EQ(model.source_axes, "forward +z, up +y");
}

TEST(ReadGltf, QuantisedAttributesAndExternalBuffer) {
  testing::TempDir dir;
  TestAsset asset = MakeTetrahedronAsset(/*ushort_joints=*/true, /*ubyte_weights=*/true);
  json gltf = asset.gltf;
  json buffer;
  buffer["byteLength"] = asset.bytes.size();
  buffer["uri"] = "tetra.bin";
  gltf["buffers"] = json::array({buffer});
  std::ofstream((dir / "tetra.bin").string(), std::ios::binary)
      .write(reinterpret_cast<const char*>(asset.bytes.data()), std::streamsize(asset.bytes.size()));
  const FishModel model = ReadGltf(WriteAsset(dir, "tetra.gltf", gltf.dump()));
  EXPECT_NEAR(model.vertices[1].weights[0], 0.2, 1e-12);
  EXPECT_NEAR(model.vertices[1].weights[1], 0.8, 1e-12);
  EXPECT_EQ(model.vertices[1].joints[0], 1);  // vertex 1: 0.2 × tail + 0.8 × root
  EXPECT_EQ(model.vertices[1].joints[1], 0);
}

TEST(ReadGltf, RoundTripsWriter) {
  testing::TempDir dir;
  for (const char* species : {"sailfin_molly_male", "three_spined_stickleback"}) {
    const FishModel model = MakeSpeciesModel(species);
    for (const char* extension : {".glb", ".gltf"}) {
      const std::string path = (dir / (std::string(species) + extension)).string();
      WriteGltf(model, path);
      const FishModel read = ReadGltf(path);
      ExpectSameModel(model, read, /*tolerance=*/1e-8);  // float precision at ~5 cm
      EXPECT_EQ(read.name, species);
    }
  }
}

TEST(ReadGltf, SeveralPrimitivesBecomeGroups) {
  testing::TempDir dir;
  TestAsset asset = MakeTetrahedronAsset();
  json& primitives = asset.gltf["meshes"][0]["primitives"];
  primitives.push_back(primitives[0]);
  const FishModel model = ReadGltf(WriteAsset(dir, "two.gltf", asset.Embedded()));
  ASSERT_EQ(model.groups.size(), 2u);
  EXPECT_EQ(model.groups[0].name, "fish_0");
  EXPECT_EQ(model.groups[1].name, "fish_1");
  EXPECT_EQ(model.vertices.size(), 8u);
}

// A model written in another axis convention (and with its root away from the
// origin) reads back to the same body-frame model when the convention is given.
TEST(ReadGltf, AxisConventionGivesSameBodyFrame) {
  testing::TempDir dir;
  const FishModel model = MakeSpeciesModel("guppy");
  Eigen::Matrix4d file_from_gltf_default = Eigen::Matrix4d::Identity();
  file_from_gltf_default.topLeftCorner<3, 3>() = AxisConvention().BodyFromFile().transpose();
  for (const AxisConvention& axes :
       {AxisConvention{"+x", "+z"}, AxisConvention{"-y", "+x"}, AxisConvention{"+z", "-x"}}) {
    // Body coordinates of the model as that convention's file would hold them,
    // expressed so that WriteGltf (which writes the glTF default) produces them.
    Eigen::Matrix4d file_from_body = Eigen::Matrix4d::Identity();
    file_from_body.topLeftCorner<3, 3>() = axes.BodyFromFile().transpose();
    file_from_body.topRightCorner<3, 1>() = Eigen::Vector3d(0.1, -0.2, 0.05);
    const Eigen::Matrix4d change = file_from_gltf_default.inverse() * file_from_body;
    FishModel in_file = model;
    in_file.joints[0].rest_local = change * model.joints[0].rest_local;
    for (Joint& joint : in_file.joints) joint.inverse_bind = joint.inverse_bind * change.inverse();
    for (Vertex& vertex : in_file.vertices) {
      vertex.position = (change * vertex.position.homogeneous()).head<3>();
      vertex.normal = change.topLeftCorner<3, 3>() * vertex.normal;
    }
    const std::string path = (dir / "other_axes.glb").string();
    WriteGltf(in_file, path);
    GltfReadOptions options;
    options.axes = axes;
    const FishModel read = ReadGltf(path, options);
    ExpectSameModel(model, read, /*tolerance=*/1e-7);
    EXPECT_EQ(read.source_axes, axes.ToString());
    // Read with the default convention it is a different (rotated) model.
    if (axes.forward != "+z") {
      EXPECT_GT((ReadGltf(path).vertices[0].position - model.vertices[0].position).norm(), 1e-3);
    }
  }
}

TEST(ReadGltf, ErrorsNameFileAndProblem) {
  testing::TempDir dir;
  {
    TestAsset asset = MakeTetrahedronAsset();
    asset.gltf.erase("skins");
    asset.gltf["nodes"][2].erase("skin");
    ExpectReadError(WriteAsset(dir, "no_skin.gltf", asset.Embedded()), {"no skin"});
  }
  {
    TestAsset asset = MakeTetrahedronAsset();
    asset.gltf["skins"].push_back(asset.gltf["skins"][0]);
    const std::string path = WriteAsset(dir, "two_skins.gltf", asset.Embedded());
    ExpectReadError(path, {"2 skins"});
    GltfReadOptions options;
    options.skin_index = 0;
    EXPECT_EQ(ReadGltf(path, options).joints.size(), 2u);
  }
  {
    TestAsset asset = MakeTetrahedronAsset();
    asset.gltf["meshes"][0]["primitives"][0]["attributes"].erase("WEIGHTS_0");
    ExpectReadError(WriteAsset(dir, "no_weights.gltf", asset.Embedded()), {"no skin weights", "fish"});
  }
  {
    // Two root joints: "tail" is no longer below "root".
    TestAsset asset = MakeTetrahedronAsset();
    asset.gltf["nodes"][0].erase("children");
    asset.gltf["scenes"][0]["nodes"].push_back(1);
    ExpectReadError(WriteAsset(dir, "two_roots.gltf", asset.Embedded()), {"not a tree", "2 roots"});
  }
  {
    // A joint listed twice.
    TestAsset asset = MakeTetrahedronAsset();
    asset.gltf["skins"][0]["joints"] = {0, 1, 1};
    ExpectReadError(WriteAsset(dir, "twice.gltf", asset.Embedded()), {"not a tree", "twice"});
  }
  {
    // A node with two parents.
    TestAsset asset = MakeTetrahedronAsset();
    asset.gltf["nodes"][2]["children"] = {1};
    ExpectReadError(WriteAsset(dir, "two_parents.gltf", asset.Embedded()), {"not a tree", "more than one parent"});
  }
  {
    // A cycle: "tail" is also the parent of "root".
    TestAsset asset = MakeTetrahedronAsset();
    asset.gltf["nodes"][1]["children"] = {0};
    ExpectReadError(WriteAsset(dir, "cycle.gltf", asset.Embedded()), {"not a tree", "cycle"});
  }
  {
    TestAsset asset = MakeTetrahedronAsset();
    asset.gltf["extensionsUsed"] = {"KHR_draco_mesh_compression"};
    asset.gltf["extensionsRequired"] = {"KHR_draco_mesh_compression"};
    json draco;
    draco["bufferView"] = 0;
    draco["attributes"]["POSITION"] = 0;
    asset.gltf["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"] = draco;
    asset.gltf["accessors"][0].erase("bufferView");
    ExpectReadError(WriteAsset(dir, "draco.gltf", asset.Embedded()), {"KHR_draco_mesh_compression", "not supported"});
  }
  ExpectReadError(WriteAsset(dir, "garbage.gltf", "{ this is not json"), {"cannot read glTF"});
  ExpectReadError(WriteAsset(dir, "garbage.glb", "glTF but not really"), {"cannot read glTF"});
  ExpectReadError((dir / "missing.glb").string(), {"no such file"});
  ExpectReadError(WriteAsset(dir, "model.obj", "v 0 0 0"), {"not a glTF file"});
}

TEST(ReadGltf, WarnsAndRepairs) {
  testing::TempDir dir;
  TestAsset asset = MakeTetrahedronAsset();
  // Weights of vertex 0 sum to 0.5; one extra degenerate triangle (0, 0, 1);
  // and a second primitive with one face only (not closed).
  const std::vector<float> weights = {0.5f, 0, 0, 0, 0.2f, 0.8f, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  asset.gltf["meshes"][0]["primitives"][0]["attributes"]["WEIGHTS_0"] = asset.Add(weights, 5126, "VEC4", 4);
  const std::vector<uint16_t> indices = {0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2, 0, 0, 1};
  asset.gltf["meshes"][0]["primitives"][0]["indices"] = asset.Add(indices, 5123, "SCALAR", 15);
  json open = asset.gltf["meshes"][0]["primitives"][0];
  open["indices"] = asset.Add(std::vector<uint16_t>{0, 1, 2}, 5123, "SCALAR", 3);
  asset.gltf["meshes"][0]["primitives"].push_back(open);
  LogCapture log;
  const FishModel model = ReadGltf(WriteAsset(dir, "repair.gltf", asset.Embedded()));
  EXPECT_NEAR(model.vertices[0].weights[0], 1.0, 1e-12);
  EXPECT_EQ(model.groups[0].triangles.size(), 4u);
  const std::string text = log.Text();
  EXPECT_NE(text.find("did not sum to 1"), std::string::npos) << text;
  EXPECT_NE(text.find("dropped 1 degenerate"), std::string::npos) << text;
  EXPECT_NE(text.find("'fish_1' is not closed"), std::string::npos) << text;
  EXPECT_EQ(text.find("'fish_0' is not closed"), std::string::npos) << text;
}

TEST(WriteGltf, RejectsUnknownExtension) {
  testing::TempDir dir;
  EXPECT_THROW(WriteGltf(MakeSpeciesModel("guppy"), (dir / "fish.fbx").string()), Error);
  EXPECT_THROW(WriteGltf(MakeSpeciesModel("guppy"), (dir / "no_dir" / "fish.glb").string()), Error);
}

// The Khronos glTF validator (npm gltf-validator) must report zero errors for
// every exported species, binary and JSON. Skipped when node or the package
// is missing (NODE_PATH from FISHMOCAP_NODE_MODULES, default <source>/node_modules).
TEST(WriteGltf, PassesKhronosValidator) {
  if (std::system("node --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "node is not installed";
  const char* modules = std::getenv("FISHMOCAP_NODE_MODULES");
  const std::string node_path = modules ? modules : (testing::SourceDir() / "node_modules").string();
  const std::string script = (testing::SourceDir() / "src/fishmocap/model/validate_gltf.cjs").string();
  testing::TempDir dir;
  std::string files;
  for (const SpeciesInfo& species : BuiltInSpecies()) {
    for (const char* extension : {".glb", ".gltf"}) {
      const std::string path = (dir / (species.name + extension)).string();
      WriteGltf(MakeSpeciesModel(species.name), path);
      files += " '" + path + "'";
    }
  }
  // An individual's shape (track --estimate-shape writes it as fish_0.glb).
  const FishModel molly = MakeSpeciesModel("sailfin_molly_female");
  FishShape shape = FishShape::Identity(molly);
  shape.height = {1.3, 1.2, 1.1, 1.0, 0.9};
  shape.width.assign(kShapeStations, 0.8);
  shape.fins.assign(shape.fins.size(), 1.25);
  const std::string shaped = (dir / "fish_0.glb").string();
  WriteGltf(ApplyShape(molly, shape), shaped);
  files += " '" + shaped + "'";
  const std::string report = (dir / "report.txt").string();
  const int status =
      std::system(("NODE_PATH='" + node_path + "' node '" + script + "'" + files + " > '" + report + "' 2>&1").c_str());
  std::ifstream stream(report);
  const std::string text((std::istreambuf_iterator<char>(stream)), std::istreambuf_iterator<char>());
  if (WIFEXITED(status) && WEXITSTATUS(status) == 77) GTEST_SKIP() << "gltf-validator is not installed";
  EXPECT_EQ(status, 0) << text;
}

}  // namespace
}  // namespace fishmocap
