// The model's outer contour (silhouette module: forward projection of
// silhouette edges) against the boundary of the ray-traced supersampled mask
// (synth: backward tracing from pixels). The two are computed independently,
// so their agreement checks both.
#include <cstdio>
#include <algorithm>
#include <cstdlib>

#include <gtest/gtest.h>

#include "fishmocap/model/species.h"
#include "fishmocap/silhouette/model_contour.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/mask_renderer.h"

namespace fishmocap {
namespace {

// Sub-pixel points where the coverage of 4-adjacent pixels crosses one half.
std::vector<Eigen::Vector2d> CoverageBoundary(const RenderedMasks& masks) {
  std::vector<Eigen::Vector2d> points;
  auto at = [&](int u, int v) { return masks.coverage[static_cast<size_t>(v) * masks.width + u] / 255.0; };
  for (int v = 0; v < masks.height; ++v) {
    for (int u = 0; u < masks.width; ++u) {
      const double here = at(u, v);
      if (u + 1 < masks.width) {
        const double right = at(u + 1, v);
        if ((here - 0.5) * (right - 0.5) < 0) points.emplace_back(u + (0.5 - here) / (right - here), v);
      }
      if (v + 1 < masks.height) {
        const double below = at(u, v + 1);
        if ((here - 0.5) * (below - 0.5) < 0) points.emplace_back(u, v + (0.5 - here) / (below - here));
      }
    }
  }
  return points;
}

double PointToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double length2 = ab.squaredNorm();
  const double t = length2 > 0 ? std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

// Mean distance from mask boundary points to the contour polylines.
double MeanDistanceToPolylines(const std::vector<Eigen::Vector2d>& points, const ModelContour& contour) {
  double sum = 0.0;
  for (const Eigen::Vector2d& p : points) {
    double best = std::numeric_limits<double>::infinity();
    for (const ContourPolyline& line : contour.polylines) {
      const int last = line.closed ? line.end : line.end - 1;
      for (int i = line.begin; i < last; ++i) {
        const int j = i + 1 < line.end ? i + 1 : line.begin;
        best = std::min(best, PointToSegment(p, contour.samples[i].pixel, contour.samples[j].pixel));
      }
      if (line.end - line.begin == 1) best = std::min(best, (p - contour.samples[line.begin].pixel).norm());
    }
    sum += best;
  }
  return sum / points.size();
}

// Mean distance from contour samples to the mask boundary, taken as the
// segment between the two nearest boundary points (which are about 1 px apart
// along the boundary).
double MeanDistanceToBoundary(const ModelContour& contour, const std::vector<Eigen::Vector2d>& boundary) {
  double sum = 0.0;
  for (const ContourSample& sample : contour.samples) {
    int first = -1, second = -1;
    double d1 = std::numeric_limits<double>::infinity(), d2 = d1;
    for (int i = 0; i < static_cast<int>(boundary.size()); ++i) {
      const double d = (boundary[i] - sample.pixel).squaredNorm();
      if (d < d1) {
        d2 = d1, second = first, d1 = d, first = i;
      } else if (d < d2) {
        d2 = d, second = i;
      }
    }
    const bool adjacent = second >= 0 && (boundary[first] - boundary[second]).norm() <= 1.5;
    sum += adjacent ? PointToSegment(sample.pixel, boundary[first], boundary[second]) : std::sqrt(d1);
  }
  return sum / contour.samples.size();
}

TEST(ModelContour, AgreesWithRayTracedMaskBoundary) {
  const char* poses_env = std::getenv("FISHMOCAP_RAYTRACE_POSES");
  const int num_poses = poses_env ? std::atoi(poses_env) : 4;
  const DatasetPreset& preset = FindDatasetPreset("paper-dataset-1");
  // The front and top cameras of dataset 1 and the side-window camera.
  Scene scene = PresetScene(preset);
  scene.cameras.push_back(PresetScene(FindDatasetPreset("side-window")).cameras[1]);
  const TankMedia media(scene.tank);
  const FishModel model = PresetFishModel(preset);
  RigOptions rig_options;
  rig_options.num_bend = static_cast<int>(FishRig(model).chain().size()) - 1;
  const FishRig rig(model, rig_options);
  const ContourExtractor extractor(model);
  SwimOptions swim;
  swim.seed = 11;
  const std::vector<FishMotion> motion =
      GenerateSwimming(rig, Eigen::Vector3d::Ones(), scene.tank, 1, std::max(num_poses, 2) * 20, swim);
  std::vector<Eigen::Vector3i> triangles;
  for (const MeshGroup& group : model.groups) triangles.insert(triangles.end(), group.triangles.begin(), group.triangles.end());
  ContourWorkspace workspace;
  ModelContour contour;
  MaskRenderOptions render;
  render.supersampling = 4;
  for (int index = 0; index < static_cast<int>(scene.cameras.size()); ++index) {
    const RefractiveCamera camera = scene.MakeRefractiveCamera(index);
    double sum = 0.0, worst = 0.0;
    int measured = 0;
    for (int pose_index = 0; pose_index < num_poses; ++pose_index) {
      TriangleMesh mesh;
      rig.PoseVertices(motion[0].poses[pose_index * 20], &mesh.vertices);
      mesh.triangles = triangles;
      MeshIntersector intersector;
      intersector.SetMeshes({mesh});
      const RenderedMasks masks = RenderMasks(media, scene.cameras[index], intersector, render);
      const std::vector<Eigen::Vector2d> boundary = CoverageBoundary(masks);
      ContourOptions options;
      extractor.Extract(camera, mesh.vertices, options, &workspace, &contour);
      if (boundary.size() < 20 || contour.samples.size() < 20) continue;
      const double to_mask = MeanDistanceToBoundary(contour, boundary);
      const double to_contour = MeanDistanceToPolylines(boundary, contour);
      const double symmetric = 0.5 * (to_mask + to_contour);
      sum += symmetric;
      worst = std::max(worst, symmetric);
      ++measured;
    }
    ASSERT_GT(measured, 0);
    std::printf("[ figures  ] %-5s %d poses: symmetric mean distance, mean %.3f px, worst pose %.3f px\n",
                scene.cameras[index].name.c_str(), measured, sum / measured, worst);
    EXPECT_LE(sum / measured, 0.2) << scene.cameras[index].name;
  }
}

}  // namespace
}  // namespace fishmocap
