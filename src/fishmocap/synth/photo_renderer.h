// Photo-like camera images of the tank by per-pixel backward ray tracing.
//
// Each pixel's ray (PinholeCamera::UnprojectToDirection, lens distortion
// included) is followed from the camera through air, glass and water with
// Snell's law (tank_tracer.h: FindNextFace). What it meets is shaded:
//   - fish meshes (Lambert + ambient, light from above, a procedural body
//     texture in the fish's body frame; fins paler and partly transparent);
//   - the gravel on the tank floor (z = 0 inside the water, seen from above);
//   - the room around the tank (a box with tiled walls, a wooden floor and a
//     bright ceiling) when the ray leaves the tank.
// At total internal reflection the ray is reflected. With Fresnel reflections
// on, every face crossing also spawns a reflected ray weighted by the Fresnel
// equations, so mirror images of the fish appear in the walls and the surface.
// Water and glass tint the light with path length. The image is then blurred
// and sensor noise is added.
//
// Like the mask renderer this never uses the refractive camera's forward
// projection or the contour code.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/imaging/image_io.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/synth/mesh_intersector.h"
#include "fishmocap/synth/tank_tracer.h"

namespace fishmocap {

// How one fish mesh is textured. Parallel to the meshes given to the
// MeshIntersector (entry i belongs to mesh i).
struct FishAppearance {
  // Per vertex of the mesh: its position in the fish's body frame (metres;
  // fish_model.h: +x forward, +y left, +z up), e.g. the model's bind-space
  // positions. The texture follows the body as it bends. The snout is the
  // largest x, the tail tip the smallest.
  std::vector<Eigen::Vector3d> body_coordinates;
  // Per triangle of the mesh: nonzero for fin triangles (fin material). Empty:
  // every triangle is body.
  std::vector<uint8_t> fin_triangles;
  // Varies the spot pattern between fish.
  uint64_t pattern_seed = 0;
};

struct PhotoRenderOptions {
  // Partial reflection at every glass and water face by the Fresnel equations
  // (unpolarised light). Off: a ray only refracts, or reflects where it is
  // totally reflected.
  bool fresnel_reflections = true;
  // Reflected rays spawned along one pixel's path, at most (>= 0).
  int max_reflection_depth = 2;
  // A reflected ray is followed only when its weight in the pixel (product of
  // the Fresnel factors on its way) is at least this (0 … 1).
  double min_reflection_weight = 0.005;
  // Faces crossed or reflected at along one ray before it is given up (black).
  // Rays caught by total internal reflection in a pane above the water need
  // many: with 24 the upper corners of a window show black wedges.
  int max_faces = 256;

  // Opacity of one fin surface (0 … 1); a ray through a fin crosses two.
  double fin_opacity = 0.45;
  // Lighting: unit direction towards the light (world frame, from above) and
  // the ambient and diffuse weights (>= 0).
  Eigen::Vector3d light_direction{0.25, -0.35, 0.9};
  double ambient = 0.35;
  double diffuse = 0.75;
  // Light transmitted per metre of path, RGB (0 … 1]: water absorbs red most.
  Eigen::Vector3d water_transmission_per_metre{0.35, 0.75, 0.80};
  Eigen::Vector3d glass_transmission_per_metre{0.20, 0.55, 0.45};
  // Draw gravel on the tank floor (a camera looking through the bottom sees
  // through the floor: gravel is drawn only for rays going down).
  bool gravel = true;
  // Gravel pebble size (metres, > 0).
  double gravel_size = 0.003;
  // Without gravel, a plain floor of this albedo (RGB, 0 … 1; all 0 = none:
  // rays go on through the bottom), lit from above: an evenly lit arena.
  Eigen::Vector3d plain_floor_albedo = Eigen::Vector3d::Zero();
  // Half the edge of the cubic room around the tank centre (metres, larger
  // than the tank and the cameras' distance from it).
  double room_half_size = 1.5;

  // Brightness factor before quantisation (> 0).
  double exposure = 1.0;
  // Standard deviation of the Gaussian blur, pixels (0 = none, else 0.1 … 5).
  double blur_sigma = 0.7;
  // Standard deviation of the Gaussian sensor noise per channel, 8-bit grey
  // levels (>= 0; 0 = none).
  double noise_sigma = 2.0;
  // Seed of the sensor noise; give every frame its own (e.g. a hash of the
  // dataset seed and the frame number). The noise of a pixel depends only on
  // the seed and the pixel's index.
  uint64_t noise_seed = 0;
  // Threads used over image rows (>= 1). Results do not depend on it.
  int num_threads = 1;

  // Throws fishmocap::Error naming the first invalid field.
  void Check() const;
};

// The fish-free image of one camera (the tank, gravel and room are static),
// rendered once and handed to RenderPhoto for every frame. It also records
// which image tiles' rays (reflections included) pass through which parts of
// the water, so that RenderPhoto traces only the tiles that can see a fish and
// copies the rest; the image is the same as without it. About 80 MB at
// 1920×1080. Copies share the data.
class PhotoBackground {
 public:
  // Renders the background with `options`; RenderPhoto must then be given the
  // same tank, camera and shading options (blur, noise and threads may
  // differ). Throws fishmocap::Error on invalid options.
  PhotoBackground(const TankMedia& media, const SceneCamera& camera, const PhotoRenderOptions& options);

  struct Data;  // defined in photo_renderer.cc

 private:
  friend Image8 RenderPhoto(const TankMedia&, const SceneCamera&, const std::vector<TriangleMesh>&,
                              const std::vector<FishAppearance>&, const MeshIntersector&, const PhotoRenderOptions&,
                              const PhotoBackground*);
  std::shared_ptr<const Data> data_;
};

// Renders the photo of `camera`. `meshes` are the posed fish meshes in the
// world frame (metres) that `intersector` was built from, `appearances` their
// textures (same size, each matching its mesh's vertex and triangle counts).
// `background` (optional) is this camera's PhotoBackground, which makes the
// render much faster. Throws fishmocap::Error on invalid options, mismatched
// sizes or a background of another camera, tank or shading.
Image8 RenderPhoto(const TankMedia& media, const SceneCamera& camera, const std::vector<TriangleMesh>& meshes,
                     const std::vector<FishAppearance>& appearances, const MeshIntersector& intersector,
                     const PhotoRenderOptions& options, const PhotoBackground* background = nullptr);

}  // namespace fishmocap
