// The glTF layer: the one place that loads, builds and saves tinygltf
// documents (tinygltf::Model) in memory. ReadGltf and WriteGltf (gltf_io.h)
// convert between a document and a FishModel; the animation writer
// (io/gltf_animation.h) starts from the document of a model and adds its
// fish, nodes and animations to it. Only those three (and this layer's
// test) include this header, and with it tinygltf's.
//
// Files: ".glb" (binary, one buffer in the BIN chunk) or ".gltf" (JSON; on
// writing, the buffer is embedded as a data URI), told apart by the
// extension, case-insensitive. Errors throw fishmocap::Error with a message
// naming the file and the problem.
#pragma once

#include <tiny_gltf.h>

#include <filesystem>
#include <vector>

#include "fishmocap/model/fish_model.h"

namespace fishmocap {

// True for a ".glb" path, false for a ".gltf" path (case-insensitive).
// Throws fishmocap::Error for another extension ("cannot write: ...").
bool IsBinaryGltfPath(const std::filesystem::path& path);

// Loads the document of a .gltf (embedded or external buffers) or .glb file
// as tinygltf reads it, with its buffers' data. Logs tinygltf's warnings.
// Throws for another extension, a missing file or one tinygltf cannot parse.
tinygltf::Model ReadGltfDocument(const std::filesystem::path& path);

// Saves `document` (its buffer 0 padded to a multiple of 4 bytes first) as
// the path's extension says: .glb (pretty-printing off) or .gltf (pretty-
// printed). Throws for another extension or a file that cannot be written.
void WriteGltfDocument(tinygltf::Model* document, const std::filesystem::path& path);

// The document of `model` (model.Check() and axes.Check() throw first) in
// the file convention `axes` (default glTF's: +Z forward, +Y up), metres:
//   - nodes 0 … J−1 are the joints in model order (node j = joint j, named as
//     the joint; translation/rotation/scale, or a matrix when the transform
//     has shear); the root joint's node carries file_from_body;
//   - nodes J … J+G−1 are one node per mesh group in model order (named as
//     the group, at the scene root, skin 0), with mesh g = group g, one
//     triangle primitive: POSITION (with bounds), NORMAL, JOINTS_0 (unsigned
//     byte for up to 256 joints, else unsigned short), WEIGHTS_0 (float,
//     summing to 1 in float) and uint32 indices, the group's vertices in
//     model order. Disabled groups are included;
//   - one skin (0) named as the model, joints 0 … J−1, skeleton 0, with float
//     inverse bind matrices; one scene (0, the default) named as the model
//     with the root joint and the group nodes; one buffer (0) without a URI;
//     asset version "2.0", generator "fishmocap".
tinygltf::Model GltfDocumentOf(const FishModel& model, const AxisConvention& axes = {});

// Appends `values` (count × the components of `type`, e.g. 3 per VEC3) to
// buffer 0 of `document`, after zero padding to a 4-byte boundary, as one
// buffer view (with `target`: TINYGLTF_TARGET_ARRAY_BUFFER,
// TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER, or 0 for none, as animation data
// requires) and one accessor of `component_type`; `with_bounds` sets the
// accessor's per-component min and max. Returns the accessor's index.
// Defined for float, uint8_t, uint16_t and uint32_t.
template <typename Scalar>
int AppendAccessor(const std::vector<Scalar>& values, int component_type, int type, int target, bool with_bounds,
                   tinygltf::Model* document);

}  // namespace fishmocap
