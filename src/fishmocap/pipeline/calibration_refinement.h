// Step 3 of the calibration (docs/calibration.md): the refractive refinement
// of a tank calibration from images of a board held under water, a bundle
// adjustment of the cameras' poses, the board poses and chosen tank values
// (fit/scene_refinement.h) that keeps the marker corners of step 2. The record
// and its report (fishmocap-refinement/1) are io/calibration_files.h's.
// Units: metres and radians.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "fishmocap/fit/scene_refinement.h"
#include "fishmocap/imaging/calibration_targets.h"
#include "fishmocap/io/calibration_files.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

struct RefineCalibrationOptions {
  BoardSpec board;
  SceneRefinementOptions refinement;  // which tank values are refined
  int min_corners = 8;                // per image, to use it (>= 4)
  // Throws fishmocap::Error naming the first invalid field.
  void Check() const;
};

// Refines the scene from board images under water. `image_dirs` pairs camera
// names with folders; images with the same file name in different folders
// show the same board pose; a pose seen by one camera only (a file name in one
// folder) is used too. `markers` are the marker observations of the tank
// calibration (they hold the cameras to the tank). Throws fishmocap::Error
// naming the folder or image when a folder is missing, an image is
// unreadable, or no board view is usable, and naming the cameras and their
// disagreement in pixels when the views cannot describe one scene.
RefineCalibration RefineCalibrationFromImages(const Scene& scene, const std::vector<MarkerCornerObservation>& markers,
                                              const std::vector<std::pair<std::string, std::filesystem::path>>& image_dirs,
                                              const RefineCalibrationOptions& options);

}  // namespace fishmocap
