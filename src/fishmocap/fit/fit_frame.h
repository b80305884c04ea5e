// Levenberg–Marquardt fit of the pose parameters of one fish (or of several,
// jointly) to the observed contours of one frame in one or more refractive
// views (reference sections 4.3–4.4; DESIGN.md pipeline steps 5–6).
//
// The solver (Ceres, wrapped here only) works on SCALED parameters so that its
// trust region is a sensible ball: one unit is
//   - 1 mm of root position,
//   - 1 mm / L radians of yaw, pitch, roll and every bend value,
//   - 1 mm / L of every scale factor,
// with L the fish's body length (the rig's rest extent along body x times the
// start's scale_x): a unit rotation moves the snout about 1 mm. The root
// position is bounded to the water volume (the first view's interface);
// pitch, bend values and scale factors are bounded by FitOptions, and the
// bend values and the pitch have weak priors towards the straight, level fish
// (FitOptions::bend_prior_turn, pitch_prior).
//
// Methods:
//   FitMethod::kFast. Exact Jacobians: ContourResidual with
//     Association::kPointToSegment, the association held fixed within one
//     evaluation, d pixel / d params from the model contour.
//   FitMethod::kPaper. The reference as published: central differences of
//     the whole residual vector (its eq. 9; Ceres' numeric differentiation
//     with CENTRAL) and brute-force point-to-sample nearest neighbours (eq. 7).
//     Combine it with RefractionMethod::kPaper for the reference's
//     per-point iterative refraction. A robust loss's scale is at least
//     kQuantisationLossScalePx (contour_residual.h): a distance to the nearest
//     contour sample (samples up to 1 px apart) is itself off by up to ½ px,
//     and with the default ¼ px the central differences from an
//     initialisation's start hardly moved (paper-dataset-1 from video, frames
//     100–139: 25 of 40 frames lost, 10.9 mm from the truth; 0 lost, 0.082 mm
//     at 0.688 px).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/fit/contour_residual.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/silhouette/model_contour.h"
#include "fishmocap/util/angles.h"

namespace fishmocap {

enum class FitMethod { kFast, kPaper };
// Parses "fast" or "paper"; throws fishmocap::Error otherwise.
FitMethod ParseFitMethod(const std::string& name);
const char* FitMethodName(FitMethod method);

struct FitOptions {
  FitMethod method = FitMethod::kFast;
  // Camera model of the model contour during the fit. kPaper needs
  // FitMethod::kPaper (it has no derivatives); kNone is the reference's
  // "without compensation".
  RefractionMethod refraction = RefractionMethod::kExact;

  // Free parameters; the others keep their start values. The root position
  // is always free.
  bool fit_yaw = true;
  bool fit_pitch = true;
  bool fit_roll = false;
  bool fit_bend = true;           // all K lateral bend values of the rig
  bool fit_dorsoventral = false;  // all M dorso-ventral values of the rig
  bool fit_scale = false;         // the three scale factors (size estimation only)

  // Bounds: every free lateral and dorso-ventral bend value stays in
  // [−bend_limit, bend_limit] radians (> 0; without them a weakly observed
  // joint near the tail tip can turn by whole revolutions), and every free
  // scale factor in [scale_min, scale_max] (0 < scale_min < scale_max).
  double bend_limit = 1.5;
  // A free pitch stays in [−pitch_limit, pitch_limit] radians (0 < pitch_limit
  // <= π/2). Beyond ±π/2 the forward axis points backwards: the same body
  // pose as yaw + π, roll + π, which a fit with roll held at 0 reaches only as
  // an upside-down fish that a view from above cannot tell from the upright one.
  double pitch_limit = kPi / 2;
  double scale_min = 0.5;
  double scale_max = 2.0;

  // Bend prior, radians, >= 0 (0 = none): every free bend value b of a chain
  // of K values (the K lateral ones; the M dorso-ventral ones) adds the
  // residual b / σ with σ = bend_prior_turn / K, so a bend of one σ costs as
  // much as an observed point 1 px off the model contour. The default makes a
  // quarter turn spread evenly over the chain one σ at every joint. It only
  // matters for a joint that the views hardly constrain, such as a tail fin
  // seen edge-on from above whose thin, translucent silhouette the
  // segmentation loses: without it that joint turns freely to wherever the
  // other view's foreshortening is best explained. A joint that the contours
  // constrain keeps its value.
  double bend_prior_turn = kPi / 2;

  // Level-swimming prior, radians, >= 0 (0 = none): a free pitch adds the
  // residual pitch / σ with σ = pitch_prior, so a pitch of one σ costs as
  // much as an observed point 1 px off the model contour. Fish swim near
  // level; the default, 20°, leaves any pitch that the contours show (two
  // views fix it to a fraction of a degree) and holds it where they hardly
  // constrain it (one camera above: the silhouette of a fish pitched by p is
  // shorter by only 1 − cos p). docs/cli.md, "Measured defaults".
  double pitch_prior = kPi / 9;

  // Depth prior (--depth-prior A:B), world z of the root, metres: a fish
  // known to swim between heights A < B (above a shelf, near a swimming
  // plane given as a thin range). The root is held to [A, B] as every joint
  // is to the water (keep_joints_in_water's residual and weight, without a
  // margin): nothing inside the range, a steep cost outside. A depth_uncertain
  // pose's depth then spreads over the range, not the whole water
  // (FishTracker::PlacePose). It matters where the views leave the depth
  // open (one camera above). NaN: none; needs keep_joints_in_water.
  double depth_prior_low = std::numeric_limits<double>::quiet_NaN();
  double depth_prior_high = std::numeric_limits<double>::quiet_NaN();
  bool has_depth_prior() const { return std::isfinite(depth_prior_low) && std::isfinite(depth_prior_high); }

  // Every joint of the fish stays inside the water, at least a margin from
  // each face of the water volume (the floor, the surface, the walls): the
  // margin is half the smallest side of the model's scaled rest bounding box
  // (half the body's thickness: a spine closer to the floor than that would
  // put the belly through it). For each joint and face the residual
  // w · max(0, margin − distance inside the face), with w = √N / margin
  // pixels per metre over the N contour residuals, so that a joint a whole
  // margin too close costs as much as every observed point 1 px off; its
  // Jacobian is exact (automatic differentiation through the rig). Without
  // it a view that hardly constrains depth or pitch (one camera above a
  // shallow arena) lets the head or tail out of the water.
  bool keep_joints_in_water = true;

  // Relative 1σ of each view's silhouette size, >= 0 (0: none), that the
  // covariance allows for (--size-uncertainty): the segmentation may grow or
  // shrink a fish's outline all round (blur, thresholds, pale fins lost), and
  // the model's size is known only so well. To first order a view cannot
  // tell a fish scaled by 1 + ε from one moved along its line of sight by ε
  // times the distance that makes its apparent size change by that much
  // (about the water's index times the air-equivalent distance): one view's
  // depth is only as sure as the size. Each view v and fish has a nuisance ε
  // with this prior σ, whose residual column j = J_v g is that move (g, the
  // root's step per unit ε, from the projection's Jacobian), and the
  // covariance is that of the pose with the nuisances marginalised:
  //   C = (I − Σ b bᵀ / d)⁻¹,  b = Jᵀ j / (σ² τ),
  //   d = jᵀ j / (σ² τ) + 1 / size_uncertainty²,
  // with I the information of FitResult::covariance. A view that another
  // view sees across keeps its depth. The fit itself is unchanged.
  double size_uncertainty = 0.0;

  // FitMethod::kFast: the solver's model of the cost takes the robust loss's
  // own curvature for the residuals within the loss's scale
  // (ContourResidual::curvature_ratios, FastCost in fit_frame.cc) instead of
  // the Gauss–Newton curvature of the robustified residuals, which overstates
  // it there; the cost and its gradient are the same either way, and so is
  // the covariance (from the residuals' own Jacobian).
  bool model_loss_curvature = true;
  // false: the fit leaves FitResult's sigmas, position_covariance and
  // covariance empty (zero), for fits whose spread nobody reads (the
  // initialisation's candidates); it saves the final Jacobian's evaluations.
  bool compute_covariance = true;
  // Solver limits and tolerances (Ceres' meaning, in scaled units).
  int max_iterations = 50;            // >= 1
  double function_tolerance = 1e-4;   // relative change of the cost, > 0
  double gradient_tolerance = 1e-10;  // > 0
  double parameter_tolerance = 1e-5;  // relative step size, > 0
  // Relative step of the central differences of FitMethod::kPaper, > 0.
  double numeric_relative_step = 1e-6;
  // Threads of one cost evaluation, >= 1: the views' model contours are
  // extracted and compared in parallel (ContourResidual); results do not
  // depend on it.
  int num_threads = 1;

  // Comparator: robust loss, per-view weights, grid.
  ComparatorOptions comparator;
  // Largest spacing of model contour samples, pixels (> 0).
  double contour_spacing_px = 1.0;
  // Mesh groups of the model contour; empty = the model's enabled groups.
  std::vector<std::string> groups;
  // Of those, the groups whose contour is compared on its own beside the
  // outer contour of the others (ContourOptions::separate_groups, reference
  // 4.8): semi-transparent fins that the segmentation shows in some views or
  // frames only. Not with the symmetric term (comparator.symmetric_weight).
  std::vector<std::string> optional_groups;

  // Throws fishmocap::Error for invalid values.
  void Check() const;
};

enum class FitStatus {
  kConverged,     // a Ceres convergence criterion was met
  kNotConverged,  // iteration limit, or the solver failed (params = best found or the start)
  kNoSilhouette,  // no view has observed points, or the start shows no model contour in a
                  // view that has some (params = the start)
};
// "converged", "not_converged", "no_silhouette".
const char* FitStatusName(FitStatus status);

struct FitResult {
  FitStatus status = FitStatus::kNoSilhouette;
  std::vector<double> params;  // all rig parameters, PoseLayout order, SI units
  double rms_px = 0.0;         // sqrt(mean of the squared contour residuals) after loss and weights, pixels
  // ContourResidual::ModelToObservedMedian at the solution, pixels: how far
  // the model's contour lies from the observed one (robust to observed extras).
  double model_median_px = std::numeric_limits<double>::infinity();
  int iterations = 0;       // LM iterations taken
  double final_cost = 0.0;  // ½ Σ r̃², pixels², the bend and start priors' residuals included
  int num_residuals = 0;    // observed points used (twice that with the symmetric term)
  // Covariance of the free parameters at the solution (of all fish of the
  // fit), in scaled units:
  //   C = (JᵀJ / (σ² τ) + PᵀP)⁻¹
  // (and with FitOptions::size_uncertainty the views' size nuisances
  // marginalised),
  // with J the final Jacobian of the contour residuals r̃ (after loss and
  // weights), σ² = Σ r̃² / (N − F) over the N contour residuals and the F free
  // parameters, τ = residual_correlation_time, and P the Jacobian of the bend,
  // pitch and start priors, whose residuals are already in units of their own
  // σ. The in-water term (keep_joints_in_water), an inequality, is left out:
  // a fish held at a face keeps the σ its contours give. C is then raised to
  // the cluster-robust covariance wherever that is larger
  // (LargerInEveryDirection, ClusterRobustCovariance with clusters of
  // neighbouring observed points, about 16 per view, and the Gauss–Newton
  // curvature, which the tracker's gates were measured with), and with one view and
  // FitOptions::size_uncertainty the out-of-plane angle's second-order
  // spread is added (fit_frame.cc, OutOfPlaneStep). With fewer bend values
  // than the chain's bendable joints (FitMethod::kFast), the error that the
  // bends they cannot make cause is added too (UnmodelledBendCovariance in
  // fit_frame.cc: one more evaluation at the solution, along those bends).
  // Neighbouring contour residuals are not independent (a pixel staircase, an
  // edge that the segmentation moved): N residuals carry about N / τ
  // independent ones, so without τ the covariance would be too small by that
  // factor. Empty (and the covariances zero) when it cannot be computed.
  //   sigmas: 1σ of every rig parameter, PoseLayout order, SI units (metres,
  //     radians, scale factors); 0 for parameters held fixed.
  //   position_covariance: the root position's block, world frame, mm².
  //   covariance: C of every rig parameter, PoseLayout order, SI units,
  //     rows and columns of zeros for parameters held fixed.
  std::vector<double> sigmas;
  // 1σ of each rig parameter's error, as params.csv reports it (PoseLayout
  // order, SI units, 0 for parameters held fixed, empty with `sigmas`): from
  // the cluster-robust covariance alone (with a robust loss, the
  // M-estimator's: ClusterRobustCovariance), not raised to C; with
  // FitOptions::size_uncertainty, what the size nuisances add to C is
  // added. The bends and the out-of-plane spread are added as to the
  // covariance. `sigmas` stays the conservative one,
  // for the tracker's decisions (whether a fit places the fish, jumps, its
  // weight in the track's filter): a fit in a wrong basin (a small fish
  // placed at another depth) has residuals that do not show it, where C
  // does.
  std::vector<double> error_sigmas;
  Eigen::Matrix3d position_covariance = Eigen::Matrix3d::Zero();
  Eigen::MatrixXd covariance;
  // τ = 1 + 2 Σ_k ρ_k of the contour residuals in each view's order of its
  // observed points (IntegratedCorrelationTime); 1 for independent residuals.
  // A blob's crack points come in scan order (observed_contour.h), so points
  // next to each other on an edge lie a few indices apart, on neighbouring
  // rows, and the lags count rows rather than steps along the contour.
  double residual_correlation_time = 1.0;
  std::string BriefReport() const;
};

// How much lower the deviance of fit `b` is than that of fit `a`, two fits of
// the same observed points (other starts, or other models): the difference
// of their sums of squared contour residuals in units of the better fit's
// residual variance and correlation time, S / (s² τ), about a χ² difference
// (positive: `b` explains the points better). NaN when a fit has no
// residuals.
double DevianceDrop(const FitResult& a, const FitResult& b);

// Fits the pose of one fish, or of several fish jointly (an occlusion: each
// observed point is compared with the nearest contour of any of them,
// ContourResidual), each fish with its own model or all with one. Keeps
// buffers across frames (not thread-safe; one fitter per thread). The rigs
// and extractors (each extractor built from its rig's model) must outlive it.
class FrameFitter {
 public:
  // num_fish fish of one model. Throws fishmocap::Error for invalid options
  // or num_fish < 1.
  FrameFitter(const FishRig& rig, const ContourExtractor& extractor, const FitOptions& options, int num_fish = 1);
  // One fish per entry of `fish`, each with its own model (individuals of
  // one template: every rig with fish 0's pose layout and spine chain). The
  // parameters' units, the in-water margin and the unmodelled bends are each
  // fish's own. Throws fishmocap::Error for invalid options, no fish, a null
  // pointer or a rig whose layout or chain differs from fish 0's.
  FrameFitter(const std::vector<FishModelRef>& fish, const FitOptions& options);
  ~FrameFitter();
  FrameFitter(const FrameFitter&) = delete;
  FrameFitter& operator=(const FrameFitter&) = delete;

  // Fits from start_params (rig.layout().Size() values) to the observed
  // contour points of each view. A start outside the water is moved to its
  // nearest point inside (and free bends and scales into their bounds). Throws fishmocap::Error for a wrong parameter
  // count or null cameras; expected failures come back in FitResult::status.
  FitResult Fit(const std::vector<ViewObservation>& views, const std::vector<double>& start_params);
  // The same for a fitter of num_fish() fish: one start per fish, one result
  // per fish, from one solve over all their parameters. The results share
  // the solve's status, iterations, cost, rms_px and model_median_px (over
  // all fish); each has its own params and position_covariance (its block of
  // the joint covariance). Fit needs num_fish() == 1.
  //
  // With start_sigmas (one per fish, rig.layout().Size() standard deviations
  // each, SI units, > 0), every free parameter p also has the prior residual
  // (p − start) / σ, as many pixels as σs from its start: a motion prior for
  // what the contours do not constrain, such as the depth of a fish hidden
  // behind another (the predicted pose as the start, its predicted spread as
  // σ). The priors enter the covariance and are left out of rms_px.
  std::vector<FitResult> FitJointly(const std::vector<ViewObservation>& views,
                                    const std::vector<std::vector<double>>& start_params,
                                    const std::vector<std::vector<double>>& start_sigmas = {});
  int num_fish() const;

  // The model it fits (the constructor's arguments; fish 0's).
  const FishRig& rig() const;
  const ContourExtractor& extractor() const;
  const FitOptions& options() const;
  // The contour residuals r̃ (after loss and weights, pixels, in the views'
  // order) at the solution of the last fit that had observed points; valid
  // until the next fit.
  const std::vector<double>& residuals() const;
  // ContourResidual::UnexplainedPoints at the solution of the last fit that
  // had observed points, per view of that fit (pixels); valid until the next fit.
  std::vector<std::vector<Eigen::Vector2d>> UnexplainedPoints(double fraction) const;
  // The contour residuals r̃ at `params` (rig.layout().Size() values), without
  // fitting, into *residuals and, with `jacobian`, d r̃ / d params (row-major,
  // residuals × rig.layout().Size(), SI units). False when a view with
  // observed points shows no model contour. Needs num_fish() == 1.
  bool ResidualsAt(const std::vector<ViewObservation>& views, const std::vector<double>& params,
                   std::vector<double>* residuals, std::vector<double>* jacobian = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The integrated autocorrelation time τ = 1 + 2 Σ_{k≥1} ρ_k of a sequence made
// of runs (the residuals of each view's observed points, one run after another),
// with the autocorrelations ρ_k = γ_k / γ_0 pooled over the runs
// (γ_k = mean of r_i r_{i+k} over the pairs inside a run; residuals of a
// least-squares solution, not centred, so that an offset shared along a run
// counts as correlation). The sum is Geyer's initial positive sequence
// (Geyer 1992, "Practical Markov chain Monte Carlo", Statistical Science
// 7(4)): pairs ρ_{2m} + ρ_{2m+1} while positive, and at most half the longest
// run. N such values vary about as much as N / τ independent ones. Returns
// 1 for fewer than 4 values or γ_0 = 0.
double IntegratedCorrelationTime(const double* values, const std::vector<int>& run_lengths);

// The cluster-robust ("sandwich") covariance of a least-squares fit whose
// residuals are correlated within clusters and independent between them
// (Liang and Zeger 1986, "Longitudinal data analysis using generalized
// linear models", Biometrika 73(1)): with the objective's curvature
// A = Jᵀ diag(c) J / s + Π (s the residuals' variance scale, Π the priors'
// information) and the clusters' scores g_c = Σ_{i∈c} J_iᵀ r_i,
//   C = A⁻¹ (G / (G − F) · Σ_c g_c g_cᵀ / s² + Π) A⁻¹
// over G clusters and F parameters (the factor only when G > F).
// `clusters[i]` in [0, G) is residual i's cluster. Without a robust loss,
// c = 1. With one, r and J are the robust residuals r̃ and their Jacobian
// (contour_residual.h), whose scores are the loss's (J_iᵀ r̃_i =
// ψ(r_i) ∂r_i/∂θ), and c = `curvature_weights` (ContourResidual::
// loss_curvatures) turns the Gauss–Newton curvature J̃ᵀJ̃ into the loss's
// own, Σ ψ'(r_i) ∂r_iᵀ∂r_i: the M-estimator's sandwich (Huber 1967, "The
// behavior of maximum likelihood estimates under nonstandard conditions",
// Proc. 5th Berkeley Symposium 1). The Gauss–Newton curvature exceeds the
// loss's own as residuals approach the scale, which reads them as too
// informative. A must be positive definite.
Eigen::MatrixXd ClusterRobustCovariance(const Eigen::MatrixXd& jacobian, const Eigen::VectorXd& residuals,
                                        const std::vector<int>& clusters, double s,
                                        const Eigen::MatrixXd& prior_information,
                                        const Eigen::VectorXd& curvature_weights);

// The covariance that is the larger of a and b along every direction: with
// a = L Lᵀ and L⁻¹ b L⁻ᵀ = V Λ Vᵀ, L V max(Λ, 1) Vᵀ Lᵀ. a must be positive
// definite and b positive semi-definite, of the same size.
Eigen::MatrixXd LargerInEveryDirection(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

// One-shot FrameFitter(rig, extractor, options).Fit(views, start_params).
FitResult FitFrame(const FishRig& rig, const ContourExtractor& extractor, const std::vector<ViewObservation>& views,
                   const std::vector<double>& start_params, const FitOptions& options = {});

}  // namespace fishmocap
