// The water level found in an image: the line where the water surface meets
// the front window, seen by a camera that looks through that window (used by
// `calibrate tank --detect-water-level`, docs/calibration.md). Heights are
// metres above the tank's inner bottom; pixels follow docs/conventions.md.
#pragma once

#include <string>

#include "fishmocap/imaging/image_io.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

// The water level (metres) from the front window image of `camera` (which must
// look through the front window): the row of the strongest horizontal edge
// next to the predicted water line (within 60 rows of the projection of
// scene.tank.water_level, the first guess) in 25 columns across the middle
// half of the window, each converted to a height by the exact refractive
// projection; the median of these heights. `source` names the image in
// errors. Throws fishmocap::Error when the camera does not look through the
// front window, or when fewer than 5 of the columns show a line.
double DetectWaterLevel(const Scene& scene, int camera, const Image8& image, const std::string& source);

}  // namespace fishmocap
