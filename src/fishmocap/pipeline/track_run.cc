#include "fishmocap/pipeline/track_run.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <future>
#include <limits>
#include <map>
#include <optional>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <nlohmann/json.hpp>

#include "fishmocap/imaging/blob_association.h"
#include "fishmocap/imaging/observed_contour.h"
#include "fishmocap/io/overlay_video.h"
#include "fishmocap/pipeline/view_input.h"
#include "fishmocap/imaging/image_io.h"
#include "fishmocap/io/result_folder.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/model/model_info.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/track/blob_assignment.h"
#include "fishmocap/track/fish_tracker.h"
#include "fishmocap/track/kalman.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"
#include "fishmocap/util/progress.h"
#include "fishmocap/util/timer.h"

namespace fishmocap {
namespace {

constexpr double kDegrees = M_PI / 180.0;
// A motion prior's standard deviation that constrains nothing (SI units).
constexpr double kUnconstrainedSigma = 1e3;
// Blobs smaller than this fraction of the smallest expected fish silhouette in
// a view (MinimumBlobArea) are segmentation noise.
constexpr double kMinimumBlobFraction = 0.25;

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

// Model extents (metres, at scale 1): the longest side of its bounding box,
// the area of the smallest cross-section of the box (seen end-on), and the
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
  const auto body = std::max_element(model.groups.begin(), model.groups.end(), [](const MeshGroup& a, const MeshGroup& b) {
    return a.triangles.size() < b.triangles.size();
  });
  Eigen::AlignedBox3d body_box;
  if (body != model.groups.end()) {
    for (const Eigen::Vector3i& triangle : body->triangles) {
      for (int k = 0; k < 3; ++k) body_box.extend(model.vertices[size_t(triangle(k))].position);
    }
  }
  const double body_length = body_box.isEmpty() ? sides(2) : body_box.sizes().x();
  return {sides(2), sides(0) * sides(1), body_length};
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
      blob_views.push_back({&views[v].camera, &frames[v].blobs, frames[v].input == FrameInput::kOk && frames[v].whole_image});
    }
    for (const AssociatedFish& fish : AssociateBlobs(blob_views, tank, association).fish) {
      std::vector<FishObservation> observed(views.size());
      for (size_t v = 0; v < views.size(); ++v) {
        if (fish.blob_of_view[v] >= 0) observed[v] = ObserveBlobs(frames[v].blobs, {fish.blob_of_view[v]});
      }
      const std::optional<Eigen::Vector3d> position =
          fish.num_views >= 2 ? std::optional<Eigen::Vector3d>(fish.position) : InitialPosition(Cameras(views), observed, tank);
      if (!position) continue;
      for (size_t v = 0; v < views.size(); ++v) {
        if (fish.blob_of_view[v] < 0) continue;
        ratios.push_back(BlobLengthRatio(frames[v].blobs[fish.blob_of_view[v]], views[v].camera, *position, model_length));
      }
    }
  }
  return ratios;
}

// Fish that the association reports in a frame, at least: other fish in view
// are told apart from the one the track follows instead of taking its place
// when their blobs are larger.
constexpr int kMaxAssociatedFish = 8;

}  // namespace

void TrackOptions::Check() const {
  FISHMOCAP_CHECK(!masks.empty() || !videos.empty() || !images.empty())
      << "at least one view: --masks, --video or --images CAM=…";
  FISHMOCAP_CHECK(bend_params >= 0 || bend_params == kFullChainBends || bend_params == kDefaultBends)
      << "--bend-params must be >= 0 or full";
  FISHMOCAP_CHECK(num_fish >= 1) << "--fish must be >= 1";
  FISHMOCAP_CHECK(duplicate_distance_lengths >= 0) << "duplicate_distance_lengths must be >= 0";
  FISHMOCAP_CHECK(estimate_size >= 0) << "--estimate-size must be >= 0";
  FISHMOCAP_CHECK(model_scale > 0.0 && std::isfinite(model_scale)) << "--model-scale must be > 0";
  FISHMOCAP_CHECK(first_frame >= 0 && (last_frame < 0 || last_frame > first_frame)) << "--frames A:B needs 0 <= A < B";
  FISHMOCAP_CHECK(frame_rate >= 0 && std::isfinite(frame_rate)) << "--fps must be > 0";
  FISHMOCAP_CHECK(empty_leading_frames >= 0) << "--empty-frames must be >= 0";
  FISHMOCAP_CHECK(empty_leading_frames > 0 || background_samples >= 3)
      << "--background-samples must be >= 3";
  segmentation.Check();
  tracker.Check();
  fit.Check();
}

double BlobLengthRatio(const ObservedBlob& blob, const RefractiveCamera& camera, const Eigen::Vector3d& position,
                       double model_length) {
  // The longest extent over at most 512 of the contour points.
  const std::vector<Eigen::Vector2d>& points = blob.points;
  const size_t stride = points.size() / 512 + 1;
  double longest = 0.0;
  for (size_t i = 0; i < points.size(); i += stride) {
    for (size_t j = i + stride; j < points.size(); j += stride) longest = std::max(longest, (points[i] - points[j]).norm());
  }
  // The model's length, projected as a short piece (an eighth of it, so that
  // its ends stay in the water near walls and for models far too large)
  // scaled up: the projection is nearly linear over a fish.
  constexpr double kPiece = 0.125;
  double projected = 0.0;
  for (const Eigen::Vector3d& axis : {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()}) {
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
  if (options.frame_rate > 0) {
    rate = options.frame_rate;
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
  const bool masks_of_one_fish = options.videos.empty() && options.images.empty() && options.num_fish == 1;
  return masks_of_one_fish ? RobustLoss::kNone : RobustLoss::kCauchy;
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
  const int chain_bends = int(FishRig(model).chain().size()) - 1;
  rig_options.num_bend = options.bend_params == kFullChainBends ? chain_bends
                         : options.bend_params == kDefaultBends ? std::min(kDefaultBendCount, chain_bends)
                                                                : options.bend_params;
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
  // With several fish the threads step different fish (step_tracks), each
  // fit in one thread.
  if (options.num_fish > 1) fit_options.num_threads = 1;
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
    segmentation.min_blob_area =
        MinimumBlobArea(camera, scene.tank, model_size, options.model_scale, kMinimumBlobFraction);
    views.push_back({spec.camera, camera, std::make_unique<ViewInput>(spec, camera.pinhole(), segmentation)});
  }
  std::vector<std::pair<std::string, double>> video_rates;
  for (const View& view : views) {
    if (view.input->frames_per_second() > 0) video_rates.emplace_back(view.name, view.input->frames_per_second());
  }
  const double frame_rate = ResolveFrameRate(options, video_rates);
  const std::vector<const RefractiveCamera*> cameras = Cameras(views);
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
  for (int k = 0; k < 3; ++k) defaults[rig.layout().ScaleIndex() + k] = options.model_scale;

  TrackSummary summary;
  summary.scale = Eigen::Vector3d::Constant(options.model_scale);
  summary.num_small_blobs.assign(views.size(), 0);
  // Each view's smallest blob for fish of `scale` (the model's scale factor).
  auto keep_blobs_of = [&](double scale) {
    for (View& view : views) {
      view.input->SetMinimumBlobArea(MinimumBlobArea(view.camera, scene.tank, model_size, scale, kMinimumBlobFraction));
    }
  };
  // Built at the first initialisation that needs it, shared by the size
  // pre-pass, the main pass and all fish.
  SharedInitialisationDatabase init_database;
  AssociationOptions association_options;
  association_options.fish_length = model_size.length;
  association_options.max_fish = std::max(kMaxAssociatedFish, options.num_fish);
  const int num_views = static_cast<int>(views.size());

  // One fish id's track. A dropped duplicate starts a new tracker (and filter)
  // for the id; smoothing runs per tracker over the frames it stepped.
  struct FishTrack {
    std::unique_ptr<FishTracker> tracker;
    std::vector<int> filtered_frames;  // frames that stepped the tracker's filter, in order
  };
  auto make_tracks = [&](const FitOptions& fit) {
    std::vector<FishTrack> tracks(options.num_fish);
    for (FishTrack& track : tracks) {
      track.tracker = std::make_unique<FishTracker>(options.tracker, frame_rate, rig, extractor, fit, scene.tank, &init_database);
    }
    return tracks;
  };

  // Reads every view's next frame, associates the blobs and picks the blobs of
  // each view that each fish's track follows: for the fish with a track, the
  // gated global assignment of their predictions to the blobs
  // (AssignTracksToBlobs); a tracked fish of several that gets no blob
  // coasts. A fish without a track (or the only fish, when its track follows
  // no blob in any view) takes the first
  // associated fish none of whose blobs another fish took, and in the views
  // where that fish has no blob, the blob it may hide in (HiddenBlobs). With
  // several fish, a tracked fish also follows another tracked fish's blob where that blob
  // meets the box of its own predicted joints in the view, grown by a quarter
  // of the box's larger side: a fish partly hidden behind another shows there
  // (and perhaps as pieces of its own), and the two are fitted jointly.
  struct FrameInputs {
    std::vector<ViewFrame> frames;
    BlobAssociation association;
    std::vector<std::vector<FishObservation>> observed;         // [fish][view]: the union of its blobs
    std::vector<std::vector<std::vector<int>>> followed;  // [fish][view]: the blobs the fish's track follows
    std::vector<double> identity_confidence;               // [fish]: AssignTracksToBlobs
    bool any_input = false;
  };
  Timer stage;
  ThreadCpuTimer fit_cpu;  // the fits run in this thread
  tbb::task_arena arena(std::max(1, options.tracker.init_database.num_threads));  // step_tracks' threads
  auto next_frame = [&](std::vector<FishTrack>& tracks, const std::vector<double>& defaults) {
    FrameInputs inputs;
    std::vector<BlobView> blob_views;
    for (View& view : views) inputs.frames.push_back(view.input->Next());
    std::vector<std::vector<bool>> taken(num_views);
    for (int v = 0; v < num_views; ++v) {
      const ViewFrame& frame = inputs.frames[v];
      summary.read_seconds += frame.read_seconds;
      summary.segment_seconds += frame.segment_seconds;
      inputs.any_input = inputs.any_input || frame.input == FrameInput::kOk;
      blob_views.push_back({&views[v].camera, &frame.blobs, frame.input == FrameInput::kOk && frame.whole_image});
      taken[v].assign(frame.blobs.size(), false);
    }
    stage.Restart();
    association_options.fish_length = model_size.length * summary.scale.maxCoeff();
    const size_t num_fish = tracks.size();
    std::vector<std::vector<double>> predicted(num_fish);
    for (size_t f = 0; f < num_fish; ++f) {
      const ConstantVelocityFilter& filter = tracks[f].tracker->filter();
      if (!filter.initialized()) continue;
      predicted[f] = filter.PredictNext();
      const Eigen::Vector3d root = InsideWater(Eigen::Vector3d(predicted[f].data()), scene.tank);
      for (int v = 0; v < num_views; ++v) {
        Eigen::Vector2d pixel;
        if (views[v].camera.Project(root, RefractionMethod::kExact, &pixel) == Visibility::kOk) {
          blob_views[v].tracked_pixels.push_back(pixel);
        }
      }
    }
    inputs.association = AssociateBlobs(blob_views, scene.tank, association_options);
    inputs.followed.assign(num_fish, std::vector<std::vector<int>>(num_views));
    auto take = [&](size_t f, const std::vector<int>& blobs) {
      for (int v = 0; v < num_views; ++v) {
        inputs.followed[f][v].clear();
        if (blobs[v] < 0) continue;
        inputs.followed[f][v].push_back(blobs[v]);
        taken[v][blobs[v]] = true;
      }
    };
    auto follows_any = [&](size_t f) {
      bool any = false;
      for (const std::vector<int>& blobs : inputs.followed[f]) any = any || !blobs.empty();
      return any;
    };
    std::vector<std::optional<TrackPrediction>> predictions(num_fish);
    for (size_t f = 0; f < num_fish; ++f) {
      if (predicted[f].empty()) continue;
      const std::vector<double> sigma = tracks[f].tracker->filter().PredictNextSigma();
      predictions[f] = TrackPrediction{InsideWater(Eigen::Vector3d(predicted[f].data()), scene.tank),
                                       Eigen::Vector3d(sigma[PoseLayout::kX], sigma[PoseLayout::kY],
                                                       sigma[PoseLayout::kZ])
                                           .cwiseAbs2()
                                           .asDiagonal()};
    }
    BlobAssignmentOptions assignment_options;
    assignment_options.fish_length = association_options.fish_length;
    const TrackBlobs assigned = AssignTracksToBlobs(inputs.association, blob_views, predictions, assignment_options);
    inputs.identity_confidence = assigned.identity_confidence;
    for (size_t f = 0; f < num_fish; ++f) {
      if (predictions[f]) take(f, assigned.blob_of_view[f]);
    }
    for (size_t f = 0; f < num_fish; ++f) {
      // A tracked fish of several that follows no blob coasts: a free blob
      // beyond its gate is another fish (or none), not a place to jump to.
      if (follows_any(f) || (num_fish > 1 && predictions[f])) continue;
      // Free groups: the association's fish, then (several fish) its other
      // pairings and single free fish blobs; those with the most views first,
      // in that order otherwise.
      std::vector<const AssociatedFish*> candidates;
      for (const std::vector<AssociatedFish>* list : {&inputs.association.fish, &inputs.association.alternatives}) {
        for (const AssociatedFish& fish : *list) {
          bool free = true;
          for (int v = 0; v < num_views; ++v) free = free && (fish.blob_of_view[v] < 0 || !taken[v][fish.blob_of_view[v]]);
          if (free && (list == &inputs.association.fish || num_fish > 1)) candidates.push_back(&fish);
        }
      }
      // With several fish, also each free fish blob that no free group holds
      // (its group's other blobs were taken by a fish that chose another
      // pairing), alone.
      std::vector<AssociatedFish> singles;
      for (int v = 0; v < num_views && num_fish > 1; ++v) {
        for (int b = 0; b < static_cast<int>(inputs.association.role[v].size()); ++b) {
          bool held = taken[v][b] || inputs.association.role[v][b] != BlobRole::kFish;
          for (const AssociatedFish* candidate : candidates) held = held || candidate->blob_of_view[v] == b;
          if (held) continue;
          singles.push_back({std::vector<int>(num_views, -1), Eigen::Vector3d::Zero(), 1});
          singles.back().blob_of_view[v] = b;
        }
      }
      for (const AssociatedFish& single : singles) candidates.push_back(&single);
      if (candidates.empty()) continue;
      std::stable_sort(candidates.begin(), candidates.end(),
                       [](const AssociatedFish* a, const AssociatedFish* b) { return a->num_views > b->num_views; });
      // The candidate's blobs per view and its observation: with several
      // fish, a view without a blob of this one may show it merged into
      // another fish's blob (HiddenBlobs), which is then shared.
      struct Start {
        const AssociatedFish* fish;
        std::vector<std::vector<int>> blobs;
        std::vector<FishObservation> observed;
      };
      auto start_of = [&](const AssociatedFish* fish) {
        Start start{fish, std::vector<std::vector<int>>(num_views), {}};
        const std::vector<int> hidden =
            num_fish > 1 ? HiddenBlobs(inputs.association, blob_views, fish->blob_of_view, scene.tank, association_options)
                         : std::vector<int>(num_views, -1);
        for (int v = 0; v < num_views; ++v) {
          if (fish->blob_of_view[v] >= 0) start.blobs[v].push_back(fish->blob_of_view[v]);
          if (hidden[v] >= 0) start.blobs[v].push_back(hidden[v]);
          start.observed.push_back(ObserveBlobs(inputs.frames[v].blobs, start.blobs[v]));
          start.observed.back().shared = hidden[v] >= 0;
        }
        return start;
      };
      Start chosen = start_of(candidates.front());
      // With several fish and no track yet, several pairings of the views'
      // blobs with the most views (fish in line for one camera): the one
      // whose initialisation fits best (the least rms of the trusted ones,
      // else the first) starts the track, with that fit if it is trusted.
      FishTracker& tracker = *tracks[f].tracker;
      const int most_views = candidates.front()->num_views;
      if (num_fish > 1 && !tracker.filter().initialized() && most_views >= 2 && candidates.size() >= 2 &&
          candidates[1]->num_views == most_views) {
        std::optional<FitResult> best;
        for (const AssociatedFish* candidate : candidates) {
          if (candidate->num_views < most_views) break;
          Start start = start_of(candidate);
          const FitResult fit = tracker.TrialInitialisation(cameras, start.observed, defaults);
          const bool better = !best || (tracker.Trusted(fit) && (!tracker.Trusted(*best) || fit.rms_px < best->rms_px));
          if (better) {
            best = fit;
            chosen = std::move(start);
          }
        }
        // Without a trusted one, the track's first Step initialises again on
        // the first, once the frame's shared blobs are known (a blob of this
        // pairing that another fish turns out to share is then judged apart).
        if (tracker.Trusted(*best)) tracker.StartNextWith(*best);
      }
      take(f, chosen.fish->blob_of_view);
      inputs.followed[f] = chosen.blobs;
    }
    const std::vector<std::vector<std::vector<int>>> own = inputs.followed;  // before the additions below
    for (size_t f = 0; f < num_fish && num_fish > 1; ++f) {
      if (predicted[f].empty()) continue;
      const std::vector<Eigen::Vector3d> joints = rig.JointPositions(rig.layout().Unpack(predicted[f]));
      for (int v = 0; v < num_views; ++v) {
        Eigen::AlignedBox2d box;
        for (const Eigen::Vector3d& joint : joints) {
          Eigen::Vector2d pixel;
          if (views[v].camera.Project(joint, RefractionMethod::kExact, &pixel) == Visibility::kOk) box.extend(pixel);
        }
        if (box.isEmpty()) continue;
        const double margin = 0.25 * box.sizes().maxCoeff();
        box.min() -= Eigen::Vector2d::Constant(margin);
        box.max() += Eigen::Vector2d::Constant(margin);
        std::vector<int>& mine = inputs.followed[f][v];
        for (size_t g = 0; g < num_fish; ++g) {
          if (g == f || predicted[g].empty()) continue;
          for (int blob : own[g][v]) {
            if (box.intersects(PixelBox(inputs.frames[v].blobs[blob])) && std::find(mine.begin(), mine.end(), blob) == mine.end()) mine.push_back(blob);
          }
        }
      }
    }
    inputs.observed.assign(num_fish, std::vector<FishObservation>(num_views));
    // While some fish has no track, the next frames are segmented whole: a
    // fish may appear anywhere, not only near the blobs seen so far.
    bool all_tracked = true;
    for (const FishTrack& track : tracks) all_tracked = all_tracked && track.tracker->filter().initialized();
    const bool whole_frame = !all_tracked;
    for (int v = 0; v < num_views; ++v) {
      std::vector<Segmenter::PixelBox> focus;
      for (const AssociatedFish& fish : inputs.association.fish) {
        if (whole_frame) break;
        if (fish.blob_of_view[v] < 0) continue;
        const ObservedBlob& blob = inputs.frames[v].blobs[fish.blob_of_view[v]];
        focus.push_back({blob.min_u, blob.min_v, blob.max_u, blob.max_v});
      }
      std::vector<int> followers(inputs.frames[v].blobs.size(), 0);
      for (size_t f = 0; f < num_fish; ++f) {
        for (int blob : inputs.followed[f][v]) ++followers[blob];
      }
      for (size_t f = 0; f < num_fish; ++f) {
        FishObservation& observation = inputs.observed[f][v];
        observation = ObserveBlobs(inputs.frames[v].blobs, inputs.followed[f][v]);
        for (int blob : inputs.followed[f][v]) observation.shared = observation.shared || followers[blob] > 1;
      }
      views[v].input->Focus(focus);
    }
    summary.associate_seconds += stage.ElapsedSeconds();
    return inputs;
  };
  // Fish whose tracks follow one blob in some view (an occlusion: fish merged
  // into one silhouette) are fitted together from their predictions
  // (FrameFitter::FitJointly): in each view, every point of the union of
  // their blobs is compared with the nearest of their contours, so each
  // fish explains its own part of a merged silhouette. A trusted joint fit
  // steps each of their filters; otherwise their results stay empty, for
  // step_tracks to fit each fish on its own. `joint_fitters`: by number of
  // fish, built when first needed.
  auto fit_occlusions_jointly = [&](const FrameInputs& inputs, std::vector<FishTrack>* tracks,
                                    std::map<size_t, std::unique_ptr<FrameFitter>>* joint_fitters,
                                    std::vector<std::optional<FishTracker::Frame>>* results) {
    const size_t num_fish = tracks->size();
    std::vector<size_t> group(num_fish);
    for (size_t f = 0; f < num_fish; ++f) group[f] = f;
    auto root = [&](size_t f) {
      while (group[f] != f) f = group[f];
      return f;
    };
    auto tracked = [&](size_t f) { return (*tracks)[f].tracker->filter().initialized(); };
    for (int v = 0; v < num_views; ++v) {
      for (size_t f = 0; f < num_fish; ++f) {
        for (size_t g = f + 1; g < num_fish; ++g) {
          const std::vector<int>& mine = inputs.followed[f][v];
          bool share = false;
          for (int blob : inputs.followed[g][v]) share = share || std::find(mine.begin(), mine.end(), blob) != mine.end();
          if (!share || !tracked(f) || !tracked(g)) continue;
          const size_t a = root(f), b = root(g);  // the smaller root stays the group's
          group[std::max(a, b)] = std::min(a, b);
        }
      }
    }
    for (size_t first = 0; first < num_fish; ++first) {
      std::vector<size_t> members;
      for (size_t f = first; f < num_fish; ++f) {
        if (root(f) == first && tracked(f)) members.push_back(f);
      }
      if (members.size() < 2) continue;
      std::vector<ViewObservation> fit_views;
      for (int v = 0; v < num_views; ++v) {
        std::vector<int> blobs;
        for (size_t f : members) {
          for (int blob : inputs.followed[f][v]) {
            if (std::find(blobs.begin(), blobs.end(), blob) == blobs.end()) blobs.push_back(blob);
          }
        }
        if (!blobs.empty()) fit_views.push_back({&views[v].camera, ObserveBlobs(inputs.frames[v].blobs, blobs).points});
      }
      std::vector<std::vector<double>> starts, sigmas;
      for (size_t f : members) {
        starts.push_back((*tracks)[f].tracker->filter().PredictNext());
        sigmas.push_back((*tracks)[f].tracker->filter().PredictNextSigma());
        // The size pre-pass measures the scale: no prior on it (the filter
        // holds it nearly fixed).
        if ((*tracks)[f].tracker->fit_options().fit_scale) {
          for (int k = 0; k < 3; ++k) sigmas.back()[rig.layout().ScaleIndex() + k] = kUnconstrainedSigma;
        }
      }
      const FishTracker& lead = *(*tracks)[members.front()].tracker;
      std::unique_ptr<FrameFitter>& fitter = (*joint_fitters)[members.size()];
      if (!fitter) {
        // One joint fit at a time: it takes the run's threads.
        FitOptions joint_options = lead.fit_options();
        joint_options.num_threads = options.fit.num_threads;
        fitter = std::make_unique<FrameFitter>(rig, extractor, joint_options, int(members.size()));
      }
      const std::vector<FitResult> fits = fitter->FitJointly(fit_views, starts, sigmas);
      LogDebug("joint fit of {} fish (first {}): {}", members.size(), members.front(), fits.front().BriefReport());
      if (!lead.Trusted(fits.front())) continue;
      for (size_t i = 0; i < members.size(); ++i) {
        (*results)[members[i]] = (*tracks)[members[i]].tracker->Accept(fits[i], sigmas[i], fit_views);
      }
    }
  };
  // Steps every fish's track with the frame (joint fits of occlusions first,
  // then each other fish on its own; without any input, coasts them), then
  // drops duplicates (TrackOptions::duplicate_distance_lengths); calls
  // `dropped(f)` before replacing fish f's tracker. Per fish: nullopt when it
  // has no track yet and no view shows it.
  auto step_tracks = [&](const FrameInputs& inputs, const std::vector<double>& defaults, std::vector<FishTrack>* tracks,
                         std::map<size_t, std::unique_ptr<FrameFitter>>* joint_fitters,
                         const std::function<void(size_t)>& dropped) {
    stage.Restart();
    fit_cpu.Restart();
    std::vector<std::optional<FishTracker::Frame>> results(tracks->size());
    if (inputs.any_input) fit_occlusions_jointly(inputs, tracks, joint_fitters, &results);
    summary.fit_cpu_seconds += fit_cpu.ElapsedSeconds();
    // The other fish step on their own, in parallel: each tracker is its own
    // state, so the results do not depend on the threads.
    std::vector<double> step_cpu_seconds(tracks->size(), 0.0);
    arena.execute([&] {
      tbb::parallel_for(size_t(0), tracks->size(), [&](size_t f) {
        const ThreadCpuTimer step_cpu;
        FishTracker& tracker = *(*tracks)[f].tracker;
        if (results[f]) return;
        if (inputs.any_input) {
          results[f] = tracker.Step(cameras, inputs.observed[f], defaults);
        } else if (tracker.filter().initialized()) {
          results[f] = tracker.Coast(TrackStatus::kNoInput);
        }
        step_cpu_seconds[f] = step_cpu.ElapsedSeconds();
      });
    });
    for (const double seconds : step_cpu_seconds) summary.fit_cpu_seconds += seconds;
    fit_cpu.Restart();
    const double duplicate_distance = options.duplicate_distance_lengths * association_options.fish_length;
    auto fitted = [&](size_t f) {
      return results[f] && IsFittedPose(results[f]->status);
    };
    for (size_t f = 0; f < tracks->size(); ++f) {
      for (size_t g = f + 1; g < tracks->size() && fitted(f); ++g) {
        if (!fitted(g) || (Eigen::Vector3d(results[f]->params.data()) - Eigen::Vector3d(results[g]->params.data())).norm() >
                              duplicate_distance) {
          continue;
        }
        const size_t worse = results[g]->fit.model_median_px >= results[f]->fit.model_median_px ? g : f;
        LogInfo("fish {} and fish {} were fitted to one fish ({:.1f} mm apart): fish {} is dropped and starts again",
                f, g, 1e3 * (Eigen::Vector3d(results[f]->params.data()) - Eigen::Vector3d(results[g]->params.data())).norm(),
                worse);
        dropped(worse);
        (*tracks)[worse].tracker = std::make_unique<FishTracker>(
            options.tracker, frame_rate, rig, extractor, (*tracks)[worse].tracker->fit_options(), scene.tank, &init_database);
        (*tracks)[worse].filtered_frames.clear();
        results[worse] = FishTracker::Frame{{}, results[worse]->fit, TrackStatus::kLost, {}};
      }
    }
    summary.fit_seconds += stage.ElapsedSeconds();
    summary.fit_cpu_seconds += fit_cpu.ElapsedSeconds();
    return results;
  };
  auto start_views = [&](int end, bool keep_frames, bool write_masks) {
    for (View& view : views) {
      view.input->Start(options.first_frame, end, keep_frames,
                        write_masks && !options.write_masks.empty() ? options.write_masks / view.name
                                                                    : std::filesystem::path());
    }
  };

  // Size pre-pass (reference 4.6): fit the scale with the pose over the first
  // frames and average it, over all fish.
  if (options.estimate_size > 0) {
    const int end = std::min(last, options.first_frame + options.estimate_size);
    // The blobs' own size first, from blobs down to a quarter of the model's
    // length (SizeFromBlobs): a model far too large or small would find no
    // fish to start from.
    double start_scale = options.model_scale;
    {
      keep_blobs_of(0.25 * options.model_scale);
      start_views(end, false, false);
      AssociationOptions association = association_options;
      association.fish_length = model_size.length * options.model_scale;
      // A blob shows the body, with or without the fins (a caudal fin seen
      // edge-on from above, a translucent one lost by the segmentation): the
      // model's length between the two.
      const std::vector<double> ratios = BlobLengthRatios(views, end - options.first_frame, scene.tank, association,
                                                          std::sqrt(model_size.length * model_size.body_length));
      const double blob_scale = SizeFromBlobs(ratios);
      // Only a size that the pre-pass's bounds would not reach from the
      // model's (FitOptions::scale_min, scale_max) replaces it: the estimate
      // is rough (a lost translucent tail fin shortens every blob).
      const FitOptions& bounds = fit_options;
      if (!std::isfinite(blob_scale)) {
        LogInfo("no blob of the first {} frames was associated as a fish: the size pre-pass starts from {:.3g}",
                end - options.first_frame, options.model_scale);
      } else if (blob_scale > bounds.scale_max * options.model_scale ||
                 blob_scale < bounds.scale_min * options.model_scale) {
        LogInfo("the blobs say the fish are {:.3g} times the model's length ({} blobs), not {:.3g}: the size pre-pass "
                "starts from {:.3g}", blob_scale, ratios.size(), options.model_scale, blob_scale);
        start_scale = blob_scale;
        for (int k = 0; k < 3; ++k) defaults[rig.layout().ScaleIndex() + k] = start_scale;
      }
      keep_blobs_of(fit_options.scale_min * start_scale);
    }
    FitOptions fit = fit_options;
    fit.fit_scale = true;
    fit.scale_min *= start_scale;
    fit.scale_max *= start_scale;
    std::vector<FishTrack> tracks = make_tracks(fit);
    std::map<size_t, std::unique_ptr<FrameFitter>> joint_fitters;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double sum_squared_length = 0.0;
    int used = 0;
    summary.scale = Eigen::Vector3d::Constant(start_scale);  // unless a fit measures it
    start_views(end, false, false);
    Progress progress("size frames", end - options.first_frame, options.quiet);
    for (int frame = options.first_frame; frame < end; ++frame) {
      const FrameInputs inputs = next_frame(tracks, defaults);
      for (const auto& result : step_tracks(inputs, defaults, &tracks, &joint_fitters, [](size_t) {})) {
        if (result && HasDeterminedPose(result->status)) {
          const Eigen::Map<const Eigen::Vector3d> scale(result->params.data() + rig.layout().ScaleIndex());
          sum += scale;
          sum_squared_length += scale.x() * scale.x();
          ++used;
        }
      }
      progress.Advance();
    }
    progress.Finish();
    if (used > 0) summary.scale = sum / used;
    if (used > 1) {
      const double mean = summary.scale.x();
      summary.scale_sigma = std::sqrt(std::max(0.0, (sum_squared_length - used * mean * mean) / (used - 1)));
    }
    if (used == 0) {
      LogWarning("the size pre-pass made no trusted fit with a determined position in {} frames: the scale stays "
                 "{:.3g}", end - options.first_frame, start_scale);
    }
    LogInfo("estimated scale {:.4f} {:.4f} {:.4f} from {} fits", summary.scale.x(), summary.scale.y(),
            summary.scale.z(), used);
    for (int k = 0; k < 3; ++k) defaults[rig.layout().ScaleIndex() + k] = summary.scale(k);
    keep_blobs_of(summary.scale.minCoeff());
  }

  std::error_code error;
  std::filesystem::create_directories(out_dir, error);
  if (error) FISHMOCAP_THROW(out_dir.string() << ": cannot create the output folder (" << error.message() << ")");
  const bool overlay = !options.overlay.empty();
  std::vector<std::unique_ptr<OverlayWriter>> overlays;
  if (overlay) {
    for (const View& view : views) {
      const double rate = view.input->frames_per_second() > 0 ? view.input->frames_per_second() : frame_rate;
      overlays.push_back(std::make_unique<OverlayWriter>(options.overlay, view.name, view.camera.pinhole().width(),
                                                         view.camera.pinhole().height(), rate));
    }
  }
  std::ofstream views_csv(out_dir / "views.csv");
  views_csv << "frame,camera,input,blobs,mirror_images,fish_blob_area";
  for (int f = 1; f < options.num_fish; ++f) views_csv << ",fish_blob_area_" << f;
  views_csv << '\n';

  std::vector<FishTrack> tracks = make_tracks(fit_options);
  std::map<size_t, std::unique_ptr<FrameFitter>> joint_fitters;
  std::vector<FishFrameParams> rows;
  std::map<std::pair<int, int>, size_t> row_of;  // (fish, frame) → index into rows
  // Replaces the rows of fish f's current tracker by its smoothed estimates.
  auto smooth = [&](size_t f) {
    const FishTrack& track = tracks[f];
    if (!options.smooth || !track.tracker->filter().initialized()) return;
    std::vector<std::vector<double>> sigmas;
    const std::vector<std::vector<double>> smoothed = track.tracker->filter().Smooth(&sigmas);
    for (size_t i = 0; i < track.filtered_frames.size() && i < smoothed.size(); ++i) {
      const auto found = row_of.find({static_cast<int>(f), track.filtered_frames[i]});
      if (found == row_of.end()) continue;
      rows[found->second].pose = rig.layout().Unpack(smoothed[i]);
      rows[found->second].sigma = RowSigma(sigmas[i], summary.scale_sigma);
    }
  };
  std::vector<std::vector<int>> small_blob_areas(views.size());  // per view, of the main pass
  std::vector<int> frames_with_only_small_blobs(views.size(), 0);  // per view: no blob kept, some dropped as small
  ContourWorkspace workspace;
  ModelContour contour;
  std::vector<Eigen::Vector3d> vertices;
  start_views(last, overlay, true);
  Progress progress("frames", last - options.first_frame, options.quiet);
  for (int frame = options.first_frame; frame < last; ++frame) {
    const FrameInputs inputs = next_frame(tracks, defaults);
    const std::vector<std::optional<FishTracker::Frame>> results =
        step_tracks(inputs, defaults, &tracks, &joint_fitters, [&](size_t f) {
          smooth(f);
          ++summary.num_duplicates_dropped;
        });
    ++summary.num_frames;
    progress.Advance();

    stage.Restart();
    for (int v = 0; v < num_views; ++v) {
      const ViewFrame& view_frame = inputs.frames[v];
      int mirrors = 0;
      for (BlobRole role : inputs.association.role[v]) mirrors += role == BlobRole::kMirrorImage;
      summary.num_mirror_images += mirrors;
      summary.num_missing_inputs += view_frame.input != FrameInput::kOk;
      summary.num_small_blobs[v] += int(view_frame.small_blob_areas.size());
      frames_with_only_small_blobs[v] += view_frame.blobs.empty() && !view_frame.small_blob_areas.empty();
      small_blob_areas[v].insert(small_blob_areas[v].end(), view_frame.small_blob_areas.begin(),
                                 view_frame.small_blob_areas.end());
      views_csv << frame << ',' << views[v].name << ',' << FrameInputName(view_frame.input) << ','
                << view_frame.blobs.size() << ',' << mirrors;
      for (size_t f = 0; f < tracks.size(); ++f) {
        views_csv << ',';
        int area = 0;
        for (int blob : inputs.followed[f][v]) area += view_frame.blobs[blob].area;
        if (!inputs.followed[f][v].empty()) views_csv << area;
      }
      views_csv << '\n';
    }
    if (overlay) {
      std::vector<std::vector<OverlayFish>> fish_of_view(num_views);
      for (size_t f = 0; f < tracks.size(); ++f) {
        const std::optional<FishTracker::Frame>& result = results[f];
        if (!result) continue;
        const bool posed = !result->params.empty() && result->status != TrackStatus::kLost;
        if (posed) rig.PoseVertices(rig.layout().Unpack(result->params), &vertices);
        for (int v = 0; v < num_views; ++v) {
          OverlayFish one;
          one.id = static_cast<int>(f);
          one.status = result->status;
          one.rms_px = result->fit.rms_px;
          one.observed = inputs.observed[f][v].points;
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
          fish_of_view[v].push_back(std::move(one));
        }
      }
      for (int v = 0; v < num_views; ++v) {
        const ViewFrame& view_frame = inputs.frames[v];
        std::vector<Eigen::Vector2d> other;
        for (int b = 0; b < static_cast<int>(view_frame.blobs.size()); ++b) {
          bool followed = false;
          for (const std::vector<std::vector<int>>& blobs : inputs.followed) {
            followed = followed || std::find(blobs[v].begin(), blobs[v].end(), b) != blobs[v].end();
          }
          if (!followed) other.insert(other.end(), view_frame.blobs[b].points.begin(), view_frame.blobs[b].points.end());
        }
        overlays[v]->Write(view_frame.image, frame, FrameInputName(view_frame.input), fish_of_view[v], other);
      }
    }
    summary.write_seconds += stage.ElapsedSeconds();
    for (size_t f = 0; f < tracks.size(); ++f) {
      const std::optional<FishTracker::Frame>& result = results[f];
      if (!result) {
        ++summary.frames_per_status[TrackStatus::kNoSilhouette];
        continue;
      }
      ++summary.frames_per_status[result->status];
      if (tracks[f].tracker->filter().initialized()) tracks[f].filtered_frames.push_back(frame);
      if (result->params.empty()) continue;
      row_of[{static_cast<int>(f), frame}] = rows.size();
      rows.push_back({frame, static_cast<int>(f), rig.layout().Unpack(result->params), result->fit.rms_px,
                      result->fit.iterations, result->status, RowSigma(result->sigmas, summary.scale_sigma)});
      // With several fish, the identity confidence of a fitted row (a coasted one follows no blob).
      if (options.num_fish > 1 && f < inputs.identity_confidence.size() && result->fit.iterations > 0) {
        rows.back().identity_confidence = inputs.identity_confidence[f];
      }
    }
  }
  progress.Finish();
  for (View& view : views) view.input->Stop();
  overlays.clear();
  for (size_t v = 0; v < views.size(); ++v) {
    std::vector<int>& areas = small_blob_areas[v];
    if (areas.empty()) continue;
    std::sort(areas.begin(), areas.end());
    // A warning where they may have been the fish: when more than half of
    // the frames kept no blob but dropped smaller ones (fish-free frames at
    // the start of a recording, with some noise, are fewer).
    const int empty = frames_with_only_small_blobs[v];
    const bool suspicious = 2 * empty > summary.num_frames;
    const std::string message = fmt::format(
        "camera '{}': {} blobs dropped as too small for a fish (under {} px, the least a fish {:.3g} times the "
        "model's size covers there; theirs: median {} px, {} to {} px); {} frames kept no other blob{}",
        views[v].name, areas.size(), views[v].input->minimum_blob_area(), summary.scale.minCoeff(),
        areas[areas.size() / 2], areas.front(), areas.back(), empty,
        suspicious ? ": if those were the fish, give --model-scale or --estimate-size" : "");
    if (suspicious) {
      LogWarning("{}", message);
    } else {
      LogInfo("{}", message);
    }
  }
  if (!views_csv) FISHMOCAP_THROW((out_dir / "views.csv").string() << ": cannot write");
  for (size_t f = 0; f < tracks.size(); ++f) smooth(f);
  stage.Restart();
  WriteParamsCsv(out_dir / "params.csv", rows);
  std::vector<JointPosition> joints;
  for (const FishFrameParams& row : rows) {
    if (!HasTrustedPose(row.status)) continue;  // no trusted pose: no joints (docs/file-formats.md)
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
                      {"bend_params", rig.layout().num_bend},
                      {"bend_prior_deg", options.fit.bend_prior_turn * 180.0 / M_PI},
                      {"pitch_prior_deg", options.fit.pitch_prior * 180.0 / M_PI},
                      {"groups", fit_options.groups},
                      {"optional_groups", fit_options.optional_groups},
                      {"estimate_size", options.estimate_size},
                      {"smooth", options.smooth},
                      {"fish", options.num_fish},
                      {"frame_rate", frame_rate},
                      {"model_scale", options.model_scale},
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
  json["frames_per_status"] = nlohmann::json::object();
  for (TrackStatus status : kTrackStatuses) {
    if (status == TrackStatus::kGroundTruth) continue;
    json["frames_per_status"][std::string(TrackStatusName(status))] = summary.FramesWith(status);
  }
  json["frames"] = summary.num_frames;
  json["duplicate_fits_dropped"] = summary.num_duplicates_dropped;
  json["mirror_images_rejected"] = summary.num_mirror_images;
  json["small_blobs_dropped"] = nlohmann::json::object();
  for (size_t v = 0; v < views.size(); ++v) json["small_blobs_dropped"][views[v].name] = summary.num_small_blobs[v];
  json["missing_view_frames"] = summary.num_missing_inputs;
  std::ofstream stream(out_dir / "summary.json");
  if (!(stream << json.dump(2) << "\n")) FISHMOCAP_THROW((out_dir / "summary.json").string() << ": cannot write");
  return summary;
}

}  // namespace fishmocap
