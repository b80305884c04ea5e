// `fishmocap demo`: the embedded default run.
#pragma once

#include <ostream>

#include "fishmocap/scene/scene.h"

namespace fishmocap {

// The default scene: a replica of the reference method's dataset 1 set-up
// (26 × 18 × 17 cm tank, 4 mm glass, water at 15 cm; a front camera through the
// front window and a top camera through the water surface, 1920×1080).
Scene DefaultScene();

// Runs the demo and writes its report to `out`. For now it builds the default
// scene, projects points through every camera with each refraction method and
// reports how far the approximate models land from the exact one.
void RunDemo(std::ostream& out);

}  // namespace fishmocap
