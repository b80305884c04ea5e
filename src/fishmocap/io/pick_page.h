// `fishmocap scene pick`: an offline HTML page on which a user clicks the
// tank's corners in one camera's image and saves them as a
// fishmocap-tank-points/1 file (scene/tank_points.h) for
// `fishmocap calibrate from-points`. The page's code is pick_page.html,
// compiled in at build time.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "fishmocap/imaging/image_io.h"
#include "fishmocap/scene/tank_points.h"

namespace fishmocap {

// Writes the page: `image` embedded as PNG, named `image_name` in the
// points file, the corners to pick in their order, and picks to start from
// (their names among `corners`; empty for none). Throws fishmocap::Error
// naming the output when it cannot be written, or for an empty image.
void WritePickPage(const Image8& image, const std::string& image_name, const std::vector<TankCorner>& corners,
                   const TankPointPicks& start, const std::filesystem::path& output);

}  // namespace fishmocap
