// The skinned fish model: skeleton, vertices with skin weights, mesh groups.
//
// Frames and units (DESIGN.md, "Fish body frame"):
//   - Every length is in metres.
//   - The model is stored in the fish BODY frame: the origin is the root joint
//     in its rest pose, +x points forward (towards the snout), +y to the fish's
//     left and +z up. It is right-handed: forward × left = up.
//   - glTF assets default to +Y up and +Z forward, so a glTF file's +X is the
//     fish's left. Files made in another convention are read with an explicit
//     AxisConvention (CLI: --model-forward AXIS --model-up AXIS, e.g. "+x",
//     "-z"); the reader rotates them into the body frame and moves the root
//     joint to the origin. The writer emits the glTF default (+Z forward, +Y up).
//
// Skinning semantics are glTF's: a vertex v (bind space = body frame here)
// is posed as sum_i weight_i * world_from_joint[joint_i] * inverse_bind[joint_i] * v.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace fishmocap {

// An axis of a model file, written as a sign and a letter: "+x", "-x", "+y",
// "-y", "+z" or "-z" (case-insensitive).
//
// The file's forward and up axes. Defaults are glTF's: forward +z, up +y.
struct AxisConvention {
  std::string forward = "+z";  // the file axis that points to the snout
  std::string up = "+y";       // the file axis that points to the fish's back

  // Throws fishmocap::Error unless both are valid axis strings and they are
  // perpendicular (not the same letter).
  void Check() const;
  // The rotation body_from_file: its rows are the file's forward, left
  // (= up × forward) and up directions, in file coordinates.
  Eigen::Matrix3d BodyFromFile() const;
  // "forward +z, up +y".
  std::string ToString() const;
};

// One joint of the skeleton (a glTF node listed in the skin).
struct Joint {
  std::string name;  // glTF node name, e.g. "head", "spine_1"; unique in a model
  int parent = -1;   // index of the parent joint; -1 for the root. Always < own index.
  // parent_from_joint in the rest pose (4×4 affine, metres). For the root it is
  // body_from_joint, which is a pure rotation/scale at the origin.
  Eigen::Matrix4d rest_local = Eigen::Matrix4d::Identity();
  // joint_from_bind: maps bind-space (body-frame) vertex positions into the
  // joint's frame (4×4 affine). Usually the inverse of the rest world matrix.
  Eigen::Matrix4d inverse_bind = Eigen::Matrix4d::Identity();
};

// A named part of the mesh that can be switched on and off (reference 4.8),
// e.g. "body", "caudal_fin", "dorsal_fin". One glTF primitive.
struct MeshGroup {
  std::string name;
  // Triangles as vertex indices into FishModel::vertices, counter-clockwise
  // seen from outside (outward normals by the right-hand rule).
  std::vector<Eigen::Vector3i> triangles;
  bool enabled = true;
};

// One vertex in bind space (= the body frame).
struct Vertex {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // metres, body frame
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   // unit, body frame
  std::array<int, 4> joints = {0, 0, 0, 0};            // joint indices
  std::array<double, 4> weights = {1.0, 0.0, 0.0, 0.0};  // >= 0, sum to 1
};

// A skinned fish model in the body frame (see the top of this file).
struct FishModel {
  std::string name;                // species or file stem
  std::vector<Joint> joints;       // topologically ordered: joints[0] is the root
  std::vector<Vertex> vertices;
  std::vector<MeshGroup> groups;
  std::string source_axes = AxisConvention().ToString();  // convention of the source file

  // Throws fishmocap::Error when the model is inconsistent: no joints, a parent
  // index not smaller than its child's, duplicate joint names, out-of-range
  // vertex or joint indices, negative weights or weights that do not sum to 1
  // (tolerance 1e-6), non-finite numbers.
  void Check() const;
  // Index of the joint with this name, or -1.
  int FindJoint(const std::string& name) const;
  // Index of the group with this name, or -1.
  int FindGroup(const std::string& name) const;
  int NumTriangles() const;
  // Rest-pose world (body) matrix of every joint: body_from_joint.
  std::vector<Eigen::Matrix4d> RestWorldFromJoint() const;
  // Axis-aligned bounds of the vertices of all groups, body frame, metres.
  // Returns {min, max}; both zero for a model without vertices.
  std::array<Eigen::Vector3d, 2> Bounds() const;
};

// The fish's length (metres), the one definition the project uses: at rest
// and at scale 1, the extent of the model's vertices along the body's
// forward axis x, from the tip of the caudal fin (the smallest x) to the
// snout (the largest x): "snout to caudal fin tip", the length a dataset
// preset scales its fish to (DatasetPreset::fish_length, synth --model);
// not the longest side of the bounds (a tall fin does not count). 0 for a
// model without vertices. (A built-in species' FishLength is its table's
// SpeciesInfo::length for the stickleback and the zebrafish; the mollies'
// and the guppy's caudal fins reach 4–7 % past it.)
double FishLength(const FishModel& model);
// The same measure of rest (bind-space) positions in the body frame, e.g.
// FishRig::rest_positions(), which are the model's vertices.
double FishLength(const std::vector<Eigen::Vector3d>& rest_positions);

// Mesh quality of one group, as the glTF reader reports it.
struct MeshTopology {
  int boundary_edges = 0;      // edges used by one triangle
  int non_manifold_edges = 0;  // edges used by three or more triangles
  int inconsistent_edges = 0;  // edges used twice in the same direction (flipped winding)
  // Closed and consistently wound: every edge used once in each direction.
  bool IsClosed() const {
    return boundary_edges == 0 && non_manifold_edges == 0 && inconsistent_edges == 0;
  }
};

// Counts the edge defects of a triangle list.
MeshTopology AnalyseTopology(const std::vector<Eigen::Vector3i>& triangles);

// Signed volume enclosed by a triangle list (m³; positive for outward normals
// of a closed mesh), by the divergence theorem.
double SignedVolume(const std::vector<Vertex>& vertices,
                    const std::vector<Eigen::Vector3i>& triangles);

// Scales the whole model uniformly about the body-frame origin by `factor`
// (> 0): vertex positions and the translations of the rest and inverse bind
// matrices. Skinning at any pose then gives the same shape, `factor` times
// larger. Throws fishmocap::Error for factor <= 0.
void ScaleModel(double factor, FishModel* model);

// Sets every vertex normal to the normalised, area-weighted sum of the normals
// of the triangles that use it (all groups). A vertex of no triangle keeps its
// normal; a vertex whose sum vanishes gets +z.
void ComputeVertexNormals(FishModel* model);

}  // namespace fishmocap
