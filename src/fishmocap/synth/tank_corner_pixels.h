// Where a camera above the water sees the tank's inner corners (the ground
// truth of picking them, scene/tank_points.h), by Fermat's principle: the
// light from a corner under the water reaches the camera along the path of
// least optical length through the water surface. Independent of the
// refractive camera's forward projection (as the rest of synth).
#pragma once

#include "fishmocap/scene/scene.h"
#include "fishmocap/scene/tank_points.h"

namespace fishmocap {

// The pixel of a point for scene camera `camera` looking through the water
// surface: a point in the water along the least-time path through the
// surface point Q (which lies between the camera and the point seen from
// above: a golden-section search of n_air |C − Q| + n_water |Q − P|), a point
// in air straight. Throws fishmocap::Error for a camera that does not look
// through the water surface.
Eigen::Vector2d LeastTimePixel(const Scene& scene, int camera, const Eigen::Vector3d& point_in_world);

// LeastTimePixel of every TankCorners corner that lies in front of the
// camera and on its image, as picks on an image named `image`.
TankPointPicks TankCornerPicks(const Scene& scene, int camera, const std::string& image);

}  // namespace fishmocap
