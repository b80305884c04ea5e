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
  FISHMOCAP_CHECK(coarse_stride >= 1 && bounds_margin >= 0) << "coarse_stride >= 1 and bounds_margin >= 0";
}

namespace {

// Whether the segment start + s·direction, s in [0, length], meets the box.
bool SegmentMeetsBox(const PathSegment& segment, const Eigen::AlignedBox3d& box) {
  double enter = 0.0, leave = segment.length;
  for (int axis = 0; axis < 3; ++axis) {
    const double d = segment.direction(axis), o = segment.start(axis);
    if (d == 0.0) {
      if (o < box.min()(axis) || o > box.max()(axis)) return false;
      continue;
    }
    double a = (box.min()(axis) - o) / d, b = (box.max()(axis) - o) / d;
    if (a > b) std::swap(a, b);
    enter = std::max(enter, a);
    leave = std::min(leave, b);
    if (enter > leave) return false;
  }
  return true;
}

// Marks the coarse cells whose sample ray passes through a grown mesh box in
// the water, and their eight neighbours. cells_x × cells_y, row-major.
std::vector<uint8_t> MarkCells(const TankMedia& media, const SceneCamera& camera, const MeshIntersector& intersector,
                               const MaskRenderOptions& options, int cells_x, int cells_y) {
  std::vector<Eigen::AlignedBox3d> boxes;
  for (const Eigen::AlignedBox3d& box : intersector.bounds()) {
    if (box.isEmpty()) continue;
    boxes.emplace_back(box.min().array() - options.bounds_margin, box.max().array() + options.bounds_margin);
  }
  const Rigid3d world_from_cam = camera.cam_from_world.Inverse();
  const int stride = options.coarse_stride;
  std::vector<uint8_t> hit(static_cast<size_t>(cells_x) * cells_y, 0);
  for (int cy = 0; cy < cells_y; ++cy) {
    for (int cx = 0; cx < cells_x; ++cx) {
      const Eigen::Vector2d pixel(std::min(cx * stride + 0.5 * (stride - 1), camera.pinhole.width() - 1.0),
                                  std::min(cy * stride + 0.5 * (stride - 1), camera.pinhole.height() - 1.0));
      const std::optional<Eigen::Vector3d> direction = camera.pinhole.UnprojectToDirection(pixel);
      if (!direction) continue;
      const Ray3d ray{world_from_cam.translation, world_from_cam.rotation * *direction};
      bool meets = false;
      TraceThroughTank(media, ray, [&](const PathSegment& segment) {
        for (const Eigen::AlignedBox3d& box : boxes) meets = meets || SegmentMeetsBox(segment, box);
        return meets;
      });
      hit[static_cast<size_t>(cy) * cells_x + cx] = meets;
    }
  }
  std::vector<uint8_t> marked(hit.size(), 0);
  for (int cy = 0; cy < cells_y; ++cy) {
    for (int cx = 0; cx < cells_x; ++cx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = cx + dx, y = cy + dy;
          if (x >= 0 && y >= 0 && x < cells_x && y < cells_y && hit[static_cast<size_t>(y) * cells_x + x]) {
            marked[static_cast<size_t>(cy) * cells_x + cx] = 1;
          }
        }
      }
    }
  }
  return marked;
}

}  // namespace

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
  // Cells of the coarse pass (one cell per pixel when it is off).
  const int stride = options.bounds_margin > 0 ? options.coarse_stride : 1;
  const int cells_x = (masks.width + stride - 1) / stride, cells_y = (masks.height + stride - 1) / stride;
  const std::vector<uint8_t> marked = options.bounds_margin > 0
                                          ? MarkCells(media, camera, intersector, options, cells_x, cells_y)
                                          : std::vector<uint8_t>(static_cast<size_t>(cells_x) * cells_y, 1);
  tbb::task_arena arena(options.num_threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, masks.height), [&](const tbb::blocked_range<int>& rows) {
      std::array<int, 256> counts{};
      for (int v = rows.begin(); v < rows.end(); ++v) {
        for (int u = 0; u < masks.width; ++u) {
          if (!marked[static_cast<size_t>(v / stride) * cells_x + u / stride]) continue;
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
