// Ray-traced masks of the fish in one camera: every pixel is traced backwards
// from the camera through the tank (tank_tracer.h) to the fish meshes.
#pragma once

#include <cstdint>
#include <vector>

#include "fishmocap/scene/scene.h"
#include "fishmocap/synth/mesh_intersector.h"
#include "fishmocap/synth/tank_tracer.h"

namespace fishmocap {

struct MaskRenderOptions {
  // Samples per pixel along each axis (1 = the pixel centre only; 4 = 16
  // samples on a regular grid). Coverage is the fraction of samples on a fish.
  int supersampling = 1;
  // Threads used over image rows (>= 1). Results do not depend on it.
  int num_threads = 1;
  // Pixels are traced only near where the fish can be: a coarse pass traces
  // every coarse_stride-th pixel against the meshes' bounding boxes grown by
  // bounds_margin metres, and full tracing covers the cells it marks and their
  // neighbours. The margin must exceed the coarse stride's footprint in the
  // water (a few mm for the presets); 0 traces every pixel.
  int coarse_stride = 4;
  double bounds_margin = 0.003;
  void Check() const;
};

// Row-major images of width × height pixels.
struct RenderedMasks {
  int width = 0;
  int height = 0;
  // 0 where no fish; otherwise 1 + the index of the mesh covering most samples
  // of the pixel, when fish cover at least half of its samples.
  std::vector<uint8_t> fish_id;
  // Fraction of the pixel's samples on any fish, 0 … 255.
  std::vector<uint8_t> coverage;
};

// Renders the masks of the meshes in `intersector` as seen by `camera`: the
// direct views of the fish, not their mirror images by total internal
// reflection (a photo-like image shows those).
// Lens distortion is the camera's; up to 254 meshes.
RenderedMasks RenderMasks(const TankMedia& media, const SceneCamera& camera, const MeshIntersector& intersector,
                          const MaskRenderOptions& options);

// What the backward ray of one pixel position meets.
struct PixelTrace {
  int mesh = -1;  // the mesh hit first, or -1
  MeshHit hit;    // valid when mesh >= 0; distance along the last segment
  int num_total_reflections = 0;  // on the way to the hit: > 0 for a mirror image
};

// Traces one pixel position (sub-pixel coordinates, OpenCV pixel convention).
// The building block of RenderMasks.
PixelTrace TracePixel(const TankMedia& media, const SceneCamera& camera, const MeshIntersector& intersector,
                      const Eigen::Vector2d& pixel);

}  // namespace fishmocap
