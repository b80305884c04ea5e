// One fish's track: its constant-velocity filter (kalman.h), the frame fits
// that step it, its initialisation (reference section 4.5) and the status of
// each frame (track_status.h): whether a fit is trusted, and how well it
// places the fish.
//
// A FishTracker is used by one thread at a time; the trackers of different
// fish may step in parallel (they share only the initialisation database,
// under its mutex).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/fit/fit_frame.h"
#include "fishmocap/fit/initialisation_database.h"
#include "fishmocap/imaging/observed_contour.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/silhouette/model_contour.h"
#include "fishmocap/track/kalman.h"
#include "fishmocap/track/track_status.h"

namespace fishmocap {

// The outer contours of a fish's blobs in one view, or nothing.
struct FishObservation {
  std::vector<Eigen::Vector2d> points;  // pixels
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  bool shared = false;  // other fish's tracks follow the blob too (merged fish)
};

// The observation of a view from some of its blobs (indices into `blobs`):
// their outer contours, in that order, and the points' centroid.
FishObservation ObserveBlobs(const std::vector<ObservedBlob>& blobs, const std::vector<int>& indices);

// The nearest point inside the tank's water, 2 mm from its faces (metres).
Eigen::Vector3d InsideWater(const Eigen::Vector3d& point, const Tank& tank);

// Reference section 4.5: the refracted centroid rays of all views meet near
// the fish; with one view, the ray's point closest to the middle of the
// tank. `observed[v]` is the observation in `cameras[v]`; nullopt when no
// view shows the fish.
std::optional<Eigen::Vector3d> InitialPosition(const std::vector<const RefractiveCamera*>& cameras,
                                               const std::vector<FishObservation>& observed, const Tank& tank);

// The pose of the fish reflected in the plane across `line_of_sight` (unit,
// world) through its root: under orthographic projection along that line its
// silhouette is the same, so one camera can hardly tell the two apart (a
// fish seen end-on, head towards the camera or away). A fish is symmetric
// about its median plane, so the reflected fish is the fish turned so that
// its forward and up axes are reflected, with its lateral bends negated.
// Position and scale are kept. `params` in `layout`'s order.
std::vector<double> MirrorAcrossLineOfSight(const std::vector<double>& params, const PoseLayout& layout,
                                            const Eigen::Vector3d& line_of_sight);

// The pose turned end for end (yaw + π, −pitch, the lateral bends negated),
// moved so that the mean of its joints stays where it was: a fish fitted head
// to tail covers about the same silhouette. `params` in `rig`'s layout.
std::vector<double> TurnedEndForEnd(const std::vector<double>& params, const FishRig& rig);

struct FishTrackerOptions {
  // A fit whose model contour lies farther than this (pixels, median) from
  // the observed contour (FitResult::model_median_px) is not trusted: the
  // frame is re-initialised, and lost if that fails too.
  double lost_distance_px = 3.0;
  // Initialisation (reference 4.5): the position from the centroid rays, then
  // a fit from each of the init_candidates best orientations of the
  // initialisation database (and each turned end for end), those orientations
  // at least init_candidate_separation_deg apart (degrees); with
  // init_candidates 0 (no database), a fit from every orientation of a yaw ×
  // pitch grid of init_yaw_step_deg × init_pitch_step_deg (degrees, pitch
  // within ±60°). When none of the fits is trusted the frame is lost. The
  // database renders the fit's groups (init_database.groups is not read).
  InitialisationDatabaseOptions init_database;
  int init_candidates = 4;
  double init_candidate_separation_deg = 20.0;
  double init_yaw_step_deg = 30.0;
  double init_pitch_step_deg = 30.0;
  // A file that keeps the database's rendered entries between runs
  // (InitialisationDatabase's cache); empty = render them in every run.
  std::filesystem::path init_database_cache;
  // Kalman model (kalman.h) for position, angles and bend values:
  // white-acceleration spectral densities q (m²/s³; rad²/s³) and measurement
  // variances r (m²; rad²).
  double position_process_noise = 0.03, angle_process_noise = 50.0, bend_process_noise = 1500.0;
  double position_measurement_noise = 4e-8, angle_measurement_noise = 3e-4, bend_measurement_noise = 1.2e-3;
  // The filter keeps a track's every frame, for smoothing (filter().Smooth);
  // false keeps the current frame only, so a long track's memory stays flat.
  bool keep_filter_history = true;
  // The fish's own size: a track's first own_size_frames trusted fits of its
  // own (not joint ones) fit the scale too, within the fit options'
  // [scale_min, scale_max], and its filter averages them; later fits keep
  // that scale. 0: every fit keeps the scale it starts from.
  int own_size_frames = 0;
  // The fit that starts a track from one view, when its mirror
  // (MirrorAcrossLineOfSight) heads more than mirror_distinct_deg away from
  // it, is fitted again from that mirror, and the trusted one with the
  // lesser rms starts the track. When the other's rms is within
  // mirror_rms_ratio of it, the two explain the silhouette about equally:
  // the row is ambiguous (no trusted pose) while the track goes on with it.
  // A fit that jumps from the prediction (Jumps) is not
  // trusted: the frame is re-initialised, and lost when the re-initialisation
  // jumps too. In standard deviations of the prediction; 0: off.
  double max_jump_sigmas = 5.0;
  double mirror_distinct_deg = 30.0;
  double mirror_rms_ratio = 1.05;
  // Fish swim head first: a track whose filter has moved it tail first (its
  // velocity's component against the heading, less twice that component's
  // σ, so that a speed the filter has not yet measured does not count,
  // faster than tail_first_lengths_per_s fish lengths per second) at the
  // end of tail_first_frames frames in a row (in a fast turn the velocity
  // follows the heading a frame or two late) is fitted turned end for end
  // too (TurnedEndForEnd), and turned when that fit is trusted and its
  // deviance (DevianceDrop) is at most tail_first_deviance worse: of two
  // poses that explain the silhouettes about equally, the motion decides.
  // Not while the own size is learnt. A track's start is fitted turned too
  // (ResolveEndForEnd). tail_first_lengths_per_s 0: both off.
  double tail_first_lengths_per_s = 0.5;
  double tail_first_deviance = 9.0;
  int tail_first_frames = 3;
  // Throws fishmocap::Error naming the flag of an invalid option.
  void Check() const;
};

// The run's initialisation database, shared by its trackers, which may
// initialise at once from several threads: made under the mutex at the
// first initialisation that needs it (it renders its entries lazily).
struct SharedInitialisationDatabase {
  std::mutex mutex;
  std::shared_ptr<const InitialisationDatabase> database;
  // The model a tracker renders the database from when it makes it (its
  // pointees outlive the database); null: that tracker's own. Trackers of
  // fish with their own shapes share one database, which then does not
  // depend on which of them initialises first.
  FishModelRef model;
  // Writes the database's cache file (InitialisationDatabase::WriteCache)
  // and drops it. Call with the mutex held or no tracker running.
  void Close();
  // Wall-clock seconds spent rendering entries and reading cache files, by
  // the dropped databases and the current one.
  double Seconds() const;

 private:
  double closed_seconds_ = 0.0;
};

class FishTracker {
 public:
  // `frame_rate`: the recording's, Hz (the filter's time step). `fit`: the
  // frame fits' options. `database`: shared by the run's trackers, outlives
  // this one; so do `options`, `rig` and `extractor`.
  FishTracker(const FishTrackerOptions& options, double frame_rate, const FishRig& rig,
              const ContourExtractor& extractor, const FitOptions& fit, const Tank& tank,
              SharedInitialisationDatabase* database);

  // One frame of the track.
  struct Frame {
    std::vector<double> params;  // the pose (PoseLayout, SI units); empty for a dropped frame
    FitResult fit;
    TrackStatus status = TrackStatus::kOk;
    // 1σ of params (SI units): the fit's (FitResult::sigmas) for a fitted
    // pose, the filter's for a coasted one; empty when unknown.
    std::vector<double> sigmas;
  };

  // Fits one frame from its observations (`observed[v]` in `cameras[v]`,
  // empty where the view does not show the fish): from the prediction, and
  // when that fit is not Trusted, by initialisation (reinitialised); lost
  // when neither is trusted. A trusted fit's status is PlacePose's. Without
  // any observed view the track coasts (no_silhouette). Returns nullopt when
  // no view shows the fish and there is no track yet. `defaults`: the
  // parameters an initialisation starts from (its scale, bends).
  std::optional<Frame> Step(const std::vector<const RefractiveCamera*>& cameras,
                            const std::vector<FishObservation>& observed, const std::vector<double>& defaults);

  // The initialisation fit of a new track from `observed`, without starting
  // the track (to choose between pairings of the views' blobs).
  FitResult TrialInitialisation(const std::vector<const RefractiveCamera*>& cameras,
                                const std::vector<FishObservation>& observed, const std::vector<double>& defaults);
  // The next Step of a fish without a track starts it with `fit` (a trusted
  // TrialInitialisation of that frame's observation) instead of fitting again.
  void StartNextWith(const FitResult& fit) { next_start_ = fit; }
  // A fit of this track's model to `observed` from `start` (PoseLayout, SI
  // units), without stepping the track (to ask which of several fish its
  // model explains best). FitResult{} (no silhouette) without an observed
  // view.
  FitResult TrialFit(const std::vector<const RefractiveCamera*>& cameras, const std::vector<FishObservation>& observed,
                     const std::vector<double>& start);
  // Starts the track's filter again at `fit`, a trusted fit of this track's
  // model to this frame's `observed` made elsewhere (TrialFit, or a joint
  // fit of merged fish): the fish the track followed was another's, so its
  // motion is forgotten (rates 0, history from here). The frame's status is
  // PlacePose's, with ok reported as reinitialised (the pose is not from the
  // track's prediction).
  Frame Restart(const FitResult& fit, const std::vector<const RefractiveCamera*>& cameras,
                const std::vector<FishObservation>& observed);

  // A frame without a fit: the filter's prediction, with `status`.
  Frame Coast(TrackStatus status);

  // A trusted fit made elsewhere (jointly with other fish) from this track's
  // prediction: steps the filter with it.
  // `prior_sigmas`: the start prior of that fit (the prediction's σ), which
  // its covariance holds and the filter must not count twice.
  // `views`: those of the joint fit.
  Frame Accept(const FitResult& fit, const std::vector<double>& prior_sigmas,
               const std::vector<ViewObservation>& views);

  // The status of a trusted fit by how well it places the fish, from its
  // position covariance Σ (principal axes σ1 >= σ2 >= σ3) and fish length L:
  // - ok: σ1 <= kUncertainLengths L;
  // - depth_uncertain: only along a line of sight is the position open: σ2
  //   <= kUncertainLengths L and σ1's axis lies within kLineOfSightDeg of
  //   the in-water viewing direction of one of the fit's `views` (a fish seen
  //   by one camera, at a depth that its size and the refraction hardly fix;
  //   the pixel where the camera sees it is sure). Its variance along that
  //   axis is then that of the water there (SpreadDepthOverTheWater);
  // - uncertain: otherwise, or without a covariance (the information is
  //   singular).
  TrackStatus PlacePose(const std::vector<ViewObservation>& views, FitResult* fit) const;

  // Whether a fit is near enough the observed contour to be kept
  // (FishTrackerOptions::lost_distance_px).
  bool Trusted(const FitResult& fit) const;
  // Whether a fit moved the root or the yaw farther from the filter's
  // prediction than the motion model allows: max_jump_sigmas times the
  // combined σ of the prediction and the fit, on any of x, y, z, yaw. False
  // without a track or a covariance.
  bool Jumps(const FitResult& fit) const;
  // How far a fit lies from the filter's prediction: ½ Σ (Δ / σ)² over x,
  // y, z and yaw, σ the combined σ of the prediction and the fit, in the
  // units of FitResult::final_cost (a step of one σ costs ½, as a prior
  // residual of 1 does). A re-initialisation adds
  // it to each candidate fit's cost, so of fits that explain the silhouettes
  // about equally it keeps the one the motion supports. Needs a track.
  double MotionCost(const FitResult& fit) const;

  // Whether the track's filter has moved the fish tail first for
  // tail_first_frames frames in a row (FishTrackerOptions::
  // tail_first_lengths_per_s). False without a track.
  bool SwimsTailFirst() const;

  const ConstantVelocityFilter& filter() const { return filter_; }
  const FitOptions& fit_options() const { return fit_options_; }

  // A fitted pose whose position 1σ exceeds this many fish lengths is
  // uncertain (no trusted pose): the views do not fix where the fish is, and
  // a tenth of its body is the scale of the kinematics it would be used for.
  static constexpr double kUncertainLengths = 0.1;
  // Degrees within which the longest axis of a fit's position uncertainty is
  // taken for a camera's line of sight (depth_uncertain).
  static constexpr double kLineOfSightDeg = 15.0;

 private:
  void SpreadDepthOverTheWater(const Eigen::Vector3d& axis, FitResult* fit) const;
  // Whether the filter moves the fish tail first in the current frame, and
  // the count of frames in a row that it has (after each filter step).
  bool MovesTailFirst() const;
  void CountTailFirst();
  // For a track that swims tail first (SwimsTailFirst), its trusted fit
  // from the prediction, `fit`, fitted again turned end for end: that fit
  // when it is to be taken (FishTrackerOptions::tail_first_deviance).
  std::optional<FitResult> TurnedIfTailFirst(const std::vector<ViewObservation>& fit_views, const FitResult& fit);
  // The mirror test above for the trusted `frame` that starts a track from
  // one view (`fit_views`): may replace its fit by the mirror's and mark it
  // ambiguous.
  void ResolveMirror(const std::vector<ViewObservation>& fit_views, Frame* frame);
  // The same for the start turned end for end (TurnedEndForEnd): the fit
  // of lower deviance is kept, and the row is ambiguous when the two are
  // within tail_first_deviance (the track's motion then decides,
  // SwimsTailFirst).
  void ResolveEndForEnd(const std::vector<ViewObservation>& fit_views, Frame* frame);
  // `fit` (to `fit_views`) fitted again from its pose turned end for end
  // (TurnedEndForEnd), and how much lower that fit's deviance is
  // (DevianceDrop; NaN without residuals).
  FitResult FitTurnedEndForEnd(const std::vector<ViewObservation>& fit_views, const FitResult& fit, double* drop);
  // Whether a track's start was fitted to a blob other fish share (a
  // FishObservation::shared view with points).
  static bool StartsOnAMergedBlob(const std::vector<FishObservation>& observed);
  FitResult Initialise(const std::vector<const RefractiveCamera*>& cameras,
                       const std::vector<FishObservation>& observed, const std::vector<ViewObservation>& fit_views,
                       const std::vector<double>& defaults);

  const FishTrackerOptions& options_;
  const FitOptions fit_options_;
  const FishRig& rig_;
  FrameFitter fitter_;
  std::unique_ptr<FrameFitter> size_fitter_;  // with the scale free, while the own size is learnt
  int size_fits_ = 0;                         // trusted fits of the own size so far
  Tank tank_;
  ConstantVelocityFilter filter_;
  SharedInitialisationDatabase* database_;
  std::optional<FitResult> next_start_;  // StartNextWith
  bool coasting_ = false;                // the filter's last step had no measurement
  int failed_reinitialisations_ = 0;     // in a row, since the last trusted fit
  int reinitialisation_wait_ = 0;        // lost frames to coast before the next attempt
  double rest_length_ = 0.0;             // the model's rest extent along body x, metres
  int tail_first_frames_ = 0;            // frames in a row that the filter moved the fish tail first
};

}  // namespace fishmocap
