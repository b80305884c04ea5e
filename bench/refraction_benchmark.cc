// Refractive projection speed: points per second on one core for the exact,
// paper and none models on the same points of the default scene, one point per
// call (Project) and all points in one call (ProjectPoints, which runs exact
// and none in SIMD lanes), and the ratio exact / paper measured in the same run.
//
//   build/bench/refraction_benchmark
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "fishmocap/pipeline/demo.h"

namespace fishmocap {
namespace {

constexpr int kNumPoints = 4096;

// Points spread over the water volume of the default scene.
const std::vector<Eigen::Vector3d>& Points() {
  static const std::vector<Eigen::Vector3d> points = [] {
    const Eigen::AlignedBox3d water = DefaultScene().tank.WaterVolume();
    std::mt19937_64 random(7);
    std::vector<Eigen::Vector3d> result(kNumPoints);
    for (Eigen::Vector3d& point : result) {
      for (int i = 0; i < 3; ++i) {
        point(i) = std::uniform_real_distribution<double>(water.min()(i), water.max()(i))(random);
      }
    }
    return result;
  }();
  return points;
}

// state.range(0): camera index (0 front window, 1 water surface);
// state.range(1): RefractionMethod; state.range(2): with the Jacobian.
void BM_Project(benchmark::State& state) {
  const Scene scene = DefaultScene();
  const RefractiveCamera camera = scene.MakeRefractiveCamera(static_cast<int>(state.range(0)));
  const auto method = static_cast<RefractionMethod>(state.range(1));
  const bool with_jacobian = state.range(2) != 0;
  const std::vector<Eigen::Vector3d>& points = Points();
  Eigen::Vector2d pixel;
  Eigen::Matrix<double, 2, 3> jacobian;
  for (auto _ : state) {
    for (const Eigen::Vector3d& point : points) {
      const Visibility visibility = with_jacobian ? camera.ProjectWithJacobian(point, method, &pixel, &jacobian)
                                                  : camera.Project(point, method, &pixel);
      benchmark::DoNotOptimize(visibility);
      benchmark::DoNotOptimize(pixel);
    }
  }
  state.SetItemsProcessed(state.iterations() * points.size());
  state.SetLabel(scene.cameras[state.range(0)].name + "/" + RefractionMethodName(method) +
                 (with_jacobian ? "+jacobian" : "") + "/point");
}

// state.range(0): camera index; state.range(1): RefractionMethod.
void BM_ProjectPoints(benchmark::State& state) {
  const Scene scene = DefaultScene();
  const RefractiveCamera camera = scene.MakeRefractiveCamera(static_cast<int>(state.range(0)));
  const auto method = static_cast<RefractionMethod>(state.range(1));
  const std::vector<Eigen::Vector3d>& points = Points();
  std::vector<Eigen::Vector2d> pixels(points.size());
  std::vector<Visibility> visibility(points.size());
  for (auto _ : state) {
    camera.ProjectPoints(points.data(), int(points.size()), method, pixels.data(), visibility.data());
    benchmark::DoNotOptimize(pixels.data());
    benchmark::DoNotOptimize(visibility.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * points.size());
  state.SetLabel(scene.cameras[state.range(0)].name + "/" + RefractionMethodName(method) + "/batch");
}

// state.range(0): camera index. The analytic Jacobians of ProjectionJacobians
// for all points in one call (exact model).
void BM_ProjectionJacobians(benchmark::State& state) {
  const Scene scene = DefaultScene();
  const RefractiveCamera camera = scene.MakeRefractiveCamera(static_cast<int>(state.range(0)));
  const std::vector<Eigen::Vector3d>& points = Points();
  std::vector<Eigen::Matrix<double, 2, 3>> jacobians(points.size());
  for (auto _ : state) {
    camera.ProjectionJacobians(points.data(), int(points.size()), RefractionMethod::kExact, jacobians.data());
    benchmark::DoNotOptimize(jacobians.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * points.size());
  state.SetLabel(scene.cameras[state.range(0)].name + "/exact jacobian/batch");
}
BENCHMARK(BM_ProjectionJacobians)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

BENCHMARK(BM_ProjectPoints)
    ->ArgsProduct({{0, 1},
                   {static_cast<int>(RefractionMethod::kExact), static_cast<int>(RefractionMethod::kPaper),
                    static_cast<int>(RefractionMethod::kNone)}})
    ->Unit(benchmark::kMicrosecond);

BENCHMARK(BM_Project)
    ->ArgsProduct({{0, 1},
                   {static_cast<int>(RefractionMethod::kExact), static_cast<int>(RefractionMethod::kPaper),
                    static_cast<int>(RefractionMethod::kNone)},
                   {0}})
    ->Args({0, static_cast<int>(RefractionMethod::kExact), 1})
    ->Args({1, static_cast<int>(RefractionMethod::kExact), 1})
    ->Unit(benchmark::kMicrosecond);

// Prints the usual table, then the exact / paper speed ratio per camera.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      const auto rate = run.counters.find("items_per_second");
      if (rate != run.counters.end()) rates_[run.report_label] = rate->second.value;
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    for (const char* camera : {"front", "top"}) {
      for (const char* call : {"batch", "point"}) {
        const std::string exact = std::string(camera) + "/exact/" + call;
        const std::string paper = std::string(camera) + "/paper/" + call;
        if (rates_.count(exact) && rates_.count(paper)) {
          std::printf("%s, %s: exact %.2f M points/s, paper %.2f M points/s, exact/paper = %.1fx\n", camera, call,
                      rates_[exact] / 1e6, rates_[paper] / 1e6, rates_[exact] / rates_[paper]);
        }
      }
    }
  }

 private:
  std::map<std::string, double> rates_;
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
