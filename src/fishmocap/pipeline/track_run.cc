#include "fishmocap/pipeline/track_run.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <future>
#include <map>
#include <optional>

#include <nlohmann/json.hpp>

#include "fishmocap/imaging/blob_association.h"
#include "fishmocap/imaging/observed_contour.h"
#include "fishmocap/io/overlay_video.h"
#include "fishmocap/pipeline/view_input.h"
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
// Blobs smaller than this fraction of the smallest expected fish silhouette in
// a view (MinimumBlobArea) are segmentation noise.
constexpr double kMinimumBlobFraction = 0.25;

// One camera of the run.
struct View {
  std::string name;
  RefractiveCamera camera;
  std::unique_ptr<ViewInput> input;
};

// The outer contour of the fish's blob in one view, or nothing.
struct Observation {
  std::vector<Eigen::Vector2d> points;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
};

Observation ObservationOf(const ObservedBlob& blob) {
  Observation observation;
  observation.points = blob.points;
  for (const Eigen::Vector2d& p : observation.points) observation.centroid += p;
  if (!observation.points.empty()) observation.centroid /= observation.points.size();
  return observation;
}

// Model extents (metres, at scale 1): the longest side of its bounding box
// and the area of the smallest cross-section of the box (seen end-on).
struct ModelSize {
  double length = 0.0;
  double smallest_section = 0.0;
};

ModelSize MeasureModel(const FishModel& model) {
  Eigen::AlignedBox3d box;
  for (const Vertex& vertex : model.vertices) box.extend(vertex.position);
  Eigen::Vector3d sides = box.sizes();
  std::sort(sides.data(), sides.data() + 3);
  return {sides(2), sides(0) * sides(1)};
}

// The smallest blob area (pixels) to keep in a view: `fraction` of the fish
// seen end-on, as an ellipse, at the water's farthest corner from the camera.
int MinimumBlobArea(const RefractiveCamera& camera, const Tank& tank, const ModelSize& size, double scale,
                    double fraction) {
  const Eigen::AlignedBox3d water = tank.WaterVolume();
  double farthest = 0.0;
  for (int corner = 0; corner < 8; ++corner) {
    farthest = std::max(farthest, (water.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner)) -
                                   camera.center_in_world())
                                      .norm());
  }
  const double pixels_per_metre = camera.pinhole().fx() / farthest;
  const double area = M_PI / 4.0 * size.smallest_section * scale * scale * pixels_per_metre * pixels_per_metre;
  return std::max(4, static_cast<int>(fraction * area));
}

// The nearest point inside the water, 2 mm from its faces.
Eigen::Vector3d InsideWater(const Eigen::Vector3d& point, const Tank& tank) {
  const Eigen::AlignedBox3d water = tank.WaterVolume();
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(0.002);
  return point.cwiseMax(water.min() + margin).cwiseMin(water.max() - margin);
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
  return InsideWater(point, tank);
}

// The per-frame fitting logic, shared by the size pre-pass and the main pass.
class Tracker {
 public:
  // `database`: the run's initialisation database, shared by its trackers
  // (built at the first initialisation that needs it).
  Tracker(const TrackOptions& options, const FishRig& rig, const ContourExtractor& extractor, const FitOptions& fit,
          const Tank& tank, std::shared_ptr<const InitialisationDatabase>* database)
      : options_(options), rig_(rig), fitter_(rig, extractor, fit), tank_(tank), filter_(FilterOptions(options, rig)),
        database_(database) {}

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
      return Coast("no_silhouette");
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

  // A frame without any input: the filter's prediction, with `status`.
  Frame Coast(const std::string& status) {
    filter_.Step(nullptr);
    return Frame{filter_.Current(), FitResult{}, status};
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
    const bool trusted = fit.status != FitStatus::kNoSilhouette && fit.model_median_px <= options_.lost_distance_px;
    if (!trusted) LogDebug("fit not trusted ({} px allowed): {}", options_.lost_distance_px, fit.BriefReport());
    return trusted;
  }

  // Position from the centroid rays, then the fits from the database's
  // candidates; without a database (init_candidates 0), the best of a yaw ×
  // pitch grid of short fits, refined by a full fit (TrackOptions).
  FitResult Initialise(const std::vector<View>& views, const std::vector<Observation>& observed,
                       const std::vector<ViewObservation>& fit_views, const std::vector<double>& defaults) {
    const std::optional<Eigen::Vector3d> position = InitialPosition(views, observed, tank_);
    FitResult best;
    best.rms_px = std::numeric_limits<double>::infinity();
    if (!position) return best;
    if (options_.init_candidates > 0) {
      std::vector<const RefractiveCamera*> cameras;
      for (const View& view : views) cameras.push_back(&view.camera);
      std::shared_ptr<const InitialisationDatabase>& database = *database_;
      if (!database || database->cameras() != cameras || database->layout().Size() != rig_.layout().Size()) {
        Timer build;
        const Eigen::Vector3d scale(defaults.data() + rig_.layout().ScaleIndex());
        // The database renders the groups that the fit compares.
        InitialisationDatabaseOptions database_options = options_.init_database;
        database_options.groups = options_.fit.groups;
        if (options_.init_database_cache.empty()) {
          database = std::make_shared<const InitialisationDatabase>(
              rig_, fitter_.extractor(), cameras, tank_.WaterVolume().center(), scale, database_options);
        } else {
          database = InitialisationDatabase::BuildOrLoad(rig_, fitter_.extractor(), cameras,
                                                         tank_.WaterVolume().center(), scale, database_options,
                                                         options_.init_database_cache);
        }
        LogInfo("initialisation database: {} entries in {:.1f} s", database->num_entries(),
                build.ElapsedSeconds());
      }
      // The database covers every orientation: when none of its candidates
      // fits, the observation (not the start) is at fault, and a grid of
      // starts would cost seconds for nothing.
      return FitFromDatabase(*database, fit_views, *position, defaults, options_.init_candidates,
                             options_.init_candidate_separation_deg * kDegrees, &fitter_);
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
  std::shared_ptr<const InitialisationDatabase>* database_;
};

// Fish that the association reports in a frame, at most: other fish in view
// are told apart from the one the track follows (FollowedBlobs) instead of
// taking its place when their blobs are larger.
constexpr int kMaxAssociatedFish = 8;

}  // namespace

void TrackOptions::Check() const {
  FISHMOCAP_CHECK(!masks.empty() || !videos.empty() || !images.empty())
      << "at least one view: --masks, --video or --images CAM=…";
  FISHMOCAP_CHECK(bend_params >= 0) << "--bend-params must be >= 0";
  FISHMOCAP_CHECK(estimate_size >= 0) << "--estimate-size must be >= 0";
  FISHMOCAP_CHECK(first_frame >= 0 && (last_frame < 0 || last_frame > first_frame)) << "--frames A:B needs 0 <= A < B";
  FISHMOCAP_CHECK(lost_distance_px > 0 && init_yaw_step_deg > 0 && init_pitch_step_deg > 0 && frame_rate > 0);
  FISHMOCAP_CHECK(empty_leading_frames >= 0) << "--empty-frames must be >= 0";
  FISHMOCAP_CHECK(empty_leading_frames > 0 || background_samples >= 3)
      << "--background-samples must be >= 3";
  segmentation.Check();
  FISHMOCAP_CHECK(init_candidates >= 0 && init_candidate_separation_deg >= 0)
      << "initialisation: candidates and their separation must be >= 0";
  init_database.Check();
  fit.Check();
}

RobustLoss AutomaticLoss(const TrackOptions& options) {
  return options.videos.empty() && options.images.empty() ? RobustLoss::kNone : RobustLoss::kCauchy;
}

std::vector<std::string> FinGroups(const FishModel& model, const std::vector<std::string>& groups) {
  std::vector<const MeshGroup*> contour;
  for (const MeshGroup& group : model.groups) {
    const bool in_contour =
        groups.empty() ? group.enabled : std::find(groups.begin(), groups.end(), group.name) != groups.end();
    if (in_contour) contour.push_back(&group);
  }
  const auto body = std::max_element(contour.begin(), contour.end(), [](const MeshGroup* a, const MeshGroup* b) {
    return a->triangles.size() < b->triangles.size();
  });
  std::vector<std::string> fins;
  for (auto it = contour.begin(); it != contour.end(); ++it) {
    if (it != body) fins.push_back((*it)->name);
  }
  return fins;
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
  const ModelSize model_size = MeasureModel(model);
  for (const auto& [flag, names] : {std::pair{"--groups", &options.fit.groups},
                                     std::pair{"--optional-groups", &options.fit.optional_groups}}) {
    for (const std::string& name : *names) {
      if (model.FindGroup(name) >= 0) continue;
      std::string groups;
      for (const MeshGroup& group : model.groups) groups += (groups.empty() ? "" : ", ") + group.name;
      FISHMOCAP_THROW(flag << ": the model " << options.model << " has no mesh group '" << name << "' (it has "
                           << groups << ")");
    }
  }
  for (const std::string& name : options.fit.optional_groups) {
    const std::vector<std::string>& groups = options.fit.groups;
    if (!groups.empty() && std::find(groups.begin(), groups.end(), name) == groups.end()) {
      FISHMOCAP_THROW("--optional-groups: '" << name << "' is not one of --groups");
    }
  }
  FitOptions fit_options = options.fit;
  if (options.fins_optional && fit_options.optional_groups.empty()) {
    fit_options.optional_groups = FinGroups(model, fit_options.groups);
  }
  fit_options.Check();

  // Open every view and check it before any work.
  std::vector<ViewInputSpec> specs;
  for (const auto& [list, kind] : {std::pair{&options.masks, InputKind::kMasks}, std::pair{&options.videos, InputKind::kVideo},
                                   std::pair{&options.images, InputKind::kImages}}) {
    for (const auto& [name, path] : *list) specs.push_back({name, kind, path, 0});
  }
  for (const auto& [name, offset] : options.offsets) {
    const auto found = std::find_if(specs.begin(), specs.end(), [&](const ViewInputSpec& s) { return s.camera == name; });
    if (found == specs.end()) FISHMOCAP_THROW("--offset " << name << ": no view of that camera is given");
    found->offset = offset;
  }
  std::vector<View> views;
  for (const ViewInputSpec& spec : specs) {
    for (const View& view : views) {
      if (view.name == spec.camera) FISHMOCAP_THROW("camera '" << spec.camera << "' is given twice");
    }
    const int index = scene.CameraIndex(spec.camera);
    const RefractiveCamera camera = scene.MakeRefractiveCamera(index);
    SegmentationOptions segmentation = options.segmentation;
    segmentation.min_blob_area = MinimumBlobArea(camera, scene.tank, model_size, 1.0, kMinimumBlobFraction);
    views.push_back({spec.camera, camera, std::make_unique<ViewInput>(spec, camera.pinhole(), segmentation)});
  }
  int longest = 0, shortest = std::numeric_limits<int>::max();
  for (const View& view : views) {
    longest = std::max(longest, view.input->available_frames());
    shortest = std::min(shortest, view.input->available_frames());
  }
  if (shortest != longest) {
    std::string lengths;
    for (const View& view : views) lengths += " " + view.name + ": " + std::to_string(view.input->available_frames());
    LogWarning("the views have different lengths ({} ); frames past a view's end are fitted without it", lengths);
  }
  const int last = options.last_frame < 0 ? longest : std::min(options.last_frame, longest);
  FISHMOCAP_CHECK(options.first_frame < last) << "--frames: no frame in range (the longest view has " << longest << ")";
  // Background frames, one thread per view (decoding dominates).
  std::vector<std::future<void>> backgrounds;
  for (View& view : views) {
    backgrounds.push_back(std::async(std::launch::async, [&view, &options] {
      view.input->PrepareBackground(options.empty_leading_frames, options.background_samples);
    }));
  }
  for (std::future<void>& background : backgrounds) background.get();
  std::vector<double> defaults(rig.layout().Size(), 0.0);
  for (int k = 0; k < 3; ++k) defaults[rig.layout().ScaleIndex() + k] = 1.0;

  TrackSummary summary;
  // Built at the first initialisation that needs it, shared by the size
  // pre-pass and the main pass.
  std::shared_ptr<const InitialisationDatabase> init_database;
  AssociationOptions association_options;
  association_options.fish_length = model_size.length;
  association_options.max_fish = kMaxAssociatedFish;

  // Reads every view's next frame, associates the blobs and picks the blob of
  // each view that `tracker` follows (FollowedBlobs).
  struct FrameInputs {
    std::vector<ViewFrame> frames;
    BlobAssociation association;
    std::vector<Observation> observed;
    std::vector<int> followed;  // per view, the blob that the track follows, or -1
    bool any_input = false;
  };
  Timer stage;
  ThreadCpuTimer fit_cpu;  // the fits run in this thread
  auto next_frame = [&](const Tracker& tracker) {
    FrameInputs inputs;
    std::vector<BlobView> blob_views;
    for (View& view : views) inputs.frames.push_back(view.input->Next());
    for (size_t v = 0; v < views.size(); ++v) {
      const ViewFrame& frame = inputs.frames[v];
      summary.read_seconds += frame.read_seconds;
      summary.segment_seconds += frame.segment_seconds;
      inputs.any_input = inputs.any_input || frame.input == FrameInput::kOk;
      blob_views.push_back({&views[v].camera, &frame.blobs, frame.input == FrameInput::kOk && frame.whole_image});
    }
    stage.Restart();
    association_options.fish_length = model_size.length * summary.scale.maxCoeff();
    inputs.association = AssociateBlobs(blob_views, scene.tank, association_options);
    std::optional<Eigen::Vector3d> predicted;
    if (tracker.filter().initialized()) {
      const std::vector<double> next = tracker.filter().PredictNext();
      predicted = InsideWater(Eigen::Vector3d(next[0], next[1], next[2]), scene.tank);
    }
    inputs.followed = FollowedBlobs(inputs.association, blob_views, association_options.fish_length, predicted);
    inputs.observed.resize(views.size());
    for (size_t v = 0; v < views.size(); ++v) {
      std::vector<Segmenter::PixelBox> focus;
      for (const AssociatedFish& fish : inputs.association.fish) {
        if (fish.blob_of_view[v] < 0) continue;
        const ObservedBlob& blob = inputs.frames[v].blobs[fish.blob_of_view[v]];
        focus.push_back({blob.min_u, blob.min_v, blob.max_u, blob.max_v});
      }
      if (inputs.followed[v] >= 0) inputs.observed[v] = ObservationOf(inputs.frames[v].blobs[inputs.followed[v]]);
      views[v].input->Focus(focus);
    }
    summary.associate_seconds += stage.ElapsedSeconds();
    return inputs;
  };
  auto start_views = [&](int end, bool keep_frames, bool write_masks) {
    for (View& view : views) {
      view.input->Start(options.first_frame, end, keep_frames,
                        write_masks && !options.write_masks.empty() ? options.write_masks / view.name
                                                                    : std::filesystem::path());
    }
  };

  // Size pre-pass (reference 4.6): fit the scale with the pose over the first
  // frames and average it.
  if (options.estimate_size > 0) {
    FitOptions fit = fit_options;
    fit.fit_scale = true;
    Tracker tracker(options, rig, extractor, fit, scene.tank, &init_database);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int used = 0;
    const int end = std::min(last, options.first_frame + options.estimate_size);
    start_views(end, false, false);
    Progress progress("size frames", end - options.first_frame, options.quiet);
    for (int frame = options.first_frame; frame < end; ++frame) {
      const FrameInputs inputs = next_frame(tracker);
      stage.Restart();
      fit_cpu.Restart();
      const auto result = tracker.Step(views, inputs.observed, defaults);
      summary.fit_seconds += stage.ElapsedSeconds();
      summary.fit_cpu_seconds += fit_cpu.ElapsedSeconds();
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

  std::error_code error;
  std::filesystem::create_directories(out_dir, error);
  if (error) FISHMOCAP_THROW(out_dir.string() << ": cannot create the output folder (" << error.message() << ")");
  const bool overlay = !options.overlay.empty();
  std::vector<std::unique_ptr<OverlayWriter>> overlays;
  if (overlay) {
    for (const View& view : views) {
      const double rate = view.input->frames_per_second() > 0 ? view.input->frames_per_second() : options.frame_rate;
      overlays.push_back(std::make_unique<OverlayWriter>(options.overlay, view.name, view.camera.pinhole().width(),
                                                         view.camera.pinhole().height(), rate));
    }
  }
  std::ofstream views_csv(out_dir / "views.csv");
  views_csv << "frame,camera,input,blobs,mirror_images,fish_blob_area\n";

  Tracker tracker(options, rig, extractor, fit_options, scene.tank, &init_database);
  std::vector<FishFrameParams> rows;
  std::vector<int> filtered_frames;  // frames that stepped the filter, in order
  ContourWorkspace workspace;
  ModelContour contour;
  std::vector<Eigen::Vector3d> vertices;
  start_views(last, overlay, true);
  Progress progress("frames", last - options.first_frame, options.quiet);
  for (int frame = options.first_frame; frame < last; ++frame) {
    const FrameInputs inputs = next_frame(tracker);
    stage.Restart();
    fit_cpu.Restart();
    std::optional<Tracker::Frame> result;
    if (inputs.any_input) {
      result = tracker.Step(views, inputs.observed, defaults);
    } else if (tracker.filter().initialized()) {
      result = tracker.Coast("no_input");
    }
    summary.fit_seconds += stage.ElapsedSeconds();
    summary.fit_cpu_seconds += fit_cpu.ElapsedSeconds();
    ++summary.num_frames;
    progress.Advance();

    stage.Restart();
    for (size_t v = 0; v < views.size(); ++v) {
      const ViewFrame& view_frame = inputs.frames[v];
      int mirrors = 0;
      for (BlobRole role : inputs.association.role[v]) mirrors += role == BlobRole::kMirrorImage;
      summary.num_mirror_images += mirrors;
      summary.num_missing_inputs += view_frame.input != FrameInput::kOk;
      const int fish_blob = inputs.followed[v];
      views_csv << frame << ',' << views[v].name << ',' << FrameInputName(view_frame.input) << ','
                << view_frame.blobs.size() << ',' << mirrors << ',';
      if (fish_blob >= 0) views_csv << view_frame.blobs[fish_blob].area;
      views_csv << '\n';
    }
    if (overlay) {
      bool posed = result && !result->params.empty() && result->status != "lost";
      if (posed) rig.PoseVertices(rig.layout().Unpack(result->params), &vertices);
      for (size_t v = 0; v < views.size(); ++v) {
        std::vector<OverlayFish> fish;
        std::vector<Eigen::Vector2d> other;
        const ViewFrame& view_frame = inputs.frames[v];
        const int fish_blob = inputs.followed[v];
        for (int b = 0; b < static_cast<int>(view_frame.blobs.size()); ++b) {
          if (b != fish_blob) other.insert(other.end(), view_frame.blobs[b].points.begin(), view_frame.blobs[b].points.end());
        }
        if (result) {
          OverlayFish one;
          one.status = result->status;
          one.rms_px = result->fit.rms_px;
          one.observed = inputs.observed[v].points;
          if (posed) {
            ContourOptions contour_options;
            contour_options.refraction = options.fit.refraction;
            contour_options.groups = options.fit.groups;
            extractor.Extract(views[v].camera, vertices, contour_options, &workspace, &contour);
            for (const ContourPolyline& line : contour.polylines) {
              std::vector<Eigen::Vector2d> points;
              for (int s = line.begin; s < line.end; ++s) points.push_back(contour.samples[s].pixel);
              if (line.closed && !points.empty()) points.push_back(points.front());
              one.fitted.push_back(std::move(points));
            }
          }
          fish.push_back(std::move(one));
        }
        overlays[v]->Write(view_frame.image, frame, FrameInputName(view_frame.input), fish, other);
      }
    }
    summary.write_seconds += stage.ElapsedSeconds();
    if (!result) {
      ++summary.num_no_silhouette;
      continue;
    }
    summary.num_ok += result->status == "ok";
    summary.num_reinitialised += result->status == "reinitialised";
    summary.num_lost += result->status == "lost";
    summary.num_no_silhouette += result->status == "no_silhouette";
    summary.num_no_input += result->status == "no_input";
    if (tracker.filter().initialized()) filtered_frames.push_back(frame);
    if (result->params.empty()) continue;
    rows.push_back({frame, 0, rig.layout().Unpack(result->params), result->fit.rms_px, result->fit.iterations,
                    result->status});
  }
  progress.Finish();
  for (View& view : views) view.input->Stop();
  overlays.clear();
  if (!views_csv) FISHMOCAP_THROW((out_dir / "views.csv").string() << ": cannot write");
  if (options.smooth && tracker.filter().initialized()) {
    const std::vector<std::vector<double>> smoothed = tracker.filter().Smooth();
    std::map<int, size_t> index_of;
    for (size_t i = 0; i < filtered_frames.size() && i < smoothed.size(); ++i) index_of[filtered_frames[i]] = i;
    for (FishFrameParams& row : rows) {
      const auto found = index_of.find(row.frame);
      if (found != index_of.end()) row.pose = rig.layout().Unpack(smoothed[found->second]);
    }
  }
  stage.Restart();
  WriteParamsCsv(out_dir / "params.csv", rows);
  std::vector<JointPosition> joints;
  for (const FishFrameParams& row : rows) {
    const std::vector<Eigen::Vector3d> positions = rig.JointPositions(row.pose);
    for (size_t j = 0; j < positions.size(); ++j) joints.push_back({row.frame, row.fish, model.joints[j].name, positions[j]});
  }
  WriteJointsCsv(out_dir / "joints.csv", joints);
  summary.write_seconds += stage.ElapsedSeconds();
  summary.total_seconds = total.ElapsedSeconds();

  nlohmann::json json;
  json["format"] = "fishmocap-summary/1";
  json["settings"] = {{"scene", options.scene.string()},
                      {"refraction", RefractionMethodName(options.fit.refraction)},
                      {"method", FitMethodName(options.fit.method)},
                      {"loss", options.fit.comparator.loss == RobustLoss::kHuber    ? "huber"
                               : options.fit.comparator.loss == RobustLoss::kCauchy ? "cauchy"
                                                                                    : "none"},
                      {"loss_scale_px", options.fit.comparator.loss_scale_px},
                      {"bend_params", options.bend_params},
                      {"bend_prior_deg", options.fit.bend_prior_turn * 180.0 / M_PI},
                      {"groups", fit_options.groups},
                      {"optional_groups", fit_options.optional_groups},
                      {"estimate_size", options.estimate_size},
                      {"smooth", options.smooth},
                      {"frames", {options.first_frame, last}},
                      {"cameras", nlohmann::json::array()}};
  for (const View& view : views) json["settings"]["cameras"].push_back(view.name);
  json["model"] = {{"name", model.name}, {"source", options.model}, {"vertices", model.vertices.size()},
                   {"joints", model.joints.size()},
                   {"scale", {summary.scale.x(), summary.scale.y(), summary.scale.z()}}};
  json["timings_s"] = {{"read", summary.read_seconds},         {"segment", summary.segment_seconds},
                       {"associate", summary.associate_seconds}, {"fit", summary.fit_seconds},
                       {"fit_cpu", summary.fit_cpu_seconds},
                       {"write", summary.write_seconds},       {"total", summary.total_seconds}};
  json["frames_per_status"] = {{"ok", summary.num_ok},
                               {"reinitialised", summary.num_reinitialised},
                               {"lost", summary.num_lost},
                               {"no_silhouette", summary.num_no_silhouette},
                               {"no_input", summary.num_no_input}};
  json["frames"] = summary.num_frames;
  json["mirror_images_rejected"] = summary.num_mirror_images;
  json["missing_view_frames"] = summary.num_missing_inputs;
  std::ofstream stream(out_dir / "summary.json");
  if (!(stream << json.dump(2) << "\n")) FISHMOCAP_THROW((out_dir / "summary.json").string() << ": cannot write");
  return summary;
}

}  // namespace fishmocap
