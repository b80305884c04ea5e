// `fishmocap track`: per-frame fits of one or several fish from masks, videos
// or images, with initialisation, constant-velocity prediction, size
// estimation and optional smoothing (DESIGN.md pipeline steps 5-10).
#pragma once

#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "fishmocap/fit/fit_frame.h"
#include "fishmocap/fit/initialisation_database.h"
#include "fishmocap/fit/shape_estimation.h"
#include "fishmocap/imaging/observed_contour.h"
#include "fishmocap/imaging/segmentation.h"
#include "fishmocap/track/fish_tracker.h"
#include "fishmocap/track/shoal_tracker.h"
#include "fishmocap/track/track_lifecycle.h"
#include "fishmocap/track/track_status.h"

namespace fishmocap {

// FishModelOptions::bend_params for the model's whole chain (--bend-params full),
// and for the default, kDefaultBendCount values (at most the whole chain).
// Three were measured best or within noise of the best on paper-dataset-1
// from video and on paper-dataset-2-small (fish of 40 px, where the whole
// chain of 7 overfits: 3.2 against 1.3 mm), and are the fastest
// (docs/cli.md, "Measured defaults").
inline constexpr int kFullChainBends = -1;
inline constexpr int kDefaultBends = -2;
inline constexpr int kDefaultBendCount = 3;

// The recording to track: the scene, the model, one input per camera, and
// the frames.
struct TrackInputs {
  std::filesystem::path scene;
  std::string model;                                  // glTF file or built-in species name
  std::string model_forward = "+z", model_up = "+y";  // the model file's axes (model info)
  // The views, each a camera name with one input: a folder of 8-bit mask
  // images (frame n is the n-th file by name), a video file, or a folder of
  // images; videos and images are segmented (segmentation.h).
  std::vector<std::pair<std::string, std::filesystem::path>> masks, videos, images;
  // Whether fishmocap segments some view itself (a video or images) rather
  // than taking every silhouette as given (masks).
  bool Segmented() const { return !videos.empty() || !images.empty(); }
  // Per camera: frames of its recording before the run's frame 0 (for
  // recordings that started at different times), frames >= 0. Default 0.
  std::map<std::string, int> offsets;
  int first_frame = 0;  // frames [first_frame, last_frame) …
  int last_frame = -1;  // … −1 = to the end
  // Frames per second of the recording, Hz (>= 0; --fps): the motion
  // filter's time step and the overlays' rate. 0 = the videos' own rate
  // (ResolveFrameRate).
  double frame_rate = 0.0;
  void Check() const;  // throws fishmocap::Error naming the field
};

// How the views' videos and images become silhouettes.
struct ViewSegmentationOptions {
  SegmentationOptions segmenter;  // background model, threshold, colour, focus
  // Background frames: when > 0, these leading fish-free frames of each
  // recording (frames); otherwise the fish-free first frames each view finds
  // itself, else background_samples frames (>= 3) spread over the recording.
  int empty_leading_frames = 0;
  int background_samples = 25;
  void Check() const;  // throws fishmocap::Error naming the field
};

// The model the fit poses: its parameters, size and shape.
struct FishModelOptions {
  // K lateral bend values (0 … the chain's bendable joints), or
  // kFullChainBends (one per bendable joint of the model's chain), or
  // kDefaultBends: kDefaultBendCount, or the whole chain when it has fewer
  // (docs/validation.md, "Measured defaults").
  int bend_params = kDefaultBends;
  // With FitOptions::optional_groups empty: make every contour group but the
  // largest (most triangles: the body) optional, so that each fin's contour
  // is compared on its own beside the body's (FitOptions::optional_groups,
  // reference 4.8).
  bool fins_optional = false;
  // The fish's size as a factor of the model's (> 0; --model-scale): the
  // start of the size pre-pass, or the size used without one. With
  // estimate_size, when the blobs of the pre-pass's frames say the fish are
  // more than 25 % larger or smaller than that, the pre-pass starts from
  // their size instead (SizeFromBlobs).
  double model_scale = 1.0;
  int estimate_size = 0;  // frames of the size pre-pass (>= 0); 0 = the model's size
  // Frames of the shape estimation (--estimate-shape N, which includes the
  // size, >= 0): the size pre-pass over N frames, then each fish's own shape
  // (fit/shape_estimation.h) from its trusted fits, in the views where its
  // silhouette touches no other fish's; the main pass fits each fish with its shaped
  // model, written as fish_<id>.glb. A fish without such fits keeps the
  // template. 0 = the template's shape.
  int estimate_shape = 0;
  void Check() const;  // throws fishmocap::Error naming the field
};

// Several fish: ids 0 … num_fish − 1 (--fish N), each with its own track
// (track/shoal_tracker.h: association, assignment, starting, joint fits of
// touching fish, duplicates; docs/cli.md, "Several fish"), whose lifecycle
// (track/track_lifecycle.h) confirms a track after confirm_frames frames
// that hold it and ends one that coasted max_coast_seconds (at least a frame).
struct ShoalOptions {
  int num_fish = 1;                         // >= 1
  double duplicate_distance_lengths = 0.1;  // fish lengths, >= 0 (ShoalTrackerOptions)
  int confirm_frames = 3;                   // frames, >= 1
  double max_coast_seconds = 0.5;           // seconds, > 0
  void Check() const;                       // throws fishmocap::Error naming the field
};

// Each fish's track over time.
struct TrackingOptions {
  FishTrackerOptions fish;  // trust of a fit, initialisation, motion filter
  // Rauch–Tung–Striebel pass over the sequence: on, off, or (nullopt) on
  // exactly when there is one view (docs/validation.md, "Measured defaults").
  std::optional<bool> smooth;
  void Check() const;  // throws fishmocap::Error naming the field
};

// What the run writes besides its result folder, and how it reports.
struct TrackOutputOptions {
  std::filesystem::path write_masks;  // non-empty: DIR/<camera>/%06d.png of the segmentation
  std::filesystem::path overlay;      // non-empty: DIR/<camera>.mp4 overlay videos
  bool quiet = false;                 // no progress bar on stderr
  // Optional: called in RunTrack's thread after every frame of the size
  // pre-pass (pass "size frames") and of the main pass (pass "frames") with
  // the frames done so far and the pass's total. An exception it throws ends
  // the run. Empty: none (the bar on stderr is independent of it).
  std::function<void(const std::string& pass, int done, int total)> progress;
};

struct TrackOptions {
  TrackInputs inputs;
  ViewSegmentationOptions segmentation;
  FishModelOptions fish_model;
  FitOptions fit;  // refraction, method, comparator, priors, solver
  ShoalOptions shoal;
  TrackingOptions tracking;
  TrackOutputOptions outputs;
  // Each group's Check, and the rules between groups. Throws fishmocap::Error
  // naming the field (inputs.first_frame, …) or, for a rule between groups,
  // the flags.
  void Check() const;
};

struct TrackSummary {
  int num_frames = 0;
  // Per fish and frame of the main pass, summed over the fish (frames before
  // a fish's first fit count as no_silhouette).
  std::map<TrackStatus, int> frames_per_status;
  int FramesWith(TrackStatus status) const {
    const auto found = frames_per_status.find(status);
    return found == frames_per_status.end() ? 0 : found->second;
  }
  // Of the main pass: tracks started, and ended by why (shoal_tracker.h;
  // kDuplicate: fits dropped for following another track's fish).
  int num_tracks_started = 0;
  std::map<TrackEnd, int> tracks_ended;
  int num_exchanged_by_shape = 0;  // pairs of ids that exchanged fish by their shapes (ShoalFrame)
  int TracksEnded(TrackEnd end) const {
    const auto found = tracks_ended.find(end);
    return found == tracks_ended.end() ? 0 : found->second;
  }
  double fit_seconds = 0.0;      // in fits, initialisation included
  double fit_cpu_seconds = 0.0;  // the same, CPU time of the fitting thread
  // Per stage, summed over the views' reader threads (which run beside the
  // fit): decoding or reading, and segmentation with contour extraction.
  double read_seconds = 0.0;
  double segment_seconds = 0.0;
  double associate_seconds = 0.0;  // blob association, in the fitting thread
  double write_seconds = 0.0;      // overlays and result files
  int num_mirror_images = 0;       // blobs rejected as mirror images, all views
  int num_missing_inputs = 0;      // (frame, camera) pairs dropped, unreadable or ended
  double total_seconds = 0.0;
  // Of total_seconds: opening the views and learning their backgrounds,
  // before the first frame; building or reading the initialisation database
  // (at the first initialisation; also counted in fit_seconds).
  double startup_seconds = 0.0, init_database_seconds = 0.0;
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();  // the scale used (estimated or 1)
  // The standard deviation of the size pre-pass's per-frame fits of the
  // length scale (scale_x) about their mean: params.csv's sigma_scale. NaN
  // without size estimation or with fewer than two fits.
  double scale_sigma = std::numeric_limits<double>::quiet_NaN();
  // Per view (the run's view order), blobs of the main pass dropped as too
  // small for a fish of the size used (ViewFrame::small_blob_areas).
  std::vector<int> num_small_blobs;
  // Fish 0's shape (--estimate-shape), and the pass's wall time, s.
  std::optional<ShapeEstimate> shape;
  double shape_seconds = 0.0;
  // Each fish's (id order; nullopt: it kept the template). Empty without
  // --estimate-shape or when no fish had a trusted fit to estimate it from.
  std::vector<std::optional<ShapeEstimate>> shapes;
};

// The length of the fish in a blob as a factor of a model's length
// (metres): the blob's longest extent (the largest distance between two of
// its contour points, pixels) over the model's length projected at
// `position` (world, metres), laid out horizontally along the world x axis
// or y axis, whichever image is longer (exact refraction). NaN when the
// camera does not see the model there.
double BlobLengthRatio(const ObservedBlob& blob, const RefractiveCamera& camera, const Eigen::Vector3d& position,
                       double model_length);

// The fish's size from BlobLengthRatio's ratios of the blobs of several
// frames: fish seen foreshortened or bent look shorter, never longer, so a
// high quantile, the 90th percentile. NaN without ratios.
double SizeFromBlobs(std::vector<double> ratios);

// The frame rate when neither --fps nor a video tells: the reference's cameras'.
inline constexpr double kDefaultFrameRate = 57.0;

// The frame rate of a run, Hz: TrackOptions::frame_rate when given (> 0),
// else the first video's rate (`video_rates`: each video view's container
// rate, 0 when unknown), else kDefaultFrameRate, with a log line saying
// which. Views whose rates differ by more than 1 % from the one used get a
// warning (the filter assumes one rate).
double ResolveFrameRate(const TrackOptions& options, const std::vector<std::pair<std::string, double>>& video_rates);

// The initialisation database's cache file that `track` uses unless given
// one (--init-cache) or told not to (--no-init-cache): in the per-user cache
// folder ($FISHMOCAP_CACHE_DIR, else $XDG_CACHE_HOME/fishmocap, else
// $HOME/.cache/fishmocap), named by a hash of what the database depends on:
// the scene file's and the model file's contents (a species: its name), the
// model's axes and scale, the bend count, the mesh groups, the grid step and
// the cameras in use. The file itself is checked before it is read
// (InitialisationDatabase, its cache). Empty when no folder is known.
std::filesystem::path DefaultInitialisationCache(const TrackOptions& options);

// The robust loss `track --loss auto` stands for: Cauchy when fishmocap
// segments views itself (videos or images hold fish merged with their mirror
// images, translucent fins, and parts as dark as the floor behind them) or
// tracks several fish (merged silhouettes), none when one fish is fitted to
// masks.
RobustLoss AutomaticLoss(const TrackOptions& options);

// The silhouette size uncertainty `track --size-uncertainty auto` stands for
// (FitOptions::size_uncertainty): kSegmentedSizeUncertainty when fishmocap
// segments the views of one fish itself; 0 for masks (their outlines, and
// the fish's size, taken as given) and for several fish (measured:
// docs/cli.md, --size-uncertainty).
double AutomaticSizeUncertainty(const TrackOptions& options);
// How much a segmented blob's size may differ from the fish's outline (pale
// fins lost, blur): measured in docs/cli.md, --size-uncertainty.
inline constexpr double kSegmentedSizeUncertainty = 0.05;

// The groups of `groups` (names; empty = the model's enabled groups) but the
// one with the most triangles (the first of those): the fins of
// TrackOptions::fins_optional. Empty for a single group.
std::vector<std::string> FinGroups(const FishModel& model, const std::vector<std::string>& groups);

// Runs the tracker and writes out_dir/params.csv, joints.csv and summary.json
// and views.csv (docs/file-formats.md). Throws fishmocap::Error for bad input
// before any frame is fitted: an unknown camera, a camera given twice, a
// missing or empty folder, a missing or undecodable video, a first frame whose
// size differs from its camera's. Later unreadable, dropped or missing frames
// are warned about, recorded in views.csv, and the other views are used.
TrackSummary RunTrack(const TrackOptions& options, const std::filesystem::path& out_dir);

}  // namespace fishmocap
