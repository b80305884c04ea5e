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
// Search (Query): the features of every view that shows the fish are looked
// up in that view's k-d tree (nearest_neighbour_index.h); the entries found
// in any view are ranked by the sum over the showing views of their squared
// feature distances, and the best ones that differ enough in orientation are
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
  // Threads of the build (>= 1); the database does not depend on it.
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
  // Renders every entry in every camera with the root at reference_position
  // (world, metres; inside the water) and the model at `scale` (length, width,
  // height factors). `cameras` must outlive the database (they identify the
  // views in Query). Entries whose silhouette a camera does not show are left
  // out of that camera's search. Throws fishmocap::Error for invalid options
  // or no camera.
  InitialisationDatabase(const FishRig& rig, const ContourExtractor& extractor,
                         std::vector<const RefractiveCamera*> cameras, const Eigen::Vector3d& reference_position,
                         const Eigen::Vector3d& scale, const InitialisationDatabaseOptions& options = {});
  // The same database, read from `cache` when that file holds one built with
  // the same arguments, else built and written there (a failure to write is
  // logged as a warning). A cached file is accepted when its grid and
  // options match and 3 of its entries, rendered again, give the same
  // features to 1e-9 (so a changed model or camera is noticed). Throws as
  // the constructor above.
  static std::unique_ptr<InitialisationDatabase> BuildOrLoad(const FishRig& rig, const ContourExtractor& extractor,
                                                             std::vector<const RefractiveCamera*> cameras,
                                                             const Eigen::Vector3d& reference_position,
                                                             const Eigen::Vector3d& scale,
                                                             const InitialisationDatabaseOptions& options,
                                                             const std::filesystem::path& cache);
  ~InitialisationDatabase();
  InitialisationDatabase(const InitialisationDatabase&) = delete;
  InitialisationDatabase& operator=(const InitialisationDatabase&) = delete;

  int num_entries() const;
  // The layout of the rig the database was built with.
  const PoseLayout& layout() const;
  const std::vector<const RefractiveCamera*>& cameras() const;

  // Up to max_candidates entries for the observed contour points of each
  // camera (observed[c] for cameras()[c]; empty = the camera does not show
  // the fish), best first; each differs from every better one by more than
  // min_separation (radians) in the direction of the fish's forward axis or
  // in its bend. Empty when no camera shows the fish. Throws fishmocap::Error
  // when observed.size() != cameras().size(). Thread-safe.
  std::vector<InitialisationCandidate> Query(const std::vector<std::vector<Eigen::Vector2d>>& observed,
                                             int max_candidates, double min_separation) const;

 private:
  struct Impl;
  explicit InitialisationDatabase(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Reference section 4.5 as a whole: the database's best max_candidates
// orientations for `views` (each view's camera must be one of
// database.cameras()) and each of them turned end for end (yaw + π, −pitch,
// −bend), each fitted by `fitter` from root_position (world, metres) with the
// other parameters of `defaults` (rig.layout().Size() values) and, with one
// view (whose depth root_position only guesses), also from where a fit of
// the root alone puts it; the fit of lowest cost (FitResult::final_cost, the
// objective with its priors, so that of two fits that explain the contours
// equally the straighter, more level fish wins; plus motion_cost of the fit
// when given) is fitted once more. Returns that fit;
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
