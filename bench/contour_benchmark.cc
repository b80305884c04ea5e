// Model contour speed: skinning + facing + silhouette edges + exact refractive
// projection + ≤ 1 px sampling + outer-contour selection for one built-in fish
// (about 1000 vertices) in one 1920×1080 view, with and without the Jacobian
// d pixel / d pose of every sample. One core; the workspace is reused, so the
// timed loop does not allocate. The reference's own refraction (paper, no
// Jacobian) runs in the same program, so that the speed of exact can be read
// as a ratio to it on a noisy machine.
//
//   build/bench/contour_benchmark
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "fishmocap/model/species.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/silhouette/model_contour.h"

namespace fishmocap {
namespace {

// The reference set-up's cameras: 0 through the front window, 1 through the
// water surface (the same as the pipeline's DefaultScene, which is a higher layer).
RefractiveCamera MakeCamera(int index) {
  Scene scene;
  SceneCamera camera;
  camera.pinhole = PinholeCamera(1920, 1080, 1400.0, 1400.0, 959.5, 539.5,
                                 {-0.05, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0});
  Eigen::Matrix3d cam_from_world_rotation;  // rows: camera axes in the world frame
  Eigen::Vector3d center_in_world;
  if (index == 0) {
    cam_from_world_rotation << 1, 0, 0, 0, 0, -1, 0, 1, 0;
    center_in_world = {0.13, -0.31, 0.085};
    camera.view_through = ViewThrough::kFront;
  } else {
    cam_from_world_rotation << 1, 0, 0, 0, -1, 0, 0, 0, -1;
    center_in_world = {0.13, 0.09, 0.60};
    camera.view_through = ViewThrough::kWaterSurface;
  }
  const Eigen::Quaterniond rotation(cam_from_world_rotation);
  camera.cam_from_world = Rigid3d(rotation, -(rotation * center_in_world));
  scene.cameras.push_back(camera);
  return scene.MakeRefractiveCamera(0);
}

// state.range(0): camera (0 front, 1 top); state.range(1): RefractionMethod
// (0 exact, 1 paper, 2 none); state.range(2): with the Jacobian.
void BM_Contour(benchmark::State& state) {
  const FishModel model = MakeSpeciesModel("sailfin_molly_male");
  RigOptions rig_options;
  rig_options.num_bend = 3;
  const FishRig rig(model, rig_options);
  const ContourExtractor extractor(model);
  const RefractiveCamera camera = MakeCamera(int(state.range(0)));
  ContourOptions options;
  options.refraction = static_cast<RefractionMethod>(state.range(1));
  options.jacobian = state.range(2) != 0;
  // A bent fish in the middle of the tank, turned a little towards the camera.
  std::vector<double> params(rig.layout().Size(), 0.0);
  params[PoseLayout::kX] = 0.13;
  params[PoseLayout::kY] = 0.09;
  params[PoseLayout::kZ] = 0.08;
  params[PoseLayout::kYaw] = 0.5;
  params[PoseLayout::kPitch] = 0.2;
  params[PoseLayout::kBend] = 0.3;
  params[PoseLayout::kBend + 2] = -0.4;
  for (int i = 0; i < 3; ++i) params[rig.layout().ScaleIndex() + i] = 1.0;
  ContourWorkspace workspace;
  ModelContour contour;
  for (auto _ : state) {
    extractor.ExtractPosed(rig, params, camera, options, &workspace, &contour);
    benchmark::DoNotOptimize(contour.samples.data());
  }
  state.counters["vertices"] = model.vertices.size();
  state.counters["samples"] = contour.samples.size();
  state.counters["sampled_edges"] = contour.num_sampled_edges;
  state.counters["projected"] = contour.num_projected_samples;
  state.SetLabel(std::string(state.range(0) == 0 ? "front" : "top") + "/" +
                 RefractionMethodName(options.refraction) + (options.jacobian ? "+jacobian" : ""));
}
BENCHMARK(BM_Contour)
    ->Args({0, 0, 0})
    ->Args({0, 0, 1})
    ->Args({1, 0, 0})
    ->Args({1, 0, 1})
    ->Args({0, 1, 0})
    ->Args({1, 1, 0})
    ->Args({0, 2, 0})
    ->Args({0, 2, 1})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace fishmocap

BENCHMARK_MAIN();
