#include "fishmocap/synth/mask_renderer.h"

#include <algorithm>
#include <array>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "fishmocap/util/check.h"

namespace fishmocap {

void MaskRenderOptions::Check() const {
  FISHMOCAP_CHECK(supersampling >= 1 && supersampling <= 16) << "supersampling must be 1 … 16";
  FISHMOCAP_CHECK(num_threads >= 1) << "num_threads must be >= 1";
}

PixelTrace TracePixel(const TankMedia& media, const SceneCamera& camera, const MeshIntersector& intersector,
                      const Eigen::Vector2d& pixel) {
  PixelTrace trace;
  const std::optional<Eigen::Vector3d> direction_in_cam = camera.pinhole.UnprojectToDirection(pixel);
  if (!direction_in_cam) return trace;
  const Rigid3d world_from_cam = camera.cam_from_world.Inverse();
  const Ray3d ray{world_from_cam.translation, world_from_cam.rotation * *direction_in_cam};
  const TraceResult result = TraceThroughTank(media, ray, [&](const PathSegment& segment) {
    if (!intersector.Intersect(segment.start, segment.direction, segment.length, &trace.hit)) return false;
    trace.mesh = trace.hit.mesh;
    return true;
  });
  trace.num_total_reflections = result.num_total_reflections;
  return trace;
}

RenderedMasks RenderMasks(const TankMedia& media, const SceneCamera& camera, const MeshIntersector& intersector,
                          const MaskRenderOptions& options) {
  options.Check();
  RenderedMasks masks;
  masks.width = camera.pinhole.width();
  masks.height = camera.pinhole.height();
  masks.fish_id.assign(static_cast<size_t>(masks.width) * masks.height, 0);
  masks.coverage.assign(masks.fish_id.size(), 0);
  const int s = options.supersampling;
  const int samples = s * s;
  tbb::task_arena arena(options.num_threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, masks.height), [&](const tbb::blocked_range<int>& rows) {
      std::array<int, 256> counts{};
      for (int v = rows.begin(); v < rows.end(); ++v) {
        for (int u = 0; u < masks.width; ++u) {
          int covered = 0;
          int best_mesh = -1, best_count = 0;
          for (int i = 0; i < samples; ++i) {
            const Eigen::Vector2d pixel(u + ((i % s) + 0.5) / s - 0.5, v + ((i / s) + 0.5) / s - 0.5);
            const PixelTrace trace = TracePixel(media, camera, intersector, pixel);
            if (trace.mesh < 0 || trace.num_total_reflections > 0) continue;
            const int mesh = trace.mesh;
            ++covered;
            const int count = ++counts[std::min(mesh, 254)];
            if (count > best_count) best_count = count, best_mesh = mesh;
          }
          if (covered > 0) std::fill(counts.begin(), counts.end(), 0);
          const size_t index = static_cast<size_t>(v) * masks.width + u;
          masks.coverage[index] = static_cast<uint8_t>((255 * covered + samples / 2) / samples);
          if (2 * covered >= samples && best_mesh >= 0) masks.fish_id[index] = static_cast<uint8_t>(best_mesh + 1);
        }
      }
    });
  });
  return masks;
}

}  // namespace fishmocap
