// Ray-traced rendering speed on one core: a 1920×1080 mask and a photo-like
// image of one fish of paper-dataset-1, per camera.
//
//   build/bench/render_benchmark
#include <benchmark/benchmark.h>

#include "fishmocap/model/species.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/mask_renderer.h"
#include "fishmocap/synth/photo_renderer.h"

namespace fishmocap {
namespace {

// One posed fish of the preset's first swimming frame.
struct Frame {
  DatasetPreset preset = FindDatasetPreset("paper-dataset-1");
  Scene scene = PresetScene(preset);
  TankMedia media{scene.tank};
  FishModel model = MakeSpeciesModel(preset.species);
  std::vector<TriangleMesh> meshes;
  std::vector<FishAppearance> appearances;
  MeshIntersector intersector;

  Frame() {
    RigOptions rig_options;
    rig_options.num_bend = static_cast<int>(FishRig(model).chain().size()) - 1;
    const FishRig rig(model, rig_options);
    const double scale = preset.fish_length / (model.Bounds()[1].x() - model.Bounds()[0].x());
    const std::vector<FishMotion> motion =
        GenerateSwimming(rig, Eigen::Vector3d::Constant(scale), scene.tank, 1, 100, SwimOptions{});
    TriangleMesh mesh;
    rig.PoseVertices(motion[0].poses[50], &mesh.vertices);
    FishAppearance appearance;
    for (const Vertex& vertex : model.vertices) appearance.body_coordinates.push_back(vertex.position);
    for (const MeshGroup& group : model.groups) {
      mesh.triangles.insert(mesh.triangles.end(), group.triangles.begin(), group.triangles.end());
      appearance.fin_triangles.insert(appearance.fin_triangles.end(), group.triangles.size(), group.name != "body");
    }
    meshes = {mesh};
    appearances = {appearance};
    intersector.SetMeshes(meshes);
  }
};

const Frame& TheFrame() {
  static const Frame frame;
  return frame;
}

// state.range(0): camera index; state.range(1): supersampling.
void BM_RenderMask(benchmark::State& state) {
  const Frame& frame = TheFrame();
  const SceneCamera& camera = frame.scene.cameras[state.range(0)];
  MaskRenderOptions options;
  options.supersampling = static_cast<int>(state.range(1));
  for (auto _ : state) benchmark::DoNotOptimize(RenderMasks(frame.media, camera, frame.intersector, options));
  state.SetLabel(camera.name + (options.supersampling > 1 ? " supersampled" : ""));
}
BENCHMARK(BM_RenderMask)->Args({0, 1})->Args({1, 1})->Args({0, 4})->Unit(benchmark::kMillisecond);

void BM_RenderPhoto(benchmark::State& state) {
  const Frame& frame = TheFrame();
  const SceneCamera& camera = frame.scene.cameras[state.range(0)];
  const PhotoRenderOptions options;
  const PhotoBackground background(frame.media, camera, options);
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        RenderPhoto(frame.media, camera, frame.meshes, frame.appearances, frame.intersector, options, &background));
  }
  state.SetLabel(camera.name);
}
BENCHMARK(BM_RenderPhoto)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace fishmocap

BENCHMARK_MAIN();
