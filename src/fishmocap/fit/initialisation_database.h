// The initialisation database of the reference (section 4.5): the model's
// silhouette in every camera over a grid of orientations and bends, described
// by shape features and searched by nearest neighbour, to give the starting
// yaw, pitch and bend of a frame whose track is new or lost.
//
// Entries. Yaw over [0, 360°) and pitch over [−pitch_limit, pitch_limit] in
// steps of yaw_step and pitch_step, times every total lateral bend value b of
// InitialisationDatabaseOptions::bend_values (b spread evenly over the rig's
// K bend values, each b / K: a constant curvature whose tangent turns by b;
// K = 0 keeps only b = 0). With the defaults (2°, ±60°, 3 bends) that is
// 180 × 61 × 3 = 32,940 entries, the reference's "about 32,400". Each entry
// is the model's outer contour (silhouette module, ContourExtractor) with the
// root at a reference position, in every camera.
//
// Features of one silhouette in one view (SilhouetteFeatures): its support
// function h(d) = max over contour points p of p · d, for D unit directions
// d_k at angles 2πk/D in the image, taken relative to the centre of the
// silhouette's axis-aligned extent and divided by the mean of the D values.
// They are invariant to the silhouette's position and size in the image (so
// one reference position and scale serve a fish anywhere in the tank, up to
// the change of perspective and refraction between there and the reference)
// and depend only on its extreme points, hence not on how densely the
// contour is sampled (model samples and observed crack points compare).
//
// Lazy rendering. The grid is cut into tiles of up to tile_deg × tile_deg
// (yaw × pitch, at least one grid step each way; one bend value each). Nothing is rendered when
// the database is made. A query in a camera first renders that camera's
// coarse grid, the middle entry of every tile (1 / 16 of the entries
// with the defaults), once. The best tiles of the coarse search and the tiles around
// them are then rendered in the showing cameras, once each, and searched in
// full. A run renders only the views that show a fish and only the
// orientations near the fish it initialises. A cache file keeps what was
// rendered for the next run.
//
// Search (Query): the features of every view that shows the fish, and those
// of its observation turned in the image by up to half a tile, are looked up
// in that view's k-d tree of the coarse grid (nearest_neighbour_index.h).
// The tiles found in any view are ranked by the sum, over the showing views,
// of the least squared feature distance of their middle entries to the
// view's turned observations. Every entry of
// the tiles_per_query best tiles and their 8 neighbours is then ranked by
// the same sum, and the best ones that differ enough in orientation are
// returned. FitFromDatabase refines each by a fit at the frame's initial
// position and keeps the best.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/fit/fit_frame.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/silhouette/model_contour.h"

namespace fishmocap {

struct InitialisationDatabaseOptions {
  // Grid steps, degrees (> 0), and the largest |pitch| (degrees, in [0, 90)).
  double yaw_step_deg = 2.0;
  double pitch_step_deg = 2.0;
  double pitch_limit_deg = 60.0;
  // Total lateral bend values b of the entries, radians (see the top of this file).
  std::vector<double> bend_values = {-0.6, 0.0, 0.6};
  // Sample spacing of the rendered contours, pixels (> 0); the features use
  // extreme points only, so a coarse spacing costs little accuracy.
  double contour_spacing_px = 2.0;
  // Directions of the support-function features per view, a multiple of 4 (>= 8).
  int num_directions = 32;
  // Nearest entries looked up per view in Query (>= 1).
  int neighbours_per_view = 64;
  // Mesh groups of the rendered contours, as ContourOptions::groups (empty =
  // the model's enabled groups); they should be those the fit compares.
  std::vector<std::string> groups;
  // The largest side of a tile, degrees (>= 0; see the top of this file).
  // Below both steps every entry is in the coarse grid, so a camera's first
  // query renders them all.
  double tile_deg = 8.0;
  // Best tiles of the coarse search whose entries, and their neighbours', a
  // query compares in full (>= 1).
  int tiles_per_query = 8;
  // Threads that render (>= 1); the database does not depend on it.
  int num_threads = 1;

  // Throws fishmocap::Error for invalid values.
  void Check() const;
};

// One database entry as a starting orientation.
struct InitialisationCandidate {
  double yaw = 0.0;    // radians, [0, 2π)
  double pitch = 0.0;  // radians
  double bend = 0.0;   // total lateral bend b, radians
  // Sum over the showing views of the squared feature distances (unitless).
  double feature_distance = 0.0;
  // The rig parameters of this orientation at root_position with the other
  // parameters of `defaults` (rig.layout().Size() values; bend values b / K).
  std::vector<double> Params(const PoseLayout& layout, const Eigen::Vector3d& root_position,
                             const std::vector<double>& defaults) const;
};

// The support-function features of one silhouette (see the top of this
// file): num_directions values written to `features`. False (features
// unspecified) for fewer than 3 points or a silhouette of no extent.
bool SilhouetteFeatures(const std::vector<Eigen::Vector2d>& points, int num_directions, double* features);

class InitialisationDatabase {
 public:
  // A database with the root at reference_position (world, metres; inside
  // the water) and the model at `scale` (length, width, height factors).
  // `rig`, `extractor` and `cameras` must outlive it (the cameras identify
  // the views in Query). Entries are rendered lazily (see the top of this
  // file); those a camera does not show are left out of its search.
  // `cache`: a file that keeps the rendered entries between runs (empty =
  // none). It is read here when it was written with the same arguments: its
  // grid and options match, and up to 3 of its entries per camera, rendered
  // again, give the same features to 1e-9 (so a changed model or camera is
  // noticed); otherwise it is left alone until WriteCache. Throws
  // fishmocap::Error for invalid options or no camera.
  InitialisationDatabase(const FishRig& rig, const ContourExtractor& extractor,
                         std::vector<const RefractiveCamera*> cameras, const Eigen::Vector3d& reference_position,
                         const Eigen::Vector3d& scale, const InitialisationDatabaseOptions& options = {},
                         std::filesystem::path cache = {});
  ~InitialisationDatabase();
  InitialisationDatabase(const InitialisationDatabase&) = delete;
  InitialisationDatabase& operator=(const InitialisationDatabase&) = delete;

  // Entries of the grid, and those rendered so far summed over the cameras
  // (an entry rendered in two cameras counts twice; at most C × N).
  int num_entries() const;
  int num_rendered() const;
  // Wall-clock seconds spent rendering entries so far (in Query), and reading the cache.
  double render_seconds() const;
  double read_seconds() const;
  // Writes every rendered entry to the cache file when some were rendered
  // since it was read or last written; beside it first, then renamed onto it,
  // so that a run reading it at the same time never sees half a file. A
  // failure is logged as a warning. Thread-safe; nothing without a cache.
  void WriteCache() const;
  // The layout of the rig the database was built with.
  const PoseLayout& layout() const;
  const std::vector<const RefractiveCamera*>& cameras() const;

  // Up to max_candidates entries for the observed contour points of each
  // camera (observed[c] for cameras()[c]; empty = the camera does not show
  // the fish), best first; each differs from every better one by more than
  // min_separation (radians) in the direction of the fish's forward axis or
  // in its bend. Empty when no camera shows the fish. Renders the entries it
  // needs that are not yet rendered. Throws fishmocap::Error when
  // observed.size() != cameras().size(). Thread-safe.
  std::vector<InitialisationCandidate> Query(const std::vector<std::vector<Eigen::Vector2d>>& observed,
                                             int max_candidates, double min_separation) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reference section 4.5 as a whole: the database's best max_candidates
// orientations for `views` (each view's camera must be one of
// database.cameras()) and each of them turned end for end (yaw + π, −pitch,
// −bend), each fitted by `fitter` from root_position (world, metres) with the
// other parameters of `defaults` (rig.layout().Size() values) and, with one
// view (whose depth root_position only guesses), also from where a fit of
// the root alone puts it. Each of those fits runs for a few iterations; the
// few of lowest cost (FitResult::final_cost, the objective with its priors,
// so that of two fits that explain the contours equally the straighter, more
// level fish wins; plus motion_cost of the fit when given) are fitted to
// convergence, and the lowest of those once more. Returns that fit;
// FitStatus::kNoSilhouette when no candidate could be fitted.
// `motion_cost`: a cost in the units of final_cost that a track adds for a
// fit far from its prediction, so that a re-initialisation prefers the
// candidates its motion supports.
// Throws fishmocap::Error for a camera that is not in the database.
FitResult FitFromDatabase(const InitialisationDatabase& database, const std::vector<ViewObservation>& views,
                          const Eigen::Vector3d& root_position, const std::vector<double>& defaults, int max_candidates,
                          double min_separation, FrameFitter* fitter,
                          const std::function<double(const FitResult&)>& motion_cost = {});

}  // namespace fishmocap
