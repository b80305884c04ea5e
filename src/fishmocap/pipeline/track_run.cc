#include "fishmocap/pipeline/track_run.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>

#include <nlohmann/json.hpp>

#include "fishmocap/fit/observed_contour.h"
#include "fishmocap/geometry/ray.h"
#include "fishmocap/imaging/image_io.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/model/model_info.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/track/kalman.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"
#include "fishmocap/util/progress.h"
#include "fishmocap/util/timer.h"

namespace fishmocap {
namespace {

constexpr double kDegrees = M_PI / 180.0;

std::vector<std::filesystem::path> MaskFiles(const std::string& camera, const std::filesystem::path& dir) {
  if (!std::filesystem::is_directory(dir)) FISHMOCAP_THROW("--masks " << camera << "=" << dir.string() << ": no such folder");
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    std::string extension = entry.path().extension().string();
    std::transform(extension.begin(), extension.end(), extension.begin(), ::tolower);
    if (entry.is_regular_file() && (extension == ".png" || extension == ".pgm" || extension == ".tif" ||
                                    extension == ".tiff" || extension == ".jpg" || extension == ".jpeg" ||
                                    extension == ".bmp")) {
      files.push_back(entry.path());
    }
  }
  if (files.empty()) FISHMOCAP_THROW("--masks " << camera << "=" << dir.string() << ": no mask images in the folder");
  std::sort(files.begin(), files.end());
  return files;
}

struct View {
  std::string name;
  RefractiveCamera camera;
  std::vector<std::filesystem::path> files;
};

// The outer contour of the largest blob of one view's mask, or nothing.
struct Observation {
  std::vector<Eigen::Vector2d> points;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
};

Observation Observe(const View& view, int frame) {
  const Image8 mask = ReadImage(view.files[frame], 1);
  const PinholeCamera& pinhole = view.camera.pinhole();
  if (mask.width != pinhole.width() || mask.height != pinhole.height()) {
    FISHMOCAP_THROW(view.files[frame].string() << ": the mask is " << mask.width << "x" << mask.height << ", camera '"
                                               << view.name << "' is " << pinhole.width() << "x" << pinhole.height());
  }
  Observation observation;
  const std::vector<ObservedBlob> blobs = ExtractObservedContours(mask.data.data(), mask.width, mask.height);
  if (blobs.empty()) return observation;
  observation.points = blobs.front().points;
  for (const Eigen::Vector2d& p : observation.points) observation.centroid += p;
  observation.centroid /= observation.points.size();
  return observation;
}

// Reference section 4.5: the refracted centroid rays of all views meet near
// the fish; with one view, the ray's point closest to the middle of the tank.
std::optional<Eigen::Vector3d> InitialPosition(const std::vector<View>& views, const std::vector<Observation>& observed,
                                               const Tank& tank) {
  std::vector<Ray3d> rays;
  for (size_t v = 0; v < views.size(); ++v) {
    if (observed[v].points.empty()) continue;
    Ray3d ray;
    if (views[v].camera.BackProject(observed[v].centroid, RefractionMethod::kExact, &ray) == Visibility::kOk) {
      rays.push_back(ray);
    }
  }
  if (rays.empty()) return std::nullopt;
  const Eigen::AlignedBox3d water = tank.WaterVolume();
  Eigen::Vector3d point = water.center();
  const bool intersected =
      rays.size() >= 2 && IntersectRaysLeastSquares(rays.data(), static_cast<int>(rays.size()), &point);
  if (!intersected) point = rays[0].At(std::max(0.0, (water.center() - rays[0].origin).dot(rays[0].direction)));
  // Inside the water, 2 mm from the faces.
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(0.002);
  return point.cwiseMax(water.min() + margin).cwiseMin(water.max() - margin);
}

// The per-frame fitting logic, shared by the size pre-pass and the main pass.
class Tracker {
 public:
  Tracker(const TrackOptions& options, const FishRig& rig, const ContourExtractor& extractor, const FitOptions& fit,
          const Tank& tank)
      : options_(options), rig_(rig), fitter_(rig, extractor, fit), tank_(tank), filter_(FilterOptions(options, rig)) {}

  // Fits one frame; returns nullopt when no view shows the fish and there is
  // no track yet.
  struct Frame {
    std::vector<double> params;
    FitResult fit;
    std::string status;
  };
  std::optional<Frame> Step(const std::vector<View>& views, const std::vector<Observation>& observed,
                            const std::vector<double>& defaults) {
    std::vector<ViewObservation> fit_views;
    for (size_t v = 0; v < views.size(); ++v) {
      if (!observed[v].points.empty()) fit_views.push_back({&views[v].camera, observed[v].points});
    }
    if (fit_views.empty()) {
      if (!filter_.initialized()) return std::nullopt;
      filter_.Step(nullptr);
      return Frame{filter_.Current(), FitResult{}, "no_silhouette"};
    }
    Frame frame;
    if (filter_.initialized()) {
      frame.fit = fitter_.Fit(fit_views, filter_.PredictNext());
      frame.status = "ok";
      if (!Trusted(frame.fit)) {
        frame.fit = Initialise(views, observed, fit_views, defaults);
        frame.status = Trusted(frame.fit) ? "reinitialised" : "lost";
      }
      const bool trusted = frame.status != "lost";
      filter_.Step(trusted ? &frame.fit.params : nullptr);
      frame.params = trusted ? frame.fit.params : filter_.Current();
      return frame;
    }
    frame.fit = Initialise(views, observed, fit_views, defaults);
    if (!Trusted(frame.fit)) return Frame{frame.fit.params, frame.fit, "lost"};
    frame.status = "ok";
    filter_.Initialize(frame.fit.params);
    frame.params = frame.fit.params;
    return frame;
  }

  const ConstantVelocityFilter& filter() const { return filter_; }

 private:
  static ConstantVelocityOptions FilterOptions(const TrackOptions& options, const FishRig& rig) {
    const PoseLayout& layout = rig.layout();
    ConstantVelocityOptions filter;
    filter.frame_interval = 1.0 / options.frame_rate;
    for (int i = 0; i < layout.Size(); ++i) {
      const bool position = i < PoseLayout::kYaw, angle = i >= PoseLayout::kYaw && i < PoseLayout::kBend;
      const bool scale = i >= layout.ScaleIndex();
      filter.process_noise.push_back(position ? options.position_process_noise
                                     : angle  ? options.angle_process_noise
                                     : scale  ? 1e-9
                                              : options.bend_process_noise);
      filter.measurement_noise.push_back(position ? options.position_measurement_noise
                                         : angle  ? options.angle_measurement_noise
                                         : scale  ? 1e-6
                                                  : options.bend_measurement_noise);
    }
    return filter;
  }

  bool Trusted(const FitResult& fit) const {
    return fit.status != FitStatus::kNoSilhouette && fit.rms_px <= options_.lost_rms_px;
  }

  // Position from the centroid rays, then the fits from the database's
  // candidates, or else the best of a yaw × pitch grid of short fits, refined
  // by a full fit (TrackOptions).
  FitResult Initialise(const std::vector<View>& views, const std::vector<Observation>& observed,
                       const std::vector<ViewObservation>& fit_views, const std::vector<double>& defaults) {
    const std::optional<Eigen::Vector3d> position = InitialPosition(views, observed, tank_);
    FitResult best;
    best.rms_px = std::numeric_limits<double>::infinity();
    if (!position) return best;
    if (options_.init_candidates > 0) {
      std::vector<const RefractiveCamera*> cameras;
      for (const View& view : views) cameras.push_back(&view.camera);
      const auto& database = options_.built_init_database;
      if (!database || database->cameras() != cameras || database->layout().Size() != rig_.layout().Size()) {
        Timer build;
        const Eigen::Vector3d scale(defaults.data() + rig_.layout().ScaleIndex());
        if (options_.init_database_cache.empty()) {
          options_.built_init_database = std::make_shared<const InitialisationDatabase>(
              rig_, fitter_.extractor(), cameras, tank_.WaterVolume().center(), scale, options_.init_database);
        } else {
          options_.built_init_database = InitialisationDatabase::BuildOrLoad(
              rig_, fitter_.extractor(), cameras, tank_.WaterVolume().center(), scale, options_.init_database,
              options_.init_database_cache);
        }
        LogInfo("initialisation database: {} entries in {:.1f} s", options_.built_init_database->num_entries(),
                build.ElapsedSeconds());
      }
      best = FitFromDatabase(*options_.built_init_database, fit_views, *position, defaults, options_.init_candidates,
                             options_.init_candidate_separation_deg * kDegrees, &fitter_);
      if (Trusted(best)) return best;
    }
    std::vector<double> start = defaults;
    for (int k = 0; k < 3; ++k) start[k] = (*position)(k);
    for (double pitch = -60.0; pitch <= 60.0 + 1e-9; pitch += options_.init_pitch_step_deg) {
      for (double yaw = 0.0; yaw < 360.0 - 1e-9; yaw += options_.init_yaw_step_deg) {
        start[PoseLayout::kYaw] = yaw * kDegrees;
        start[PoseLayout::kPitch] = pitch * kDegrees;
        const FitResult candidate = fitter_.Fit(fit_views, start);
        if (candidate.status != FitStatus::kNoSilhouette && candidate.rms_px < best.rms_px) best = candidate;
      }
    }
    if (best.params.empty()) return best;
    return fitter_.Fit(fit_views, best.params);
  }

  const TrackOptions& options_;
  const FishRig& rig_;
  FrameFitter fitter_;
  Tank tank_;
  ConstantVelocityFilter filter_;
};

}  // namespace

void TrackOptions::Check() const {
  FISHMOCAP_CHECK(!masks.empty()) << "at least one --masks CAM=DIR";
  FISHMOCAP_CHECK(bend_params >= 0) << "--bend-params must be >= 0";
  FISHMOCAP_CHECK(estimate_size >= 0) << "--estimate-size must be >= 0";
  FISHMOCAP_CHECK(first_frame >= 0 && (last_frame < 0 || last_frame > first_frame)) << "--frames A:B needs 0 <= A < B";
  FISHMOCAP_CHECK(lost_rms_px > 0 && init_yaw_step_deg > 0 && init_pitch_step_deg > 0 && frame_rate > 0);
  FISHMOCAP_CHECK(init_candidates >= 0 && init_candidate_separation_deg >= 0)
      << "initialisation: candidates and their separation must be >= 0";
  init_database.Check();
  fit.Check();
}

TrackSummary RunTrack(const TrackOptions& options, const std::filesystem::path& out_dir) {
  options.Check();
  Timer total;
  const Scene scene = ReadScene(options.scene);
  GltfReadOptions read;
  read.axes.forward = options.model_forward;
  read.axes.up = options.model_up;
  const FishModel model = LoadModel(options.model, read);
  RigOptions rig_options;
  rig_options.num_bend = options.bend_params;
  const FishRig rig(model, rig_options);
  const ContourExtractor extractor(model);
  std::vector<View> views;
  for (const auto& [name, dir] : options.masks) {
    views.push_back({name, scene.MakeRefractiveCamera(scene.CameraIndex(name)), MaskFiles(name, dir)});
  }
  size_t num_files = views.front().files.size();
  for (const View& view : views) {
    if (view.files.size() != num_files) {
      LogWarning("cameras have different numbers of masks ({} has {}); using the common {} frames", view.name,
                 view.files.size(), std::min(num_files, view.files.size()));
    }
    num_files = std::min(num_files, view.files.size());
  }
  const int last = options.last_frame < 0 ? static_cast<int>(num_files) : std::min<int>(options.last_frame, num_files);
  FISHMOCAP_CHECK(options.first_frame < last) << "--frames: no frame in range (the masks have " << num_files << ")";
  std::vector<double> defaults(rig.layout().Size(), 0.0);
  for (int k = 0; k < 3; ++k) defaults[rig.layout().ScaleIndex() + k] = 1.0;

  TrackSummary summary;
  Timer stage;
  auto observe_all = [&](int frame) {
    stage.Restart();
    std::vector<Observation> observed;
    for (const View& view : views) observed.push_back(Observe(view, frame));
    summary.read_seconds += stage.ElapsedSeconds();
    return observed;
  };

  // Size pre-pass (reference 4.6): fit the scale with the pose over the first
  // frames and average it.
  if (options.estimate_size > 0) {
    FitOptions fit = options.fit;
    fit.fit_scale = true;
    Tracker tracker(options, rig, extractor, fit, scene.tank);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int used = 0;
    const int end = std::min(last, options.first_frame + options.estimate_size);
    Progress progress("size frames", end - options.first_frame, options.quiet);
    for (int frame = options.first_frame; frame < end; ++frame) {
      const std::vector<Observation> observed = observe_all(frame);
      stage.Restart();
      const auto result = tracker.Step(views, observed, defaults);
      summary.fit_seconds += stage.ElapsedSeconds();
      if (result && (result->status == "ok" || result->status == "reinitialised")) {
        sum += Eigen::Map<const Eigen::Vector3d>(result->params.data() + rig.layout().ScaleIndex());
        ++used;
      }
      progress.Advance();
    }
    progress.Finish();
    if (used > 0) summary.scale = sum / used;
    LogInfo("estimated scale {:.4f} {:.4f} {:.4f} from {} frames", summary.scale.x(), summary.scale.y(),
            summary.scale.z(), used);
    for (int k = 0; k < 3; ++k) defaults[rig.layout().ScaleIndex() + k] = summary.scale(k);
  }

  Tracker tracker(options, rig, extractor, options.fit, scene.tank);
  std::vector<FishFrameParams> rows;
  std::vector<int> filtered_frames;  // frames that stepped the filter, in order
  Progress progress("frames", last - options.first_frame, options.quiet);
  for (int frame = options.first_frame; frame < last; ++frame) {
    const std::vector<Observation> observed = observe_all(frame);
    stage.Restart();
    const auto result = tracker.Step(views, observed, defaults);
    summary.fit_seconds += stage.ElapsedSeconds();
    ++summary.num_frames;
    progress.Advance();
    if (!result) {
      ++summary.num_no_silhouette;
      continue;
    }
    summary.num_ok += result->status == "ok";
    summary.num_reinitialised += result->status == "reinitialised";
    summary.num_lost += result->status == "lost";
    summary.num_no_silhouette += result->status == "no_silhouette";
    if (tracker.filter().initialized()) filtered_frames.push_back(frame);
    if (result->params.empty()) continue;
    rows.push_back({frame, 0, rig.layout().Unpack(result->params), result->fit.rms_px, result->fit.iterations,
                    result->status});
  }
  progress.Finish();
  if (options.smooth && tracker.filter().initialized()) {
    const std::vector<std::vector<double>> smoothed = tracker.filter().Smooth();
    std::map<int, size_t> index_of;
    for (size_t i = 0; i < filtered_frames.size() && i < smoothed.size(); ++i) index_of[filtered_frames[i]] = i;
    for (FishFrameParams& row : rows) {
      const auto found = index_of.find(row.frame);
      if (found != index_of.end()) row.pose = rig.layout().Unpack(smoothed[found->second]);
    }
  }
  std::error_code error;
  std::filesystem::create_directories(out_dir, error);
  if (error) FISHMOCAP_THROW(out_dir.string() << ": cannot create the output folder (" << error.message() << ")");
  WriteParamsCsv(out_dir / "params.csv", rows);
  std::vector<JointPosition> joints;
  for (const FishFrameParams& row : rows) {
    const std::vector<Eigen::Vector3d> positions = rig.JointPositions(row.pose);
    for (size_t j = 0; j < positions.size(); ++j) joints.push_back({row.frame, row.fish, model.joints[j].name, positions[j]});
  }
  WriteJointsCsv(out_dir / "joints.csv", joints);
  summary.total_seconds = total.ElapsedSeconds();

  nlohmann::json json;
  json["format"] = "fishmocap-summary/1";
  json["settings"] = {{"scene", options.scene.string()},
                      {"refraction", RefractionMethodName(options.fit.refraction)},
                      {"method", FitMethodName(options.fit.method)},
                      {"bend_params", options.bend_params},
                      {"estimate_size", options.estimate_size},
                      {"smooth", options.smooth},
                      {"frames", {options.first_frame, last}},
                      {"cameras", nlohmann::json::array()}};
  for (const View& view : views) json["settings"]["cameras"].push_back(view.name);
  json["model"] = {{"name", model.name}, {"source", options.model}, {"vertices", model.vertices.size()},
                   {"joints", model.joints.size()},
                   {"scale", {summary.scale.x(), summary.scale.y(), summary.scale.z()}}};
  json["timings_s"] = {{"read_and_segment", summary.read_seconds}, {"fit", summary.fit_seconds},
                       {"total", summary.total_seconds}};
  json["frames_per_status"] = {{"ok", summary.num_ok},
                               {"reinitialised", summary.num_reinitialised},
                               {"lost", summary.num_lost},
                               {"no_silhouette", summary.num_no_silhouette}};
  json["frames"] = summary.num_frames;
  std::ofstream stream(out_dir / "summary.json");
  if (!(stream << json.dump(2) << "\n")) FISHMOCAP_THROW((out_dir / "summary.json").string() << ": cannot write");
  return summary;
}

}  // namespace fishmocap
