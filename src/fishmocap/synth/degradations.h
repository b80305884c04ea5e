// Seeded degradations of the synthetic ground truth, so that the fitter meets
// the errors of real data (reference 4.8):
//   - transparent fins missing from the mask, in part of the frames or in a
//     region of the tank (choose meshes, then render them with RenderMasks);
//   - boundary jitter, holes and spurious blobs in a rendered mask;
//   - an error in the scene handed to the fitter (calibration sensitivity).
// Every result is a function of the inputs, the seed and the frame number only.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "fishmocap/scene/scene.h"
#include "fishmocap/synth/mesh_intersector.h"

namespace fishmocap {

// When fins go missing from the masks, as a segmentation loses transparent
// fins. A fish loses its fins in a frame when the frame is drawn (probability
// frame_probability) or when its mesh centroid lies in `region`.
struct FinDropoutOptions {
  // Probability that all fish lose their fins in a frame (0 … 1).
  double frame_probability = 0.0;
  // World-frame box (metres) where fish lose their fins in every frame; empty
  // (the default) for none. E.g. the part of the tank far from a window.
  Eigen::AlignedBox3d region;
  uint64_t seed = 0;
  void Check() const;
};

// The meshes to render the degraded masks of `frame` from: meshes[i] without
// its fin triangles (fin_triangles[i][t] != 0; an empty list means no fins)
// for the fish that lose their fins, the others unchanged. Render them with
// RenderMasks (fish ids stay the mesh indices). Throws fishmocap::Error on
// mismatched sizes or invalid options.
std::vector<TriangleMesh> MeshesWithMissingFins(const std::vector<TriangleMesh>& meshes,
                                                const std::vector<std::vector<uint8_t>>& fin_triangles,
                                                const FinDropoutOptions& options, int frame);

// Damage to a binary mask.
struct MaskDegradationOptions {
  // The boundary moves by a smooth random offset of at most this many pixels,
  // in or out (>= 0; 0 = no jitter).
  double jitter_amplitude = 0.0;
  // Typical distance along the boundary over which the offset changes, pixels (> 0).
  double jitter_scale = 12.0;
  // Elliptical holes cut into the mask, centred on random mask pixels.
  int num_holes = 0;
  double hole_min_radius = 2.0;  // semi-axes, pixels (0 < min <= max)
  double hole_max_radius = 6.0;
  // Elliptical blobs added where there is no fish, each apart from the mask
  // and from the other blobs (so each is a new connected component).
  int num_blobs = 0;
  double blob_min_radius = 2.0;  // semi-axes, pixels (0 < min <= max)
  double blob_max_radius = 8.0;
  uint64_t seed = 0;
  void Check() const;
};

// Degrades a width × height row-major mask (nonzero = fish) in this order:
// jitter, holes, blobs. Returns a mask of 0 and 255. Blobs that find no free
// place after a number of tries are left out. Throws fishmocap::Error on a
// size mismatch or invalid options.
std::vector<uint8_t> DegradeMask(const std::vector<uint8_t>& mask, int width, int height,
                                 const MaskDegradationOptions& options, int frame);

// Gaussian errors of the scene handed to the fitter (standard deviations).
struct SceneErrorOptions {
  double camera_rotation = 0.0;     // radians, about a random axis through the camera centre
  double camera_translation = 0.0;  // metres, per axis of the camera centre
  double focal_length = 0.0;        // relative: fx, fy scaled by the same 1 + N(0, σ²)
  double principal_point = 0.0;     // pixels, per coordinate
  double glass_thickness = 0.0;     // metres (the result stays >= 10 % of the true thickness)
  double water_level = 0.0;         // metres (the result stays within (0, inner height])
  uint64_t seed = 0;
  void Check() const;  // throws unless every deviation is >= 0
};

// A copy of `scene` with seeded errors; each camera gets its own. Distortion,
// image size and view_through are kept.
Scene PerturbScene(const Scene& scene, const SceneErrorOptions& options);

}  // namespace fishmocap
