#include "fishmocap/synth/degradations.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fishmocap/imaging/filters.h"
#include "fishmocap/synth/seeded_random.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

namespace {

// Streams of one seed, so each degradation draws its own numbers.
enum Stream : uint64_t { kFinFrames = 1, kJitter, kHoles, kBlobs, kSceneTank, kSceneCameras };

// Sets (value) the pixels of an ellipse with semi-axes a, b, rotated by
// `angle` (radians), centred at (cu, cv); clipped to the image.
void FillEllipse(double cu, double cv, double a, double b, double angle, uint8_t value, int width, int height,
                 std::vector<uint8_t>* mask) {
  const double c = std::cos(angle), s = std::sin(angle);
  const double reach = std::max(a, b);
  const int u0 = std::max(0, static_cast<int>(std::floor(cu - reach)));
  const int u1 = std::min(width - 1, static_cast<int>(std::ceil(cu + reach)));
  const int v0 = std::max(0, static_cast<int>(std::floor(cv - reach)));
  const int v1 = std::min(height - 1, static_cast<int>(std::ceil(cv + reach)));
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      const double x = c * (u - cu) + s * (v - cv), y = -s * (u - cu) + c * (v - cv);
      if ((x * x) / (a * a) + (y * y) / (b * b) <= 1.0) (*mask)[static_cast<size_t>(v) * width + u] = value;
    }
  }
}

}  // namespace

void FinDropoutOptions::Check() const {
  FISHMOCAP_CHECK(frame_probability >= 0 && frame_probability <= 1) << "frame_probability must be 0 … 1";
}

std::vector<TriangleMesh> MeshesWithMissingFins(const std::vector<TriangleMesh>& meshes,
                                                const std::vector<std::vector<uint8_t>>& fin_triangles,
                                                const FinDropoutOptions& options, int frame) {
  options.Check();
  FISHMOCAP_CHECK_EQ(meshes.size(), fin_triangles.size()) << "one fin list per mesh";
  const bool whole_frame =
      HashToUnit(HashKeys(options.seed, kFinFrames, static_cast<uint64_t>(frame))) < options.frame_probability;
  std::vector<TriangleMesh> result = meshes;
  for (size_t index = 0; index < meshes.size(); ++index) {
    const std::vector<uint8_t>& fins = fin_triangles[index];
    if (fins.empty()) continue;
    FISHMOCAP_CHECK(fins.size() == meshes[index].triangles.size())
        << "mesh " << index << ": fin_triangles must have one entry per triangle";
    bool drop = whole_frame;
    if (!drop && !options.region.isEmpty() && !meshes[index].vertices.empty()) {
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (const Eigen::Vector3d& vertex : meshes[index].vertices) centroid += vertex;
      drop = options.region.contains(centroid / static_cast<double>(meshes[index].vertices.size()));
    }
    if (!drop) continue;
    std::vector<Eigen::Vector3i>& triangles = result[index].triangles;
    triangles.clear();
    for (size_t t = 0; t < fins.size(); ++t) {
      if (fins[t] == 0) triangles.push_back(meshes[index].triangles[t]);
    }
  }
  return result;
}

void MaskDegradationOptions::Check() const {
  FISHMOCAP_CHECK(jitter_amplitude >= 0) << "jitter_amplitude must be >= 0";
  FISHMOCAP_CHECK(jitter_scale > 0) << "jitter_scale must be > 0";
  FISHMOCAP_CHECK(num_holes >= 0 && num_blobs >= 0) << "num_holes and num_blobs must be >= 0";
  FISHMOCAP_CHECK(hole_min_radius > 0 && hole_min_radius <= hole_max_radius) << "need 0 < hole_min_radius <= max";
  FISHMOCAP_CHECK(blob_min_radius > 0 && blob_min_radius <= blob_max_radius) << "need 0 < blob_min_radius <= max";
}

std::vector<uint8_t> DegradeMask(const std::vector<uint8_t>& mask, int width, int height,
                                 const MaskDegradationOptions& options, int frame) {
  options.Check();
  FISHMOCAP_CHECK(width > 0 && height > 0 && mask.size() == static_cast<size_t>(width) * height)
      << "mask must have width × height pixels";
  const auto frame_key = static_cast<uint64_t>(frame);
  std::vector<uint8_t> result(mask.size());
  for (size_t i = 0; i < mask.size(); ++i) result[i] = mask[i] ? 255 : 0;

  // Jitter: threshold the signed distance to the boundary (positive inside, the
  // boundary at 0, half way between pixel centres) plus a smooth offset field.
  if (options.jitter_amplitude > 0) {
    const std::vector<float> inside = DistanceToOtherValue(result, width, height, 255);
    const std::vector<float> outside = DistanceToOtherValue(result, width, height, 0);
    const uint64_t seed = HashKeys(options.seed, kJitter, frame_key);
    std::vector<uint8_t> jittered(result.size());
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        const size_t i = static_cast<size_t>(v) * width + u;
        const double signed_distance =
            result[i] ? inside[i] - 0.5 : -(outside[i] - 0.5);
        const double offset =
            options.jitter_amplitude * (2.0 * ValueNoise(seed, u / options.jitter_scale, v / options.jitter_scale) - 1.0);
        jittered[i] = signed_distance + offset > 0 ? 255 : 0;
      }
    }
    result.swap(jittered);
  }

  if (options.num_holes > 0) {
    std::vector<size_t> fish_pixels;
    for (size_t i = 0; i < result.size(); ++i) {
      if (result[i]) fish_pixels.push_back(i);
    }
    SeededSequence random(HashKeys(options.seed, kHoles), frame_key);
    for (int hole = 0; hole < options.num_holes && !fish_pixels.empty(); ++hole) {
      const size_t centre = fish_pixels[random.Index(static_cast<int>(fish_pixels.size()))];
      const double a = random.Uniform(options.hole_min_radius, options.hole_max_radius);
      const double b = random.Uniform(options.hole_min_radius, options.hole_max_radius);
      FillEllipse(static_cast<double>(centre % width), static_cast<double>(centre / width), a, b,
                  random.Uniform(0, kPi), 0, width, height, &result);
    }
  }

  if (options.num_blobs > 0) {
    constexpr int kTriesPerBlob = 50;
    constexpr double kGap = 2.0;  // pixels between a blob and anything else
    const std::vector<float> to_fish = DistanceToOtherValue(result, width, height, 0);
    SeededSequence random(HashKeys(options.seed, kBlobs), frame_key);
    struct Placed {
      double u, v, reach;
    };
    std::vector<Placed> placed;
    for (int blob = 0; blob < options.num_blobs; ++blob) {
      for (int attempt = 0; attempt < kTriesPerBlob; ++attempt) {
        const double a = random.Uniform(options.blob_min_radius, options.blob_max_radius);
        const double b = random.Uniform(options.blob_min_radius, options.blob_max_radius);
        const double angle = random.Uniform(0, kPi);
        const double reach = std::max(a, b);
        const double u = random.Uniform(reach + 1, width - reach - 1);
        const double v = random.Uniform(reach + 1, height - reach - 1);
        if (u < reach + 1 || v < reach + 1) break;  // the image is too small for this blob
        const int pu = static_cast<int>(std::lround(u)), pv = static_cast<int>(std::lround(v));
        if (to_fish[static_cast<size_t>(pv) * width + pu] <= reach + kGap + 1) continue;
        const bool apart = std::all_of(placed.begin(), placed.end(), [&](const Placed& other) {
          return std::hypot(u - other.u, v - other.v) > reach + other.reach + kGap;
        });
        if (!apart) continue;
        FillEllipse(u, v, a, b, angle, 255, width, height, &result);
        placed.push_back({u, v, reach});
        break;
      }
    }
  }
  return result;
}

void SceneErrorOptions::Check() const {
  FISHMOCAP_CHECK(camera_rotation >= 0 && camera_translation >= 0 && focal_length >= 0 && principal_point >= 0 &&
                  glass_thickness >= 0 && water_level >= 0)
      << "scene error deviations must be >= 0";
}

Scene PerturbScene(const Scene& scene, const SceneErrorOptions& options) {
  options.Check();
  Scene perturbed = scene;
  Tank& tank = perturbed.tank;
  SeededSequence tank_random(options.seed, kSceneTank);
  tank.glass_thickness =
      std::max(0.1 * scene.tank.glass_thickness, scene.tank.glass_thickness + options.glass_thickness * tank_random.Gaussian());
  tank.water_level = std::clamp(scene.tank.water_level + options.water_level * tank_random.Gaussian(),
                                1e-3 * scene.tank.inner_size.z(), scene.tank.inner_size.z());
  for (size_t index = 0; index < perturbed.cameras.size(); ++index) {
    SceneCamera& camera = perturbed.cameras[index];
    SeededSequence random(HashKeys(options.seed, kSceneCameras), index);
    const Rigid3d world_from_cam = camera.cam_from_world.Inverse();
    Eigen::Vector3d axis(random.Gaussian(), random.Gaussian(), random.Gaussian());
    axis = axis.norm() > 0 ? Eigen::Vector3d(axis.normalized()) : Eigen::Vector3d::UnitZ();
    const Eigen::Quaterniond rotation_error(Eigen::AngleAxisd(options.camera_rotation * random.Gaussian(), axis));
    Eigen::Vector3d centre = world_from_cam.translation;
    for (int k = 0; k < 3; ++k) centre(k) += options.camera_translation * random.Gaussian();
    camera.cam_from_world = Rigid3d(rotation_error * world_from_cam.rotation, centre).Inverse();
    const PinholeCamera& pinhole = camera.pinhole;
    const double focal_scale = std::max(0.1, 1.0 + options.focal_length * random.Gaussian());
    const double cx = pinhole.cx() + options.principal_point * random.Gaussian();
    const double cy = pinhole.cy() + options.principal_point * random.Gaussian();
    camera.pinhole = PinholeCamera(pinhole.width(), pinhole.height(), focal_scale * pinhole.fx(),
                                   focal_scale * pinhole.fy(), cx, cy, pinhole.distortion());
  }
  return perturbed;
}

}  // namespace fishmocap
