#include "fishmocap/model/gltf_document.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <string>

#include "fishmocap/model/gltf_io.h"
#include "fishmocap/model/species.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

std::string FileBytes(const std::filesystem::path& path) {
  std::ifstream stream(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(stream), std::istreambuf_iterator<char>());
}

// The floats of accessor `index` (tightly packed, as the writer lays them out).
std::vector<float> AccessorFloats(const tinygltf::Model& document, int index) {
  const tinygltf::Accessor& accessor = document.accessors[size_t(index)];
  const tinygltf::BufferView& view = document.bufferViews[size_t(accessor.bufferView)];
  std::vector<float> values(view.byteLength / sizeof(float));
  std::memcpy(values.data(), document.buffers[size_t(view.buffer)].data.data() + view.byteOffset, view.byteLength);
  return values;
}

// The layout that the top of gltf_document.h promises, and the body-frame
// vertices in glTF's axes: (X, Y, Z)_file = (left, up, forward) = (y, z, x)_body.
TEST(GltfDocumentOf, Nominal) {
  const FishModel model = MakeSpeciesModel("guppy");
  const tinygltf::Model document = GltfDocumentOf(model);
  const int num_joints = int(model.joints.size());
  const int num_groups = int(model.groups.size());
  ASSERT_EQ(int(document.nodes.size()), num_joints + num_groups);
  ASSERT_EQ(document.skins.size(), 1u);
  ASSERT_EQ(document.buffers.size(), 1u);
  EXPECT_TRUE(document.buffers[0].uri.empty());
  EXPECT_EQ(document.asset.version, "2.0");
  ASSERT_EQ(document.scenes.size(), 1u);
  EXPECT_EQ(document.defaultScene, 0);
  std::vector<int> scene_nodes = {0};
  for (int j = 0; j < num_joints; ++j) {
    EXPECT_EQ(document.nodes[j].name, model.joints[j].name);
    EXPECT_EQ(document.skins[0].joints[j], j);
    const int parent = model.joints[j].parent;
    if (parent >= 0) {
      const std::vector<int>& children = document.nodes[parent].children;
      EXPECT_NE(std::find(children.begin(), children.end(), j), children.end()) << model.joints[j].name;
    }
  }
  for (int g = 0; g < num_groups; ++g) {
    const tinygltf::Node& node = document.nodes[num_joints + g];
    EXPECT_EQ(node.name, model.groups[g].name);
    EXPECT_EQ(node.mesh, g);
    EXPECT_EQ(node.skin, 0);
    scene_nodes.push_back(num_joints + g);
  }
  EXPECT_EQ(document.scenes[0].nodes, scene_nodes);

  // The first group's positions: its vertices in model order.
  const MeshGroup& group = model.groups[0];
  std::vector<int> used;
  for (const Eigen::Vector3i& triangle : group.triangles) used.insert(used.end(), triangle.data(), triangle.data() + 3);
  std::sort(used.begin(), used.end());
  used.erase(std::unique(used.begin(), used.end()), used.end());
  const tinygltf::Primitive& primitive = document.meshes[0].primitives[0];
  const std::vector<float> positions = AccessorFloats(document, primitive.attributes.at("POSITION"));
  ASSERT_EQ(positions.size(), 3 * used.size());
  for (size_t i = 0; i < used.size(); ++i) {
    const Eigen::Vector3d& p = model.vertices[size_t(used[i])].position;
    EXPECT_NEAR(positions[3 * i + 0], p.y(), 1e-7);
    EXPECT_NEAR(positions[3 * i + 1], p.z(), 1e-7);
    EXPECT_NEAR(positions[3 * i + 2], p.x(), 1e-7);
  }
}

// The in-memory document is the one a reader gets back from the file
// WriteGltf writes: equal as tinygltf compares documents, and
// saving either gives the same bytes, .glb and .gltf.
TEST(GltfDocumentOf, EqualsTheDocumentReadBackFromTheFile) {
  testing::TempDir dir;
  for (const std::string species : {"sailfin_molly_male", "zebrafish"}) {
    const FishModel model = MakeSpeciesModel(species);
    for (const char* extension : {".glb", ".gltf"}) {
      const std::filesystem::path written = dir / (species + extension);
      WriteGltf(model, written);
      tinygltf::Model read_back = ReadGltfDocument(written);
      ASSERT_EQ(read_back.buffers.size(), 1u);
      read_back.buffers[0].uri.clear();  // a .gltf's buffer comes back with its data URI
      tinygltf::Model in_memory = GltfDocumentOf(model);
      EXPECT_TRUE(read_back == in_memory) << written;
      const std::filesystem::path saved_read_back = dir / ("read_back" + std::string(extension));
      const std::filesystem::path saved_in_memory = dir / ("in_memory" + std::string(extension));
      WriteGltfDocument(&read_back, saved_read_back);
      WriteGltfDocument(&in_memory, saved_in_memory);
      EXPECT_EQ(FileBytes(saved_read_back), FileBytes(saved_in_memory)) << written;
      EXPECT_EQ(FileBytes(saved_in_memory), FileBytes(written)) << written;
    }
  }
}

TEST(AppendAccessor, AlignsToFourBytesAndSetsBounds) {
  tinygltf::Model document;
  const int bytes = AppendAccessor(std::vector<uint8_t>{1, 2, 3}, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                   TINYGLTF_TYPE_SCALAR, 0, /*with_bounds=*/false, &document);
  const int floats = AppendAccessor(std::vector<float>{1.5f, -2.0f, 0.25f, 4.0f}, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                    TINYGLTF_TYPE_VEC2, TINYGLTF_TARGET_ARRAY_BUFFER, /*with_bounds=*/true, &document);
  EXPECT_EQ(bytes, 0);
  EXPECT_EQ(floats, 1);
  ASSERT_EQ(document.bufferViews.size(), 2u);
  EXPECT_EQ(document.bufferViews[0].byteLength, 3u);
  EXPECT_EQ(document.bufferViews[0].target, 0);
  EXPECT_EQ(document.bufferViews[1].byteOffset, 4u);
  EXPECT_EQ(document.bufferViews[1].byteLength, 16u);
  EXPECT_EQ(document.bufferViews[1].target, TINYGLTF_TARGET_ARRAY_BUFFER);
  EXPECT_EQ(document.buffers[0].data[3], 0);  // the padding
  const tinygltf::Accessor& accessor = document.accessors[1];
  EXPECT_EQ(accessor.count, 2u);
  EXPECT_EQ(accessor.minValues, (std::vector<double>{0.25, -2.0}));
  EXPECT_EQ(accessor.maxValues, (std::vector<double>{1.5, 4.0}));
  EXPECT_TRUE(document.accessors[0].minValues.empty());
}

TEST(GltfDocument, ErrorsNameTheFile) {
  testing::TempDir dir;
  tinygltf::Model document = GltfDocumentOf(MakeSpeciesModel("guppy"));
  EXPECT_TRUE(IsBinaryGltfPath("fish.GLB"));
  EXPECT_FALSE(IsBinaryGltfPath("fish.gltf"));
  for (const std::filesystem::path& path : {dir / "fish.fbx", dir / "no_dir" / "fish.glb"}) {
    try {
      WriteGltfDocument(&document, path);
      ADD_FAILURE() << "no error for " << path;
    } catch (const Error& error) {
      EXPECT_NE(std::string(error.what()).find(path.string()), std::string::npos) << error.what();
    }
  }
  EXPECT_THROW(ReadGltfDocument(dir / "missing.glb"), Error);
  EXPECT_THROW(ReadGltfDocument(dir / "fish.obj"), Error);
  testing::WriteFile(dir / "broken.gltf", "{ not json");
  EXPECT_THROW(ReadGltfDocument(dir / "broken.gltf"), Error);
}

}  // namespace
}  // namespace fishmocap
