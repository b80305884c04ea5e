// The visual check of a calibrated scene (`scene check --draw`,
// docs/calibration.md): the tank's water volume drawn over a camera's image
// through the exact refractive projection, so that a wrong pose, glass
// thickness or water level shows as lines off the tank's edges.
#pragma once

#include "fishmocap/imaging/image_io.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

// The camera image (gray or RGB) with the scene drawn over it, refracted, as
// an RGB image: the edges of the water volume (yellow), the water line (cyan)
// and a 1 cm grid on the inner back wall (magenta). Throws fishmocap::Error
// when the image size differs from the camera's.
Image8 DrawSceneCheck(const Scene& scene, int camera, const Image8& image);

}  // namespace fishmocap
