#include "fishmocap/model/fish_model.h"

#include <gtest/gtest.h>

#include <Eigen/LU>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// A tetrahedron with outward (counter-clockwise seen from outside) triangles.
std::vector<Vertex> TetrahedronVertices() {
  std::vector<Vertex> vertices(4);
  vertices[0].position = Eigen::Vector3d(0, 0, 0);
  vertices[1].position = Eigen::Vector3d(1, 0, 0);
  vertices[2].position = Eigen::Vector3d(0, 1, 0);
  vertices[3].position = Eigen::Vector3d(0, 0, 1);
  return vertices;
}

std::vector<Eigen::Vector3i> TetrahedronTriangles() {
  return {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
}

TEST(AxisConvention, Nominal) {
  // glTF default: forward +Z, up +Y, so the file's +X is the fish's left.
  const Eigen::Matrix3d body_from_file = AxisConvention().BodyFromFile();
  EXPECT_TRUE((body_from_file * Eigen::Vector3d::UnitZ()).isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_TRUE((body_from_file * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE((body_from_file * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_NEAR(body_from_file.determinant(), 1.0, 1e-15);
}

TEST(AxisConvention, OtherConventions) {
  const AxisConvention same_as_body{"+x", "+z"};
  EXPECT_TRUE(same_as_body.BodyFromFile().isIdentity());
  const AxisConvention odd{"-y", "+x"};  // snout along file −y, back along file +x
  const Eigen::Matrix3d body_from_file = odd.BodyFromFile();
  EXPECT_TRUE((body_from_file * -Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_TRUE((body_from_file * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(body_from_file.determinant(), 1.0, 1e-15);
  EXPECT_NO_THROW((AxisConvention{"-Z", "+Y"}.Check()));
}

TEST(AxisConvention, RejectsInvalid) {
  EXPECT_THROW((AxisConvention{"+w", "+y"}.Check()), Error);
  EXPECT_THROW((AxisConvention{"z", "+y"}.Check()), Error);
  EXPECT_THROW((AxisConvention{"+z", "-z"}.Check()), Error);
}

TEST(AnalyseTopology, Nominal) {
  const MeshTopology topology = AnalyseTopology(TetrahedronTriangles());
  EXPECT_TRUE(topology.IsClosed());
  EXPECT_NEAR(SignedVolume(TetrahedronVertices(), TetrahedronTriangles()), 1.0 / 6.0, 1e-15);
}

TEST(AnalyseTopology, FindsHolesAndFlips) {
  std::vector<Eigen::Vector3i> open = TetrahedronTriangles();
  open.pop_back();
  EXPECT_EQ(AnalyseTopology(open).boundary_edges, 3);

  std::vector<Eigen::Vector3i> flipped = TetrahedronTriangles();
  std::swap(flipped[0][1], flipped[0][2]);
  EXPECT_EQ(AnalyseTopology(flipped).inconsistent_edges, 3);
  EXPECT_FALSE(AnalyseTopology(flipped).IsClosed());

  std::vector<Eigen::Vector3i> fin = TetrahedronTriangles();
  fin.emplace_back(0, 1, 2);  // a third triangle on edges 0-1, 1-2, 2-0
  EXPECT_EQ(AnalyseTopology(fin).non_manifold_edges, 3);
}

TEST(FishModel, CheckRejectsInconsistentModels) {
  FishModel model;
  model.name = "test";
  model.joints.resize(2);
  model.joints[0].name = "a";
  model.joints[1].name = "b";
  model.joints[1].parent = 0;
  model.vertices = TetrahedronVertices();
  model.groups.push_back({"body", TetrahedronTriangles(), true});
  EXPECT_NO_THROW(model.Check());

  FishModel bad_parent = model;
  bad_parent.joints[1].parent = 1;
  EXPECT_THROW(bad_parent.Check(), Error);

  FishModel bad_weights = model;
  bad_weights.vertices[2].weights = {0.5, 0.2, 0.0, 0.0};
  EXPECT_THROW(bad_weights.Check(), Error);

  FishModel bad_index = model;
  bad_index.groups[0].triangles[0][0] = 7;
  EXPECT_THROW(bad_index.Check(), Error);

  FishModel duplicate = model;
  duplicate.joints[1].name = "a";
  EXPECT_THROW(duplicate.Check(), Error);
}

TEST(FishModel, BoundsAndNormals) {
  FishModel model;
  model.joints.resize(1);
  model.vertices = TetrahedronVertices();
  model.groups.push_back({"body", TetrahedronTriangles(), true});
  const auto bounds = model.Bounds();
  EXPECT_TRUE(bounds[0].isZero());
  EXPECT_TRUE(bounds[1].isApprox(Eigen::Vector3d::Ones()));
  ComputeVertexNormals(&model);
  // Vertex 3 = (0,0,1): the outward normals of its faces sum towards +z and outward.
  EXPECT_GT(model.vertices[3].normal.z(), 0.0);
  // Vertex 0 at the corner points into the negative octant.
  EXPECT_TRUE(model.vertices[0].normal.isApprox(-Eigen::Vector3d::Ones().normalized()));
}

// A fin taller than the fish is long: the length is the extent along the
// forward axis x (snout to tail tip), not the longest side of the bounds.
TEST(FishLength, IsTheForwardExtent) {
  FishModel model;
  model.joints.resize(1);
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.03, 0.0, 0.0), Eigen::Vector3d(-0.02, 0.01, 0.0),
                                   Eigen::Vector3d(0.0, -0.01, 0.09), Eigen::Vector3d(0.01, 0.0, -0.01)}) {
    Vertex vertex;
    vertex.position = p;
    model.vertices.push_back(vertex);
  }
  model.groups.push_back({"body", TetrahedronTriangles(), true});
  EXPECT_DOUBLE_EQ(FishLength(model), 0.05);
  const Eigen::Vector3d sides = model.Bounds()[1] - model.Bounds()[0];
  EXPECT_DOUBLE_EQ(sides.maxCoeff(), 0.10);
  // The positions alone give the same, and a shifted root does not matter.
  std::vector<Eigen::Vector3d> positions;
  for (const Vertex& vertex : model.vertices) positions.push_back(vertex.position + Eigen::Vector3d(0.5, 0.0, 0.0));
  EXPECT_NEAR(FishLength(positions), 0.05, 1e-15);
  EXPECT_EQ(FishLength(FishModel()), 0.0);
  EXPECT_EQ(FishLength(std::vector<Eigen::Vector3d>()), 0.0);
}

}  // namespace
}  // namespace fishmocap
