#include "fishmocap/synth/calibration_renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "fishmocap/imaging/filters.h"
#include "fishmocap/synth/seeded_random.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Samples per pixel axis where a print's edge is seen (anti-aliasing); other
// pixels take one sample.
constexpr int kSamplesPerAxis = 3;
// A pixel is on an edge when the centre samples of its 3×3 neighbourhood
// differ by more than this many grey levels.
constexpr float kEdgeContrast = 1.0f;

struct Hit {
  double distance = std::numeric_limits<double>::infinity();
  double reflectance = 0.0;  // 0 (black) … 1 (white paper)
  int rectangle = -1;
};

// Bilinear texture value (0 … 1) at plane coordinates (metres).
double SampleTexture(const TexturedRectangle& print, const Eigen::Vector2d& on_plane) {
  const Image8& texture = *print.texture;
  const double u = on_plane.x() / print.size.x() * texture.width - 0.5;
  const double v = on_plane.y() / print.size.y() * texture.height - 0.5;
  const int u0 = static_cast<int>(std::floor(u)), v0 = static_cast<int>(std::floor(v));
  const double fu = u - u0, fv = v - v0;
  auto at = [&](int x, int y) {
    return texture.At(std::clamp(x, 0, texture.width - 1), std::clamp(y, 0, texture.height - 1)) / 255.0;
  };
  return (1 - fv) * ((1 - fu) * at(u0, v0) + fu * at(u0 + 1, v0)) + fv * ((1 - fu) * at(u0, v0 + 1) + fu * at(u0 + 1, v0 + 1));
}

// A rectangle with its world-to-plane transform as a matrix.
struct PlacedRectangle {
  const TexturedRectangle* print;
  Eigen::Matrix3d rotation_plane_from_world;
  Eigen::Vector3d translation_plane_from_world;
};

std::vector<PlacedRectangle> Place(const std::vector<TexturedRectangle>& prints) {
  std::vector<PlacedRectangle> placed;
  for (const TexturedRectangle& print : prints) {
    const Rigid3d plane_from_world = print.world_from_plane.Inverse();
    placed.push_back({&print, plane_from_world.rotation.toRotationMatrix(), plane_from_world.translation});
  }
  return placed;
}

// The nearest hit of the ray origin + s·direction, s in (0, max_distance), on the rectangles.
void IntersectRectangles(const std::vector<PlacedRectangle>& prints, int index_offset, const Eigen::Vector3d& origin,
                         const Eigen::Vector3d& direction, double max_distance, Hit* hit) {
  for (size_t i = 0; i < prints.size(); ++i) {
    const TexturedRectangle& print = *prints[i].print;
    const Eigen::Vector3d o = prints[i].rotation_plane_from_world * origin + prints[i].translation_plane_from_world;
    const Eigen::Vector3d d = prints[i].rotation_plane_from_world * direction;
    if (std::abs(d.z()) < 1e-12) continue;
    const double s = -o.z() / d.z();
    if (s <= 0 || s >= max_distance || s >= hit->distance) continue;
    const Eigen::Vector2d p = (o + s * d).head<2>();
    const bool on_paper = p.x() >= -print.margin && p.y() >= -print.margin && p.x() <= print.size.x() + print.margin &&
                          p.y() <= print.size.y() + print.margin;
    if (!on_paper) continue;
    const bool on_print = p.x() >= 0 && p.y() >= 0 && p.x() <= print.size.x() && p.y() <= print.size.y();
    hit->distance = s;
    hit->reflectance = on_print ? SampleTexture(print, p) : 1.0;
    hit->rectangle = index_offset + static_cast<int>(i);
  }
}

class CalibrationTracer {
 public:
  CalibrationTracer(const std::optional<TankMedia>& media, const SceneCamera& camera,
                    const std::vector<TexturedRectangle>& stickers, const std::vector<TexturedRectangle>& underwater,
                    const CalibrationRenderOptions& options)
      : media_(media), camera_(camera), stickers_(Place(stickers)), underwater_(Place(underwater)), options_(options),
        world_from_cam_(camera.cam_from_world.Inverse()) {
    const PinholeCamera::Distortion& d = camera.pinhole.distortion();
    distortion_free_ = std::all_of(d.begin(), d.end(), [](double k) { return k == 0.0; });
  }

  // Grey value (0 … 255) seen along the pixel's ray; *rectangle is the print hit or -1.
  double Shade(const Eigen::Vector2d& pixel, int* rectangle) const {
    *rectangle = -1;
    // Without distortion the ray is the pinhole's (UnprojectToDirection's Newton solve is exact there too, slower).
    const PinholeCamera& pinhole = camera_.pinhole;
    const std::optional<Eigen::Vector3d> direction_in_cam =
        distortion_free_ ? std::optional<Eigen::Vector3d>(Eigen::Vector3d((pixel.x() - pinhole.cx()) / pinhole.fx(),
                                                                          (pixel.y() - pinhole.cy()) / pinhole.fy(), 1.0))
                         : pinhole.UnprojectToDirection(pixel);
    if (!direction_in_cam) return 0.0;
    const Eigen::Vector3d origin = world_from_cam_.translation;
    const Eigen::Vector3d direction = (world_from_cam_.rotation * *direction_in_cam).normalized();
    // Stickers are in air, seen before the ray reaches any glass.
    double first_face = std::numeric_limits<double>::infinity();
    if (media_) {
      const FaceEvent face = FindNextFace(*media_, origin, direction, media_->At(origin));
      if (face.found) first_face = face.distance;
    }
    Hit hit;
    IntersectRectangles(stickers_, 0, origin, direction, first_face + 1e-9, &hit);
    if (hit.rectangle >= 0) {
      *rectangle = hit.rectangle;
      return Print(hit.reflectance, 0.0);
    }
    if (!media_ || !std::isfinite(first_face)) return options_.background;  // misses the tank
    double water_path = 0.0;
    Hit underwater_hit;
    const int offset = static_cast<int>(stickers_.size());
    TraceThroughTank(*media_, Ray3d{origin, direction}, [&](const PathSegment& segment) {
      IntersectRectangles(underwater_, offset, segment.start, segment.direction, segment.length, &underwater_hit);
      if (underwater_hit.rectangle >= 0) {
        water_path += underwater_hit.distance;
        return true;
      }
      water_path += std::isfinite(segment.length) ? segment.length : 0.0;
      return false;
    });
    const double transmission = std::pow(options_.water_transmission_per_metre, water_path);
    if (underwater_hit.rectangle >= 0) {
      *rectangle = underwater_hit.rectangle;
      return Print(underwater_hit.reflectance, water_path);
    }
    return options_.background * transmission;
  }

 private:
  double Print(double reflectance, double water_path) const {
    const double level = options_.black_level + (1 - options_.black_level) * reflectance;
    return 235.0 * level * std::pow(options_.water_transmission_per_metre, water_path);
  }

  const std::optional<TankMedia>& media_;
  const SceneCamera& camera_;
  const std::vector<PlacedRectangle> stickers_;
  const std::vector<PlacedRectangle> underwater_;
  const CalibrationRenderOptions& options_;
  Rigid3d world_from_cam_;
  bool distortion_free_ = false;
};

// Calls per_row(v) for every image row v, on num_threads threads.
template <typename PerRow>
void ForEachRow(int num_threads, int height, const PerRow& per_row) {
  tbb::task_arena arena(num_threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& rows) {
      for (int v = rows.begin(); v < rows.end(); ++v) per_row(v);
    });
  });
}

}  // namespace

void CalibrationRenderOptions::Check() const {
  FISHMOCAP_CHECK(blur_sigma == 0 || (blur_sigma >= 0.1 && blur_sigma <= 10)) << "blur_sigma: 0 or 0.1 … 10 pixels";
  FISHMOCAP_CHECK(noise_sigma >= 0) << "noise_sigma: must be >= 0";
  FISHMOCAP_CHECK(background >= 0 && background <= 255) << "background: 0 … 255";
  FISHMOCAP_CHECK(water_transmission_per_metre > 0 && water_transmission_per_metre <= 1)
      << "water_transmission_per_metre: (0, 1]";
  FISHMOCAP_CHECK(black_level >= 0 && black_level < 1) << "black_level: [0, 1)";
  FISHMOCAP_CHECK(num_threads >= 1) << "num_threads: at least 1";
}

Image8 RenderCalibrationImage(const std::optional<TankMedia>& media, const SceneCamera& camera,
                              const std::vector<TexturedRectangle>& stickers,
                              const std::vector<TexturedRectangle>& underwater,
                              const CalibrationRenderOptions& options) {
  options.Check();
  for (const auto* prints : {&stickers, &underwater}) {
    for (const TexturedRectangle& print : *prints) {
      FISHMOCAP_CHECK(print.texture && print.texture->channels == 1 && print.texture->width > 0)
          << "every rectangle needs a gray texture";
      FISHMOCAP_CHECK(print.size.minCoeff() > 0) << "rectangle sizes must be positive";
    }
  }
  const CalibrationTracer tracer(media, camera, stickers, underwater, options);
  const int width = camera.pinhole.width(), height = camera.pinhole.height();
  std::vector<float> grey(static_cast<size_t>(width) * height);
  std::vector<int> rectangle(grey.size());
  // Pass 1: one ray through every pixel centre.
  ForEachRow(options.num_threads, height, [&](int v) {
    for (int u = 0; u < width; ++u) {
      const size_t index = static_cast<size_t>(v) * width + u;
      grey[index] = static_cast<float>(tracer.Shade(Eigen::Vector2d(u, v), &rectangle[index]));
    }
  });
  // Pass 2: pixels at an edge on or of a print are averaged over a grid of samples.
  std::vector<float> antialiased = grey;
  ForEachRow(options.num_threads, height, [&](int v) {
    for (int u = 0; u < width; ++u) {
      bool near_print = false;
      float low = grey[static_cast<size_t>(v) * width + u], high = low;
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          const size_t index = static_cast<size_t>(std::clamp(v + dv, 0, height - 1)) * width + std::clamp(u + du, 0, width - 1);
          near_print = near_print || rectangle[index] >= 0;
          low = std::min(low, grey[index]);
          high = std::max(high, grey[index]);
        }
      }
      if (!near_print || high - low <= kEdgeContrast) continue;
      double sum = 0.0;
      int unused = 0;
      for (int i = 0; i < kSamplesPerAxis; ++i) {
        for (int j = 0; j < kSamplesPerAxis; ++j) {
          const Eigen::Vector2d offset((i + 0.5) / kSamplesPerAxis - 0.5, (j + 0.5) / kSamplesPerAxis - 0.5);
          sum += tracer.Shade(Eigen::Vector2d(u, v) + offset, &unused);
        }
      }
      antialiased[static_cast<size_t>(v) * width + u] = static_cast<float>(sum / (kSamplesPerAxis * kSamplesPerAxis));
    }
  });
  if (options.blur_sigma > 0) GaussianBlurInPlace(&antialiased, width, height, 1, options.blur_sigma);
  Image8 image(width, height, 1);
  for (size_t index = 0; index < antialiased.size(); ++index) {
    double noise = 0.0;
    if (options.noise_sigma > 0) noise = options.noise_sigma * SeededSequence(options.noise_seed, index).Gaussian();
    image.data[index] = static_cast<uint8_t>(std::clamp(antialiased[index] + noise, 0.0, 255.0) + 0.5);
  }
  return image;
}

}  // namespace fishmocap
