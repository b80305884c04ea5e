// The contour comparator of the reference (section 4.3, eqs. 7 and 8) as a
// residual vector with exact derivatives, for the Levenberg–Marquardt fit.
//
// For observed contour point q of view v (observed_contour.h), the residual is
// the distance from q to the model's contour in that view (model_contour.h:
// the outer contour, and with ContourOptions::separate_groups beside it those
// groups' own), stacked view after view (eq. 8):
//
//   Association::kPointToSegment (fast). The nearest point of the contour
//     polylines, found through a uniform grid over the segments. With the
//     nearest segment (samples a, b), its parameter λ ∈ [0, 1] and the unit
//     normal n held fixed within one evaluation, the residual is the signed
//     point-to-line distance
//         r = n · (q − ((1 − λ) p_a + λ p_b)),
//     n = the segment's left normal when 0 < λ < 1, or the unit direction from
//     the nearest endpoint to q when λ is 0 or 1 (the distance to that
//     vertex). Its Jacobian is dr/dθ = −nᵀ((1 − λ) J_a + λ J_b), from the
//     per-sample Jacobians J = d pixel / d params of ModelContour.
//   Association::kBruteForcePointToSample (the reference as published): the
//     Euclidean distance to the nearest contour SAMPLE, by brute force over
//     all samples (eq. 7). The Jacobian, if asked for, is −nᵀ J_s with n the
//     unit direction from the sample to q.
//
// Symmetric term (ComparatorOptions::symmetric_weight > 0): view v adds as
// many residuals as it has observed points, N_v, for N_v points spread evenly
// along the total length of the model contour (slot k at arc length
// (k + ½)/N_v of it, on a segment (a, b) at λ). Each is the distance from
// that point p to the nearest observed point q (a k-d tree over the observed
// points), r = n · (p − q) with n = (p − q)/|p − q| held fixed, so
// dr/dθ = nᵀ((1 − λ) J_a + λ J_b). It penalises model contour that no
// observed point explains (e.g. a fin the segmentation lost) — including
// thin parts, such as a fin seen edge-on, that a binary mask sampled at pixel
// centres does not show; combine it with a robust loss. It does not combine
// with separate groups, whose own contours lie partly inside the body.
// contour.separate_groups and a symmetric term throw in the constructor.
//
// Then each residual is passed through the robust loss and weighted:
//   r̃ = sqrt(w_v) · sign(r) · sqrt(ρ(r²))
// (times sqrt(symmetric_weight) for the symmetric term), so that the sum of
// squares is Σ w_v ρ(r²) (ρ(s) = s without a loss). The
// Jacobian is scaled by dr̃/dr (a Gauss–Newton approximation of the robust
// cost that lacks the second-order correction of Triggs et al.).
//
// Several fish: each fish has its own rig and parameter vector, and a view's
// model contour is the union of the contours of all fish (each observed point
// matches the nearest segment of any fish; its derivative is non-zero only
// for that fish). Samples of one fish's contour that lie inside another
// fish's silhouette (the closed polylines of its outer contour, even-odd
// rule) are left out, so the points are compared with the outer contour of
// the union of the silhouettes, which is what a segmentation of fish merged
// by occlusion shows, whichever is in front. A segment is left out when both
// its samples are; ModelToObservedMedian skips those samples.
//
// Pixels follow docs/conventions.md (centre of pixel (0,0) at (0,0)).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/silhouette/model_contour.h"

namespace fishmocap {

// How observed points are matched to the model contour (see the top of this file).
enum class Association { kPointToSegment, kBruteForcePointToSample };

// Robust loss ρ(s) of a squared residual s = r² (a = ComparatorOptions::loss_scale_px):
enum class RobustLoss {
  kNone,    // ρ(s) = s
  kHuber,   // ρ(s) = s for s <= a², 2a√s − a² beyond
  kCauchy,  // ρ(s) = a² log(1 + s / a²)
};
// Every loss, in the order of the documentation (docs/cli.md, `--loss`).
inline constexpr std::array<RobustLoss, 3> kRobustLosses = {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy};
// "none", "huber" or "cauchy": the names of `track --loss` and of
// summary.json's settings.loss.
const char* RobustLossName(RobustLoss loss);
// The loss of a name that RobustLossName gives; nullopt for any other.
std::optional<RobustLoss> FindRobustLoss(std::string_view name);

// A quarter pixel: see ComparatorOptions::loss_scale_px.
inline constexpr double kDefaultLossScalePx = 0.25;
// Cauchy's tuning constant for 95 % asymptotic efficiency, 2.3849 σ (Holland
// and Welsch 1977), for the quantisation of a contour point of a binary mask
// sampled at pixel centres (uniform within ±½ px, σ = 1/√12 px): 0.688 px.
inline constexpr double kQuantisationLossScalePx = 2.3849 * 0.28867513459481287;

struct ComparatorOptions {
  RobustLoss loss = RobustLoss::kNone;
  // Scale a of the robust loss, pixels, > 0: residuals below it are nearly
  // quadratic. The default, ¼ px, is set by how a segmented edge goes wrong.
  // A contour point of a binary mask sampled at pixel centres lies within
  // ±½ px of the true edge where the edge pixels are classified right, and a
  // whole pixel or more off where they are not: a pale rim that fades into the
  // background, compression artefacts, a neighbouring fish merged into the
  // blob. With Cauchy's weight 1 / (1 + r² / a²), a point 1 px off then
  // weighs 1/17 of one on the model contour and one ½ px off 1/5, so the fit
  // settles on the edge that most points agree on instead of between the
  // right and the misclassified ones. (kQuantisationLossScalePx let them
  // pull: on paper-dataset-1 from video the mean position error was 0.097 mm
  // with it and 0.079 mm with ¼ px; docs/cli.md, --loss-scale.)
  // FitMethod::kPaper raises it to kQuantisationLossScalePx (fit_frame.h).
  double loss_scale_px = kDefaultLossScalePx;
  // Weight w_v of every residual of view v, >= 0 (finite); empty = all 1.
  // When given it must have one entry per view.
  std::vector<double> view_weights;
  // Side of a cell of the segment grid, pixels, > 0 (grown so that the grid
  // has at most 128 cells along each axis).
  double grid_cell_px = 3.0;
  // Weight of the symmetric (model to observed) term, >= 0; 0 = off. Only
  // with Association::kPointToSegment.
  double symmetric_weight = 0.0;

  // Throws fishmocap::Error for invalid values.
  void Check() const;
};

// The model of one fish in a frame problem. Both must outlive the residual;
// the extractor must be built from the rig's model.
struct FishModelRef {
  const FishRig* rig = nullptr;
  const ContourExtractor* extractor = nullptr;
};

// The observation of one view.
struct ViewObservation {
  const RefractiveCamera* camera = nullptr;  // must outlive the residual
  std::vector<Eigen::Vector2d> points;       // observed contour points, pixels
  // Whether ModelToObservedMedian counts this view. False for a blob that
  // other fish, not in this problem, share: there the model's contour may
  // lie inside the blob, hidden behind another fish.
  bool in_model_median = true;
};

// The association of one observed point after an evaluation.
struct PointMatch {
  int fish = -1;                                      // fish of the matched segment
  int sample_a = -1;                                  // samples of that fish's ModelContour in this view
  int sample_b = -1;                                  // == sample_a for a single sample
  double lambda = 0.0;                                // position on the segment, [0, 1]
  Eigen::Vector2d normal = Eigen::Vector2d::UnitX();  // unit, pixels
  int observed = -1;                                  // symmetric term: index of the nearest observed point
  double distance = 0.0;                              // |q − nearest point|, pixels (before loss and weight)
  double residual = 0.0;                              // r (before loss and weight), pixels
};

// The stride of the samples that ContourResidual::ModelToObservedMedian
// uses in a contour of num_samples samples: at most 256 of them (a median of
// 256 distances is stable to a fraction of a pixel), spread along it.
inline size_t MedianSampleStride(size_t num_samples) { return num_samples / 256 + 1; }

// The stacked residual of one frame. Not thread-safe (evaluations reuse
// buffers); after the buffers have grown, Evaluate does not allocate.
class ContourResidual {
 public:
  // `contour` selects the camera model and sampling of the model contours;
  // contour.jacobian is ignored (set per evaluation). With num_threads > 1 an
  // evaluation extracts and compares the views in parallel (up to that many
  // threads; the results do not depend on it). Throws fishmocap::Error for
  // invalid options, null pointers, num_threads < 1, or view_weights of the
  // wrong size.
  ContourResidual(std::vector<FishModelRef> fish, const ComparatorOptions& comparator, const ContourOptions& contour,
                  Association association, int num_threads = 1);
  ~ContourResidual();
  ContourResidual(const ContourResidual&) = delete;
  ContourResidual& operator=(const ContourResidual&) = delete;

  // Replaces the observations (one per view; the frame changes, the fish do not).
  void SetViews(std::vector<ViewObservation> views);

  int num_fish() const;
  int num_views() const;
  // Total number of observed points over all views, twice that with the
  // symmetric term. Residuals are ordered view after view; within a view the
  // observed points come first, then the symmetric term's slots.
  int num_residuals() const;
  // Parameters of fish f: its rig's layout().Size().
  int num_params(int fish) const;

  // Residuals at params[f] (num_params(f) values each, PoseLayout order, SI
  // units). residuals: num_residuals() values, view after view, point after
  // point. jacobians may be nullptr; otherwise jacobians[f] is nullptr or
  // row-major num_residuals() × num_params(f) d residual / d params (pixels
  // per parameter unit). Returns false (outputs unspecified) when some view
  // with observed points has no model contour sample of any fish, or when a
  // Jacobian is asked for with RefractionMethod::kPaper.
  bool Evaluate(const double* const* params, double* residuals, double* const* jacobians);

  // After a successful Evaluate, the Jacobian of its residuals, at the same
  // poses and with the same matches, by the parameters of other rigs of the
  // same models: rigs[f] at params[f] must pose fish f as that Evaluate's
  // params did (FishRig::WithJointBends). jacobians[f] (nullptr: none) is
  // row-major num_residuals() × rigs[f]->layout().Size(); only the columns
  // of jacobian_params (ascending) are non-zero. It costs the contours'
  // Jacobians only, not their extraction; the contours' own Jacobians are
  // replaced. Returns false (outputs unspecified) with
  // RefractionMethod::kPaper.
  bool JacobianForRigs(const std::vector<const FishRig*>& rigs, const double* const* params,
                       const std::vector<int>& jacobian_params, double* const* jacobians);

  // After a successful Evaluate with Jacobians: per residual row, the ratio
  // sqrt(ρ'(s) + 2 s ρ''(s)) / (dr̃/dr) at s = r² within the loss's scale
  // (|r| < a): the loss's own curvature d²/dr² ½ρ(r²) against the
  // Gauss–Newton curvature (dr̃/dr)² of the residual r̃ (the view weight
  // cancels); 1 beyond the scale, where Cauchy is concave and Huber linear,
  // and everywhere without a loss. For Cauchy it falls from 1 at r = 0 to 0
  // at r = a. A solver that scales row i of the Jacobian by it models the
  // loss's curvature where the loss is convex (FitOptions::
  // model_loss_curvature, fit_frame.cc).
  const std::vector<double>& curvature_ratios() const;
  // After a successful Evaluate with Jacobians: per residual row, the
  // loss's own curvature d²/dr² ½ρ(r²) over the Gauss–Newton one (dr̃/dr)²,
  // everywhere and signed: within the scale the square of
  // curvature_ratios(), beyond it 0 for Huber and negative for Cauchy; 1
  // without a loss. Row i's share of the cost's curvature is this times
  // J̃_iᵀJ̃_i: the bread of the robust covariance (ClusterRobustCovariance,
  // fit_frame.h).
  const std::vector<double>& loss_curvatures() const;

  // After a successful Evaluate: the contour of fish f in view v, and the
  // match of observed point i of view v.
  const ModelContour& contour(int view, int fish) const;
  const PointMatch& match(int view, int point) const;
  // The symmetric term's slot k of view v: sample_a, sample_b and lambda
  // locate the model point, `observed` its nearest observed point, `normal` n.
  const PointMatch& symmetric_match(int view, int slot) const;
  // After a successful Evaluate: the median distance (pixels) from the model
  // contour samples (all fish; views with observed points and
  // in_model_median; every
  // MedianSampleStride-th sample of each outer contour, num_outer_samples;
  // separate groups' own contours are not counted) to the nearest observed
  // point of their view; infinite without samples. Unlike the
  // residuals it stays small when the model explains only part of what is
  // observed (a mirror image merged with the fish, a spurious region touching
  // it), and, being a median, when thin parts of the model (a fin seen
  // edge-on) have no observed counterpart; it grows when most of the model
  // contour lies off the observed one.
  double ModelToObservedMedian();
  // After a successful Evaluate: per view, the observed points farther from
  // every fish's contour than `fraction` of the largest fish contour's size
  // there (the diagonal of its samples' bounding box, pixels): the part of
  // the observed silhouettes that no model explains.
  std::vector<std::vector<Eigen::Vector2d>> UnexplainedPoints(double fraction) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fishmocap
