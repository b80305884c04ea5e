// BVH (Biovision hierarchy) export of one fitted fish, for motion-capture tools.
//
// Frames and units:
//   - The BVH frame is Y up: (X, Y, Z)_bvh = (x, z, −y)_world, the same
//     mapping as the glTF export (GltfFromWorld()). Lengths are metres.
//   - The hierarchy is the model's skeleton; each OFFSET is the joint's rest
//     position relative to its parent (body frame at scale 1, mapped like the
//     world with the body frame at rest), so the rest pose is the fish
//     pointing along +X, back up (+Y). A joint without children ends in an
//     "End Site" with a zero offset.
//   - Every joint has six channels "Xposition Yposition Zposition Zrotation
//     Xrotation Yrotation": its translation in its parent's frame (for the
//     root: in the BVH frame), which replaces the OFFSET as BVH readers
//     such as three.js's BVHLoader read it, then its rotation relative to its
//     parent, R = Rz · Rx · Ry, in degrees. Position channels on every joint
//     keep the joint positions exact under a non-uniform fitted scale,
//     which no fixed offsets can.
//   - A joint's orientation is its world_from_joint rotation (the rotation
//     part of its polar decomposition) relative to its rest orientation, so
//     all rotations are zero at the rest pose.
//   - One motion frame per video frame from the track's first to its last
//     frame at 1 / fps seconds; a frame without a pose repeats the previous one.
// The joint world positions the channels produce are FishRig::JointPositions
// of each frame's pose (in the BVH frame) to the printed precision (1e-9 m).
#pragma once

#include <filesystem>

#include "fishmocap/io/result_folder.h"
#include "fishmocap/model/fish_model.h"

namespace fishmocap {

struct BvhOptions {
  double fps = 57.0;  // frames per second of the video; > 0
  // Throws fishmocap::Error unless fps is finite and > 0.
  void Check() const;
};

// Writes the motion of one track on `model` (rigged with the track's number
// of bend and dorso-ventral values). Throws fishmocap::Error for an empty
// track, poses that do not fit the rig, or a file that cannot be written.
void WriteBvh(const FishModel& model, const FishTrack& track, const BvhOptions& options,
              const std::filesystem::path& path);

}  // namespace fishmocap
