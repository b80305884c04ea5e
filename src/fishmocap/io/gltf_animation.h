// glTF 2.0 animation export of fitted fish: the document of the model
// (model/gltf_document.h) with each fish's nodes and animation added (the
// only tinygltf user in io).
//
// The file holds, for every fish, a copy of the skinned model (skin and
// joint nodes as WriteGltf writes them, sharing the model's mesh, or its own
// model's mesh for a fish with one) and one animation named "fish_<id>".
// Frames and units:
//   - The scene root is one node "tank" whose rotation maps the tank (world)
//     frame (z up, docs/conventions.md) into glTF's +Y-up frame:
//     (X, Y, Z)_gltf = (x, z, −y)_world. Lengths are metres.
//   - Under it, each fish has a node "fish_<id>" (identity transform) that
//     holds the fish's joint hierarchy. The root joint's local transform is
//     world_from_joint: root position, orientation and the fitted scale
//     (FishPose::scale) of that frame. Every other joint's local transform is
//     parent_from_joint: its rest transform followed by its bend.
//   - Channels: translation and rotation (unit quaternions, consecutive keys
//     on the same hemisphere) for the root and for every bent chain joint; a
//     scale channel for the root only when the scale changes over the track.
//     Linear interpolation, one key per frame with a pose at time
//     frame / fps seconds.
//   - The mesh nodes (one per mesh group and fish, named "<group>_fish<id>")
//     sit at the scene root, as glTF requires for skinned meshes.
// So a client that plays the animations reproduces FishRig::PoseVertices of
// every frame's pose (in the glTF frame above) up to float rounding.
#pragma once

#include <filesystem>
#include <map>
#include <vector>

#include "fishmocap/io/result_folder.h"
#include "fishmocap/model/fish_model.h"

namespace fishmocap {

struct GltfAnimationOptions {
  double fps = 57.0;  // frames per second of the video: frame f plays at f / fps seconds; > 0
  // Throws fishmocap::Error unless fps is finite and > 0.
  void Check() const;
};

// The rotation gltf_from_world of the "tank" node (see the top of this file).
Eigen::Matrix3d GltfFromWorld();

// Writes the animation of `tracks` (at least one; each with at least one
// frame, poses with the same number K of bend values and M of dorso-ventral
// values) on `model`, rigged with RigOptions{K, M}; a fish with an entry in
// `own_models` (by fish id: its own shape, track --estimate-shape's
// fish_<id>.glb, with `model`'s joints and mesh groups) on its own model,
// whose mesh the file then holds beside `model`'s. The format follows the
// extension: ".glb" or ".gltf" (buffer embedded). Throws fishmocap::Error for
// an invalid model, poses that do not fit the rig, a joint transform with
// shear, another extension, or a file that cannot be written.
void WriteGltfAnimation(const FishModel& model, const std::vector<FishTrack>& tracks,
                        const GltfAnimationOptions& options, const std::filesystem::path& path,
                        const std::map<int, FishModel>& own_models = {});

// Checks that `target` can carry an animation fitted with `fitted`
// (retargeting): both have the same joint names with the same parent names.
// Throws fishmocap::Error naming the first difference.
void CheckRetargetCompatible(const FishModel& fitted, const FishModel& target);

}  // namespace fishmocap
