// Synthetic calibration images by per-pixel backward ray tracing: printed
// boards held in air or under water, and ArUco markers stuck on the tank's
// outer glass, seen by a camera with its lens distortion.
//
// A pixel's ray (PinholeCamera::UnprojectToDirection) leaves the camera in air.
// Before it reaches any glass it may hit a sticker (a textured rectangle in
// air, e.g. a corner marker). Otherwise it is followed through the tank by
// TraceThroughTank (Snell's law at every face), and a textured rectangle in the
// water (an underwater board) is shaded where a water segment hits it. Rays
// that hit nothing show a grey background, darker the longer their path in
// water, so the water line is visible on the windows. The image is then
// blurred and sensor noise is added. Like the other synth renderers this never
// uses the refractive camera's forward projection.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/geometry/rigid3.h"
#include "fishmocap/imaging/image_io.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/synth/tank_tracer.h"

namespace fishmocap {

// A flat printed rectangle: plane coordinates (x, y) in [0, size.x] × [0,
// size.y] metres map linearly onto the gray `texture` (pixel (i, j) covers x in
// [i, i+1) · size.x / texture.width). Outside the texture it is white up to
// `margin` metres (the paper around a print).
struct TexturedRectangle {
  Rigid3d world_from_plane;  // plane frame: x, y on the print, z = 0
  Eigen::Vector2d size = Eigen::Vector2d::Zero();  // metres
  double margin = 0.0;                             // metres of white paper around the print
  const Image8* texture = nullptr;                 // gray, not owned; outlives the render
};

struct CalibrationRenderOptions {
  // Standard deviation of the Gaussian blur, pixels (0 = none).
  double blur_sigma = 0.7;
  // Standard deviation of the Gaussian sensor noise, 8-bit grey levels (>= 0).
  double noise_sigma = 2.0;
  // Seed of the sensor noise; give each image its own.
  uint64_t noise_seed = 0;
  // Grey level (0 … 255) of a ray that leaves the tank region through air only.
  double background = 150.0;
  // Light transmitted per metre of water along a ray (0 … 1]: darkens the
  // background seen through the water and the underwater boards.
  double water_transmission_per_metre = 0.2;
  // Texture darkening of prints: black prints reflect this fraction of white.
  double black_level = 0.08;
  // Threads used over image rows (>= 1). Results do not depend on it.
  int num_threads = 1;
  // Throws fishmocap::Error naming the first invalid field.
  void Check() const;
};

// Renders the gray image of `camera`. `media` is the tank (nullopt: no tank,
// everything is air, as for intrinsic calibration in front of the camera).
// `stickers` are rectangles in air (boards in air, markers on the outer
// glass); `underwater` rectangles lie in the water. Throws fishmocap::Error on
// invalid options or a rectangle without texture.
Image8 RenderCalibrationImage(const std::optional<TankMedia>& media, const SceneCamera& camera,
                              const std::vector<TexturedRectangle>& stickers,
                              const std::vector<TexturedRectangle>& underwater,
                              const CalibrationRenderOptions& options);

}  // namespace fishmocap
