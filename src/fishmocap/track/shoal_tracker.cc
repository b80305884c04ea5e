#include "fishmocap/track/shoal_tracker.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "fishmocap/imaging/observed_contour.h"
#include "fishmocap/track/blob_assignment.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"
#include "fishmocap/util/timer.h"

namespace fishmocap {
namespace {

// The joint fitters' key: the members' rigs, in member order.
std::vector<const FishRig*> ModelKey(const std::vector<FishModelRef>& models) {
  std::vector<const FishRig*> key;
  for (const FishModelRef& model : models) key.push_back(model.rig);
  return key;
}

// A motion prior's standard deviation that constrains nothing (SI units).
constexpr double kUnconstrainedSigma = 1e3;

// The pixel distance from a root (world, metres; kept inside the water) to a
// candidate's blob in the first view that sees both; infinite when none does.
double PixelDistance(const std::vector<BlobView>& views, const Tank& tank, const Eigen::Vector3d& root,
                     const AssociatedFish& candidate) {
  for (size_t v = 0; v < views.size(); ++v) {
    if (candidate.blob_of_view[v] < 0) continue;
    Eigen::Vector2d pixel;
    if (views[v].camera->Project(InsideWater(root, tank), RefractionMethod::kExact, &pixel) != Visibility::kOk) {
      continue;
    }
    return (pixel - ContourCentroid((*views[v].blobs)[size_t(candidate.blob_of_view[v])])).norm();
  }
  return std::numeric_limits<double>::infinity();
}

// Blobs per view already followed by a track this frame.
using TakenBlobs = std::vector<std::vector<bool>>;

// The free groups: the association's fish, then (several fish) its other
// pairings and single free fish blobs that no free group holds (its group's
// other blobs were taken by a track that chose another pairing). `singles`
// holds the latter; the result points into it and into `association`.
std::vector<const AssociatedFish*> FreeCandidates(const BlobAssociation& association, const TakenBlobs& taken,
                                                  size_t num_fish, std::vector<AssociatedFish>* singles) {
  const int num_views = static_cast<int>(taken.size());
  std::vector<const AssociatedFish*> candidates;
  for (const std::vector<AssociatedFish>* list : {&association.fish, &association.alternatives}) {
    for (const AssociatedFish& fish : *list) {
      bool free = true;
      for (int v = 0; v < num_views; ++v) free = free && (fish.blob_of_view[v] < 0 || !taken[v][fish.blob_of_view[v]]);
      if (free && (list == &association.fish || num_fish > 1)) candidates.push_back(&fish);
    }
  }
  singles->clear();
  for (int v = 0; v < num_views && num_fish > 1; ++v) {
    for (int b = 0; b < static_cast<int>(association.role[v].size()); ++b) {
      bool held = taken[v][b] || association.role[v][b] != BlobRole::kFish;
      for (const AssociatedFish* candidate : candidates) held = held || candidate->blob_of_view[v] == b;
      if (held) continue;
      singles->push_back({std::vector<int>(num_views, -1), Eigen::Vector3d::Zero(), 1});
      singles->back().blob_of_view[v] = b;
    }
  }
  for (const AssociatedFish& single : *singles) candidates.push_back(&single);
  return candidates;
}

// `candidates` in the order a track starts from them: those with the most
// views first; then, for an id seen before (`last_root`, with several fish),
// the nearest to where it was last seen; else in the association's order.
std::vector<const AssociatedFish*> StartOrder(const std::vector<const AssociatedFish*>& candidates,
                                              const std::optional<Eigen::Vector3d>& last_root, size_t num_fish,
                                              const std::vector<BlobView>& views, const Tank& tank) {
  std::vector<double> distance(candidates.size(), 0.0);
  if (last_root && num_fish > 1) {
    for (size_t c = 0; c < candidates.size(); ++c) distance[c] = PixelDistance(views, tank, *last_root, *candidates[c]);
  }
  std::vector<size_t> order(candidates.size());
  for (size_t c = 0; c < order.size(); ++c) order[c] = c;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (candidates[a]->num_views != candidates[b]->num_views)
      return candidates[a]->num_views > candidates[b]->num_views;
    return distance[a] < distance[b];
  });
  std::vector<const AssociatedFish*> sorted;
  for (size_t c : order) sorted.push_back(candidates[c]);
  return sorted;
}

// A candidate's blobs per view and its observation, for starting a track:
// with several fish, a view without a blob of this one may show it merged
// into another fish's blob (HiddenBlobs), which is then shared.
struct TrackStart {
  const AssociatedFish* fish;
  std::vector<std::vector<int>> blobs;
  std::vector<FishObservation> observed;
};

TrackStart StartOf(const AssociatedFish* fish, const BlobAssociation& association, const std::vector<BlobView>& views,
                   const Tank& tank, const AssociationOptions& association_options, size_t num_fish) {
  const int num_views = static_cast<int>(views.size());
  TrackStart start{fish, std::vector<std::vector<int>>(num_views), {}};
  const std::vector<int> hidden = num_fish > 1
                                      ? HiddenBlobs(association, views, fish->blob_of_view, tank, association_options)
                                      : std::vector<int>(num_views, -1);
  for (int v = 0; v < num_views; ++v) {
    if (fish->blob_of_view[v] >= 0) start.blobs[v].push_back(fish->blob_of_view[v]);
    if (hidden[v] >= 0) start.blobs[v].push_back(hidden[v]);
    start.observed.push_back(ObserveBlobs(*views[v].blobs, start.blobs[v]));
    start.observed.back().shared = hidden[v] >= 0;
  }
  return start;
}

// Whether two tracks follow a common blob in some view (`a[v]`, `b[v]`: the
// blobs each follows in view v).
bool ShareABlob(const std::vector<std::vector<int>>& a, const std::vector<std::vector<int>>& b) {
  for (size_t v = 0; v < a.size(); ++v) {
    for (int blob : b[v]) {
      if (std::find(a[v].begin(), a[v].end(), blob) != a[v].end()) return true;
    }
  }
  return false;
}

// Whether a track follows a blob in some view.
bool FollowsAny(const std::vector<std::vector<int>>& blobs_of_view) {
  for (const std::vector<int>& blobs : blobs_of_view) {
    if (!blobs.empty()) return true;
  }
  return false;
}

std::vector<const RefractiveCamera*> Cameras(const std::vector<BlobView>& views) {
  std::vector<const RefractiveCamera*> cameras;
  for (const BlobView& view : views) cameras.push_back(view.camera);
  return cameras;
}

// The largest share, over the views of a fit, of a view's observed points
// that no model explains (FrameFitter::UnexplainedPoints).
double WorstUnexplainedShare(const std::vector<std::vector<Eigen::Vector2d>>& unexplained,
                             const std::vector<ViewObservation>& views) {
  double worst = 0.0;
  for (size_t v = 0; v < views.size(); ++v) {
    if (!views[v].points.empty())
      worst = std::max(worst, double(unexplained[v].size()) / double(views[v].points.size()));
  }
  return worst;
}

}  // namespace

std::string_view TrackEndName(TrackEnd end) {
  switch (end) {
    case TrackEnd::kNotConfirmed:
      return "not_confirmed";
    case TrackEnd::kCoasted:
      return "coasted";
    case TrackEnd::kDuplicate:
      return "duplicate";
    case TrackEnd::kReacquired:
      return "reacquired";
  }
  FISHMOCAP_THROW("unknown track end " << static_cast<int>(end));
}

void ShoalTrackerOptions::Check() const {
  FISHMOCAP_CHECK(num_fish >= 1) << "--fish must be >= 1";
  FISHMOCAP_CHECK(min_associated_fish >= 1) << "min_associated_fish must be >= 1";
  FISHMOCAP_CHECK(duplicate_distance_lengths >= 0) << "duplicate_distance_lengths must be >= 0";
  FISHMOCAP_CHECK(shape_exchange_deviance >= 0) << "shape_exchange_deviance must be >= 0";
  FISHMOCAP_CHECK(unexplained_share >= 0 && unexplained_share <= 1 && unexplained_share_drop >= 0 &&
                  unexplained_distance_lengths > 0)
      << "unexplained_share and unexplained_share_drop must be in [0, 1], unexplained_distance_lengths > 0";
  FISHMOCAP_CHECK(num_threads >= 1) << "--threads must be >= 1";
  lifecycle.Check();
}

ShoalTracker::ShoalTracker(const ShoalTrackerOptions& options, const FishTrackerOptions& fish_options,
                           double frame_rate, double fish_length, const std::vector<FishModelRef>& models,
                           const FitOptions& fit, const Tank& tank, SharedInitialisationDatabase* database)
    : options_(options),
      fish_options_(fish_options),
      frame_rate_(frame_rate),
      fish_length_(fish_length),
      models_(models),
      fit_(fit),
      tank_(tank),
      database_(database),
      arena_(options.num_threads) {
  options_.Check();
  FISHMOCAP_CHECK(fish_length > 0) << "the fish length must be > 0";
  FISHMOCAP_CHECK(models_.size() == 1 || int(models_.size()) == options_.num_fish)
      << "one model for every fish or one per fish, got " << models_.size() << " for " << options_.num_fish;
  if (models_.size() == 1) models_.assign(size_t(options_.num_fish), models.front());
  // With several fish the threads step different fish, each fit in one.
  if (options_.num_fish > 1) fit_.num_threads = 1;
  for (size_t f = 0; f < size_t(options_.num_fish); ++f) {
    tracks_.push_back({NewTracker(f), TrackLifecycle(options_.lifecycle), {}});
  }
  touched_.assign(tracks_.size(), std::vector<bool>(tracks_.size(), false));
}

std::unique_ptr<FishTracker> ShoalTracker::NewTracker(size_t fish) const {
  return std::make_unique<FishTracker>(fish_options_, frame_rate_, *models_[fish].rig, *models_[fish].extractor, fit_,
                                       tank_, database_);
}

bool ShoalTracker::AllTracked() const {
  for (const Track& track : tracks_) {
    if (!track.tracker->filter().initialized()) return false;
  }
  return true;
}

void ShoalTracker::EndTrack(size_t fish, TrackEnd why, const EndedCallback& ended, ShoalFrame* frame) {
  Track& track = tracks_[fish];
  if (track.tracker->filter().initialized()) ended(fish, *track.tracker);
  track.tracker = NewTracker(fish);
  track.lifecycle.End();
  for (size_t other = 0; other < tracks_.size(); ++other) touched_[fish][other] = touched_[other][fish] = false;
  frame->ended.emplace_back(fish, why);
}

ShoalFrame ShoalTracker::Step(std::vector<BlobView> views, bool any_input, const std::vector<double>& defaults,
                              const EndedCallback& ended) {
  Timer stage;
  ShoalFrame frame;
  const size_t num_fish = tracks_.size();
  Assign(views, defaults, ended, &frame);
  frame.associate_seconds = stage.ElapsedSeconds();

  stage.Restart();
  ThreadCpuTimer fit_cpu;  // the joint fits run in this thread
  frame.fish.assign(num_fish, std::nullopt);
  const std::vector<size_t> fitted_alone = any_input ? FitTouchingFishJointly(views, &frame) : std::vector<size_t>{};
  if (any_input) ExchangeFishByShape(views, &frame);
  frame.fit_cpu_seconds += fit_cpu.ElapsedSeconds();
  const std::vector<const RefractiveCamera*> cameras = Cameras(views);
  // The other fish step on their own, in parallel: each tracker is its own
  // state, so the results do not depend on the threads.
  std::vector<double> step_cpu_seconds(num_fish, 0.0);
  arena_.execute([&] {
    tbb::parallel_for(size_t(0), num_fish, [&](size_t f) {
      const ThreadCpuTimer step_cpu;
      FishTracker& tracker = *tracks_[f].tracker;
      if (frame.fish[f]) return;
      if (any_input) {
        frame.fish[f] = tracker.Step(cameras, frame.observed[f], defaults);
      } else if (tracker.filter().initialized()) {
        frame.fish[f] = tracker.Coast(TrackStatus::kNoInput);
      }
      step_cpu_seconds[f] = step_cpu.ElapsedSeconds();
    });
  });
  for (const double seconds : step_cpu_seconds) frame.fit_cpu_seconds += seconds;
  // A fish in a merged silhouette fitted on its own may explain another's
  // part of it: its pose is not trusted.
  for (const size_t f : fitted_alone) {
    if (frame.fish[f] && HasTrustedPose(frame.fish[f]->status)) frame.fish[f]->status = TrackStatus::kUncertain;
  }
  fit_cpu.Restart();
  DropDuplicates(ended, &frame);
  // The lifecycle: a track that started this frame, or the frame of one
  // that exists.
  for (size_t f = 0; f < num_fish; ++f) {
    Track& track = tracks_[f];
    const std::optional<FishTracker::Frame>& result = frame.fish[f];
    if (result && HasTrustedPose(result->status)) {
      track.last_root = Eigen::Vector3d(result->params.data());
    }
    if (!track.lifecycle.has_track()) {
      if (track.tracker->filter().initialized()) {
        track.lifecycle.Start();
        frame.started.push_back(f);
        // The id was given without its shape: it is compared with every other.
        for (size_t g = 0; g < num_fish; ++g) touched_[std::min(f, g)][std::max(f, g)] = g != f;
      }
    } else if (result) {
      const TrackPhase before = track.lifecycle.phase();
      track.lifecycle.Step(result->status);
      if (!track.lifecycle.has_track()) {
        const TrackEnd why = before == TrackPhase::kTentative ? TrackEnd::kNotConfirmed : TrackEnd::kCoasted;
        LogDebug("fish {}: its track ends ({})", f, TrackEndName(why));
        EndTrack(f, why, ended, &frame);
      }
    }
  }
  frame.fit_seconds = stage.ElapsedSeconds();
  frame.fit_cpu_seconds += fit_cpu.ElapsedSeconds();
  return frame;
}

void ShoalTracker::Assign(const std::vector<BlobView>& input_views, const std::vector<double>& defaults,
                          const EndedCallback& ended, ShoalFrame* frame) {
  std::vector<BlobView> views = input_views;
  const size_t num_fish = tracks_.size();
  const int num_views = static_cast<int>(views.size());
  TakenBlobs taken(num_views);
  for (int v = 0; v < num_views; ++v) taken[v].assign(views[v].blobs->size(), false);

  // The predictions; their roots' pixels tell the association that a blob
  // is a fish.
  std::vector<std::vector<double>> predicted(num_fish);
  for (size_t f = 0; f < num_fish; ++f) {
    const ConstantVelocityFilter& filter = tracks_[f].tracker->filter();
    if (!filter.initialized()) continue;
    predicted[f] = filter.PredictNext();
    const Eigen::Vector3d root = InsideWater(Eigen::Vector3d(predicted[f].data()), tank_);
    for (int v = 0; v < num_views; ++v) {
      Eigen::Vector2d pixel;
      if (views[v].camera->Project(root, RefractionMethod::kExact, &pixel) == Visibility::kOk) {
        views[v].tracked_pixels.push_back(pixel);
      }
    }
  }
  AssociationOptions association_options;
  association_options.fish_length = fish_length_;
  association_options.max_fish = std::max(options_.min_associated_fish, options_.num_fish);
  frame->association = AssociateBlobs(views, tank_, association_options);
  frame->followed.assign(num_fish, std::vector<std::vector<int>>(num_views));

  // The gated global assignment of the predictions.
  std::vector<std::optional<TrackPrediction>> predictions(num_fish);
  for (size_t f = 0; f < num_fish; ++f) {
    if (predicted[f].empty()) continue;
    const std::vector<double> sigma = tracks_[f].tracker->filter().PredictNextSigma();
    predictions[f] = TrackPrediction{
        InsideWater(Eigen::Vector3d(predicted[f].data()), tank_),
        Eigen::Vector3d(sigma[PoseLayout::kX], sigma[PoseLayout::kY], sigma[PoseLayout::kZ]).cwiseAbs2().asDiagonal()};
  }
  BlobAssignmentOptions assignment_options;
  assignment_options.fish_length = fish_length_;
  const TrackBlobs assigned = AssignTracksToBlobs(frame->association, views, predictions, assignment_options);
  frame->identity_confidence = assigned.identity_confidence;
  for (size_t f = 0; f < num_fish; ++f) {
    if (predictions[f]) Follow(f, assigned.blob_of_view[f], &taken, frame);
  }
  if (num_fish > 1) ReacquireCoastingTracks(views, taken, &predicted, &predictions, ended, frame);

  // Starting: each id without a track. A tracked fish of several that
  // follows no blob coasts: a free blob beyond its gate is another fish (or
  // none), not a place to jump to.
  for (size_t f = 0; f < num_fish; ++f) {
    if (FollowsAny(frame->followed[f]) || (num_fish > 1 && predictions[f])) continue;
    StartTrack(f, views, association_options, defaults, &taken, frame);
  }

  if (num_fish > 1) FollowTouchingFish(views, predicted, frame);
  ObserveFollowedBlobs(views, frame);
}

void ShoalTracker::Follow(size_t f, const std::vector<int>& blob_of_view, std::vector<std::vector<bool>>* taken,
                          ShoalFrame* frame) const {
  for (size_t v = 0; v < blob_of_view.size(); ++v) {
    frame->followed[f][v].clear();
    if (blob_of_view[v] < 0) continue;
    frame->followed[f][v].push_back(blob_of_view[v]);
    (*taken)[v][size_t(blob_of_view[v])] = true;
  }
}

void ShoalTracker::StartTrack(size_t f, const std::vector<BlobView>& views,
                              const AssociationOptions& association_options, const std::vector<double>& defaults,
                              std::vector<std::vector<bool>>* taken, ShoalFrame* frame) {
  const size_t num_fish = tracks_.size();
  const BlobAssociation& association = frame->association;
  std::vector<AssociatedFish> singles;
  const std::vector<const AssociatedFish*> free_groups = FreeCandidates(association, *taken, num_fish, &singles);
  if (free_groups.empty()) return;
  const std::vector<const AssociatedFish*> candidates =
      StartOrder(free_groups, tracks_[f].last_root, num_fish, views, tank_);
  TrackStart chosen = StartOf(candidates.front(), association, views, tank_, association_options, num_fish);
  // With several fish and no track yet, several pairings of the views'
  // blobs with the most views (fish in line for one camera): the one whose
  // initialisation fits best (the least rms of the trusted ones, else the
  // first) starts the track, with that fit if it is trusted.
  FishTracker& tracker = *tracks_[f].tracker;
  const int most_views = candidates.front()->num_views;
  if (num_fish > 1 && !tracker.filter().initialized() && most_views >= 2 && candidates.size() >= 2 &&
      candidates[1]->num_views == most_views) {
    const std::vector<const RefractiveCamera*> cameras = Cameras(views);
    std::optional<FitResult> best;
    for (const AssociatedFish* candidate : candidates) {
      if (candidate->num_views < most_views) break;
      TrackStart start = StartOf(candidate, association, views, tank_, association_options, num_fish);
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
  Follow(f, chosen.fish->blob_of_view, taken, frame);
  frame->followed[f] = chosen.blobs;
}

// Re-acquisition: a track that has coasted confirm_frames frames ends when a
// free fish of the association (none of its blobs `taken`; not its
// alternative pairings or single blobs, which may be pieces) is in view, the
// nearest such track first; its prediction is dropped, so that it starts
// again there.
void ShoalTracker::ReacquireCoastingTracks(const std::vector<BlobView>& views,
                                           const std::vector<std::vector<bool>>& taken,
                                           std::vector<std::vector<double>>* predicted,
                                           std::vector<std::optional<TrackPrediction>>* predictions,
                                           const EndedCallback& ended, ShoalFrame* frame) {
  const size_t num_fish = tracks_.size();
  const int num_views = static_cast<int>(views.size());
  std::vector<bool> ending(num_fish, false);
  for (const AssociatedFish& fish : frame->association.fish) {
    bool free = true;
    for (int v = 0; v < num_views; ++v) free = free && (fish.blob_of_view[v] < 0 || !taken[v][fish.blob_of_view[v]]);
    if (!free) continue;
    const AssociatedFish* candidate = &fish;
    size_t nearest = num_fish;
    double nearest_distance = std::numeric_limits<double>::infinity();
    for (size_t f = 0; f < num_fish; ++f) {
      const Track& track = tracks_[f];
      if (ending[f] || (*predicted)[f].empty() || FollowsAny(frame->followed[f]) ||
          track.lifecycle.phase() != TrackPhase::kCoasting ||
          track.lifecycle.frames_in_phase() < options_.lifecycle.confirm_frames) {
        continue;
      }
      const double distance = PixelDistance(views, tank_, Eigen::Vector3d((*predicted)[f].data()), *candidate);
      if (distance < nearest_distance) {
        nearest = f;
        nearest_distance = distance;
      }
    }
    if (nearest == num_fish) continue;
    ending[nearest] = true;
    LogDebug(
        "fish {}: coasted {} frames while a fish no track explains is {:.0f} px from its prediction: its "
        "track ends and starts there",
        nearest, tracks_[nearest].lifecycle.frames_in_phase(), nearest_distance);
    EndTrack(nearest, TrackEnd::kReacquired, ended, frame);
    (*predicted)[nearest].clear();
    (*predictions)[nearest].reset();
    frame->identity_confidence[nearest] = std::numeric_limits<double>::quiet_NaN();
  }
}

// Touching fish: a tracked fish also follows another's blob that holds at
// least a quarter of its predicted joints (where another fish hides part of
// it, or it merged into the other's silhouette). `predicted[f]`: fish f's
// predicted parameters, empty without a track.
void ShoalTracker::FollowTouchingFish(const std::vector<BlobView>& views,
                                      const std::vector<std::vector<double>>& predicted, ShoalFrame* frame) const {
  const size_t num_fish = tracks_.size();
  const int num_views = static_cast<int>(views.size());
  const std::vector<std::vector<std::vector<int>>> own = frame->followed;  // before the additions below
  for (size_t f = 0; f < num_fish; ++f) {
    if (predicted[f].empty()) continue;
    const FishRig& rig = *models_[f].rig;
    const std::vector<Eigen::Vector3d> joints = rig.JointPositions(rig.layout().Unpack(predicted[f]));
    for (int v = 0; v < num_views; ++v) {
      std::vector<Eigen::Vector2d> pixels;
      for (const Eigen::Vector3d& joint : joints) {
        Eigen::Vector2d pixel;
        if (views[v].camera->Project(joint, RefractionMethod::kExact, &pixel) == Visibility::kOk)
          pixels.push_back(pixel);
      }
      std::vector<int>& mine = frame->followed[f][v];
      for (size_t g = 0; g < num_fish; ++g) {
        if (g == f || predicted[g].empty()) continue;
        for (int blob : own[g][v]) {
          if (std::find(mine.begin(), mine.end(), blob) != mine.end()) continue;
          size_t inside = 0;
          for (const Eigen::Vector2d& pixel : pixels) inside += BlobContains((*views[v].blobs)[blob], pixel);
          if (!pixels.empty() && 4 * inside >= joints.size()) mine.push_back(blob);
        }
      }
    }
  }
}

// The observations: the union of each fish's followed blobs, shared when
// another track follows one of them.
void ShoalTracker::ObserveFollowedBlobs(const std::vector<BlobView>& views, ShoalFrame* frame) const {
  const size_t num_fish = tracks_.size();
  const int num_views = static_cast<int>(views.size());
  frame->observed.assign(num_fish, std::vector<FishObservation>(num_views));
  for (int v = 0; v < num_views; ++v) {
    std::vector<int> followers(views[v].blobs->size(), 0);
    for (size_t f = 0; f < num_fish; ++f) {
      for (int blob : frame->followed[f][v]) ++followers[blob];
    }
    for (size_t f = 0; f < num_fish; ++f) {
      FishObservation& observation = frame->observed[f][v];
      observation = ObserveBlobs(*views[v].blobs, frame->followed[f][v]);
      for (int blob : frame->followed[f][v]) observation.shared = observation.shared || followers[blob] > 1;
    }
  }
}

// Fish whose tracks follow one blob in some view (an occlusion: fish merged
// into one silhouette) are fitted together from their predictions
// (FrameFitter::FitJointly): in each view, every point of the union of their
// blobs is compared with the nearest of their contours, so each fish
// explains its own part of a merged silhouette. A trusted joint fit steps
// each of their filters, unless two fish of different models fit better
// each from the other's prediction (step 6 of shoal_tracker.h: they
// exchange fish). A joint fit that leaves part of the silhouettes
// unexplained, or is not trusted, is tried from other starts first (step 5).
// Fish of a joint fit that is not trusted have empty results, for each to
// be fitted on its own (and are returned: their poses are uncertain).
std::vector<size_t> ShoalTracker::FitTouchingFishJointly(const std::vector<BlobView>& views, ShoalFrame* frame) {
  std::vector<size_t> fitted_alone;
  const size_t num_fish = tracks_.size();
  const int num_views = static_cast<int>(views.size());
  std::vector<size_t> group(num_fish);
  for (size_t f = 0; f < num_fish; ++f) group[f] = f;
  auto root = [&](size_t f) {
    while (group[f] != f) f = group[f];
    return f;
  };
  auto tracked = [&](size_t f) { return tracks_[f].tracker->filter().initialized(); };
  for (size_t f = 0; f < num_fish; ++f) {
    for (size_t g = f + 1; g < num_fish; ++g) {
      if (!tracked(f) || !tracked(g) || !ShareABlob(frame->followed[f], frame->followed[g])) continue;
      const size_t a = root(f), b = root(g);  // the smaller root stays the group's
      group[std::max(a, b)] = std::min(a, b);
    }
  }
  for (size_t first = 0; first < num_fish; ++first) {
    std::vector<size_t> members;
    for (size_t f = first; f < num_fish; ++f) {
      if (root(f) == first && tracked(f)) members.push_back(f);
    }
    if (members.size() < 2) continue;
    std::vector<ViewObservation> fit_views;
    std::vector<int> view_of_fit_view;
    for (int v = 0; v < num_views; ++v) {
      std::vector<int> blobs;
      for (size_t f : members) {
        for (int blob : frame->followed[f][v]) {
          if (std::find(blobs.begin(), blobs.end(), blob) == blobs.end()) blobs.push_back(blob);
        }
      }
      if (blobs.empty()) continue;
      fit_views.push_back({views[v].camera, ObserveBlobs(*views[v].blobs, blobs).points});
      view_of_fit_view.push_back(v);
    }
    std::vector<std::vector<double>> starts, sigmas;
    for (size_t f : members) {
      starts.push_back(tracks_[f].tracker->filter().PredictNext());
      sigmas.push_back(tracks_[f].tracker->filter().PredictNextSigma());
      // A fit of the scale (the size pre-pass) has no prior on it (the
      // filter holds it nearly fixed).
      if (fit_.fit_scale) {
        for (int k = 0; k < 3; ++k) sigmas.back()[models_[f].rig->layout().ScaleIndex() + k] = kUnconstrainedSigma;
      }
    }
    std::vector<FishModelRef> member_models;
    for (size_t f : members) member_models.push_back(models_[f]);
    std::unique_ptr<FrameFitter>& fitter = joint_fitters_[ModelKey(member_models)];
    if (!fitter) {
      // One joint fit at a time: it takes the run's threads.
      FitOptions joint_options = fit_;
      joint_options.num_threads = options_.num_threads;
      fitter = std::make_unique<FrameFitter>(member_models, joint_options);
    }
    std::vector<FitResult> fits = fitter->FitJointly(fit_views, starts, sigmas);
    LogDebug("joint fit of {} fish (first {}): {}", members.size(), members.front(), fits.front().BriefReport());
    bool fits_trusted = AllTrusted(members, fits);
    const std::optional<size_t> moved = RefitFromOtherStarts(members, views, fit_views, view_of_fit_view, starts,
                                                             *frame, fitter.get(), &fits, &sigmas, &fits_trusted);
    if (!fits_trusted) {
      fitted_alone.insert(fitted_alone.end(), members.begin(), members.end());
      continue;
    }
    if (moved) {
      LogDebug("fish {} restarts where its joint fit explains the merged silhouettes better", *moved);
      for (size_t i = 0; i < members.size(); ++i) {
        frame->fish[members[i]] =
            members[i] == *moved
                ? tracks_[members[i]].tracker->Restart(fits[i], Cameras(views), frame->observed[members[i]])
                : tracks_[members[i]].tracker->Accept(fits[i], sigmas[i], fit_views);
      }
      continue;
    }
    if (members.size() == 2 && member_models[0].rig != member_models[1].rig) {
      // Step 6 inside the merged silhouette: each model from the other's prediction.
      const std::vector<FitResult> exchanged =
          fitter->FitJointly(fit_views, {starts[1], starts[0]}, {sigmas[1], sigmas[0]});
      const double drop = DevianceDrop(fits.front(), exchanged.front());
      if (AllTrusted(members, exchanged) && drop > options_.shape_exchange_deviance) {
        ExchangeFish(members[0], members[1], exchanged[0], exchanged[1], views, drop, frame);
        continue;
      }
      LogDebug("fish {} and fish {} merged: their shapes keep motion's ids (deviance drop {:.1f}, {} needed)",
               members[0], members[1], drop, options_.shape_exchange_deviance);
    }
    for (size_t i = 0; i < members.size(); ++i) {
      frame->fish[members[i]] = tracks_[members[i]].tracker->Accept(fits[i], sigmas[i], fit_views);
    }
  }
  return fitted_alone;
}

bool ShoalTracker::AllTrusted(const std::vector<size_t>& members, const std::vector<FitResult>& fits) const {
  for (size_t i = 0; i < members.size(); ++i) {
    if (!tracks_[members[i]].tracker->Trusted(fits[i])) return false;
  }
  return true;
}

// Step 5 of shoal_tracker.h: the fish together explain the merged
// silhouettes, or one of them is elsewhere or turned end for end (its fit
// not trusted, or a part of a view unexplained); then each in turn starts
// on the unexplained part, and turned end for end.
std::optional<size_t> ShoalTracker::RefitFromOtherStarts(
    const std::vector<size_t>& members, const std::vector<BlobView>& views,
    const std::vector<ViewObservation>& fit_views, const std::vector<int>& view_of_fit_view,
    const std::vector<std::vector<double>>& starts, const ShoalFrame& frame, FrameFitter* fitter,
    std::vector<FitResult>* fits, std::vector<std::vector<double>>* sigmas, bool* trusted) {
  const double tolerance = options_.unexplained_distance_lengths;
  const std::vector<std::vector<Eigen::Vector2d>> unexplained = fitter->UnexplainedPoints(tolerance);
  double unexplained_share = WorstUnexplainedShare(unexplained, fit_views);
  const double first_share = unexplained_share;
  std::optional<size_t> moved;
  const bool explained = *trusted && unexplained_share <= options_.unexplained_share;
  std::vector<bool> tail_first(members.size());
  for (size_t i = 0; i < members.size(); ++i) tail_first[i] = tracks_[members[i]].tracker->SwimsTailFirst();
  if (explained && std::find(tail_first.begin(), tail_first.end(), true) == tail_first.end()) return moved;
  for (size_t i = 0; i < members.size(); ++i) {
    for (const bool turn : {false, true}) {
      // Of two fits that explain the silhouettes about equally, the one that
      // swims head first (FishTrackerOptions::tail_first_deviance).
      const bool motion_decides = *trusted && turn && tail_first[i];
      if (explained && !motion_decides) continue;
      std::vector<std::vector<double>> moved_starts = starts, moved_sigmas = *sigmas;
      if (turn) {
        TurnEndForEnd(members[i], &moved_starts[i], &moved_sigmas[i]);
      } else if (!MoveOntoUnexplained(members[i], views, view_of_fit_view, unexplained, frame, &moved_starts[i],
                                      &moved_sigmas[i])) {
        continue;
      }
      std::vector<FitResult> candidate = fitter->FitJointly(fit_views, moved_starts, moved_sigmas);
      if (!AllTrusted(members, candidate)) continue;
      const double share = WorstUnexplainedShare(fitter->UnexplainedPoints(tolerance), fit_views);
      const double drop = DevianceDrop(fits->front(), candidate.front());
      LogDebug(
          "joint fit of {} fish (first {}) with fish {} {}: {:.0f} % unexplained (from {:.0f} %), deviance drop {:.1f}",
          members.size(), members.front(), members[i], turn ? "turned end for end" : "moved onto the unexplained part",
          100.0 * share, 100.0 * unexplained_share, drop);
      const bool explains_more =
          share < unexplained_share - options_.unexplained_share_drop && drop > options_.shape_exchange_deviance;
      // (Explaining less means a tenth of a view less, as explaining more does.)
      const bool head_first =
          motion_decides && drop >= -fish_options_.tail_first_deviance &&
          share <= std::max(first_share, options_.unexplained_share) + options_.unexplained_share_drop;
      if (*trusted ? explains_more || head_first : share <= options_.unexplained_share) {
        *trusted = true;
        unexplained_share = share;
        *fits = std::move(candidate);
        *sigmas = std::move(moved_sigmas);
        moved = members[i];
      }
    }
  }
  return moved;
}

// Fish f's start moved to where the rays through its observations meet,
// with, in each view where its blob is shared (merged fish) and some of the
// joint fit's observed points are unexplained, their centroid in place of
// its observation's: a fish fitted onto another's part of a merged
// silhouette, whose own part nothing explains. Its position's prior is
// loosened to a fish length. False when no view of it changes or the rays
// place it nowhere.
bool ShoalTracker::MoveOntoUnexplained(size_t f, const std::vector<BlobView>& views,
                                       const std::vector<int>& view_of_fit_view,
                                       const std::vector<std::vector<Eigen::Vector2d>>& unexplained,
                                       const ShoalFrame& frame, std::vector<double>* start,
                                       std::vector<double>* sigmas) {
  std::vector<FishObservation> observed = frame.observed[f];
  bool changed = false;
  for (size_t k = 0; k < view_of_fit_view.size(); ++k) {
    FishObservation& view = observed[size_t(view_of_fit_view[k])];
    if (!view.shared || unexplained[k].empty()) continue;
    view.points = unexplained[k];
    view.centroid = Eigen::Vector2d::Zero();
    for (const Eigen::Vector2d& point : view.points) view.centroid += point;
    view.centroid /= double(view.points.size());
    changed = true;
  }
  if (!changed) return false;
  const std::vector<const RefractiveCamera*> cameras = Cameras(views);
  const std::optional<Eigen::Vector3d> position = InitialPosition(cameras, observed, tank_);
  if (!position) return false;
  std::vector<double> moved = *start;
  for (int k = 0; k < 3; ++k) moved[size_t(PoseLayout::kX + k)] = (*position)[k];
  // Fitted alone to the unexplained part (and its own blobs), it takes that
  // part's place rather than the middle of the merged silhouette.
  const FitResult alone = tracks_[f].tracker->TrialFit(cameras, observed, moved);
  if (alone.status == FitStatus::kNoSilhouette) return false;
  *start = alone.params;
  for (int k = 0; k < 3; ++k) (*sigmas)[size_t(PoseLayout::kX + k)] = fish_length_;
  return true;
}

// Fish f's start turned end for end (TurnedEndForEnd), with a prior that
// lets the joint fit place and turn it (σ: a fish length for the position,
// unconstrained angles and bends): a fish fitted head to tail.
void ShoalTracker::TurnEndForEnd(size_t f, std::vector<double>* start, std::vector<double>* sigmas) const {
  const FishRig& rig = *models_[f].rig;
  *start = TurnedEndForEnd(*start, rig);
  for (int k = 0; k < 3; ++k) (*sigmas)[size_t(PoseLayout::kX + k)] = fish_length_;
  for (int k = PoseLayout::kYaw; k < PoseLayout::kBend + rig.layout().num_bend; ++k) {
    (*sigmas)[size_t(k)] = kUnconstrainedSigma;
  }
}

// Step 6 of shoal_tracker.h. Pairs of ids of different models only: with
// one model for every fish nothing is fitted or changed here.
void ShoalTracker::ExchangeFishByShape(const std::vector<BlobView>& views, ShoalFrame* frame) {
  const size_t num_fish = tracks_.size();
  const std::vector<const RefractiveCamera*> cameras = Cameras(views);
  auto tracked = [&](size_t f) { return tracks_[f].tracker->filter().initialized(); };
  for (size_t f = 0; f < num_fish; ++f) {
    for (size_t g = f + 1; g < num_fish; ++g) {
      if (models_[f].rig == models_[g].rig || !tracked(f) || !tracked(g)) continue;
      if (ShareABlob(frame->followed[f], frame->followed[g])) {
        touched_[f][g] = true;
        continue;
      }
      // Parted: each follows blobs of its own, and neither was fitted jointly with a third fish.
      if (!touched_[f][g] || !FollowsAny(frame->followed[f]) || !FollowsAny(frame->followed[g]) || frame->fish[f] ||
          frame->fish[g]) {
        continue;
      }
      const size_t ids[2] = {f, g};
      FitResult fits[2][2];  // [model of ids[m]][fish that motion gave ids[b]]
      arena_.execute([&] {
        tbb::parallel_for(0, 2, [&](int m) {
          for (int b = 0; b < 2; ++b) {
            fits[m][b] = tracks_[ids[m]].tracker->TrialFit(cameras, frame->observed[ids[b]],
                                                           tracks_[ids[b]].tracker->filter().PredictNext());
          }
        });
      });
      bool trusted = true;
      for (int m = 0; m < 2; ++m) {
        for (int b = 0; b < 2; ++b) trusted = trusted && tracks_[ids[m]].tracker->Trusted(fits[m][b]);
      }
      const double drop = DevianceDrop(fits[0][0], fits[1][0]) + DevianceDrop(fits[1][1], fits[0][1]);
      if (!trusted) {  // undecided: again in the next frame where both are apart
        LogDebug("fish {} and fish {} parted: not every fit of the shape comparison is trusted (deviance drop {:.1f})",
                 f, g, drop);
        continue;
      }
      touched_[f][g] = false;
      if (!(drop > options_.shape_exchange_deviance)) {
        LogDebug("fish {} and fish {} parted: their shapes keep motion's ids (deviance drop {:.1f}, {} needed)", f, g,
                 drop, options_.shape_exchange_deviance);
        continue;
      }
      ExchangeFish(f, g, fits[0][1], fits[1][0], views, drop, frame);
    }
  }
}

void ShoalTracker::ExchangeFish(size_t f, size_t g, const FitResult& fit_f, const FitResult& fit_g,
                                const std::vector<BlobView>& views, double drop, ShoalFrame* frame) {
  LogInfo("fish {} and fish {}: by their shapes each follows the other's fish (deviance drop {:.1f} > {})", f, g, drop,
          options_.shape_exchange_deviance);
  const std::vector<const RefractiveCamera*> cameras = Cameras(views);
  std::swap(frame->followed[f], frame->followed[g]);
  std::swap(frame->observed[f], frame->observed[g]);
  std::swap(frame->identity_confidence[f], frame->identity_confidence[g]);
  frame->fish[f] = tracks_[f].tracker->Restart(fit_f, cameras, frame->observed[f]);
  frame->fish[g] = tracks_[g].tracker->Restart(fit_g, cameras, frame->observed[g]);
  frame->exchanged_by_shape.emplace_back(f, g);
}

void ShoalTracker::DropDuplicates(const EndedCallback& ended, ShoalFrame* frame) {
  const double duplicate_distance = options_.duplicate_distance_lengths * fish_length_;
  std::vector<std::optional<FishTracker::Frame>>& results = frame->fish;
  auto fitted = [&](size_t f) { return results[f] && IsFittedPose(results[f]->status); };
  auto root = [&](size_t f) { return Eigen::Vector3d(results[f]->params.data()); };
  for (size_t f = 0; f < results.size(); ++f) {
    for (size_t g = f + 1; g < results.size() && fitted(f); ++g) {
      if (!fitted(g) || (root(f) - root(g)).norm() > duplicate_distance) continue;
      const size_t worse = results[g]->fit.model_median_px >= results[f]->fit.model_median_px ? g : f;
      LogInfo("fish {} and fish {} were fitted to one fish ({:.1f} mm apart): fish {} is dropped and starts again", f,
              g, 1e3 * (root(f) - root(g)).norm(), worse);
      EndTrack(worse, TrackEnd::kDuplicate, ended, frame);
      results[worse] = FishTracker::Frame{{}, results[worse]->fit, TrackStatus::kLost, {}};
    }
  }
}

}  // namespace fishmocap
