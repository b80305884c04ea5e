// glTF 2.0 reading and writing of skinned fish models, through the in-memory
// documents of gltf_document.h (the glTF layer that wraps tinygltf).
//
// Reading: .gltf (embedded or external buffers) and .glb. The file's skin
// gives the skeleton; every mesh primitive on a node that uses that skin
// becomes one MeshGroup, named after its mesh ("body") or, for a mesh with
// several primitives, mesh name + "_" + primitive index ("fins_0", "fins_1").
// Joints keep their glTF node names; the parent of a joint is its nearest
// joint ancestor (transforms of non-joint nodes in between are folded in).
// As glTF specifies, the transform of a skinned mesh's node is ignored. The
// model is converted into the body frame (fish_model.h) with the
// AxisConvention of the options and moved so that the root joint's rest
// position is the origin.
//
// Errors throw fishmocap::Error with a message naming the file and the
// problem: unreadable or malformed file, no skin, several skins without
// skin_index, joints that are not a tree, missing POSITION / JOINTS_0 /
// WEIGHTS_0, an unsupported required extension (e.g. Draco compression),
// sparse accessors, non-triangle primitives, out-of-range indices, vertices
// with all-zero weights. Warnings (LogWarning) and repairs: weights that do
// not sum to 1 are renormalised; degenerate triangles are dropped and counted;
// groups that are not closed and consistently wound are reported.
#pragma once

#include <filesystem>

#include "fishmocap/model/fish_model.h"

namespace fishmocap {

// Options of ReadGltf.
struct GltfReadOptions {
  // Forward and up axes of the file (default glTF: forward +z, up +y).
  AxisConvention axes;
  // Which skin to use when the file has several; -1 = the file must have
  // exactly one.
  int skin_index = -1;
  // Throws fishmocap::Error on an invalid axis convention.
  void Check() const { axes.Check(); }
};

// Reads a skinned model; see the top of this file for what is checked.
FishModel ReadGltf(const std::filesystem::path& path, const GltfReadOptions& options = {});

// Writes a model as glTF 2.0 with one skin, in the glTF convention (+Z
// forward, +Y up, metres): one node per joint (named as the joint, with
// translation/rotation/scale), one mesh with one primitive per group (named
// as the group; POSITION, NORMAL, JOINTS_0, WEIGHTS_0, indices) on a node at
// the scene root. Disabled groups are written too. The format follows the
// extension: ".glb" (binary) or ".gltf" (JSON with the buffer embedded as a
// data URI). Throws fishmocap::Error for another extension, an invalid model
// or a file that cannot be written.
// `axes`: the file's forward and up axes (default: glTF's, +z and +y).
void WriteGltf(const FishModel& model, const std::filesystem::path& path, const AxisConvention& axes = {});

}  // namespace fishmocap
