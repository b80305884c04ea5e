#include "fishmocap/synth/photo_renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "fishmocap/imaging/filters.h"
#include "fishmocap/synth/seeded_random.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

void PhotoRenderOptions::Check() const {
  FISHMOCAP_CHECK(max_reflection_depth >= 0) << "max_reflection_depth must be >= 0";
  FISHMOCAP_CHECK(min_reflection_weight >= 0 && min_reflection_weight <= 1) << "min_reflection_weight must be 0 … 1";
  FISHMOCAP_CHECK(max_faces >= 1) << "max_faces must be >= 1";
  FISHMOCAP_CHECK(fin_opacity >= 0 && fin_opacity <= 1) << "fin_opacity must be 0 … 1";
  FISHMOCAP_CHECK(light_direction.allFinite() && light_direction.normalized().z() > 0)
      << "light_direction must point upwards";
  FISHMOCAP_CHECK(ambient >= 0 && diffuse >= 0) << "ambient and diffuse must be >= 0";
  for (const Eigen::Vector3d* transmission : {&water_transmission_per_metre, &glass_transmission_per_metre}) {
    FISHMOCAP_CHECK(transmission->minCoeff() > 0 && transmission->maxCoeff() <= 1)
        << "transmissions per metre must be in (0, 1]";
  }
  FISHMOCAP_CHECK(gravel_size > 0) << "gravel_size must be > 0";
  FISHMOCAP_CHECK(plain_floor_albedo.minCoeff() >= 0 && plain_floor_albedo.maxCoeff() <= 1)
      << "plain_floor_albedo must be in [0, 1]";
  FISHMOCAP_CHECK(room_half_size > 0) << "room_half_size must be > 0";
  FISHMOCAP_CHECK(exposure > 0) << "exposure must be > 0";
  FISHMOCAP_CHECK(blur_sigma == 0 || (blur_sigma >= 0.1 && blur_sigma <= 5)) << "blur_sigma must be 0 or 0.1 … 5";
  FISHMOCAP_CHECK(noise_sigma >= 0) << "noise_sigma must be >= 0";
  FISHMOCAP_CHECK(num_threads >= 1) << "num_threads must be >= 1";
}

namespace {

using Color = Eigen::Vector3d;  // linear factors, 1 = full brightness

double Smoothstep(double edge0, double edge1, double x) {
  const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// Three octaves of value noise, in [0, 1).
double FractalNoise(uint64_t seed, double x, double y) {
  return (4 * ValueNoise(seed, x, y) + 2 * ValueNoise(seed + 1, 2 * x, 2 * y) + ValueNoise(seed + 2, 4 * x, 4 * y)) /
         7.0;
}

// Worley (cellular) noise on a unit lattice with one jittered feature point
// per cell (Worley, "A cellular texture basis function", SIGGRAPH 1996):
// distances to the nearest and second-nearest points and the nearest one's cell hash.
struct Cells {
  double nearest = 0, second = 0;
  uint64_t cell = 0;
};

Cells CellularNoise(uint64_t seed, double x, double y) {
  const auto ix = static_cast<int64_t>(std::floor(x)), iy = static_cast<int64_t>(std::floor(y));
  Cells cells;
  cells.nearest = cells.second = std::numeric_limits<double>::infinity();
  for (int64_t j = iy - 1; j <= iy + 1; ++j) {
    for (int64_t i = ix - 1; i <= ix + 1; ++i) {
      const uint64_t cell = HashKeys(seed, static_cast<uint64_t>(i), static_cast<uint64_t>(j));
      const double px = i + 0.1 + 0.8 * HashToUnit(MixBits(cell));
      const double py = j + 0.1 + 0.8 * HashToUnit(MixBits(cell + 1));
      const double distance = std::hypot(x - px, y - py);
      if (distance < cells.nearest) {
        cells.second = cells.nearest;
        cells.nearest = distance;
        cells.cell = cell;
      } else if (distance < cells.second) {
        cells.second = distance;
      }
    }
  }
  return cells;
}

Color Mix(const Color& a, const Color& b, double t) { return a + t * (b - a); }

// Unpolarised Fresnel reflectance of a face from index n1 into n2 with the
// cosines of the incidence and refraction angles (Hecht, Optics, 5th ed., 4.6).
double FresnelReflectance(double n1, double n2, double cos_in, double cos_out) {
  const double rs = (n1 * cos_in - n2 * cos_out) / (n1 * cos_in + n2 * cos_out);
  const double rp = (n1 * cos_out - n2 * cos_in) / (n1 * cos_out + n2 * cos_in);
  return 0.5 * (rs * rs + rp * rp);
}

// Per fish mesh: what shading needs beyond the mesh.
struct FishShading {
  std::vector<Eigen::Vector3d> vertex_normals;  // unit, world frame, area-weighted
  double snout_x = 0, length = 1;               // body frame, metres
};

class PhotoTracer {
 public:
  PhotoTracer(const TankMedia& media, const std::vector<TriangleMesh>& meshes,
              const std::vector<FishAppearance>& appearances, const MeshIntersector& intersector,
              const PhotoRenderOptions& options)
      : media_(media), meshes_(meshes), appearances_(appearances), intersector_(intersector), options_(options) {
    light_ = options.light_direction.normalized();
    const Tank& tank = media.tank();
    room_center_ = Eigen::Vector3d(tank.inner_size.x() / 2, tank.inner_size.y() / 2, tank.inner_size.z() / 2);
    for (int k = 0; k < 3; ++k) {
      log_water_(k) = std::log(options.water_transmission_per_metre(k));
      log_glass_(k) = std::log(options.glass_transmission_per_metre(k));
    }
    shading_.resize(meshes.size());
    for (size_t index = 0; index < meshes.size(); ++index) {
      const TriangleMesh& mesh = meshes[index];
      FishShading& shading = shading_[index];
      shading.vertex_normals.assign(mesh.vertices.size(), Eigen::Vector3d::Zero());
      for (const Eigen::Vector3i& triangle : mesh.triangles) {
        const Eigen::Vector3d area_normal = (mesh.vertices[triangle(1)] - mesh.vertices[triangle(0)])
                                                .cross(mesh.vertices[triangle(2)] - mesh.vertices[triangle(0)]);
        for (int k = 0; k < 3; ++k) shading.vertex_normals[triangle(k)] += area_normal;
      }
      for (Eigen::Vector3d& normal : shading.vertex_normals) {
        normal = normal.norm() > 0 ? Eigen::Vector3d(normal.normalized()) : Eigen::Vector3d::UnitZ();
      }
      double min_x = std::numeric_limits<double>::infinity(), max_x = -min_x;
      for (const Eigen::Vector3d& body : appearances[index].body_coordinates) {
        min_x = std::min(min_x, body.x());
        max_x = std::max(max_x, body.x());
      }
      shading.snout_x = max_x;
      shading.length = std::max(max_x - min_x, 1e-6);
    }
  }

  // Light arriving along the ray position + s·direction, s > 0, from
  // `medium`, after `depth` reflected branches of total weight `weight`.
  // With `meets_fish` given, only probes: follows the same paths without
  // shading, returns zero and sets *meets_fish when one of them meets a fish
  // (it is left unchanged otherwise). With `water_segments` given, appends
  // every piece of the paths in the water up to a fish.
  Color Trace(Eigen::Vector3d position, Eigen::Vector3d direction, Medium medium, int depth, double weight,
              bool* meets_fish = nullptr, std::vector<PathSegment>* water_segments = nullptr) const {
    constexpr int kMaxFinLayers = 4;
    constexpr double kFinStep = 1e-6;  // metres past a fin surface before the ray goes on
    Color color = Color::Zero();
    Color throughput = Color::Ones();
    for (int faces = 0; faces <= options_.max_faces; ++faces) {
      const FaceEvent face = FindNextFace(media_, position, direction, medium);
      const double length = face.found ? face.distance : std::numeric_limits<double>::infinity();
      if (medium == Medium::kWater) {
        if (water_segments) water_segments->push_back({position, direction, length, medium});
        double start = 0.0;
        for (int layer = 0; layer < kMaxFinLayers; ++layer) {
          const Eigen::Vector3d origin = position + start * direction;
          MeshHit hit;
          if (!intersector_.Intersect(origin, direction, length - start, &hit)) break;
          if (meets_fish) {
            *meets_fish = true;
            return color;
          }
          bool is_fin = false;
          const Color surface = ShadeFish(hit, origin + hit.distance * direction, direction, &is_fin);
          const double alpha = is_fin ? options_.fin_opacity : 1.0;
          start += hit.distance;
          color += alpha * throughput.cwiseProduct(Transmission(log_water_, start)).cwiseProduct(surface);
          if (alpha >= 1.0) return color;
          throughput *= 1.0 - alpha;
          start += kFinStep;
        }
      }
      if (!face.found) return meets_fish ? color : Color(color + throughput.cwiseProduct(Room(position, direction)));
      if (medium != Medium::kAir) {
        throughput = throughput.cwiseProduct(Transmission(medium == Medium::kWater ? log_water_ : log_glass_, length));
      }
      const bool floor = medium == Medium::kWater && face.next == Medium::kGlass && face.normal.z() > 0.5;
      if (floor && options_.gravel) {
        return meets_fish ? color : Color(color + throughput.cwiseProduct(Gravel(face.point)));
      }
      if (floor && options_.plain_floor_albedo.maxCoeff() > 0.0) {
        const Color plain = Lambert(Eigen::Vector3d::UnitZ()) * options_.plain_floor_albedo;
        return meets_fish ? color : Color(color + throughput.cwiseProduct(plain));
      }
      position = face.point;
      const double n1 = media_.Index(medium), n2 = media_.Index(face.next);
      const double cos_in = -face.normal.dot(direction);
      const Eigen::Vector3d reflected = direction + 2.0 * cos_in * face.normal;
      const double ratio = n1 / n2;
      const double sin2_out = ratio * ratio * (1.0 - cos_in * cos_in);
      if (sin2_out >= 1.0) {  // total internal reflection
        direction = reflected;
        continue;
      }
      const double cos_out = std::sqrt(1.0 - sin2_out);
      if (options_.fresnel_reflections) {
        const double reflectance = FresnelReflectance(n1, n2, cos_in, cos_out);
        const double branch_weight = weight * reflectance * throughput.maxCoeff();
        if (depth < options_.max_reflection_depth && branch_weight >= options_.min_reflection_weight) {
          color += reflectance *
                   throughput.cwiseProduct(Trace(position, reflected, medium, depth + 1, branch_weight, meets_fish,
                                                 water_segments));
          if (meets_fish && *meets_fish) return color;
        }
        throughput *= 1.0 - reflectance;
      }
      direction = (ratio * direction + (ratio * cos_in - cos_out) * face.normal).normalized();
      medium = face.next;
    }
    return color;  // too many faces: no light
  }

 private:
  static Color Transmission(const Eigen::Vector3d& log_per_metre, double length) {
    return (log_per_metre * length).array().exp().matrix();
  }

  double Lambert(const Eigen::Vector3d& normal) const {
    return options_.ambient + options_.diffuse * std::max(0.0, normal.dot(light_));
  }

  // The lit colour of a fish surface point; *is_fin tells the material.
  Color ShadeFish(const MeshHit& hit, const Eigen::Vector3d& point, const Eigen::Vector3d& direction,
                  bool* is_fin) const {
    const TriangleMesh& mesh = meshes_[hit.mesh];
    const FishAppearance& appearance = appearances_[hit.mesh];
    const FishShading& shading = shading_[hit.mesh];
    const Eigen::Vector3i& triangle = mesh.triangles[hit.triangle];
    // Barycentric coordinates of the hit point.
    const Eigen::Vector3d a = mesh.vertices[triangle(0)];
    const Eigen::Vector3d e1 = mesh.vertices[triangle(1)] - a, e2 = mesh.vertices[triangle(2)] - a, p = point - a;
    const double d11 = e1.dot(e1), d12 = e1.dot(e2), d22 = e2.dot(e2), dp1 = p.dot(e1), dp2 = p.dot(e2);
    const double denominator = d11 * d22 - d12 * d12;
    double w1 = 0, w2 = 0;
    if (denominator > 0) {
      w1 = std::clamp((d22 * dp1 - d12 * dp2) / denominator, 0.0, 1.0);
      w2 = std::clamp((d11 * dp2 - d12 * dp1) / denominator, 0.0, 1.0 - w1);
    }
    const double w0 = 1.0 - w1 - w2;
    Eigen::Vector3d normal = w0 * shading.vertex_normals[triangle(0)] + w1 * shading.vertex_normals[triangle(1)] +
                             w2 * shading.vertex_normals[triangle(2)];
    const Eigen::Vector3d facing = hit.normal.dot(direction) < 0 ? hit.normal : Eigen::Vector3d(-hit.normal);
    if (normal.dot(facing) < 0) normal = -normal;
    normal.normalize();
    const Eigen::Vector3d body = w0 * appearance.body_coordinates[triangle(0)] +
                                 w1 * appearance.body_coordinates[triangle(1)] +
                                 w2 * appearance.body_coordinates[triangle(2)];
    *is_fin = !appearance.fin_triangles.empty() && appearance.fin_triangles[hit.triangle] != 0;
    return Lambert(normal) * BodyAlbedo(appearance.pattern_seed, shading, body, *is_fin);
  }

  // The procedural texture at a body-frame point: a dark back, a light belly,
  // rows of spots growing towards the tail, faint vertical bars and an eye.
  static Color BodyAlbedo(uint64_t seed, const FishShading& shading, const Eigen::Vector3d& body, bool is_fin) {
    const double length = shading.length;
    const double along = std::clamp((shading.snout_x - body.x()) / length, 0.0, 1.0);  // 0 snout … 1 tail tip
    if (is_fin) {
      const double rays = 0.5 + 0.5 * std::sin(2 * kPi * (body.x() + 0.6 * body.z()) / (0.02 * length));
      return Mix(Color(0.90, 0.80, 0.55), Color(0.70, 0.58, 0.38), 0.6 * rays);
    }
    const double height = body.z() / (0.1 * length);  // about −1 at the belly, +1 at the back
    Color albedo = Mix(Color(0.92, 0.90, 0.84), Color(0.58, 0.58, 0.50), Smoothstep(-0.7, 0.0, height));
    albedo = Mix(albedo, Color(0.18, 0.19, 0.14), Smoothstep(0.15, 0.7, height));
    const double flank = 1.0 - Smoothstep(0.5, 1.0, std::abs(height));
    albedo *= 1.0 - 0.12 * flank * (0.5 + 0.5 * std::cos(2 * kPi * 7 * along));
    const uint64_t side_seed = HashKeys(seed, body.y() >= 0 ? 1 : 2);
    const double cell = 0.045 * length;
    const Cells spots = CellularNoise(side_seed, body.x() / cell, body.z() / cell);
    const double spot_radius = 0.18 + 0.22 * along;
    albedo *= 1.0 - 0.45 * flank * Smoothstep(0.6, 0.8, along + 0.5) * (1.0 - Smoothstep(0.8, 1.0, spots.nearest / spot_radius));
    const double eye = std::hypot(body.x() - (shading.snout_x - 0.08 * length), body.z() - 0.015 * length) / length;
    if (eye < 0.03) albedo = eye < 0.018 ? Color(0.03, 0.03, 0.04) : Color(0.75, 0.62, 0.30);
    return albedo;
  }

  // Gravel on the tank floor at `point` (z = 0), lit from above.
  Color Gravel(const Eigen::Vector3d& point) const {
    const Cells pebbles = CellularNoise(7, point.x() / options_.gravel_size, point.y() / options_.gravel_size);
    static const Color kPalette[] = {{0.50, 0.45, 0.38}, {0.42, 0.38, 0.32}, {0.56, 0.52, 0.45},
                                     {0.40, 0.38, 0.36}, {0.52, 0.42, 0.32}, {0.60, 0.57, 0.52}};
    const Color stone = kPalette[MixBits(pebbles.cell) % 6];
    const double dome = 0.7 + 0.3 * Smoothstep(0.0, 0.25, pebbles.second - pebbles.nearest);
    const double grain = 0.85 + 0.3 * FractalNoise(11, point.x() / (0.3 * options_.gravel_size),
                                                   point.y() / (0.3 * options_.gravel_size));
    return Lambert(Eigen::Vector3d::UnitZ()) * dome * grain * stone;
  }

  // The room around the tank, where a ray leaving the tank ends: tiled walls,
  // a plank floor and a bright ceiling.
  Color Room(const Eigen::Vector3d& position, const Eigen::Vector3d& direction) const {
    const double h = options_.room_half_size;
    double exit = std::numeric_limits<double>::infinity();
    int axis_hit = 2;
    for (int axis = 0; axis < 3; ++axis) {
      if (direction(axis) == 0.0) continue;
      const double wall = room_center_(axis) + (direction(axis) > 0 ? h : -h);
      const double distance = (wall - position(axis)) / direction(axis);
      if (distance >= 0 && distance < exit) exit = distance, axis_hit = axis;
    }
    if (!std::isfinite(exit)) return Color(0.5, 0.5, 0.5);
    const Eigen::Vector3d point = position + exit * direction - room_center_;
    if (axis_hit == 2 && direction.z() > 0) {  // ceiling with a lamp above the tank
      const double lamp = 1.0 - Smoothstep(0.3, 0.6, std::max(std::abs(point.x()), std::abs(point.y())));
      return Mix(Color(0.80, 0.80, 0.78), Color(1.0, 0.98, 0.92), lamp);
    }
    if (axis_hit == 2) {  // wooden floor: planks along x
      const double plank = point.y() / 0.14;
      const uint64_t board = HashKeys(21, static_cast<uint64_t>(static_cast<int64_t>(std::floor(plank))));
      const double grain = FractalNoise(23, point.x() / 0.4, 8 * plank + 10 * HashToUnit(board));
      const double seam = Smoothstep(0.0, 0.04, std::min(plank - std::floor(plank), std::ceil(plank) - plank));
      return (0.35 + 0.65 * seam) * Mix(Color(0.45, 0.30, 0.18), Color(0.62, 0.45, 0.28), grain);
    }
    // A wall: square tiles with grout, the upper part lit more.
    const double across = axis_hit == 0 ? point.y() : point.x();
    const double tile_size = 0.15;
    const double tu = across / tile_size, tv = point.z() / tile_size;
    const double edge = std::min({tu - std::floor(tu), std::ceil(tu) - tu, tv - std::floor(tv), std::ceil(tv) - tv});
    const uint64_t tile = HashKeys(31 + axis_hit, static_cast<uint64_t>(static_cast<int64_t>(std::floor(tu))),
                                   static_cast<uint64_t>(static_cast<int64_t>(std::floor(tv))));
    Color tile_color = Mix(Color(0.80, 0.76, 0.66), Color(0.88, 0.85, 0.76), HashToUnit(tile));
    tile_color *= 0.92 + 0.16 * FractalNoise(37, across / 0.05, point.z() / 0.05);
    const Color grout(0.55, 0.53, 0.48);
    const double lit = 0.6 + 0.4 * Smoothstep(-h, h, point.z());
    return lit * Mix(grout, tile_color, Smoothstep(0.01, 0.025, edge));
  }

  const TankMedia& media_;
  const std::vector<TriangleMesh>& meshes_;
  const std::vector<FishAppearance>& appearances_;
  const MeshIntersector& intersector_;
  const PhotoRenderOptions& options_;
  std::vector<FishShading> shading_;
  Eigen::Vector3d light_;
  Eigen::Vector3d room_center_;
  Eigen::Vector3d log_water_, log_glass_;
};

// The world-frame unit direction of the ray of pixel (u, v); zero for a pixel
// without a ray (outside the invertible range of the distortion).
Eigen::Vector3d PixelDirection(const SceneCamera& camera, const Rigid3d& world_from_cam, int u, int v) {
  const std::optional<Eigen::Vector3d> direction_in_cam = camera.pinhole.UnprojectToDirection(Eigen::Vector2d(u, v));
  return direction_in_cam ? Eigen::Vector3d(world_from_cam.rotation * *direction_in_cam) : Eigen::Vector3d::Zero();
}

// True when the two option sets shade alike (every field but blur, noise and threads).
bool SameShading(const PhotoRenderOptions& a, const PhotoRenderOptions& b) {
  return a.fresnel_reflections == b.fresnel_reflections && a.max_reflection_depth == b.max_reflection_depth &&
         a.min_reflection_weight == b.min_reflection_weight && a.max_faces == b.max_faces &&
         a.fin_opacity == b.fin_opacity && a.light_direction == b.light_direction && a.ambient == b.ambient &&
         a.diffuse == b.diffuse && a.water_transmission_per_metre == b.water_transmission_per_metre &&
         a.glass_transmission_per_metre == b.glass_transmission_per_metre && a.gravel == b.gravel &&
         a.gravel_size == b.gravel_size && a.plain_floor_albedo == b.plain_floor_albedo &&
         a.room_half_size == b.room_half_size && a.exposure == b.exposure;
}

bool SameView(const Tank& a_tank, const SceneCamera& a, const Tank& b_tank, const SceneCamera& b) {
  const PinholeCamera &p = a.pinhole, &q = b.pinhole;
  return a_tank.inner_size == b_tank.inner_size && a_tank.glass_thickness == b_tank.glass_thickness &&
         a_tank.n_air == b_tank.n_air && a_tank.n_glass == b_tank.n_glass && a_tank.n_water == b_tank.n_water &&
         a_tank.water_level == b_tank.water_level && p.width() == q.width() && p.height() == q.height() &&
         p.fx() == q.fx() && p.fy() == q.fy() && p.cx() == q.cx() && p.cy() == q.cy() &&
         p.distortion() == q.distortion() && a.cam_from_world.translation == b.cam_from_world.translation &&
         a.cam_from_world.rotation.coeffs() == b.cam_from_world.rotation.coeffs();
}

constexpr int kTileSize = 16;         // pixels along each side of an image tile
constexpr double kVoxelSize = 0.01;   // metres along each side of a water voxel
constexpr double kFishMargin = 1e-3;  // metres added around a fish's box when voxels are looked up

}  // namespace

struct PhotoBackground::Data {
  Tank tank;
  SceneCamera camera;
  PhotoRenderOptions options;
  std::vector<Eigen::Vector3d> directions;  // height × width PixelDirection, row-major
  std::vector<float> radiance;              // height × width × 3 grey levels before blur and noise
  // Voxels of kVoxelSize over the water volume, and per voxel a bit per image
  // tile whose pixels have a water segment through the voxel, stored as
  // [voxel][tile row][word] with tiles_x bits per tile row.
  Eigen::Vector3i grid = Eigen::Vector3i::Ones();
  int tiles_x = 0, tiles_y = 0, words_per_row = 0;
  std::vector<uint64_t> voxel_tiles;

  int VoxelIndex(const Eigen::Vector3i& cell) const { return (cell.z() * grid.y() + cell.y()) * grid.x() + cell.x(); }
  Eigen::Vector3i Cell(const Eigen::Vector3d& point) const {
    Eigen::Vector3i cell;
    for (int k = 0; k < 3; ++k) cell(k) = std::clamp(static_cast<int>(std::floor(point(k) / kVoxelSize)), 0, grid(k) - 1);
    return cell;
  }
  // Sets the tile's bit in every voxel the segment passes through (3-D DDA:
  // Amanatides and Woo, "A fast voxel traversal algorithm for ray tracing",
  // Eurographics 1987).
  void MarkSegment(const PathSegment& segment, int tile_row, int tile_x) {
    Eigen::Vector3i cell = Cell(segment.start);
    Eigen::Vector3i step = Eigen::Vector3i::Zero();
    Eigen::Vector3d next_boundary, boundary_spacing;
    for (int k = 0; k < 3; ++k) {
      const double d = segment.direction(k);
      next_boundary(k) = boundary_spacing(k) = std::numeric_limits<double>::infinity();
      if (d == 0.0) continue;
      step(k) = d > 0 ? 1 : -1;
      next_boundary(k) = ((cell(k) + (d > 0 ? 1 : 0)) * kVoxelSize - segment.start(k)) / d;
      boundary_spacing(k) = kVoxelSize / std::abs(d);
    }
    const uint64_t bit = uint64_t{1} << (tile_x % 64);
    const size_t word_offset = static_cast<size_t>(tile_row) * words_per_row + tile_x / 64;
    const size_t words_per_voxel = static_cast<size_t>(tiles_y) * words_per_row;
    for (int guard = 0; guard < grid.sum() + 3; ++guard) {
      voxel_tiles[VoxelIndex(cell) * words_per_voxel + word_offset] |= bit;
      int axis = 0;
      next_boundary.minCoeff(&axis);
      if (next_boundary(axis) > segment.length) return;
      cell(axis) += step(axis);
      if (cell(axis) < 0 || cell(axis) >= grid(axis)) return;
      next_boundary(axis) += boundary_spacing(axis);
    }
  }
  // Per tile (row-major), whether a ray of it may pass through a voxel that
  // meets a mesh's bounding box (grown by kFishMargin).
  std::vector<uint8_t> TilesSeeing(const std::vector<TriangleMesh>& meshes) const {
    const size_t words_per_voxel = static_cast<size_t>(tiles_y) * words_per_row;
    std::vector<uint64_t> words(words_per_voxel, 0);
    for (const TriangleMesh& mesh : meshes) {
      if (mesh.vertices.empty()) continue;
      Eigen::AlignedBox3d box;
      for (const Eigen::Vector3d& vertex : mesh.vertices) box.extend(vertex);
      const Eigen::Vector3i low = Cell(box.min() - Eigen::Vector3d::Constant(kFishMargin));
      const Eigen::Vector3i high = Cell(box.max() + Eigen::Vector3d::Constant(kFishMargin));
      for (int z = low.z(); z <= high.z(); ++z) {
        for (int y = low.y(); y <= high.y(); ++y) {
          for (int x = low.x(); x <= high.x(); ++x) {
            const uint64_t* voxel = &voxel_tiles[VoxelIndex({x, y, z}) * words_per_voxel];
            for (size_t w = 0; w < words_per_voxel; ++w) words[w] |= voxel[w];
          }
        }
      }
    }
    std::vector<uint8_t> tiles(static_cast<size_t>(tiles_x) * tiles_y);
    for (int row = 0; row < tiles_y; ++row) {
      for (int x = 0; x < tiles_x; ++x) {
        tiles[static_cast<size_t>(row) * tiles_x + x] = (words[row * words_per_row + x / 64] >> (x % 64)) & 1;
      }
    }
    return tiles;
  }
};

namespace {

// The unblurred, noise-free image in grey levels (0 … 255 per channel, before
// clamping). Without a background every pixel is traced. With one, pixels of
// tiles that cannot see a fish are copied from it, and the other pixels are
// probed first and copied when no ray of theirs meets a fish.
std::vector<float> RenderRadiance(const PhotoTracer& tracer, const TankMedia& media, const SceneCamera& camera,
                                  const std::vector<TriangleMesh>& meshes, const PhotoRenderOptions& options,
                                  const PhotoBackground::Data* background) {
  const int width = camera.pinhole.width(), height = camera.pinhole.height();
  std::vector<float> radiance(static_cast<size_t>(width) * height * 3, 0.0f);
  const Rigid3d world_from_cam = camera.cam_from_world.Inverse();
  const Medium camera_medium = media.At(world_from_cam.translation);
  const double scale = 255.0 * options.exposure;
  std::vector<uint8_t> tiles;
  if (background) tiles = background->TilesSeeing(meshes);
  tbb::task_arena arena(options.num_threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& rows) {
      for (int v = rows.begin(); v < rows.end(); ++v) {
        for (int u = 0; u < width; ++u) {
          const size_t pixel = static_cast<size_t>(v) * width + u, index = 3 * pixel;
          if (background) {
            bool meets_fish = false;
            const Eigen::Vector3d& direction = background->directions[pixel];
            if (tiles[static_cast<size_t>(v / kTileSize) * background->tiles_x + u / kTileSize] &&
                !direction.isZero()) {
              tracer.Trace(world_from_cam.translation, direction, camera_medium, /*depth=*/0, /*weight=*/1.0,
                           &meets_fish);
            }
            if (!meets_fish) {
              std::copy_n(background->radiance.begin() + index, 3, radiance.begin() + index);
              continue;
            }
          }
          const Eigen::Vector3d direction =
              background ? background->directions[pixel] : PixelDirection(camera, world_from_cam, u, v);
          if (direction.isZero()) continue;
          const Color color =
              tracer.Trace(world_from_cam.translation, direction, camera_medium, /*depth=*/0, /*weight=*/1.0);
          for (int c = 0; c < 3; ++c) radiance[index + c] = static_cast<float>(scale * color(c));
        }
      }
    });
  });
  return radiance;
}

}  // namespace

PhotoBackground::PhotoBackground(const TankMedia& media, const SceneCamera& camera,
                                 const PhotoRenderOptions& options) {
  options.Check();
  auto data = std::make_shared<Data>();
  data->tank = media.tank();
  data->camera = camera;
  data->options = options;
  const int width = camera.pinhole.width(), height = camera.pinhole.height();
  data->tiles_x = (width + kTileSize - 1) / kTileSize;
  data->tiles_y = (height + kTileSize - 1) / kTileSize;
  data->words_per_row = (data->tiles_x + 63) / 64;
  const Eigen::Vector3d water(media.tank().inner_size.x(), media.tank().inner_size.y(), media.tank().water_level);
  for (int k = 0; k < 3; ++k) data->grid(k) = std::max(1, static_cast<int>(std::ceil(water(k) / kVoxelSize)));
  data->voxel_tiles.assign(static_cast<size_t>(data->grid.prod()) * data->tiles_y * data->words_per_row, 0);
  data->directions.resize(static_cast<size_t>(width) * height);
  data->radiance.assign(data->directions.size() * 3, 0.0f);

  const MeshIntersector no_fish;
  const std::vector<TriangleMesh> meshes;
  const std::vector<FishAppearance> appearances;
  const PhotoTracer tracer(media, meshes, appearances, no_fish, options);
  const Rigid3d world_from_cam = camera.cam_from_world.Inverse();
  const Medium camera_medium = media.At(world_from_cam.translation);
  const double scale = 255.0 * options.exposure;
  // Over rows of tiles: each writes only its own words of voxel_tiles.
  tbb::task_arena arena(options.num_threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, data->tiles_y), [&](const tbb::blocked_range<int>& tile_rows) {
      std::vector<PathSegment> segments;
      for (int tile_row = tile_rows.begin(); tile_row < tile_rows.end(); ++tile_row) {
        for (int v = tile_row * kTileSize; v < std::min(height, (tile_row + 1) * kTileSize); ++v) {
          for (int u = 0; u < width; ++u) {
            const size_t pixel = static_cast<size_t>(v) * width + u;
            const Eigen::Vector3d direction = PixelDirection(camera, world_from_cam, u, v);
            data->directions[pixel] = direction;
            if (direction.isZero()) continue;
            segments.clear();
            const Color color = tracer.Trace(world_from_cam.translation, direction, camera_medium, /*depth=*/0,
                                             /*weight=*/1.0, /*meets_fish=*/nullptr, &segments);
            for (int c = 0; c < 3; ++c) data->radiance[3 * pixel + c] = static_cast<float>(scale * color(c));
            for (const PathSegment& segment : segments) data->MarkSegment(segment, tile_row, u / kTileSize);
          }
        }
      }
    });
  });
  data_ = std::move(data);
}

Image8 RenderPhoto(const TankMedia& media, const SceneCamera& camera, const std::vector<TriangleMesh>& meshes,
                     const std::vector<FishAppearance>& appearances, const MeshIntersector& intersector,
                     const PhotoRenderOptions& options, const PhotoBackground* background) {
  options.Check();
  FISHMOCAP_CHECK_EQ(meshes.size(), appearances.size()) << "one appearance per mesh";
  for (size_t index = 0; index < meshes.size(); ++index) {
    FISHMOCAP_CHECK(appearances[index].body_coordinates.size() == meshes[index].vertices.size())
        << "mesh " << index << ": body_coordinates must have one entry per vertex";
    FISHMOCAP_CHECK(appearances[index].fin_triangles.empty() ||
                    appearances[index].fin_triangles.size() == meshes[index].triangles.size())
        << "mesh " << index << ": fin_triangles must be empty or have one entry per triangle";
  }
  const PhotoBackground::Data* cache = background ? background->data_.get() : nullptr;
  if (cache) {
    FISHMOCAP_CHECK(SameView(cache->tank, cache->camera, media.tank(), camera))
        << "the background was rendered for another tank or camera";
    FISHMOCAP_CHECK(SameShading(cache->options, options)) << "the background was rendered with other shading options";
  }
  const PhotoTracer tracer(media, meshes, appearances, intersector, options);
  const int width = camera.pinhole.width(), height = camera.pinhole.height();
  std::vector<float> radiance = RenderRadiance(tracer, media, camera, meshes, options, cache);
  if (options.blur_sigma > 0) GaussianBlurInPlace(&radiance, width, height, 3, options.blur_sigma);
  Image8 image(width, height, 3);
  tbb::task_arena arena(options.num_threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& rows) {
      for (int v = rows.begin(); v < rows.end(); ++v) {
        for (int u = 0; u < width; ++u) {
          const size_t index = static_cast<size_t>(v) * width + u;
          std::array<double, 4> noise{};
          if (options.noise_sigma > 0) {
            SeededSequence random(options.noise_seed, index);
            random.GaussianPair(&noise[0], &noise[1]);
            random.GaussianPair(&noise[2], &noise[3]);
          }
          for (int c = 0; c < 3; ++c) {
            const double value = radiance[3 * index + c] + options.noise_sigma * noise[c];
            image.data[3 * index + c] = static_cast<uint8_t>(std::clamp(value, 0.0, 255.0) + 0.5);
          }
        }
      }
    });
  });
  return image;
}


}  // namespace fishmocap
