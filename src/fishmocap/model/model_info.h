// Loading a model by species name or file path, and its text summary.
#pragma once

#include <string>

#include "fishmocap/model/fish_model.h"
#include "fishmocap/model/gltf_io.h"

namespace fishmocap {

// A built-in species when `model` names one (species.h), otherwise the glTF
// file at that path read with `options` (gltf_io.h). Throws fishmocap::Error
// as ReadGltf does; the message of a missing file also lists the species.
FishModel LoadModel(const std::string& model, const GltfReadOptions& options = {});

// A multi-line, human-readable summary: name, source axis convention, the
// joints as an indented tree with their rest positions (body frame, mm), the
// mesh groups (vertices, triangles, enabled, closed), the totals and the
// bounding size along length (x), width (y) and height (z) in metres.
std::string ModelInfo(const FishModel& model);

}  // namespace fishmocap
