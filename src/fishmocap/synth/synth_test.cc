#include <cstdio>

#include <gtest/gtest.h>

#include "fishmocap/synth/mask_renderer.h"
#include "fishmocap/synth/mesh_intersector.h"
#include "fishmocap/synth/tank_tracer.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/angles.h"

namespace fishmocap {
namespace {

using testing::Uniform;

// A UV sphere (closed, outward winding) of the given radius.
TriangleMesh Sphere(const Eigen::Vector3d& center, double radius, int rings = 24, int segments = 48) {
  TriangleMesh mesh;
  mesh.vertices.push_back(center + Eigen::Vector3d(0, 0, radius));
  for (int ring = 1; ring < rings; ++ring) {
    const double polar = kPi * ring / rings;
    for (int segment = 0; segment < segments; ++segment) {
      const double azimuth = 2 * kPi * segment / segments;
      mesh.vertices.push_back(center + radius * Eigen::Vector3d(std::sin(polar) * std::cos(azimuth),
                                                                std::sin(polar) * std::sin(azimuth), std::cos(polar)));
    }
  }
  mesh.vertices.push_back(center - Eigen::Vector3d(0, 0, radius));
  const int last = static_cast<int>(mesh.vertices.size()) - 1;
  auto ring_vertex = [&](int ring, int segment) { return 1 + (ring - 1) * segments + (segment % segments); };
  for (int segment = 0; segment < segments; ++segment) {
    mesh.triangles.emplace_back(0, ring_vertex(1, segment), ring_vertex(1, segment + 1));
    mesh.triangles.emplace_back(last, ring_vertex(rings - 1, segment + 1), ring_vertex(rings - 1, segment));
    for (int ring = 1; ring + 1 < rings; ++ring) {
      mesh.triangles.emplace_back(ring_vertex(ring, segment), ring_vertex(ring + 1, segment),
                                  ring_vertex(ring + 1, segment + 1));
      mesh.triangles.emplace_back(ring_vertex(ring, segment), ring_vertex(ring + 1, segment + 1),
                                  ring_vertex(ring, segment + 1));
    }
  }
  return mesh;
}

SceneCamera MakeCamera(const std::string& name, const Eigen::Vector3d& forward, const Eigen::Vector3d& down,
                       const Eigen::Vector3d& center, ViewThrough view_through) {
  Eigen::Matrix3d rows;
  rows.row(2) = forward.normalized();
  rows.row(1) = (down - down.dot(rows.row(2).transpose()) * rows.row(2).transpose()).normalized();
  rows.row(0) = rows.row(1).cross(rows.row(2));
  SceneCamera camera;
  camera.name = name;
  camera.pinhole = PinholeCamera(1920, 1080, 1400, 1400, 959.5, 539.5, {-0.05, 0.01, 0, 0, 0, 0, 0, 0});
  const Eigen::Quaterniond rotation(rows);
  camera.cam_from_world = Rigid3d(rotation, -(rotation * center));
  camera.view_through = view_through;
  return camera;
}

// The reference dataset 1 tank with front, top and side-window cameras.
Scene TestScene() {
  Scene scene;
  scene.cameras.push_back(MakeCamera("front", Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitZ(),
                                     {0.13, -0.31, 0.085}, ViewThrough::kFront));
  scene.cameras.push_back(MakeCamera("top", -Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitY(),
                                     {0.13, 0.09, 0.60}, ViewThrough::kWaterSurface));
  scene.cameras.push_back(MakeCamera("side", Eigen::Vector3d(-1, 0.35, -0.1), -Eigen::Vector3d::UnitZ(),
                                     {0.62, -0.03, 0.10}, ViewThrough::kRight));
  return scene;
}

TEST(TankMedia, Nominal) {
  const TankMedia media(Tank{});
  EXPECT_EQ(media.At({0.1, 0.1, 0.1}), Medium::kWater);
  EXPECT_EQ(media.At({0.1, 0.1, 0.16}), Medium::kAir);   // above the water, inside the tank
  EXPECT_EQ(media.At({0.1, -0.002, 0.1}), Medium::kGlass);  // front window
  EXPECT_EQ(media.At({0.1, -0.002, 0.165}), Medium::kGlass);  // front window above the water
  EXPECT_EQ(media.At({-0.002, -0.002, 0.1}), Medium::kGlass);  // corner
  EXPECT_EQ(media.At({0.1, 0.1, -0.002}), Medium::kGlass);  // bottom
  EXPECT_EQ(media.At({0.1, 0.1, 0.18}), Medium::kAir);   // above the walls
  EXPECT_EQ(media.At({0.1, -0.01, 0.1}), Medium::kAir);
}

TEST(TraceThroughTank, StraightThroughTheFrontWindowAtNormalIncidence) {
  const TankMedia media(Tank{});
  int water_segments = 0;
  const TraceResult result = TraceThroughTank(media, {{0.1, -0.3, 0.05}, Eigen::Vector3d::UnitY()},
                                              [&](const PathSegment& segment) {
                                                ++water_segments;
                                                EXPECT_NEAR(segment.start.y(), 0.0, 1e-12);
                                                EXPECT_NEAR(segment.length, 0.18, 1e-12);
                                                return false;
                                              });
  EXPECT_EQ(water_segments, 1);
  EXPECT_EQ(result.num_faces, 4);  // into and out of the front and back windows
  EXPECT_LT((result.last.direction - Eigen::Vector3d::UnitY()).norm(), 1e-12);
}

TEST(TraceThroughTank, UpwardRayIsTotallyReflectedAtTheSurface) {
  // From below the bottom, a steep ray hits the surface beyond the critical angle.
  const TankMedia media(Tank{});
  // 64 degrees from the vertical exceeds the critical angle asin(1/1.333) = 48.6.
  const Eigen::Vector3d start(0.01, 0.09, 0.10);
  const Eigen::Vector3d direction(std::sin(Radians(64)), 0, std::cos(Radians(64)));
  int segments = 0;
  Eigen::Vector3d after_reflection = Eigen::Vector3d::Zero();
  const TraceResult result = TraceThroughTank(media, {start, direction}, [&](const PathSegment& segment) {
    if (++segments == 2) after_reflection = segment.direction;
    return segments == 2;
  });
  EXPECT_EQ(result.num_total_reflections, 1);
  EXPECT_LT((after_reflection - Eigen::Vector3d(direction.x(), 0, -direction.z())).norm(), 1e-12)
      << "the ray must be mirrored at the surface";
}

// The independent agreement of the issue: the centroid of the ray-traced mask
// of a tiny sphere against the exact forward projection of its centre. Only
// direct paths count: near the surface the front camera also sees the sphere's
// mirror image by total internal reflection, which is not what Project models.
TEST(MaskRenderer, TinySphereCentroidMatchesExactProjection) {
  const Scene scene = TestScene();
  const TankMedia media(scene.tank);
  const Tank& tank = scene.tank;
  constexpr double kRadius = 0.0005;
  constexpr int kSupersampling = 16;
  constexpr int kHalfWindow = 8;
  struct Region {
    const char* name;
    Eigen::Vector3d low, high;
  };
  const Region regions[] = {
      {"centre", {0.09, 0.06, 0.05}, {0.17, 0.12, 0.10}},
      {"front window", {0.03, 0.0012, 0.02}, {0.23, 0.003, 0.13}},
      {"side window", {tank.inner_size.x() - 0.003, 0.02, 0.02}, {tank.inner_size.x() - 0.0012, 0.16, 0.13}},
      {"water surface", {0.03, 0.02, tank.water_level - 0.003}, {0.23, 0.16, tank.water_level - 0.0012}},
  };
  for (int index = 0; index < static_cast<int>(scene.cameras.size()); ++index) {
    const RefractiveCamera camera = scene.MakeRefractiveCamera(index);
    for (const Region& region : regions) {
      double max_error = 0.0;
      int measured = 0;
      for (int trial = 0; trial < 6; ++trial) {
        Eigen::Vector3d center;
        for (int k = 0; k < 3; ++k) center(k) = Uniform(region.low(k), region.high(k));
        Eigen::Vector2d expected;
        if (camera.Project(center, RefractionMethod::kExact, &expected) != Visibility::kOk) continue;
        if (expected.x() < kHalfWindow || expected.y() < kHalfWindow || expected.x() > 1919 - kHalfWindow ||
            expected.y() > 1079 - kHalfWindow) {
          continue;
        }
        MeshIntersector intersector;
        intersector.SetMeshes({Sphere(center, kRadius)});
        // Coverage-weighted centroid over a window around the expected pixel.
        Eigen::Vector2d sum = Eigen::Vector2d::Zero();
        int hits = 0;
        const int u0 = static_cast<int>(std::round(expected.x())), v0 = static_cast<int>(std::round(expected.y()));
        for (int v = v0 - kHalfWindow; v <= v0 + kHalfWindow; ++v) {
          for (int u = u0 - kHalfWindow; u <= u0 + kHalfWindow; ++u) {
            for (int i = 0; i < kSupersampling * kSupersampling; ++i) {
              const Eigen::Vector2d pixel(u + ((i % kSupersampling) + 0.5) / kSupersampling - 0.5,
                                          v + ((i / kSupersampling) + 0.5) / kSupersampling - 0.5);
              const PixelTrace trace = TracePixel(media, scene.cameras[index], intersector, pixel);
              if (trace.mesh >= 0 && trace.num_total_reflections == 0) {
                sum += pixel;
                ++hits;
              }
            }
          }
        }
        ASSERT_GT(hits, 100) << scene.cameras[index].name << " " << region.name;
        const double error = (sum / hits - expected).norm();
        max_error = std::max(max_error, error);
        ++measured;
        EXPECT_LE(error, 0.05) << scene.cameras[index].name << ", " << region.name << ", point "
                               << center.transpose();
      }
      std::printf("[ figures  ] %-6s %-14s %d spheres, max centroid error %.4f px\n",
                  scene.cameras[index].name.c_str(), region.name, measured, max_error);
    }
  }
}

TEST(MaskRenderer, CoarsePassLosesNoPixel) {
  // The same masks with and without the bounding-box coarse pass, for a body
  // and a thin, 0.4 mm wide "fin" reaching away from it, in every camera.
  Scene scene = TestScene();
  for (SceneCamera& camera : scene.cameras) {
    camera.pinhole = PinholeCamera(640, 360, 1400.0 / 3, 1400.0 / 3, 319.5, 179.5);
  }
  const TankMedia media(scene.tank);
  TriangleMesh body = Sphere({0.12, 0.05, 0.08}, 0.004);
  TriangleMesh fin = Sphere({0.0, 0.0, 0.0}, 1.0, 8, 16);
  for (Eigen::Vector3d& vertex : fin.vertices) {
    vertex = Eigen::Vector3d(0.135, 0.05, 0.08) + Eigen::Vector3d(0.012 * vertex.x(), 0.0002 * vertex.y(), 0.003 * vertex.z());
  }
  MeshIntersector intersector;
  intersector.SetMeshes({body, fin});
  for (const SceneCamera& camera : scene.cameras) {
    MaskRenderOptions coarse;
    MaskRenderOptions exhaustive;
    exhaustive.bounds_margin = 0.0;
    const RenderedMasks a = RenderMasks(media, camera, intersector, coarse);
    const RenderedMasks b = RenderMasks(media, camera, intersector, exhaustive);
    int covered = 0;
    for (uint8_t id : b.fish_id) covered += id != 0;
    EXPECT_GT(covered, 20) << camera.name;
    EXPECT_EQ(a.fish_id, b.fish_id) << camera.name;
    EXPECT_EQ(a.coverage, b.coverage) << camera.name;
  }
}

}  // namespace
}  // namespace fishmocap
