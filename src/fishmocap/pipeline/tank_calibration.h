// Step 2 of the calibration (docs/calibration.md): every camera's pose
// relative to the tank from the ArUco markers on the tank's outer glass
// (imaging/marker_layout.h) or from clicked points, and optionally the water
// level from the front camera's image (imaging/water_line.h). The record and
// its report (fishmocap-calibration/1) are io/calibration_files.h's. Units:
// metres and radians.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "fishmocap/camera/pinhole_camera.h"
#include "fishmocap/fit/scene_refinement.h"
#include "fishmocap/imaging/marker_layout.h"
#include "fishmocap/io/calibration_files.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

// One camera's input to the tank calibration: its intrinsics and either an
// image of the corner markers or a JSON file of clicked points
// (ReadClickedPoints).
struct TankCameraInput {
  std::string name;
  PinholeCamera intrinsics;
  std::filesystem::path marker_image;   // empty when points_file is given
  std::filesystem::path points_file;    // empty when marker_image is given
  std::optional<ViewThrough> view_through;  // nullopt: chosen from the geometry
};

struct TankCalibrationOptions {
  // A camera must see at least this many markers of the layout (>= 1); two
  // markers (8 corners) fix a pose, more make it more accurate.
  int min_markers = 2;
  // Marker positions are known in the tank frame, so each camera's pose is
  // fixed by its own markers and cameras need share none (a front and a top
  // camera see different faces). When true, every camera must share a marker
  // (or a clicked world point) with another, linking all of them, so that
  // their relative poses do not rest on the marker placement alone;
  // otherwise CalibrateTank throws. When false the groups are only logged.
  bool require_common_markers = false;
  // Detect the water level from the line where the surface meets the front
  // window in the image of the camera that looks through the front window
  // (otherwise the tank's water_level is kept).
  bool detect_water_level = false;
  SceneRefinementOptions refinement;
  // Throws fishmocap::Error naming the first invalid field.
  void Check() const;
};

// Solves every camera's pose by PnP from its marker corners (outside the
// glass, so seen without refraction), then refines all cameras together.
// Throws fishmocap::Error naming the camera and its image or file on: an
// unreadable input, too few markers, a degenerate layout of the seen points,
// cameras that see no common markers (when require_common_markers), a PnP
// failure, or a camera that ends up not outside the tank.
TankCalibration CalibrateTank(const Tank& tank, const MarkerLayout& layout, const std::vector<TankCameraInput>& cameras,
                              const TankCalibrationOptions& options);

}  // namespace fishmocap
