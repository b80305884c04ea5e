#include "fishmocap/pipeline/track_run.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <functional>
#include <future>
#include <iterator>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "fishmocap/imaging/blob_association.h"
#include "fishmocap/imaging/image_io.h"
#include "fishmocap/imaging/observed_contour.h"
#include "fishmocap/io/overlay_video.h"
#include "fishmocap/io/result_folder.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/model/fish_shape.h"
#include "fishmocap/model/gltf_io.h"
#include "fishmocap/model/model_info.h"
#include "fishmocap/pipeline/view_input.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/track/blob_assignment.h"
#include "fishmocap/track/fish_tracker.h"
#include "fishmocap/track/kalman.h"
#include "fishmocap/track/shoal_tracker.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"
#include "fishmocap/util/progress.h"
#include "fishmocap/util/timer.h"

namespace fishmocap {
namespace {

// Blobs smaller than this fraction of the smallest expected fish silhouette in
// a view (MinimumBlobArea) are segmentation noise.
constexpr double kMinimumBlobFraction = 0.25;

// An angle given in degrees and held in radians, back in degrees to 12
// significant digits: the value given (the conversion's last bit dropped).
double DegreesAsGiven(double radians) { return std::stod(fmt::format("{:.12g}", Degrees(radians))); }

// One camera of the run.
struct View {
  std::string name;
  RefractiveCamera camera;
  std::unique_ptr<ViewInput> input;
};

std::vector<const RefractiveCamera*> Cameras(const std::vector<View>& views) {
  std::vector<const RefractiveCamera*> cameras;
  for (const View& view : views) cameras.push_back(&view.camera);
  return cameras;
}

// Model extents (metres, at scale 1): its length (FishLength), the area of
// the smallest cross-section of its bounding box (seen end-on), and the
// length along body x of its body alone (the group with the most triangles,
// without the fins).
struct ModelSize {
  double length = 0.0;
  double smallest_section = 0.0;
  double body_length = 0.0;
};

ModelSize MeasureModel(const FishModel& model) {
  Eigen::AlignedBox3d box;
  for (const Vertex& vertex : model.vertices) box.extend(vertex.position);
  Eigen::Vector3d sides = box.sizes();
  std::sort(sides.data(), sides.data() + 3);
  const auto body =
      std::max_element(model.groups.begin(), model.groups.end(),
                       [](const MeshGroup& a, const MeshGroup& b) { return a.triangles.size() < b.triangles.size(); });
  Eigen::AlignedBox3d body_box;
  if (body != model.groups.end()) {
    for (const Eigen::Vector3i& triangle : body->triangles) {
      for (int k = 0; k < 3; ++k) body_box.extend(model.vertices[size_t(triangle(k))].position);
    }
  }
  const double body_length = body_box.isEmpty() ? sides(2) : body_box.sizes().x();
  return {FishLength(model), sides(0) * sides(1), body_length};
}

// The smallest blob area (pixels) to keep in a view: `fraction` of the fish
// seen end-on, as an ellipse, at the water's farthest corner from the camera.
int MinimumBlobArea(const RefractiveCamera& camera, const Tank& tank, const ModelSize& size, double scale,
                    double fraction) {
  const Eigen::AlignedBox3d water = tank.WaterVolume();
  double farthest = 0.0;
  for (int corner = 0; corner < 8; ++corner) {
    farthest = std::max(
        farthest,
        (water.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner)) - camera.center_in_world()).norm());
  }
  const double pixels_per_metre = camera.pinhole().fx() / farthest;
  const double area = kPi / 4.0 * size.smallest_section * scale * scale * pixels_per_metre * pixels_per_metre;
  return std::max(4, static_cast<int>(fraction * area));
}

// A row's uncertainties from 1σ of each rig parameter (PoseLayout order, SI
// units; empty = unknown) and the size pre-pass's scale σ.
PoseSigma RowSigma(const std::vector<double>& sigmas, double scale_sigma) {
  PoseSigma sigma;
  sigma.scale = scale_sigma;
  if (sigmas.empty()) return sigma;
  sigma.position = Eigen::Vector3d(sigmas[PoseLayout::kX], sigmas[PoseLayout::kY], sigmas[PoseLayout::kZ]);
  sigma.yaw = sigmas[PoseLayout::kYaw];
  sigma.pitch = sigmas[PoseLayout::kPitch];
  return sigma;
}

// The σ a frame's row reports: its fit's FitResult::error_sigmas where the
// row is the fit's (a depth_uncertain fit's are spread over the water:
// FishTracker::SpreadDepthOverTheWater); otherwise (coasted: the filter's)
// the frame's own.
const std::vector<double>& ReportedSigmas(const FishTracker::Frame& frame) {
  return IsFittedPose(frame.status) && !frame.fit.error_sigmas.empty() ? frame.fit.error_sigmas : frame.sigmas;
}

// BlobLengthRatio of the blobs of every fish that `association` finds in the
// views' next `num_frames` frames (the views started on them), at the
// position where their rays meet or, in one view, InitialPosition.
std::vector<double> BlobLengthRatios(std::vector<View>& views, int num_frames, const Tank& tank,
                                     const AssociationOptions& association, double model_length) {
  std::vector<double> ratios;
  for (int frame = 0; frame < num_frames; ++frame) {
    std::vector<ViewFrame> frames;
    std::vector<BlobView> blob_views;
    for (View& view : views) frames.push_back(view.input->Next());
    for (size_t v = 0; v < views.size(); ++v) {
      blob_views.push_back(
          {&views[v].camera, &frames[v].blobs, frames[v].input == FrameInput::kOk && frames[v].whole_image});
    }
    for (const AssociatedFish& fish : AssociateBlobs(blob_views, tank, association).fish) {
      std::vector<FishObservation> observed(views.size());
      for (size_t v = 0; v < views.size(); ++v) {
        if (fish.blob_of_view[v] >= 0) observed[v] = ObserveBlobs(frames[v].blobs, {fish.blob_of_view[v]});
      }
      const std::optional<Eigen::Vector3d> position = fish.num_views >= 2
                                                          ? std::optional<Eigen::Vector3d>(fish.position)
                                                          : InitialPosition(Cameras(views), observed, tank);
      if (!position) continue;
      for (size_t v = 0; v < views.size(); ++v) {
        if (fish.blob_of_view[v] < 0) continue;
        ratios.push_back(
            BlobLengthRatio(frames[v].blobs[fish.blob_of_view[v]], views[v].camera, *position, model_length));
      }
    }
  }
  return ratios;
}

// Fish that the association reports in a frame, at least
// (ShoalTrackerOptions::min_associated_fish).
constexpr int kMinAssociatedFish = 8;

// Checks that the model has the mesh groups the options name; the fit's
// options with the fins made optional when asked (TrackOptions::fins_optional).
FitOptions CheckedFitOptions(const TrackOptions& options, const FishModel& model) {
  for (const auto& [flag, names] :
       {std::pair{"--groups", &options.fit.groups}, std::pair{"--optional-groups", &options.fit.optional_groups}}) {
    for (const std::string& name : *names) {
      if (model.FindGroup(name) >= 0) continue;
      std::string groups;
      for (const MeshGroup& group : model.groups) groups += (groups.empty() ? "" : ", ") + group.name;
      FISHMOCAP_THROW(flag << ": the model " << options.inputs.model << " has no mesh group '" << name << "' (it has "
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
  if (options.fish_model.fins_optional && fit_options.optional_groups.empty()) {
    fit_options.optional_groups = FinGroups(model, fit_options.groups);
  }
  fit_options.Check();
  return fit_options;
}

// Every view of the options (masks, videos, images), opened and checked:
// its camera in the scene, its offset, and the smallest blob kept for a
// fish of the model's size at --model-scale.
std::vector<View> OpenViews(const TrackOptions& options, const Scene& scene, const ModelSize& model_size) {
  std::vector<ViewInputSpec> specs;
  for (const auto& [list, kind] :
       {std::pair{&options.inputs.masks, InputKind::kMasks}, std::pair{&options.inputs.videos, InputKind::kVideo},
        std::pair{&options.inputs.images, InputKind::kImages}}) {
    for (const auto& [name, path] : *list) specs.push_back({name, kind, path, 0});
  }
  for (const std::pair<const std::string, int>& offset : options.inputs.offsets) {
    const std::string& name = offset.first;  // (a lambda may not capture a structured binding)
    const auto found =
        std::find_if(specs.begin(), specs.end(), [&](const ViewInputSpec& s) { return s.camera == name; });
    if (found == specs.end()) FISHMOCAP_THROW("--offset " << name << ": no view of that camera is given");
    found->offset = offset.second;
  }
  std::vector<View> views;
  for (const ViewInputSpec& spec : specs) {
    for (const View& view : views) {
      if (view.name == spec.camera) FISHMOCAP_THROW("camera '" << spec.camera << "' is given twice");
    }
    const int index = scene.CameraIndex(spec.camera);
    const RefractiveCamera camera = scene.MakeRefractiveCamera(index);
    SegmentationOptions segmentation = options.segmentation.segmenter;
    segmentation.min_blob_area =
        MinimumBlobArea(camera, scene.tank, model_size, options.fish_model.model_scale, kMinimumBlobFraction);
    views.push_back({spec.camera, camera, std::make_unique<ViewInput>(spec, camera.pinhole(), segmentation)});
  }
  return views;
}

// Scratch space of the overlays' contours.
struct OverlayDrawing {
  ContourWorkspace workspace;
  ModelContour contour;
  std::vector<Eigen::Vector3d> vertices;
};

// Per view, every fish of the frame with a result as the overlay draws it:
// its observed points, and its fitted outer contour (the fit's groups and
// refraction, fish f's model models[f]) unless it has no pose.
std::vector<std::vector<OverlayFish>> OverlayFishOfViews(const std::vector<View>& views, const ShoalFrame& frame,
                                                         const std::vector<FishModelRef>& models, const FitOptions& fit,
                                                         OverlayDrawing* drawing) {
  std::vector<std::vector<OverlayFish>> fish_of_view(views.size());
  for (size_t f = 0; f < frame.fish.size(); ++f) {
    const std::optional<FishTracker::Frame>& result = frame.fish[f];
    if (!result) continue;
    const FishRig& rig = *models[f].rig;
    const ContourExtractor& extractor = *models[f].extractor;
    const bool posed = !result->params.empty() && result->status != TrackStatus::kLost;
    if (posed) rig.PoseVertices(rig.layout().Unpack(result->params), &drawing->vertices);
    for (size_t v = 0; v < views.size(); ++v) {
      OverlayFish one;
      one.id = static_cast<int>(f);
      one.status = result->status;
      one.rms_px = result->fit.rms_px;
      one.observed = frame.observed[f][v].points;
      if (posed) {
        ContourOptions contour_options;
        contour_options.refraction = fit.refraction;
        contour_options.groups = fit.groups;
        extractor.Extract(views[v].camera, drawing->vertices, contour_options, &drawing->workspace, &drawing->contour);
        for (const ContourPolyline& line : drawing->contour.polylines) {
          std::vector<Eigen::Vector2d> points;
          for (int s = line.begin; s < line.end; ++s) points.push_back(drawing->contour.samples[s].pixel);
          if (line.closed && !points.empty()) points.push_back(points.front());
          one.fitted.push_back(std::move(points));
        }
      }
      fish_of_view[v].push_back(std::move(one));
    }
  }
  return fish_of_view;
}

// The contour points of view v's blobs that no track follows.
std::vector<Eigen::Vector2d> UnfollowedPoints(const std::vector<ObservedBlob>& blobs, int v, const ShoalFrame& frame) {
  std::vector<Eigen::Vector2d> points;
  for (int b = 0; b < static_cast<int>(blobs.size()); ++b) {
    bool followed = false;
    for (const std::vector<std::vector<int>>& fish : frame.followed) {
      followed = followed || std::find(fish[v].begin(), fish[v].end(), b) != fish[v].end();
    }
    if (!followed) points.insert(points.end(), blobs[b].points.begin(), blobs[b].points.end());
  }
  return points;
}

// Whether fish f follows a blob of view v that another fish follows too
// (touching fish: its observed points there hold some of the other's).
bool SharesABlob(const ShoalFrame& frame, size_t f, size_t v) {
  for (size_t g = 0; g < frame.followed.size(); ++g) {
    for (int blob : frame.followed[f][v]) {
      const std::vector<int>& theirs = frame.followed[g][v];
      if (g != f && std::find(theirs.begin(), theirs.end(), blob) != theirs.end()) return true;
    }
  }
  return false;
}

// Logs, per view, the blobs of the main pass dropped as too small for a fish
// (`small_blob_areas`, sorted here), as a warning where they may have been
// the fish: when more than half of the frames kept no blob but dropped
// smaller ones (`frames_with_only_small_blobs`; fish-free frames at the start
// of a recording, with some noise, are fewer).
void ReportSmallBlobs(const std::vector<View>& views, const TrackSummary& summary,
                      const std::vector<std::map<int, int64_t>>& small_blob_areas,
                      const std::vector<int>& frames_with_only_small_blobs) {
  for (size_t v = 0; v < views.size(); ++v) {
    const std::map<int, int64_t>& count_of_area = small_blob_areas[v];
    if (count_of_area.empty()) continue;
    int64_t count = 0;
    for (const auto& [area, n] : count_of_area) count += n;
    int median = count_of_area.begin()->first;  // the (count / 2)-th smallest area, from 0
    int64_t below = 0;
    for (const auto& [area, n] : count_of_area) {
      median = area;
      if (below + n > count / 2) break;
      below += n;
    }
    const int empty = frames_with_only_small_blobs[v];
    const bool suspicious = 2 * empty > summary.num_frames;
    const std::string message = fmt::format(
        "camera '{}': {} blobs dropped as too small for a fish (under {} px, the least a fish {:.3g} times the "
        "model's size covers there; theirs: median {} px, {} to {} px); {} frames kept no other blob{}",
        views[v].name, count, views[v].input->minimum_blob_area(), summary.scale.minCoeff(), median,
        count_of_area.begin()->first, count_of_area.rbegin()->first, empty,
        suspicious ? ": if those were the fish, give --model-scale or --estimate-size" : "");
    if (suspicious) {
      LogWarning("{}", message);
    } else {
      LogInfo("{}", message);
    }
  }
}

// The shape estimate of fish `fish` in the log: each factor, and whether the views constrain it.
void LogShapeEstimate(int fish, const ShapeEstimate& estimate) {
  const std::vector<double> factors = estimate.shape.Factors();
  std::string line;
  for (int k = 0; k < estimate.shape.NumFactors(); ++k) {
    line += fmt::format(" {} {:.3f}{}", estimate.shape.FactorName(k), factors[size_t(k)],
                        estimate.observable[size_t(k)] ? "" : " (prior)");
  }
  LogInfo("fish {}: shape from {} frames in {} iterations (rms {:.3f} -> {:.3f} px): scale {:.4f};{}", fish,
          estimate.frames_used, estimate.iterations, estimate.rms_before_px, estimate.rms_after_px, estimate.scale,
          line);
}

// The shape file of fish `fish` (--estimate-shape) in the output folder.
std::string FishModelFile(int fish) { return fmt::format("fish_{}.glb", fish); }

// summary.json's "shape" of fish `fish`: each factor with its σ and
// observability, the scale, and the pass's wall time (s).
nlohmann::json ShapeJson(int fish, const ShapeEstimate& estimate, double seconds) {
  nlohmann::json json = {
      {"frames_used", estimate.frames_used},
      {"iterations", estimate.iterations},
      {"rms_before_px", estimate.rms_before_px},
      {"rms_after_px", estimate.rms_after_px},
      {"seconds", seconds},
      {"stations", std::vector<double>(kShapeStationFractions, kShapeStationFractions + kShapeStations)},
      {"model_file", FishModelFile(fish)}};
  const std::vector<double> factors = estimate.shape.Factors();
  const int n = estimate.shape.NumFactors();
  json["scale"] = {{"value", estimate.scale},
                   {"sigma", estimate.sigmas[size_t(n)]},
                   {"observable", bool(estimate.observable[size_t(n)])}};
  json["factors"] = nlohmann::json::object();
  for (int k = 0; k < n; ++k) {
    json["factors"][estimate.shape.FactorName(k)] = {{"value", factors[size_t(k)]},
                                                     {"sigma", estimate.sigmas[size_t(k)]},
                                                     {"observable", bool(estimate.observable[size_t(k)])}};
  }
  return json;
}

// summary.json (docs/file-formats.md): the run's settings, model, timings
// and counts. `frames`: the run's range [first, last).
void WriteSummaryJson(const std::filesystem::path& path, const TrackOptions& options, const FishModel& model,
                      const FishRig& rig, const FitOptions& fit_options, const std::vector<View>& views,
                      double frame_rate, std::pair<int, int> frames, const TrackSummary& summary) {
  nlohmann::json json;
  json["format"] = "fishmocap-summary/1";
  json["settings"] = {
      {"scene", options.inputs.scene.string()},
      {"refraction", RefractionMethodName(options.fit.refraction)},
      {"method", FitMethodName(options.fit.method)},
      {"loss", RobustLossName(options.fit.comparator.loss)},
      {"loss_scale_px", options.fit.comparator.loss_scale_px},
      {"bend_params", rig.layout().num_bend},
      {"bend_prior_deg", DegreesAsGiven(options.fit.bend_prior_turn)},
      {"pitch_prior_deg", DegreesAsGiven(options.fit.pitch_prior)},
      {"size_uncertainty", options.fit.size_uncertainty},
      {"depth_prior_m", options.fit.has_depth_prior()
                            ? nlohmann::json::array({options.fit.depth_prior_low, options.fit.depth_prior_high})
                            : nlohmann::json()},
      {"groups", fit_options.groups},
      {"optional_groups", fit_options.optional_groups},
      {"estimate_size", options.fish_model.estimate_size},
      {"estimate_shape", options.fish_model.estimate_shape},
      {"smooth", options.tracking.smooth.value_or(views.size() == 1)},
      {"fish", options.shoal.num_fish},
      {"frame_rate", frame_rate},
      {"model_scale", options.fish_model.model_scale},
      {"frames", {frames.first, frames.second}},
      {"cameras", nlohmann::json::array()}};
  for (const View& view : views) json["settings"]["cameras"].push_back(view.name);
  json["model"] = {{"name", model.name},
                   {"source", options.inputs.model},
                   {"source_axes", {{"forward", options.inputs.model_forward}, {"up", options.inputs.model_up}}},
                   {"file", "model.glb"},
                   {"vertices", model.vertices.size()},
                   {"joints", model.joints.size()},
                   {"scale", {summary.scale.x(), summary.scale.y(), summary.scale.z()}}};
  json["timings_s"] = {{"read", summary.read_seconds},
                       {"segment", summary.segment_seconds},
                       {"associate", summary.associate_seconds},
                       {"fit", summary.fit_seconds},
                       {"fit_cpu", summary.fit_cpu_seconds},
                       {"write", summary.write_seconds},
                       {"total", summary.total_seconds},
                       {"startup", summary.startup_seconds},
                       {"init_database", summary.init_database_seconds}};
  json["frames_per_status"] = nlohmann::json::object();
  for (TrackStatus status : kTrackStatuses) {
    if (status == TrackStatus::kGroundTruth) continue;
    json["frames_per_status"][std::string(TrackStatusName(status))] = summary.FramesWith(status);
  }
  json["frames"] = summary.num_frames;
  json["duplicate_fits_dropped"] = summary.TracksEnded(TrackEnd::kDuplicate);
  json["tracks"] = {{"started", summary.num_tracks_started}, {"ended", nlohmann::json::object()}};
  for (TrackEnd end : kTrackEnds) json["tracks"]["ended"][std::string(TrackEndName(end))] = summary.TracksEnded(end);
  json["tracks"]["exchanged_by_shape"] = summary.num_exchanged_by_shape;
  json["mirror_images_rejected"] = summary.num_mirror_images;
  json["small_blobs_dropped"] = nlohmann::json::object();
  for (size_t v = 0; v < views.size(); ++v) json["small_blobs_dropped"][views[v].name] = summary.num_small_blobs[v];
  json["missing_view_frames"] = summary.num_missing_inputs;
  if (summary.shape) json["shape"] = ShapeJson(0, *summary.shape, summary.shape_seconds);
  if (!summary.shapes.empty()) {
    json["shapes"] = nlohmann::json::array();
    for (size_t f = 0; f < summary.shapes.size(); ++f) {
      const std::optional<ShapeEstimate>& shape = summary.shapes[f];
      nlohmann::json one = shape ? ShapeJson(int(f), *shape, summary.shape_seconds)
                                 : nlohmann::json{{"model_file", "model.glb"}, {"frames_used", 0}};
      one["fish"] = f;
      json["shapes"].push_back(std::move(one));
    }
  }
  std::ofstream stream(path);
  if (!(stream << json.dump(2) << "\n")) FISHMOCAP_THROW(path.string() << ": cannot write");
}

// --estimate-shape: the shape and size of fish `fish` from its trusted
// frames of the pre-pass, and *individual, `model` (the template) deformed
// to it at its size (fish_<fish>.glb; its rows' scale is then 1). With one
// view (`only_camera`), only what it sees moves: the frames keep the size
// given (--model-scale), which the view cannot tell from the depth, and
// HeldWithOneView's parameters stay.
ShapeEstimate EstimateIndividual(const TrackOptions& options, const RefractiveCamera* only_camera,
                                 const RigOptions& rig_options, const FitOptions& fit_options,
                                 std::vector<ShapeFrame> frames, const FishModel& model, int fish,
                                 FishModel* individual) {
  LogInfo("estimating fish {}'s shape from {} frames", fish, frames.size());
  ShapeEstimationOptions shape_options;
  if (only_camera != nullptr) {
    std::vector<Eigen::Vector3d> lines_of_sight;
    for (ShapeFrame& frame : frames) {
      for (size_t k = frame.params.size() - 3; k < frame.params.size(); ++k)
        frame.params[k] = options.fish_model.model_scale;
      Eigen::Vector3d to_camera = -Eigen::Vector3d::UnitZ();
      only_camera->ViewingDirectionInWater(Eigen::Vector3d(frame.params.data()), RefractionMethod::kExact, &to_camera);
      lines_of_sight.push_back(to_camera.normalized());
    }
    shape_options.held = HeldWithOneView(FishShape::Identity(model), frames, lines_of_sight);
  }
  ShapeEstimate estimate = EstimateShape(model, rig_options, fit_options, frames, shape_options);
  *individual = ApplyShape(model, estimate.shape);
  ScaleModel(estimate.scale, individual);
  individual->name = fmt::format("fish_{}", fish);
  LogShapeEstimate(fish, estimate);
  return estimate;
}

// params.csv and joints.csv, written in (frame, fish) order as their rows
// become final, so that a long run's memory stays flat: a row added as
// waiting (its fish's track is open and will be smoothed when it ends) is
// held until Release; every other row is written once no waiting row comes
// before it. Joints are written for the rows with a trusted pose, fish f's
// from rigs[f] (one per fish, all with `model`'s joints).
class ResultRowStream {
 public:
  ResultRowStream(const std::filesystem::path& out_dir, std::vector<const FishRig*> rigs, const FishModel& model,
                  bool scale_sigma, bool identity_confidence)
      : rigs_(std::move(rigs)),
        model_(model),
        params_(out_dir / "params.csv", rigs_.front()->layout().num_bend, scale_sigma, identity_confidence),
        joints_(out_dir / "joints.csv"),
        waiting_(rigs_.size()) {}

  void Add(FishFrameParams row, bool waiting) {
    if (waiting) {
      waiting_[size_t(row.fish)].push_back(std::move(row));
    } else {
      ready_.emplace(std::make_pair(row.frame, row.fish), std::move(row));
      WriteReady();
    }
  }
  // The waiting rows of `fish`, oldest first (to be smoothed in place).
  std::deque<FishFrameParams>& Waiting(int fish) { return waiting_[size_t(fish)]; }
  // The waiting rows of `fish` are final.
  void Release(int fish) {
    for (FishFrameParams& row : waiting_[size_t(fish)]) ready_.emplace(std::make_pair(row.frame, row.fish), row);
    waiting_[size_t(fish)].clear();
    WriteReady();
  }
  // Writes every row left (releasing the waiting ones) and closes the files.
  void Close() {
    for (size_t fish = 0; fish < waiting_.size(); ++fish) Release(int(fish));
    params_.Close();
    joints_.Close();
  }

 private:
  void WriteReady() {
    std::pair<int, int> first_waiting(std::numeric_limits<int>::max(), 0);
    for (const std::deque<FishFrameParams>& rows : waiting_) {
      if (!rows.empty()) first_waiting = std::min(first_waiting, std::make_pair(rows.front().frame, rows.front().fish));
    }
    while (!ready_.empty() && ready_.begin()->first < first_waiting) {
      const FishFrameParams& row = ready_.begin()->second;
      params_.Write(row);
      if (HasTrustedPose(row.status)) {  // no trusted pose: no joints (docs/file-formats.md)
        const std::vector<Eigen::Vector3d> positions = rigs_[size_t(row.fish)]->JointPositions(row.pose);
        for (size_t j = 0; j < positions.size(); ++j) {
          joints_.Write({row.frame, row.fish, model_.joints[j].name, positions[j]});
        }
      }
      ready_.erase(ready_.begin());
    }
  }

  std::vector<const FishRig*> rigs_;  // per fish
  const FishModel& model_;
  ParamsCsvWriter params_;
  JointsCsvWriter joints_;
  std::vector<std::deque<FishFrameParams>> waiting_;
  std::map<std::pair<int, int>, FishFrameParams> ready_;  // (frame, fish) → row
};

}  // namespace

void TrackInputs::Check() const {
  FISHMOCAP_REQUIRE(!masks.empty() || !videos.empty() || !images.empty())
      << "inputs: at least one view (--masks, --video or --images CAM=…)";
  FISHMOCAP_REQUIRE(first_frame >= 0 && (last_frame < 0 || last_frame > first_frame))
      << "inputs.first_frame, last_frame: need 0 <= first < last (--frames A:B), got " << first_frame << ", "
      << last_frame;
  FISHMOCAP_REQUIRE(frame_rate >= 0 && std::isfinite(frame_rate))
      << "inputs.frame_rate: must be >= 0 Hz (0: the video's), got " << frame_rate;
}

void ViewSegmentationOptions::Check() const {
  FISHMOCAP_REQUIRE(empty_leading_frames >= 0)
      << "segmentation.empty_leading_frames: must be >= 0, got " << empty_leading_frames;
  FISHMOCAP_REQUIRE(background_samples >= 3)
      << "segmentation.background_samples: must be >= 3 (the frames a background is learnt from), got "
      << background_samples;
  segmenter.Check();
}

void FishModelOptions::Check() const {
  FISHMOCAP_REQUIRE(bend_params >= 0 || bend_params == kFullChainBends || bend_params == kDefaultBends)
      << "fish_model.bend_params: must be >= 0, kFullChainBends or kDefaultBends, got " << bend_params;
  FISHMOCAP_REQUIRE(model_scale > 0.0 && std::isfinite(model_scale))
      << "fish_model.model_scale: must be > 0, got " << model_scale;
  FISHMOCAP_REQUIRE(estimate_size >= 0) << "fish_model.estimate_size: must be >= 0 frames, got " << estimate_size;
  FISHMOCAP_REQUIRE(estimate_shape >= 0) << "fish_model.estimate_shape: must be >= 0 frames, got " << estimate_shape;
}

void ShoalOptions::Check() const {
  FISHMOCAP_REQUIRE(num_fish >= 1) << "shoal.num_fish: must be >= 1, got " << num_fish;
  FISHMOCAP_REQUIRE(duplicate_distance_lengths >= 0)
      << "shoal.duplicate_distance_lengths: must be >= 0 fish lengths, got " << duplicate_distance_lengths;
  FISHMOCAP_REQUIRE(confirm_frames >= 1) << "shoal.confirm_frames: must be >= 1, got " << confirm_frames;
  FISHMOCAP_REQUIRE(max_coast_seconds > 0 && std::isfinite(max_coast_seconds))
      << "shoal.max_coast_seconds: must be > 0 seconds, got " << max_coast_seconds;
}

void TrackingOptions::Check() const { fish.Check(); }

void TrackOptions::Check() const {
  inputs.Check();
  segmentation.Check();
  fish_model.Check();
  fit.Check();
  shoal.Check();
  tracking.Check();
}

double BlobLengthRatio(const ObservedBlob& blob, const RefractiveCamera& camera, const Eigen::Vector3d& position,
                       double model_length) {
  // The longest extent over at most 512 of the contour points.
  const std::vector<Eigen::Vector2d>& points = blob.points;
  const size_t stride = points.size() / 512 + 1;
  double longest = 0.0;
  for (size_t i = 0; i < points.size(); i += stride) {
    for (size_t j = i + stride; j < points.size(); j += stride)
      longest = std::max(longest, (points[i] - points[j]).norm());
  }
  // The model's length, projected as a short piece (an eighth of it, so that
  // its ends stay in the water near walls and for models far too large)
  // scaled up: the projection is nearly linear over a fish.
  constexpr double kPiece = 0.125;
  double projected = 0.0;
  for (const Eigen::Vector3d& axis :
       {Eigen::Vector3d(Eigen::Vector3d::UnitX()), Eigen::Vector3d(Eigen::Vector3d::UnitY())}) {
    Eigen::Vector2d a, b;
    const Eigen::Vector3d half = 0.5 * kPiece * model_length * axis;
    if (camera.Project(position - half, RefractionMethod::kExact, &a) == Visibility::kOk &&
        camera.Project(position + half, RefractionMethod::kExact, &b) == Visibility::kOk) {
      projected = std::max(projected, (a - b).norm() / kPiece);
    }
  }
  return projected > 0.0 ? longest / projected : std::numeric_limits<double>::quiet_NaN();
}

double SizeFromBlobs(std::vector<double> ratios) {
  ratios.erase(std::remove_if(ratios.begin(), ratios.end(), [](double r) { return !std::isfinite(r) || r <= 0.0; }),
               ratios.end());
  if (ratios.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto quantile = ratios.begin() + std::ptrdiff_t(0.9 * double(ratios.size() - 1) + 0.5);
  std::nth_element(ratios.begin(), quantile, ratios.end());
  return *quantile;
}

double ResolveFrameRate(const TrackOptions& options, const std::vector<std::pair<std::string, double>>& video_rates) {
  double rate = kDefaultFrameRate;
  if (options.inputs.frame_rate > 0) {
    rate = options.inputs.frame_rate;
    LogInfo("frame rate {:.6g} frames/s (--fps)", rate);
  } else if (!video_rates.empty()) {
    rate = video_rates.front().second;
    LogInfo("frame rate {:.6g} frames/s, from the video of camera '{}'", rate, video_rates.front().first);
  } else {
    LogInfo("frame rate {:.6g} frames/s: no view is a video and --fps is not given", rate);
  }
  for (const auto& [camera, video_rate] : video_rates) {
    if (std::abs(video_rate - rate) > 0.01 * rate) {
      LogWarning("the video of camera '{}' runs at {:.6g} frames/s, not {:.6g}: the motion filter uses {:.6g}", camera,
                 video_rate, rate, rate);
    }
  }
  return rate;
}

RobustLoss AutomaticLoss(const TrackOptions& options) {
  const bool masks_of_one_fish =
      options.inputs.videos.empty() && options.inputs.images.empty() && options.shoal.num_fish == 1;
  return masks_of_one_fish ? RobustLoss::kNone : RobustLoss::kCauchy;
}

std::filesystem::path DefaultInitialisationCache(const TrackOptions& options) {
  std::filesystem::path folder;
  if (const char* own = std::getenv("FISHMOCAP_CACHE_DIR"); own && *own) {
    folder = own;
  } else if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) {
    folder = std::filesystem::path(xdg) / "fishmocap";
  } else if (const char* home = std::getenv("HOME"); home && *home) {
    folder = std::filesystem::path(home) / ".cache" / "fishmocap";
  } else {
    return {};
  }
  // FNV-1a, 64 bits, over every input's bytes.
  std::uint64_t hash = 14695981039346656037ull;
  auto add = [&hash](const std::string& bytes) {
    for (const unsigned char c : bytes) hash = (hash ^ c) * 1099511628211ull;
    hash = (hash ^ 0xff) * 1099511628211ull;  // a separator
  };
  auto file_or_name = [](const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return path;  // a species name (or a file that the run will report missing)
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  add(file_or_name(options.inputs.scene.string()));
  add(file_or_name(options.inputs.model));
  add(options.inputs.model_forward + options.inputs.model_up);
  std::ostringstream settings;
  settings.precision(17);
  settings << options.fish_model.model_scale << ' ' << options.fish_model.bend_params << ' '
           << options.tracking.fish.init_database.yaw_step_deg << ' '
           << options.tracking.fish.init_database.pitch_step_deg << ' '
           << options.tracking.fish.init_database.pitch_limit_deg << ' ' << options.fish_model.fins_optional;
  for (const std::string& group : options.fit.groups) settings << " g:" << group;
  for (const auto* inputs : {&options.inputs.masks, &options.inputs.videos, &options.inputs.images}) {
    for (const auto& [camera, path] : *inputs) settings << " c:" << camera;
  }
  add(settings.str());
  char name[40];
  std::snprintf(name, sizeof(name), "init-%016llx.bin", static_cast<unsigned long long>(hash));
  return folder / name;
}

double AutomaticSizeUncertainty(const TrackOptions& options) {
  return options.inputs.Segmented() && options.shoal.num_fish == 1 ? kSegmentedSizeUncertainty : 0.0;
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

namespace {

// One run of `track` (RunTrack): the scene, the model and its rig, the views
// and the frame range, shared by its passes: the size pre-pass, the shape
// estimation and the main pass, in that order.
class TrackRun {
 public:
  // Reads the scene and the model, opens and checks every view, learns the
  // backgrounds and fixes the frames to track. Throws fishmocap::Error.
  explicit TrackRun(const TrackOptions& options);

  // Size pre-pass (reference 4.6): fits the scale with the pose over the
  // first frames and averages it, over all fish; keeps each fish's trusted
  // fits for EstimateShape. Does nothing without --estimate-size or
  // --estimate-shape.
  void EstimateSize();
  // Each fish's own shape from its trusted fits of the pre-pass: the main
  // pass fits each fish's shaped model at its estimated size. A fish without
  // such fits keeps the template, at the pre-pass's size (the length scale
  // scale_x; with one fish, as the pre-pass left it). Only with
  // --estimate-shape.
  void EstimateShape();
  // Tracks every frame and writes the result folder `out_dir`.
  TrackSummary MainPass(const std::filesystem::path& out_dir);

 private:
  // One frame of every view, with their blobs for the tracker.
  struct FrameInputs {
    std::vector<ViewFrame> frames;
    std::vector<BlobView> blob_views;
    bool any_input = false;
  };
  // The main pass's files, and what its rows wait for.
  struct MainOutputs;
  // A fish's own model (--estimate-shape, several fish): the individual at
  // its size, its rig and its contours.
  struct OwnModel {
    FishModel model;
    std::unique_ptr<const FishRig> rig;
    std::unique_ptr<const ContourExtractor> extractor;
  };
  // Fish f's model: its own, else the run's (model_).
  FishModelRef ModelOf(size_t f) const;
  // Every fish's, in id order.
  std::vector<FishModelRef> FishModels() const;
  // The σ of fish f's scale, relative to its model's size (params.csv's sigma_scale).
  double ScaleSigmaOf(size_t f) const;

  void LoadModel();
  // Opens the views; returns the longest view's frames.
  int OpenViews();
  // Learns each view's background (one thread per view: decoding
  // dominates) and returns the fish-free first frames, which are not tracked.
  int PrepareBackgrounds();
  // Each view's smallest blob for fish of `scale` (the model's scale factor).
  void KeepBlobsOf(double scale);
  // The tracker of a pass (the size pre-pass or the main pass) with `fit`.
  std::unique_ptr<ShoalTracker> MakeShoal(const FishTrackerOptions& fish, const FitOptions& fit, double scale);
  void StartViews(int end, bool keep_frames, bool write_masks);
  FrameInputs ReadFrame();
  // Steps the shoal with a frame, and focuses the next frame's segmentation
  // on the associated fish; while some fish has no track, the next frames
  // are segmented whole: a fish may appear anywhere.
  ShoalFrame StepShoal(ShoalTracker* shoal, const FrameInputs& inputs,
                       const std::function<void(size_t, const FishTracker&)>& ended);
  // The scale the size pre-pass starts from: the model's, unless the blobs
  // of its frames say the fish are beyond the pre-pass's bounds of it.
  double SizePrePassStart(int end);
  // Replaces the rows of fish f's ended track `tracker` by its smoothed
  // estimates (when smoothing), and releases them.
  void SmoothAndRelease(size_t f, const FishTracker& tracker, MainOutputs* out);
  // The main pass's rows of views.csv, its overlays, and its fish's rows.
  void WriteViewRows(int frame, const FrameInputs& inputs, const ShoalFrame& shoal_frame, MainOutputs* out);
  void WriteOverlays(int frame, const FrameInputs& inputs, const ShoalFrame& shoal_frame, MainOutputs* out);
  void AddResultRows(int frame, const ShoalFrame& shoal_frame, const ShoalTracker& shoal, MainOutputs* out);

  const TrackOptions& options_;
  Timer total_;
  Scene scene_;
  // The run's model: the template; after --estimate-shape, with one fish
  // its individual, with several the template at the pre-pass's size (the
  // model of the fish without their own, model.glb).
  FishModel model_;
  RigOptions rig_options_;
  // The run's model's rig and contours.
  std::unique_ptr<const FishRig> rig_;
  std::unique_ptr<const ContourExtractor> extractor_;
  ModelSize model_size_;  // of model_
  // Per fish after --estimate-shape with several fish: its own model, null
  // where it fits model_ (empty before, and with one fish).
  std::vector<std::unique_ptr<const OwnModel>> own_models_;
  // Per fish after --estimate-shape: the σ of its scale relative to its
  // model's size (NaN unknown); empty: summary_.scale_sigma for every fish.
  std::vector<double> scale_sigmas_;
  FitOptions fit_options_;
  std::vector<View> views_;
  int num_views_ = 0;
  double frame_rate_ = 0.0;       // Hz
  int first_ = 0, last_ = 0;      // the frames tracked, [first_, last_)
  std::vector<double> defaults_;  // the parameters a fit starts from without a prediction
  TrackSummary summary_;
  // Built at the first initialisation that needs it, shared by the size
  // pre-pass, the main pass and all fish.
  SharedInitialisationDatabase init_database_;
  AssociationOptions association_options_;
  Timer stage_;
  std::vector<std::vector<ShapeFrame>> shape_frames_;  // per fish: its trusted fits of the pre-pass (--estimate-shape)
};

struct TrackRun::MainOutputs {
  MainOutputs(const std::filesystem::path& out_dir, const std::vector<const FishRig*>& rigs, const FishModel& model,
              bool scale_sigma, size_t num_views)
      : rows(out_dir, rigs, model, scale_sigma, rigs.size() > 1),
        filtered_frames(rigs.size()),
        small_blob_areas(num_views),
        frames_with_only_small_blobs(num_views, 0) {}
  std::ofstream views_csv;
  std::vector<std::unique_ptr<OverlayWriter>> overlays;  // per view, with --overlay
  OverlayDrawing drawing;
  ResultRowStream rows;
  bool smoothing = false;
  // filtered_frames[f]: the frames that stepped fish f's current track's
  // filter, in order, each with the σ the filter weighed its fit by
  // (FitResult::sigmas; the filter's own for a coasted frame); smoothing runs
  // per track over them.
  struct FilteredFrame {
    int frame = 0;
    PoseSigma weighed;
  };
  std::vector<std::vector<FilteredFrame>> filtered_frames;
  int smoothed_out_of_water = 0;  // rows whose smoothed pose left the water
  // Per view: how many small blobs had each area (pixels; below the minimum
  // blob area, so few distinct values), and frames with no blob kept but
  // some dropped as small.
  std::vector<std::map<int, int64_t>> small_blob_areas;
  std::vector<int> frames_with_only_small_blobs;
};

TrackRun::TrackRun(const TrackOptions& options) : options_(options) {
  options_.Check();
  scene_ = ReadScene(options_.inputs.scene);
  LoadModel();
  const int longest = OpenViews();
  const int fish_free = PrepareBackgrounds();
  first_ = std::max(options_.inputs.first_frame, fish_free);
  if (first_ > options_.inputs.first_frame) {
    LogInfo("frames {} to {} are fish-free background frames: they are not tracked", options_.inputs.first_frame,
            first_ - 1);
  }
  FISHMOCAP_CHECK(first_ < last_) << "--frames: no frame in range after the " << fish_free
                                  << " fish-free frames (the longest view has " << longest << ")";
  summary_.startup_seconds = total_.ElapsedSeconds();  // views opened, backgrounds learnt
  defaults_.assign(rig_->layout().Size(), 0.0);
  for (int k = 0; k < 3; ++k) defaults_[rig_->layout().ScaleIndex() + k] = options_.fish_model.model_scale;
  summary_.scale = Eigen::Vector3d::Constant(options_.fish_model.model_scale);
  summary_.num_small_blobs.assign(views_.size(), 0);
  association_options_.fish_length = model_size_.length;
  association_options_.max_fish = std::max(kMinAssociatedFish, options_.shoal.num_fish);
  shape_frames_.resize(size_t(options_.shoal.num_fish));
}

FishModelRef TrackRun::ModelOf(size_t f) const {
  if (f < own_models_.size() && own_models_[f]) return {own_models_[f]->rig.get(), own_models_[f]->extractor.get()};
  return {rig_.get(), extractor_.get()};
}

std::vector<FishModelRef> TrackRun::FishModels() const {
  std::vector<FishModelRef> models;
  for (size_t f = 0; f < size_t(options_.shoal.num_fish); ++f) models.push_back(ModelOf(f));
  return models;
}

double TrackRun::ScaleSigmaOf(size_t f) const {
  return f < scale_sigmas_.size() ? scale_sigmas_[f] : summary_.scale_sigma;
}

void TrackRun::LoadModel() {
  GltfReadOptions read;
  read.axes.forward = options_.inputs.model_forward;
  read.axes.up = options_.inputs.model_up;
  model_ = fishmocap::LoadModel(options_.inputs.model, read);
  const int chain_bends = int(FishRig(model_).chain().size()) - 1;
  const int bend_params = options_.fish_model.bend_params;
  rig_options_.num_bend = bend_params == kFullChainBends ? chain_bends
                          : bend_params == kDefaultBends ? std::min(kDefaultBendCount, chain_bends)
                                                         : bend_params;
  rig_ = std::make_unique<const FishRig>(model_, rig_options_);
  extractor_ = std::make_unique<const ContourExtractor>(model_);
  model_size_ = MeasureModel(model_);
  fit_options_ = CheckedFitOptions(options_, model_);
  if (fit_options_.has_depth_prior() &&
      (fit_options_.depth_prior_low < 0.0 || fit_options_.depth_prior_high > scene_.tank.water_level)) {
    FISHMOCAP_THROW("--depth-prior " << fit_options_.depth_prior_low << ":" << fit_options_.depth_prior_high
                                     << ": outside the water of " << options_.inputs.scene.string() << " (heights 0 to "
                                     << scene_.tank.water_level << " m)");
  }
}

int TrackRun::OpenViews() {
  // Open every view and check it before any work.
  views_ = fishmocap::OpenViews(options_, scene_, model_size_);
  num_views_ = static_cast<int>(views_.size());
  std::vector<std::pair<std::string, double>> video_rates;
  for (const View& view : views_) {
    if (view.input->frames_per_second() > 0) video_rates.emplace_back(view.name, view.input->frames_per_second());
  }
  frame_rate_ = ResolveFrameRate(options_, video_rates);
  int longest = 0, shortest = std::numeric_limits<int>::max();
  for (const View& view : views_) {
    longest = std::max(longest, view.input->available_frames());
    shortest = std::min(shortest, view.input->available_frames());
  }
  if (shortest != longest) {
    std::string lengths;
    for (const View& view : views_) lengths += " " + view.name + ": " + std::to_string(view.input->available_frames());
    LogWarning("the views have different lengths ({} ); frames past a view's end are fitted without it", lengths);
  }
  last_ = options_.inputs.last_frame < 0 ? longest : std::min(options_.inputs.last_frame, longest);
  return longest;
}

int TrackRun::PrepareBackgrounds() {
  std::vector<std::future<int>> backgrounds;
  for (View& view : views_) {
    backgrounds.push_back(std::async(std::launch::async, [&view, this] {
      return view.input->PrepareBackground(options_.segmentation.empty_leading_frames,
                                           options_.segmentation.background_samples);
    }));
  }
  // The fish-free background frames (--empty-frames, or those every video
  // or image view starts with) are not tracked: on them any blob is noise
  // (compressed video's blocks), and a track started there would wait at
  // its place for a fish to swim by.
  int fish_free = std::numeric_limits<int>::max();
  for (size_t v = 0; v < views_.size(); ++v) {
    const int view_fish_free = backgrounds[v].get();
    if (views_[v].input->spec().kind != InputKind::kMasks) fish_free = std::min(fish_free, view_fish_free);
  }
  if (options_.segmentation.empty_leading_frames > 0 || fish_free == std::numeric_limits<int>::max()) {
    fish_free = options_.segmentation.empty_leading_frames;
  }
  return fish_free;
}

void TrackRun::KeepBlobsOf(double scale) {
  for (View& view : views_) {
    view.input->SetMinimumBlobArea(MinimumBlobArea(view.camera, scene_.tank, model_size_, scale, kMinimumBlobFraction));
  }
}

std::unique_ptr<ShoalTracker> TrackRun::MakeShoal(const FishTrackerOptions& fish, const FitOptions& fit, double scale) {
  ShoalTrackerOptions shoal;
  shoal.num_fish = options_.shoal.num_fish;
  shoal.min_associated_fish = kMinAssociatedFish;
  shoal.duplicate_distance_lengths = options_.shoal.duplicate_distance_lengths;
  shoal.lifecycle.confirm_frames = options_.shoal.confirm_frames;
  shoal.lifecycle.max_coast_frames = std::max(1, int(std::lround(options_.shoal.max_coast_seconds * frame_rate_)));
  shoal.num_threads = std::max(1, options_.tracking.fish.init_database.num_threads);
  init_database_.model = {rig_.get(), extractor_.get()};  // the run's model, whichever fish initialises
  return std::make_unique<ShoalTracker>(shoal, fish, frame_rate_, model_size_.length * scale, FishModels(), fit,
                                        scene_.tank, &init_database_);
}

void TrackRun::StartViews(int end, bool keep_frames, bool write_masks) {
  for (View& view : views_) {
    view.input->Start(first_, end, keep_frames,
                      write_masks && !options_.outputs.write_masks.empty() ? options_.outputs.write_masks / view.name
                                                                           : std::filesystem::path());
  }
}

TrackRun::FrameInputs TrackRun::ReadFrame() {
  FrameInputs inputs;
  for (View& view : views_) inputs.frames.push_back(view.input->Next());
  for (int v = 0; v < num_views_; ++v) {
    const ViewFrame& frame = inputs.frames[v];
    summary_.read_seconds += frame.read_seconds;
    summary_.segment_seconds += frame.segment_seconds;
    inputs.any_input = inputs.any_input || frame.input == FrameInput::kOk;
    inputs.blob_views.push_back(
        {&views_[v].camera, &frame.blobs, frame.input == FrameInput::kOk && frame.whole_image, {}});
  }
  return inputs;
}

ShoalFrame TrackRun::StepShoal(ShoalTracker* shoal, const FrameInputs& inputs,
                               const std::function<void(size_t, const FishTracker&)>& ended) {
  const bool whole_frame = !shoal->AllTracked();
  ShoalFrame frame = shoal->Step(inputs.blob_views, inputs.any_input, defaults_, ended);
  summary_.associate_seconds += frame.associate_seconds;
  summary_.fit_seconds += frame.fit_seconds;
  summary_.fit_cpu_seconds += frame.fit_cpu_seconds;
  for (int v = 0; v < num_views_; ++v) {
    std::vector<Segmenter::PixelBox> focus;
    for (const AssociatedFish& fish : frame.association.fish) {
      if (whole_frame) break;
      if (fish.blob_of_view[v] < 0) continue;
      const ObservedBlob& blob = inputs.frames[v].blobs[fish.blob_of_view[v]];
      focus.push_back({blob.min_u, blob.min_v, blob.max_u, blob.max_v});
    }
    views_[v].input->Focus(focus);
  }
  summary_.num_tracks_started += int(frame.started.size());
  for (const auto& [f, why] : frame.ended) ++summary_.tracks_ended[why];
  summary_.num_exchanged_by_shape += int(frame.exchanged_by_shape.size());
  return frame;
}

double TrackRun::SizePrePassStart(int end) {
  // The blobs' own size first, from blobs down to a quarter of the model's
  // length (SizeFromBlobs): a model far too large or small would find no
  // fish to start from.
  const double model_scale = options_.fish_model.model_scale;
  double start_scale = model_scale;
  KeepBlobsOf(0.25 * model_scale);
  StartViews(end, false, false);
  AssociationOptions association = association_options_;
  association.fish_length = model_size_.length * model_scale;
  // A blob shows the body, with or without the fins (a caudal fin seen
  // edge-on from above, a translucent one lost by the segmentation): the
  // model's length between the two.
  const std::vector<double> ratios = BlobLengthRatios(views_, end - first_, scene_.tank, association,
                                                      std::sqrt(model_size_.length * model_size_.body_length));
  const double blob_scale = SizeFromBlobs(ratios);
  // Only a size that the pre-pass's bounds would not reach from the
  // model's (FitOptions::scale_min, scale_max) replaces it: the estimate
  // is rough (a lost translucent tail fin shortens every blob).
  const FitOptions& bounds = fit_options_;
  if (!std::isfinite(blob_scale)) {
    LogInfo("no blob of the first {} frames was associated as a fish: the size pre-pass starts from {:.3g}",
            end - first_, model_scale);
  } else if (blob_scale > bounds.scale_max * model_scale || blob_scale < bounds.scale_min * model_scale) {
    LogInfo(
        "the blobs say the fish are {:.3g} times the model's length ({} blobs), not {:.3g}: the size pre-pass "
        "starts from {:.3g}",
        blob_scale, ratios.size(), model_scale, blob_scale);
    start_scale = blob_scale;
    for (int k = 0; k < 3; ++k) defaults_[rig_->layout().ScaleIndex() + k] = start_scale;
  }
  KeepBlobsOf(fit_options_.scale_min * start_scale);
  return start_scale;
}

void TrackRun::EstimateSize() {
  const int size_frames = std::max(options_.fish_model.estimate_size, options_.fish_model.estimate_shape);
  if (size_frames <= 0) return;
  const int end = std::min(last_, first_ + size_frames);
  const double start_scale = SizePrePassStart(end);
  FitOptions fit = fit_options_;
  fit.fit_scale = true;
  fit.scale_min *= start_scale;
  fit.scale_max *= start_scale;
  const std::unique_ptr<ShoalTracker> shoal = MakeShoal(options_.tracking.fish, fit, start_scale);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double sum_squared_length = 0.0;
  int used = 0;
  summary_.scale = Eigen::Vector3d::Constant(start_scale);  // unless a fit measures it
  StartViews(end, false, false);
  Progress progress("size frames", end - first_, options_.outputs.quiet);
  for (int frame = first_; frame < end; ++frame) {
    const FrameInputs inputs = ReadFrame();
    const ShoalFrame shoal_frame = StepShoal(shoal.get(), inputs, [](size_t, const FishTracker&) {});
    for (const auto& result : shoal_frame.fish) {
      if (result && HasDeterminedPose(result->status)) {
        const Eigen::Map<const Eigen::Vector3d> scale(result->params.data() + rig_->layout().ScaleIndex());
        sum += scale;
        sum_squared_length += scale.x() * scale.x();
        ++used;
      }
    }
    for (size_t f = 0; f < shoal_frame.fish.size() && options_.fish_model.estimate_shape > 0; ++f) {
      if (!shoal_frame.fish[f] || !HasTrustedPose(shoal_frame.fish[f]->status)) continue;
      ShapeFrame shape_frame;
      shape_frame.params = shoal_frame.fish[f]->params;
      for (int v = 0; v < num_views_; ++v) {
        const FishObservation& seen = shoal_frame.observed[f][size_t(v)];
        if (!seen.points.empty() && !SharesABlob(shoal_frame, f, size_t(v))) {
          shape_frame.views.push_back({&views_[size_t(v)].camera, seen.points});
        }
      }
      if (!shape_frame.views.empty()) shape_frames_[f].push_back(std::move(shape_frame));
    }
    progress.Advance();
    if (options_.outputs.progress) options_.outputs.progress("size frames", frame - first_ + 1, end - first_);
  }
  progress.Finish();
  if (used > 0) summary_.scale = sum / used;
  if (used > 1) {
    const double mean = summary_.scale.x();
    summary_.scale_sigma = std::sqrt(std::max(0.0, (sum_squared_length - used * mean * mean) / (used - 1)));
  }
  if (used == 0) {
    LogWarning(
        "the size pre-pass made no trusted fit with a determined position in {} frames: the scale stays "
        "{:.3g}",
        end - first_, start_scale);
  }
  LogInfo("estimated scale {:.4f} {:.4f} {:.4f} from {} fits", summary_.scale.x(), summary_.scale.y(),
          summary_.scale.z(), used);
  for (int k = 0; k < 3; ++k) defaults_[rig_->layout().ScaleIndex() + k] = summary_.scale(k);
  KeepBlobsOf(summary_.scale.minCoeff());
}

void TrackRun::EstimateShape() {
  if (options_.fish_model.estimate_shape <= 0) return;
  Timer shape_timer;
  const int pre_pass_frames = std::max(options_.fish_model.estimate_size, options_.fish_model.estimate_shape);
  const size_t num_fish = size_t(options_.shoal.num_fish);
  summary_.shapes.assign(num_fish, std::nullopt);
  std::vector<FishModel> individuals(num_fish);
  for (size_t f = 0; f < num_fish; ++f) {
    if (shape_frames_[f].empty()) {
      LogWarning(
          "fish {}: the shape pre-pass made no trusted fit of it with a view where it touches no other fish (0 of {} "
          "frames): it keeps the template's shape",
          f, pre_pass_frames);
      continue;
    }
    summary_.shapes[f] = EstimateIndividual(options_, views_.size() == 1 ? &views_[0].camera : nullptr, rig_options_,
                                            fit_options_, std::move(shape_frames_[f]), model_, int(f), &individuals[f]);
  }
  summary_.shape = summary_.shapes[0];
  const auto estimated = [](const std::optional<ShapeEstimate>& shape) { return shape.has_value(); };
  if (std::none_of(summary_.shapes.begin(), summary_.shapes.end(), estimated)) {
    summary_.shapes.clear();
    summary_.shape_seconds = shape_timer.ElapsedSeconds();
    return;
  }
  // From here on every row's scale is 1: each fish's size is in its model.
  init_database_.Close();  // rendered from the template's rig, which is replaced
  if (num_fish == 1) {
    model_ = std::move(individuals[0]);
  } else {
    // The fish without their own shape: the template at the pre-pass's length
    // scale.
    const double scale = summary_.scale.x();
    scale_sigmas_.assign(num_fish, summary_.scale_sigma / scale);
    ScaleModel(scale, &model_);
    own_models_.resize(num_fish);
    for (size_t f = 0; f < num_fish; ++f) {
      if (!summary_.shapes[f]) continue;
      auto own = std::make_unique<OwnModel>();
      own->model = std::move(individuals[f]);
      own->rig = std::make_unique<const FishRig>(own->model, rig_options_);
      own->extractor = std::make_unique<const ContourExtractor>(own->model);
      own_models_[f] = std::move(own);
      scale_sigmas_[f] = summary_.shapes[f]->sigmas.back() / summary_.shapes[f]->scale;
    }
  }
  rig_ = std::make_unique<const FishRig>(model_, rig_options_);
  extractor_ = std::make_unique<const ContourExtractor>(model_);
  model_size_ = MeasureModel(model_);
  association_options_.fish_length = model_size_.length;
  summary_.scale = Eigen::Vector3d::Ones();
  // sigma_scale: the estimate's, relative to fish_0.glb's size.
  summary_.scale_sigma = num_fish == 1 ? summary_.shape->sigmas.back() / summary_.shape->scale : ScaleSigmaOf(0);
  for (int k = 0; k < 3; ++k) defaults_[rig_->layout().ScaleIndex() + k] = 1.0;
  KeepBlobsOf(1.0);
  summary_.shape_seconds = shape_timer.ElapsedSeconds();
}

namespace {

// Axis k of a row (0 … 2: the root's x, y, z, metres; 3: yaw; 4: pitch,
// radians) and its σ.
constexpr int kRowAxes = 5;
double RowAxis(const FishPose& pose, int k) { return k < 3 ? pose.root_position[k] : k == 3 ? pose.yaw : pose.pitch; }
double RowAxisSigma(const PoseSigma& sigma, int k) {
  return k < 3 ? sigma.position[k] : k == 3 ? sigma.yaw : sigma.pitch;
}
double& RowAxisSigma(PoseSigma& sigma, int k) { return k < 3 ? sigma.position[k] : k == 3 ? sigma.yaw : sigma.pitch; }

// Replaces the poses and σ of a track's rows `fits` by the smoother's:
// `smoothed[i]` and `posterior[i]` (its σ, from the fits weighed by
// `weighed[i]`, their FitResult::sigmas) belong to `fits[i]`, whose own σ
// is its FitResult::error_sigmas. The σ allow for errors that neighbouring
// fits share (CorrelatedSmoothedSigmas); with `persistent` errors
// (segmented silhouettes or FitOptions::size_uncertainty: the outline a
// segmentation gives is off the same way in every frame, which the fits'
// scatter about the smoothed track does not show) a row keeps at least its
// own σ, as a depth_uncertain row
// does (its depth's σ is that of the water along the line of sight, and
// every fit of the track may be off the same way along it).
void SetSmoothedRows(const std::vector<FishPose>& smoothed, const std::vector<PoseSigma>& posterior,
                     const std::vector<PoseSigma>& weighed, bool persistent,
                     const std::vector<FishFrameParams*>& fits) {
  const size_t n = fits.size();
  std::vector<PoseSigma> sigmas = posterior;
  for (int k = 0; k < kRowAxes; ++k) {
    SmoothedParameter parameter;
    parameter.angle = k >= 3;
    for (size_t i = 0; i < n; ++i) {
      parameter.measured.push_back(RowAxis(fits[i]->pose, k));
      parameter.smoothed.push_back(RowAxis(smoothed[i], k));
      parameter.own_sigma.push_back(RowAxisSigma(fits[i]->sigma, k));
      parameter.weighed_sigma.push_back(RowAxisSigma(weighed[i], k));
      parameter.posterior_sigma.push_back(RowAxisSigma(posterior[i], k));
    }
    const std::vector<double> row_sigmas = CorrelatedSmoothedSigmas(parameter);
    for (size_t i = 0; i < n; ++i) {
      const double own = parameter.own_sigma[i];
      const bool keeps_own = persistent || fits[i]->status == TrackStatus::kDepthUncertain;
      RowAxisSigma(sigmas[i], k) =
          keeps_own && std::isfinite(own) ? std::max(parameter.posterior_sigma[i], own) : row_sigmas[i];
    }
  }
  for (size_t i = 0; i < n; ++i) {
    fits[i]->pose = smoothed[i];
    fits[i]->sigma = sigmas[i];
  }
}

}  // namespace

void TrackRun::SmoothAndRelease(size_t f, const FishTracker& tracker, MainOutputs* out) {
  if (out->smoothing && tracker.filter().initialized()) {
    const Eigen::AlignedBox3d water = scene_.tank.WaterVolume();
    std::vector<std::vector<double>> sigmas;
    const std::vector<std::vector<double>> smoothed = tracker.filter().Smooth(&sigmas);
    std::deque<FishFrameParams>& waiting = out->rows.Waiting(int(f));
    // The filter's history starts at the track's start, or where a
    // re-initialisation restarted it: the last smoothed.size() frames.
    const std::vector<MainOutputs::FilteredFrame>& frames = out->filtered_frames[f];
    const size_t first = frames.size() - std::min(frames.size(), smoothed.size());
    std::vector<FishPose> poses;
    std::vector<PoseSigma> pose_sigmas, weighed;
    std::vector<FishFrameParams*> rows;
    auto row = waiting.begin();  // both in frame order
    for (size_t i = 0; first + i < frames.size(); ++i) {
      const MainOutputs::FilteredFrame& filtered = frames[first + i];
      while (row != waiting.end() && row->frame < filtered.frame) ++row;
      if (row == waiting.end()) break;
      if (row->frame != filtered.frame) continue;
      const FishPose pose = rig_->layout().Unpack(smoothed[i]);
      // The smoother does not know the water's faces: a smoothed pose that
      // puts a joint outside the water keeps the fit's.
      bool in_water = true;
      for (const Eigen::Vector3d& joint : ModelOf(f).rig->JointPositions(pose)) {
        in_water = in_water && water.contains(joint);
      }
      if (!in_water) {
        ++out->smoothed_out_of_water;
        continue;
      }
      poses.push_back(pose);
      pose_sigmas.push_back(RowSigma(sigmas[i], ScaleSigmaOf(f)));
      weighed.push_back(filtered.weighed);
      rows.push_back(&*row);
    }
    SetSmoothedRows(poses, pose_sigmas, weighed, fit_options_.size_uncertainty > 0.0 || options_.inputs.Segmented(),
                    rows);
  }
  out->filtered_frames[f].clear();
  out->rows.Release(int(f));
}

void TrackRun::WriteViewRows(int frame, const FrameInputs& inputs, const ShoalFrame& shoal_frame, MainOutputs* out) {
  for (int v = 0; v < num_views_; ++v) {
    const ViewFrame& view_frame = inputs.frames[v];
    int mirrors = 0;
    for (BlobRole role : shoal_frame.association.role[v]) mirrors += role == BlobRole::kMirrorImage;
    summary_.num_mirror_images += mirrors;
    summary_.num_missing_inputs += view_frame.input != FrameInput::kOk;
    summary_.num_small_blobs[v] += int(view_frame.small_blob_areas.size());
    out->frames_with_only_small_blobs[v] += view_frame.blobs.empty() && !view_frame.small_blob_areas.empty();
    for (int area : view_frame.small_blob_areas) ++out->small_blob_areas[v][area];
    out->views_csv << frame << ',' << views_[v].name << ',' << FrameInputName(view_frame.input) << ','
                   << view_frame.blobs.size() << ',' << mirrors;
    for (size_t f = 0; f < size_t(options_.shoal.num_fish); ++f) {
      out->views_csv << ',';
      int area = 0;
      for (int blob : shoal_frame.followed[f][v]) area += view_frame.blobs[blob].area;
      if (!shoal_frame.followed[f][v].empty()) out->views_csv << area;
    }
    out->views_csv << '\n';
  }
}

void TrackRun::WriteOverlays(int frame, const FrameInputs& inputs, const ShoalFrame& shoal_frame, MainOutputs* out) {
  if (out->overlays.empty()) return;
  const std::vector<std::vector<OverlayFish>> fish_of_view =
      OverlayFishOfViews(views_, shoal_frame, FishModels(), options_.fit, &out->drawing);
  for (int v = 0; v < num_views_; ++v) {
    const ViewFrame& view_frame = inputs.frames[v];
    out->overlays[v]->Write(view_frame.image, frame, FrameInputName(view_frame.input), fish_of_view[v],
                            UnfollowedPoints(view_frame.blobs, v, shoal_frame));
  }
}

void TrackRun::AddResultRows(int frame, const ShoalFrame& shoal_frame, const ShoalTracker& shoal, MainOutputs* out) {
  for (size_t f = 0; f < size_t(options_.shoal.num_fish); ++f) {
    const std::optional<FishTracker::Frame>& result = shoal_frame.fish[f];
    if (!result) {
      ++summary_.frames_per_status[TrackStatus::kNoSilhouette];
      continue;
    }
    ++summary_.frames_per_status[result->status];
    const bool in_track = shoal.tracker(f).filter().initialized();
    if (out->smoothing && in_track) {
      out->filtered_frames[f].push_back({frame, RowSigma(result->sigmas, ScaleSigmaOf(f))});
    }
    if (result->params.empty()) continue;
    FishFrameParams row{frame,
                        static_cast<int>(f),
                        rig_->layout().Unpack(result->params),
                        result->fit.rms_px,
                        result->fit.iterations,
                        result->status,
                        RowSigma(ReportedSigmas(*result), ScaleSigmaOf(f))};
    // With several fish, the identity confidence of a fitted row (a coasted one follows no blob).
    if (options_.shoal.num_fish > 1 && f < shoal_frame.identity_confidence.size() && result->fit.iterations > 0) {
      row.identity_confidence = shoal_frame.identity_confidence[f];
    }
    out->rows.Add(std::move(row), out->smoothing && in_track);
  }
}

TrackSummary TrackRun::MainPass(const std::filesystem::path& out_dir) {
  std::error_code error;
  std::filesystem::create_directories(out_dir, error);
  if (error) FISHMOCAP_THROW(out_dir.string() << ": cannot create the output folder (" << error.message() << ")");
  std::vector<std::unique_ptr<OverlayWriter>> overlays;
  if (!options_.outputs.overlay.empty()) {
    for (const View& view : views_) {
      const double rate = view.input->frames_per_second() > 0 ? view.input->frames_per_second() : frame_rate_;
      overlays.push_back(std::make_unique<OverlayWriter>(
          options_.outputs.overlay, view.name, view.camera.pinhole().width(), view.camera.pinhole().height(), rate));
    }
  }
  // The model the rows' parameters apply to, in glTF's axes: the exports and
  // the viewer find it here (and read it without axis options).
  WriteGltf(model_, out_dir / "model.glb");
  for (size_t f = 0; f < summary_.shapes.size(); ++f) {
    if (summary_.shapes[f])
      WriteGltf(f < own_models_.size() ? own_models_[f]->model : model_, out_dir / FishModelFile(int(f)));
  }
  std::ofstream views_csv(out_dir / "views.csv");
  views_csv << "frame,camera,input,blobs,mirror_images,fish_blob_area";
  for (int f = 1; f < options_.shoal.num_fish; ++f) views_csv << ",fish_blob_area_" << f;
  views_csv << '\n';

  // The summary's counts are of the main pass.
  summary_.num_tracks_started = 0;
  summary_.tracks_ended.clear();
  summary_.num_exchanged_by_shape = 0;
  // With size estimation, each fish's track also learns its own size from
  // its first fits, within the pre-pass's bounds about the shoal's scale.
  FishTrackerOptions main_tracker = options_.tracking.fish;
  // The individual's shaped model is this run's own: its database is not
  // kept (it would replace the template's in the cache file).
  if (!summary_.shapes.empty()) main_tracker.init_database_cache.clear();
  FitOptions main_fit = fit_options_;
  if (options_.fish_model.estimate_size > 0 && summary_.shapes.empty()) {
    main_tracker.own_size_frames = options_.fish_model.estimate_size;
    main_fit.scale_min *= summary_.scale.x();
    main_fit.scale_max *= summary_.scale.x();
  }
  // Smoothing needs a track's whole filter history and holds its rows until
  // it ends; without it the filter keeps one frame and rows go out at once.
  const bool smoothing = options_.tracking.smooth.value_or(views_.size() == 1);
  main_tracker.keep_filter_history = smoothing;
  const std::unique_ptr<ShoalTracker> shoal = MakeShoal(main_tracker, main_fit, summary_.scale.maxCoeff());
  std::vector<const FishRig*> rigs;
  bool scale_sigma = false;
  for (size_t f = 0; f < size_t(options_.shoal.num_fish); ++f) {
    rigs.push_back(ModelOf(f).rig);
    scale_sigma = scale_sigma || std::isfinite(ScaleSigmaOf(f));
  }
  MainOutputs out(out_dir, rigs, model_, scale_sigma, views_.size());
  out.views_csv = std::move(views_csv);
  out.overlays = std::move(overlays);
  out.smoothing = smoothing;
  auto smooth = [this, &out](size_t f, const FishTracker& tracker) { SmoothAndRelease(f, tracker, &out); };
  StartViews(last_, !out.overlays.empty(), true);
  Progress progress("frames", last_ - first_, options_.outputs.quiet);
  for (int frame = first_; frame < last_; ++frame) {
    LogDebug("frame {}", frame);  // the debug lines below it are this frame's
    const FrameInputs inputs = ReadFrame();
    const ShoalFrame shoal_frame = StepShoal(shoal.get(), inputs, smooth);
    ++summary_.num_frames;
    progress.Advance();
    if (options_.outputs.progress) options_.outputs.progress("frames", frame - first_ + 1, last_ - first_);
    stage_.Restart();
    WriteViewRows(frame, inputs, shoal_frame, &out);
    WriteOverlays(frame, inputs, shoal_frame, &out);
    summary_.write_seconds += stage_.ElapsedSeconds();
    AddResultRows(frame, shoal_frame, *shoal, &out);
  }
  progress.Finish();
  for (View& view : views_) view.input->Stop();
  out.overlays.clear();
  ReportSmallBlobs(views_, summary_, out.small_blob_areas, out.frames_with_only_small_blobs);
  if (!out.views_csv) FISHMOCAP_THROW((out_dir / "views.csv").string() << ": cannot write");
  for (size_t f = 0; f < size_t(options_.shoal.num_fish); ++f) smooth(f, shoal->tracker(f));
  if (out.smoothed_out_of_water > 0) {
    LogInfo("{} rows keep their fitted pose: smoothed, it put a joint outside the water", out.smoothed_out_of_water);
  }
  stage_.Restart();
  out.rows.Close();
  summary_.write_seconds += stage_.ElapsedSeconds();
  init_database_.Close();  // keeps what it rendered in its cache file
  summary_.total_seconds = total_.ElapsedSeconds();
  summary_.init_database_seconds = init_database_.Seconds();
  WriteSummaryJson(out_dir / "summary.json", options_, model_, *rig_, fit_options_, views_, frame_rate_,
                   {first_, last_}, summary_);
  return summary_;
}

}  // namespace

TrackSummary RunTrack(const TrackOptions& options, const std::filesystem::path& out_dir) {
  TrackRun run(options);
  run.EstimateSize();
  run.EstimateShape();
  return run.MainPass(out_dir);
}

}  // namespace fishmocap
