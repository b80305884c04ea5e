// `fishmocap project`: projects the points of a CSV file into one camera.
#pragma once

#include <filesystem>
#include <iosfwd>
#include <string>

#include "fishmocap/scene/scene.h"

namespace fishmocap {

struct ProjectPointsSummary {
  int num_points = 0;
  int num_visible = 0;
};

// Reads points (header "x,y,z", metres, world frame) from `input`, writes one
// row "u,v,status" per input row to `output` (u, v empty when not visible).
// `source` names the input in errors. Throws fishmocap::Error naming the line
// of a malformed row, before anything is written.
ProjectPointsSummary ProjectPointsCsv(const RefractiveCamera& camera, RefractionMethod method,
                                      std::istream& input, const std::string& source,
                                      std::ostream& output);

}  // namespace fishmocap
