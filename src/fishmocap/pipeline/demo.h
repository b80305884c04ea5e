// `fishmocap demo`: the embedded default run.
#pragma once

#include <filesystem>
#include <ostream>

#include "fishmocap/scene/scene.h"

namespace fishmocap {

// The default scene: the paper-dataset-1 preset, a replica of the reference
// method's dataset 1 set-up (26 × 18 × 17 cm tank, 4 mm glass, water at 15 cm;
// a front camera through the front window and a top camera through the water
// surface, 1920×1080).
Scene DefaultScene();

// Runs the demo and writes its report to `out`: how far the approximate
// refraction models project from the exact one, then the embedded default
// run — synthesise paper-dataset-1-small (ray-traced photo-like H.264 videos,
// masks and ground truth), track it from the videos with and without
// refraction (writing overlay videos of the first) and from the clean masks,
// evaluate against the ground truth and print errors and speed. Files go to work_dir (created; empty = a
// temporary folder that is removed afterwards).
void RunDemo(std::ostream& out, const std::filesystem::path& work_dir = {});

}  // namespace fishmocap
