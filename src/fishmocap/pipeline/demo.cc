#include "fishmocap/pipeline/demo.h"

#include <algorithm>
#include <iomanip>
#include <numeric>
#include <optional>
#include <random>

#include "fishmocap/pipeline/evaluate.h"
#include "fishmocap/pipeline/synth_dataset.h"
#include "fishmocap/pipeline/track_run.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/timer.h"

namespace fishmocap {
namespace {

// Mean of a list (0 when empty).
double Summarise(const std::vector<double>& values) {
  return values.empty() ? 0.0 : std::accumulate(values.begin(), values.end(), 0.0) / values.size();
}

}  // namespace

Scene DefaultScene() { return PresetScene(FindDatasetPreset("paper-dataset-1")); }

void RunDemo(std::ostream& out, const std::filesystem::path& work_dir) {
  const Scene scene = DefaultScene();
  out << DescribeScene(scene) << "\n";
  constexpr int kPoints = 20000;
  std::mt19937_64 random(1);
  const Eigen::AlignedBox3d water = scene.tank.WaterVolume();
  std::vector<Eigen::Vector3d> points(kPoints);
  for (Eigen::Vector3d& point : points) {
    for (int i = 0; i < 3; ++i) {
      point(i) = std::uniform_real_distribution<double>(water.min()(i), water.max()(i))(random);
    }
  }
  out << "Projection of " << kPoints << " random points in the water: how far each model's\n"
      << "pixel lands from the exact refraction, and how fast it runs (all points in one\n"
      << "call; exact and none in SIMD lanes, " << RefractiveCamera::BatchInstructionSet() << ").\n\n";
  out << std::left << std::setw(8) << "camera" << std::setw(8) << "method" << std::right << std::setw(10) << "visible"
      << std::setw(14) << "mean px" << std::setw(14) << "max px" << std::setw(14) << "points/s\n";
  for (int index = 0; index < static_cast<int>(scene.cameras.size()); ++index) {
    const RefractiveCamera camera = scene.MakeRefractiveCamera(index);
    std::vector<Eigen::Vector2d> exact(kPoints);
    std::vector<bool> exact_ok(kPoints);
    for (int i = 0; i < kPoints; ++i) {
      exact_ok[i] = camera.Project(points[i], RefractionMethod::kExact, &exact[i]) == Visibility::kOk;
    }
    for (RefractionMethod method : {RefractionMethod::kExact, RefractionMethod::kPaper, RefractionMethod::kNone}) {
      int visible = 0, compared = 0;
      double sum = 0.0, max = 0.0;
      std::vector<Eigen::Vector2d> pixels(kPoints);
      std::vector<Visibility> visibility(kPoints);
      double seconds = 1e300;  // the fastest of three runs, all points in one call
      for (int run = 0; run < 3; ++run) {
        Timer timer;
        camera.ProjectPoints(points.data(), kPoints, method, pixels.data(), visibility.data());
        seconds = std::min(seconds, timer.ElapsedSeconds());
      }
      for (int i = 0; i < kPoints; ++i) {
        const bool ok = visibility[i] == Visibility::kOk;
        visible += ok;
        if (ok && exact_ok[i]) {
          const double error = (pixels[i] - exact[i]).norm();
          sum += error;
          max = std::max(max, error);
          ++compared;
        }
      }
      out << std::left << std::setw(8) << scene.cameras[index].name << std::setw(8) << RefractionMethodName(method)
          << std::right << std::setw(10) << visible << std::setw(14) << std::setprecision(4) << std::scientific
          << (compared ? sum / compared : 0.0) << std::setw(14) << max << std::setw(13) << std::fixed
          << std::setprecision(0) << kPoints / seconds << "\n";
    }
  }
  // Synthesise, capture, evaluate.
  std::filesystem::path dir = work_dir;
  std::optional<std::filesystem::path> temporary;
  if (dir.empty()) {
    std::string pattern = (std::filesystem::temp_directory_path() / "fishmocap_demo_XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) FISHMOCAP_THROW("cannot create a temporary folder for the demo");
    dir = pattern;
    temporary = dir;
  }
  SynthOptions synth;
  synth.preset = "paper-dataset-1-small";
  synth.video = true;
  synth.quiet = true;
  const SynthSummary dataset = WriteSyntheticDataset(synth, dir / "dataset");
  out << "\nSynthesised " << synth.preset << ": " << dataset.num_frames << " frames, " << dataset.num_cameras
      << " cameras, ray-traced photo-like H.264 videos, masks and ground truth (" << std::setprecision(1) << std::fixed
      << dataset.seconds << " s).\nTracking it with the female molly model, " << kDefaultBendCount
      << " bend parameters (the default):\n\n";
  struct Run {
    const char* label;
    const char* input;  // "video" or "masks"
    const char* refraction;
  };
  const std::vector<Run> runs = {
      {"video, exact", "video", "exact"}, {"video, none", "video", "none"}, {"clean masks, exact", "masks", "exact"}};
  std::vector<EvaluationResult> results;
  std::vector<double> fps;
  for (const Run& run : runs) {
    TrackOptions track;
    // A coarse initialisation database (1,404 entries), built by each run: the
    // demo initialises once per run.
    track.tracking.fish.init_database.yaw_step_deg = track.tracking.fish.init_database.pitch_step_deg = 10.0;
    track.inputs.scene = dir / "dataset" / "scene.json";
    track.inputs.model = (dir / "dataset" / "model.glb").string();
    for (const char* camera : {"front", "top"}) {
      if (std::string(run.input) == "video") {
        track.inputs.videos.emplace_back(camera, dir / "dataset" / "video" / (std::string(camera) + ".mp4"));
      } else {
        track.inputs.masks.emplace_back(camera, dir / "dataset" / "masks" / camera);
      }
    }
    // The preset's fish-free leading frames: too short a clip for a median
    // over the whole recording.
    track.segmentation.empty_leading_frames = FindDatasetPreset(synth.preset).empty_leading_frames;
    track.fit.refraction = ParseRefractionMethod(run.refraction);
    track.fit.comparator.loss = AutomaticLoss(track);  // track's defaults, as the command gives them
    track.fit.size_uncertainty = AutomaticSizeUncertainty(track);
    track.outputs.quiet = true;
    if (&run == &runs.front()) track.outputs.overlay = dir / "overlay";
    const std::filesystem::path result = dir / (std::string("track_") + run.input + "_" + run.refraction);
    const TrackSummary summary = RunTrack(track, result);
    results.push_back(Evaluate(dir / "dataset", result));
    results.back().label = run.label;
    fps.push_back(summary.num_frames / std::max(summary.total_seconds, 1e-9));
  }
  PrintEvaluation(results, out);
  out << "\nend to end (decode, segment, fit, write; initialisation included): " << std::setprecision(1) << fps[0]
      << " frames/s from video with exact refraction\n";
  const double exact = Summarise(results[0].position_mm), none = Summarise(results[1].position_mm);
  out << "refraction compensation cuts the mean position error by " << std::setprecision(0)
      << 100.0 * (1.0 - exact / none) << " % (" << std::setprecision(3) << none << " -> " << exact << " mm)\n";
  if (!temporary) out << "overlay videos of the exact run: " << (dir / "overlay").string() << "/{front,top}.mp4\n";
  if (temporary) {
    std::error_code ignored;
    std::filesystem::remove_all(*temporary, ignored);
  } else {
    out << "files in " << dir.string() << "\n";
  }
}

}  // namespace fishmocap
