// Frame fit speed: one female molly, the two 1920×1080 cameras of the
// paper-dataset-1 preset (front window and water surface), ray-traced masks
// of a synthetic swimming sequence, each frame warm-started from the previous
// frame's ground-truth pose. Compared in the same run:
//   fast  = FitMethod::kFast,  exact refraction (exact Jacobians, grid association);
//   paper = FitMethod::kPaper, the reference's per-point iterative refraction
//           (central differences, brute-force nearest samples);
// with K = 1 and 3 (track's default) bend values and with the full chain (one
// per bendable joint, the ground truth's own parameterisation). One core; times are CPU times (the
// machine may be shared). The fast/paper speed ratios are printed after the
// table.
//
//   build/bench/fit_benchmark
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "fishmocap/fit/contour_residual.h"
#include "fishmocap/fit/fit_frame.h"
#include "fishmocap/imaging/observed_contour.h"
#include "fishmocap/model/species.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/mask_renderer.h"
#include "fishmocap/synth/swim_motion.h"

namespace fishmocap {
namespace {

constexpr int kNumFrames = 8;  // fitted frames; the sequence has one more for the first warm start

// The sequence, its masks' observed contours and the models (built once).
struct Sequence {
  Scene scene;
  FishModel model;
  std::unique_ptr<FishRig> full_rig;  // one bend value per bendable chain joint (ground truth)
  std::unique_ptr<FishRig> one_rig;   // K = 1
  std::unique_ptr<FishRig> three_rig;  // K = 3
  std::unique_ptr<ContourExtractor> extractor;
  std::vector<RefractiveCamera> cameras;
  std::vector<FishPose> poses;                                  // kNumFrames + 1
  std::vector<std::vector<std::vector<Eigen::Vector2d>>> observed;  // [frame][camera]
};

const Sequence& GetSequence() {
  static const Sequence* sequence = [] {
    auto* s = new Sequence;
    const DatasetPreset& preset = FindDatasetPreset("paper-dataset-1");
    s->scene = PresetScene(preset);
    s->model = MakeSpeciesModel(preset.species);
    RigOptions full;
    full.num_bend = int(FishRig(s->model).chain().size()) - 1;
    s->full_rig = std::make_unique<FishRig>(s->model, full);
    s->one_rig = std::make_unique<FishRig>(s->model);
    RigOptions three;
    three.num_bend = 3;
    s->three_rig = std::make_unique<FishRig>(s->model, three);
    s->extractor = std::make_unique<ContourExtractor>(s->model);
    const std::array<Eigen::Vector3d, 2> bounds = s->model.Bounds();
    const double scale = preset.fish_length / (bounds[1].x() - bounds[0].x());
    SwimOptions swim;
    swim.frame_rate = preset.frame_rate;
    s->poses = GenerateSwimming(*s->full_rig, Eigen::Vector3d::Constant(scale), s->scene.tank, 1, kNumFrames + 1,
                                swim)[0].poses;
    for (int c = 0; c < int(s->scene.cameras.size()); ++c) s->cameras.push_back(s->scene.MakeRefractiveCamera(c));
    std::vector<Eigen::Vector3i> triangles;
    for (const MeshGroup& group : s->model.groups) {
      triangles.insert(triangles.end(), group.triangles.begin(), group.triangles.end());
    }
    const TankMedia media(s->scene.tank);
    s->observed.resize(kNumFrames + 1);
    for (int frame = 1; frame <= kNumFrames; ++frame) {
      TriangleMesh mesh;
      s->full_rig->PoseVertices(s->poses[frame], &mesh.vertices);
      mesh.triangles = triangles;
      MeshIntersector intersector;
      intersector.SetMeshes({mesh});
      for (const SceneCamera& camera : s->scene.cameras) {
        const RenderedMasks masks = RenderMasks(media, camera, intersector, MaskRenderOptions{});
        std::vector<uint8_t> binary(masks.fish_id.size());
        for (size_t i = 0; i < binary.size(); ++i) binary[i] = masks.fish_id[i] != 0 ? 255 : 0;
        s->observed[frame].push_back(
            AllContourPoints(ExtractObservedContours(binary.data(), masks.width, masks.height)));
      }
    }
    return s;
  }();
  return *sequence;
}

// A ground-truth pose in the parameters of `rig`: its K bend values are the
// least-squares fit of the per-joint values through the rig's bend profile
// (with K = 1, the total turning angle).
std::vector<double> PoseParams(const FishRig& rig, FishPose pose) {
  if (rig.layout().num_bend != int(pose.bend.size())) {
    const Eigen::VectorXd per_joint = Eigen::Map<const Eigen::VectorXd>(pose.bend.data(), Eigen::Index(pose.bend.size()));
    const Eigen::VectorXd bend = rig.bend_profile().colPivHouseholderQr().solve(per_joint);
    pose.bend.assign(bend.data(), bend.data() + bend.size());
  }
  return rig.layout().Pack(pose);
}

// The rig of state.range(1): 1 (K = 1), 3 (K = 3) or 0 (the full chain).
const FishRig& RigOf(const Sequence& sequence, int64_t k) {
  return k == 1 ? *sequence.one_rig : k == 3 ? *sequence.three_rig : *sequence.full_rig;
}

// state.range(0): 0 fast, 1 paper; state.range(1): K (RigOf).
void BM_FitFrame(benchmark::State& state) {
  const Sequence& sequence = GetSequence();
  const bool paper = state.range(0) != 0;
  const FishRig& rig = RigOf(sequence, state.range(1));
  FitOptions options;
  options.method = paper ? FitMethod::kPaper : FitMethod::kFast;
  options.refraction = paper ? RefractionMethod::kPaper : RefractionMethod::kExact;
  FrameFitter fitter(rig, *sequence.extractor, options);
  std::vector<ViewObservation> views(sequence.cameras.size());
  for (size_t c = 0; c < views.size(); ++c) views[c].camera = &sequence.cameras[c];
  double position_error = 0.0, iterations = 0.0;
  int frame = 0;
  for (auto _ : state) {
    state.PauseTiming();
    frame = frame % kNumFrames + 1;
    for (size_t c = 0; c < views.size(); ++c) views[c].points = sequence.observed[frame][c];
    const std::vector<double> start = PoseParams(rig, sequence.poses[frame - 1]);
    state.ResumeTiming();
    const FitResult result = fitter.Fit(views, start);
    position_error += (Eigen::Vector3d(result.params.data()) - sequence.poses[frame].root_position).norm();
    iterations += result.iterations;
  }
  const double n = double(state.iterations());
  state.counters["pos_err_mm"] = 1e3 * position_error / n;
  state.counters["iterations"] = iterations / n;
  state.counters["bend_K"] = rig.layout().num_bend;
  state.SetLabel(std::string(paper ? "paper" : "fast") + "/K=" + std::to_string(rig.layout().num_bend));
}
// fast: as many passes over the frames as fit in 2 s; paper: every frame once.
BENCHMARK(BM_FitFrame)->ArgsProduct({{0}, {1, 3, 0}})->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_FitFrame)->ArgsProduct({{1}, {1, 3, 0}})->Unit(benchmark::kMillisecond)->Iterations(kNumFrames);

// One evaluation of the stacked residual with its Jacobian (both views), and
// the contour extractions alone that it contains: the comparator's own cost is
// the difference. state.range(0): 0 residual, 1 extraction only; state.range(1): K (RigOf).
void BM_Evaluate(benchmark::State& state) {
  const Sequence& sequence = GetSequence();
  const FishRig& rig = RigOf(sequence, state.range(1));
  ContourOptions contour_options;
  contour_options.jacobian = true;
  ContourResidual residual({FishModelRef{&rig, sequence.extractor.get()}}, ComparatorOptions{}, contour_options,
                           Association::kPointToSegment);
  std::vector<ViewObservation> views;
  for (size_t c = 0; c < sequence.cameras.size(); ++c) views.push_back({&sequence.cameras[c], sequence.observed[1][c]});
  residual.SetViews(views);
  const std::vector<double> params = PoseParams(rig, sequence.poses[0]);
  std::vector<double> residuals(residual.num_residuals()), jacobian(residuals.size() * params.size());
  const double* parameter_blocks[] = {params.data()};
  double* jacobian_blocks[] = {jacobian.data()};
  ContourWorkspace workspace;
  ModelContour contour;
  for (auto _ : state) {
    if (state.range(0) == 0) {
      benchmark::DoNotOptimize(residual.Evaluate(parameter_blocks, residuals.data(), jacobian_blocks));
    } else {
      for (const RefractiveCamera& camera : sequence.cameras) {
        sequence.extractor->ExtractPosed(rig, params, camera, contour_options, &workspace, &contour);
      }
    }
    benchmark::ClobberMemory();
  }
  state.counters["residuals"] = residual.num_residuals();
  state.SetLabel(std::string(state.range(0) == 0 ? "residual+jacobian" : "extraction only") +
                 "/K=" + std::to_string(rig.layout().num_bend));
}
BENCHMARK(BM_Evaluate)->ArgsProduct({{0, 1}, {1, 3, 0}})->Unit(benchmark::kMicrosecond);

// Prints the usual table, then the fast / paper speed ratio per K.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      if (run.iterations > 0 && run.run_name.function_name == "BM_FitFrame") ms_[run.report_label] = 1e3 * run.cpu_accumulated_time / run.iterations;
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    for (const auto& [label, ms] : ms_) {
      if (label.rfind("fast/", 0) != 0) continue;
      const std::string paper = "paper/" + label.substr(5);
      if (!ms_.count(paper)) continue;
      std::printf("%s: fast %.2f ms/frame (%.0f fps), paper %.1f ms/frame, fast/paper speed ratio = %.1fx\n",
                  label.substr(5).c_str(), ms, 1e3 / ms, ms_[paper], ms_[paper] / ms);
    }
  }

 private:
  std::map<std::string, double> ms_;
};

}  // namespace
}  // namespace fishmocap

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  fishmocap::RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
