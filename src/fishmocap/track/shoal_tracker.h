// The multi-object tracker: fish ids 0 … num_fish − 1, each with its own
// FishTracker and TrackLifecycle, stepped frame by frame from the blobs of
// every view. Per frame:
//
// 1. Association (imaging/blob_association.h): the views' blobs are paired
//    into fish; a blob whose box holds a track's predicted root is never a
//    mirror image.
// 2. Assignment (blob_assignment.h): the tracks' predictions get the fish
//    blobs by a gated global assignment. A track of several fish that gets
//    no blob coasts: a free blob beyond its gate is another fish (or none).
// 3. Re-acquisition: while a track has coasted at least confirm_frames
//    frames and an associated fish that no track explains is in view, the
//    coasting track whose prediction is nearest it (in the image) ends, and
//    its id starts again there (step 4). So no fish stays without a track
//    while an id coasts on nothing.
// 4. Starting: an id without a track takes a free associated fish (none of
//    whose blobs another track follows), the nearest to where the id was
//    last seen first; with several fish, of the free pairings with the most
//    views the one whose initialisation fits best, and in the views where
//    that fish has no blob, the blob it may hide in (HiddenBlobs).
// 5. Touching fish: a tracked fish also follows another tracked fish's blob
//    that holds at least a quarter of its predicted joints in the view (a
//    fish partly hidden behind another, or merged into its silhouette, shows
//    there). Fish that follow a common blob are fitted
//    jointly (FrameFitter::FitJointly, from their predictions with their σ
//    as a prior); a trusted joint fit steps each of their filters. The fish
//    must together explain the merged silhouettes: when a joint fit leaves
//    more than unexplained_share of a view's observed points unexplained
//    (FrameFitter::UnexplainedPoints), or is not trusted, each fish in turn
//    is fitted jointly again from two other starts: from where the rays
//    through its own blobs and the centroid of the unexplained points meet
//    (a fish fitted onto another's part of a merged silhouette; it is first
//    fitted alone to its own blobs and the unexplained points), and turned
//    end for end (TurnedEndForEnd: a fish fitted head to tail). A trusted
//    fit from those starts replaces the first fit when it explains at least
//    unexplained_share_drop of a view more and its deviance (step 6) is
//    lower by more than shape_exchange_deviance, or, when the first fit was
//    not trusted, when it leaves at most unexplained_share unexplained; that
//    fish restarts there (reinitialised). A fish whose track swims tail
//    first (FishTracker::SwimsTailFirst) is fitted turned end for end too,
//    and turned when that trusted fit's deviance is at most the fish
//    options' tail_first_deviance worse and it leaves at most
//    unexplained_share_drop of a view more unexplained (than the first fit,
//    or than unexplained_share).
//    Fish of a joint fit that no start makes trusted are fitted on their
//    own, and their poses are uncertain.
// 6. Identity by shape (ids with models of their own). Two tracks are
//    compared (a) in every frame where just the two of them are fitted
//    jointly (step 5: merged fish), by a second joint fit with each model
//    started from the other's prediction (and its σ as the prior); and (b)
//    once they follow blobs of their own in every view, after they followed
//    a common blob (the fish touched and parted) or one of them started
//    (its id given without its shape): each of the two fish is fitted with
//    both ids' models, from the prediction of the track that follows it.
//    With S a fit's sum of squared contour residuals and, per observation
//    (the merged fish; each parted fish), s² the mean squared residual of
//    the better of its two fits and τ that fit's residual correlation time
//    (FitResult), a fit's deviance is S / (s² τ) (twice the negative
//    log-likelihood of Gaussian residuals, about N / τ of them independent).
//    When the fits are trusted and the deviance, summed over the
//    observations, is lower with the ids exchanged by more than
//    shape_exchange_deviance, the ids exchange fish: each restarts at its
//    model's exchanged fit (FishTracker::Restart), logged and listed in
//    ShoalFrame::exchanged_by_shape. In (b) a fit that is not trusted
//    decides nothing: the comparison is made again in the next frame where
//    both follow blobs of their own. Ids of one model are never compared.
// 7. The other fish step on their own, in parallel (FishTracker::Step).
// 8. Duplicates: when the roots of two fits come within
//    duplicate_distance_lengths fish lengths, both follow one fish: the fit
//    farther from its contour (FitResult::model_median_px) is dropped (its
//    row lost), and that id's track ends.
// 9. Lifecycle (track_lifecycle.h) of every id with the frame's status.
#pragma once

#include <tbb/task_arena.h>

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include "fishmocap/imaging/blob_association.h"
#include "fishmocap/track/blob_assignment.h"
#include "fishmocap/track/fish_tracker.h"
#include "fishmocap/track/track_lifecycle.h"

namespace fishmocap {

// Why a track ended (track_lifecycle.h).
enum class TrackEnd {
  kNotConfirmed,  // tentative, and a frame did not hold it
  kCoasted,       // coasted past max_coast_frames
  kDuplicate,     // it followed another track's fish
  kReacquired,    // it coasted while a fish no track explains was in view: it starts there
};
// "not_confirmed", "coasted", "duplicate", "reacquired".
std::string_view TrackEndName(TrackEnd end);
inline constexpr TrackEnd kTrackEnds[] = {TrackEnd::kNotConfirmed, TrackEnd::kCoasted, TrackEnd::kDuplicate,
                                          TrackEnd::kReacquired};

struct ShoalTrackerOptions {
  int num_fish = 1;  // >= 1
  // Fish that the association reports in a frame, at least num_fish: other
  // fish in view are told apart from the one a track follows instead of
  // taking its place when their blobs are larger.
  int min_associated_fish = 8;
  double duplicate_distance_lengths = 0.1;  // >= 0; two fish side by side are a body width (a sixth of a length) apart
  // Step 6: the least drop of the deviance (in units of the fits' own
  // residual variance) for which two parted ids exchange their fish by
  // shape, >= 0. The default is three standard deviations of a one-degree
  // χ² (9 = 3²).
  double shape_exchange_deviance = 9.0;
  // Step 5: an observed contour point of a joint fit is unexplained when it
  // lies farther from every fish's contour than unexplained_distance_lengths
  // of the fish's apparent length in that view (> 0). When more than
  // unexplained_share of a view's points are (in [0, 1]), or the joint fit
  // is not trusted, each fish in turn starts on the unexplained part and
  // turned end for end; such a fit is kept when it leaves at least
  // unexplained_share_drop (>= 0) less of a view unexplained (step 5).
  double unexplained_distance_lengths = 0.015;
  double unexplained_share = 0.25;
  double unexplained_share_drop = 0.1;
  TrackLifecycleOptions lifecycle;
  int num_threads = 1;  // fish stepped in parallel; a joint fit uses them all
  void Check() const;   // throws fishmocap::Error naming the field
};

// One frame of the shoal.
struct ShoalFrame {
  BlobAssociation association;
  std::vector<std::vector<std::vector<int>>> followed;  // [fish][view]: the blobs each track follows
  std::vector<std::vector<FishObservation>> observed;   // [fish][view]: the union of those blobs
  std::vector<double> identity_confidence;              // [fish]: AssignTracksToBlobs; NaN unknown
  std::vector<std::optional<FishTracker::Frame>> fish;  // [fish]: nullopt without a track and no view of it
  std::vector<TrackPhase> phases;                       // [fish]: after the frame
  std::vector<size_t> started;                          // ids whose track started this frame
  std::vector<std::pair<size_t, TrackEnd>> ended;       // ids whose track ended this frame, and why
  // Pairs of ids that exchanged the fish motion gave them, by their shapes
  // (both restarted: FishTracker::Restart).
  std::vector<std::pair<size_t, size_t>> exchanged_by_shape;
  double associate_seconds = 0.0, fit_seconds = 0.0, fit_cpu_seconds = 0.0;
};

class ShoalTracker {
 public:
  // `fish_length`: the fish's length at the run's scale, metres (the unit of
  // the gates and the duplicate distance). `frame_rate`: Hz. `models`: the
  // model of every fish (one entry), or of each id (num_fish entries; each
  // fish's own shape, every rig with one pose layout and spine chain: id f's
  // fits, alone and joint, use models[f]). `fit`: every fish's frame fits.
  // The references and the models' pointees outlive the tracker. Throws
  // fishmocap::Error for another number of models.
  ShoalTracker(const ShoalTrackerOptions& options, const FishTrackerOptions& fish_options, double frame_rate,
               double fish_length, const std::vector<FishModelRef>& models, const FitOptions& fit, const Tank& tank,
               SharedInitialisationDatabase* database);

  // Steps every id with one frame: `views` (the cameras, this frame's blobs,
  // whether the whole image was searched; tracked_pixels are filled here),
  // `any_input` false when no view had a frame (every track coasts, no_input).
  // `defaults`: the parameters an initialisation starts from.
  // `ended(f, tracker)`: called before id f's track ends, with its tracker.
  ShoalFrame Step(std::vector<BlobView> views, bool any_input, const std::vector<double>& defaults,
                  const std::function<void(size_t, const FishTracker&)>& ended);

  int num_fish() const { return static_cast<int>(tracks_.size()); }
  const FishTracker& tracker(size_t fish) const { return *tracks_[fish].tracker; }
  TrackPhase phase(size_t fish) const { return tracks_[fish].lifecycle.phase(); }
  // Whether every id has a track (else the next frames are searched whole).
  bool AllTracked() const;

 private:
  struct Track {
    std::unique_ptr<FishTracker> tracker;
    TrackLifecycle lifecycle;
    std::optional<Eigen::Vector3d> last_root;  // of its last fitted frame (world, metres)
  };
  using EndedCallback = std::function<void(size_t, const FishTracker&)>;
  void Assign(const std::vector<BlobView>& views, const std::vector<double>& defaults, const EndedCallback& ended,
              ShoalFrame* frame);
  // Fish f follows the blob of each view in `blob_of_view` (−1: none),
  // which are then taken.
  void Follow(size_t f, const std::vector<int>& blob_of_view, std::vector<std::vector<bool>>* taken,
              ShoalFrame* frame) const;
  // Starts id f's track on the best free group of the frame's association
  // (none of its blobs taken), which it then follows.
  void StartTrack(size_t f, const std::vector<BlobView>& views, const AssociationOptions& association_options,
                  const std::vector<double>& defaults, std::vector<std::vector<bool>>* taken, ShoalFrame* frame);
  void ReacquireCoastingTracks(const std::vector<BlobView>& views, const std::vector<std::vector<bool>>& taken,
                               std::vector<std::vector<double>>* predicted,
                               std::vector<std::optional<TrackPrediction>>* predictions, const EndedCallback& ended,
                               ShoalFrame* frame);
  void FollowTouchingFish(const std::vector<BlobView>& views, const std::vector<std::vector<double>>& predicted,
                          ShoalFrame* frame) const;
  void ObserveFollowedBlobs(const std::vector<BlobView>& views, ShoalFrame* frame) const;
  // Returns the fish of the joint fits that were not trusted (each is
  // fitted on its own, and its pose is uncertain).
  std::vector<size_t> FitTouchingFishJointly(const std::vector<BlobView>& views, ShoalFrame* frame);
  // Whether every fish's fit of a joint fit of `members` is trusted (each by
  // its own track's FishTracker::Trusted).
  bool AllTrusted(const std::vector<size_t>& members, const std::vector<FitResult>& fits) const;
  // Step 5's other starts for the joint fit *fits of `members` from `starts`
  // (*sigmas their priors; *trusted whether AllTrusted): when it leaves more
  // than unexplained_share of a view unexplained or is not trusted, the fits
  // from the other starts, of which one may replace *fits, *sigmas and
  // *trusted. Returns the fish whose start that one moved.
  std::optional<size_t> RefitFromOtherStarts(const std::vector<size_t>& members, const std::vector<BlobView>& views,
                                             const std::vector<ViewObservation>& fit_views,
                                             const std::vector<int>& view_of_fit_view,
                                             const std::vector<std::vector<double>>& starts, const ShoalFrame& frame,
                                             FrameFitter* fitter, std::vector<FitResult>* fits,
                                             std::vector<std::vector<double>>* sigmas, bool* trusted);
  bool MoveOntoUnexplained(size_t f, const std::vector<BlobView>& views, const std::vector<int>& view_of_fit_view,
                           const std::vector<std::vector<Eigen::Vector2d>>& unexplained, const ShoalFrame& frame,
                           std::vector<double>* start, std::vector<double>* sigmas);
  void TurnEndForEnd(size_t f, std::vector<double>* start, std::vector<double>* sigmas) const;
  void ExchangeFishByShape(const std::vector<BlobView>& views, ShoalFrame* frame);
  // Ids f and g exchange fish (step 6): f restarts at fit_f (its model on
  // the fish motion gave g), g at fit_g.
  void ExchangeFish(size_t f, size_t g, const FitResult& fit_f, const FitResult& fit_g,
                    const std::vector<BlobView>& views, double drop, ShoalFrame* frame);
  void DropDuplicates(const EndedCallback& ended, ShoalFrame* frame);
  void EndTrack(size_t fish, TrackEnd why, const EndedCallback& ended, ShoalFrame* frame);
  std::unique_ptr<FishTracker> NewTracker(size_t fish) const;  // a new track of id `fish`

  ShoalTrackerOptions options_;
  const FishTrackerOptions& fish_options_;
  double frame_rate_, fish_length_;
  std::vector<FishModelRef> models_;  // per id
  FitOptions fit_;
  Tank tank_;
  SharedInitialisationDatabase* database_;
  std::vector<Track> tracks_;
  // [f][g], f < g: the two tracks are to be compared by shape once apart
  // (step 6): they followed a common blob, or one of them started, and they
  // have not been compared since.
  std::vector<std::vector<bool>> touched_;
  std::map<std::vector<const FishRig*>, std::unique_ptr<FrameFitter>> joint_fitters_;  // by the members' rigs
  tbb::task_arena arena_;
};

}  // namespace fishmocap
