#include "fishmocap/fit/shape_estimation.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "fishmocap/silhouette/model_contour.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {
namespace {

// The frames' fits for one value of the estimated parameters θ = (shape
// factors, scale): the stacked contour residuals and each frame's pose.
struct Evaluation {
  Eigen::VectorXd residuals;
  std::vector<std::vector<double>> params;
  double cost = std::numeric_limits<double>::infinity();  // ½ |residuals|² + ½ |prior|²
};

class ShapeObjective {
 public:
  ShapeObjective(const FishModel& model, const RigOptions& rig_options, const FitOptions& fit,
                 const std::vector<ShapeFrame>& frames, const ShapeEstimationOptions& options, double start_scale)
      : model_(model),
        rig_options_(rig_options),
        fit_(fit),
        frames_(frames),
        options_(options),
        shape_(FishShape::Identity(model)),
        start_scale_(start_scale) {
    fit_.fit_scale = false;
    fit_.comparator.loss_scale_px = std::max(fit_.comparator.loss_scale_px, options.min_loss_scale_px);
    for (const ShapeFrame& frame : frames_) {
      int count = 0;
      for (const ViewObservation& view : frame.views) {
        count += int(view.points.size()) * (fit_.comparator.symmetric_weight > 0.0 ? 2 : 1);
      }
      offsets_.push_back(num_residuals_);
      counts_.push_back(count);
      num_residuals_ += count;
    }
  }

  int num_factors() const { return shape_.NumFactors(); }
  int num_params() const { return num_factors() + 1; }
  int num_residuals() const { return num_residuals_; }
  const std::vector<int>& counts() const { return counts_; }

  // The prior's residuals and their (diagonal) Jacobian.
  Eigen::VectorXd Prior(const Eigen::VectorXd& theta) const {
    Eigen::VectorXd prior = (theta.array() - 1.0) / options_.prior_sigma;
    prior(num_factors()) = (theta(num_factors()) - start_scale_) / (options_.prior_sigma * start_scale_);
    return prior;
  }
  Eigen::VectorXd PriorDiagonal() const {
    Eigen::VectorXd diagonal = Eigen::VectorXd::Constant(num_params(), 1.0 / options_.prior_sigma);
    diagonal(num_factors()) = 1.0 / (options_.prior_sigma * start_scale_);
    return diagonal;
  }

  // θ moved into its bounds.
  Eigen::VectorXd Bounded(Eigen::VectorXd theta) const {
    const double bound = options_.factor_bound;
    for (int k = 0; k < num_factors(); ++k) theta(k) = std::clamp(theta(k), 1.0 / bound, bound);
    theta(num_factors()) = std::clamp(theta(num_factors()), 0.5 * start_scale_, 2.0 * start_scale_);
    return theta;
  }

  // Fits every frame from `starts` for θ. A frame whose fit shows no
  // silhouette keeps `fallback`'s residuals and pose (none: zeros, its start).
  Evaluation Evaluate(const Eigen::VectorXd& theta, const std::vector<std::vector<double>>& starts,
                      const Evaluation* fallback) {
    const Fitter shaped = MakeFitter(theta);
    FrameFitter& fitter = *shaped.fitter;
    Evaluation evaluation;
    evaluation.residuals = Eigen::VectorXd::Zero(num_residuals_);
    evaluation.params = starts;
    for (size_t f = 0; f < frames_.size(); ++f) {
      const FitResult fit = fitter.Fit(frames_[f].views, WithScale(starts[f], theta));
      if (fit.status != FitStatus::kNoSilhouette && int(fitter.residuals().size()) == counts_[f]) {
        evaluation.residuals.segment(offsets_[f], counts_[f]) =
            Eigen::Map<const Eigen::VectorXd>(fitter.residuals().data(), counts_[f]);
        evaluation.params[f] = fit.params;
      } else if (fallback != nullptr) {
        evaluation.residuals.segment(offsets_[f], counts_[f]) = fallback->residuals.segment(offsets_[f], counts_[f]);
        evaluation.params[f] = fallback->params[f];
      }
    }
    evaluation.cost = 0.5 * evaluation.residuals.squaredNorm() + 0.5 * Prior(theta).squaredNorm();
    return evaluation;
  }

  // The Jacobian of the stacked residuals with each frame's pose at its best
  // for the shape (variable projection, Kaufman's approximation: Golub and
  // Pereyra 2003, "Separable nonlinear least squares: the variable
  // projection method and its applications", Inverse Problems 19(2)): the
  // shape's partial derivatives at the frames' poses held (central
  // differences, a step of options.step in a factor and of step / 6
  // relative to the scale), each frame's block projected off the span of its
  // free pose parameters' exact Jacobian, J_p: J_red = J_s − J_p (J_pᵀ J_p)⁻¹
  // J_pᵀ J_s. Holding the poses keeps the differences deterministic: re-fitted
  // poses would carry the fits' tolerance into the columns.
  // *gradient gets the gradient of the residuals' half squared norm, ½|r|², by
  // the same central differences of that norm itself. It is the reduced
  // cost's gradient at the poses held (Danskin's theorem: the poses are at
  // their optimum), where Jᵀr is not: the poses' fit is not where J_pᵀ r = 0
  // (its priors, and its loss's curvature model), so the projection can turn
  // Jᵀr, and a residual is not linear over a step (a point that changes the
  // segment it matches); docs/validation.md, "The shape pass's gradient",
  // measures the difference.
  Eigen::MatrixXd Jacobian(const Eigen::VectorXd& theta, const Evaluation& at, Eigen::VectorXd* gradient) {
    Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(num_residuals_, num_params());
    *gradient = Eigen::VectorXd::Zero(num_params());
    for (int k = 0; k < num_params(); ++k) {
      const double step = k < num_factors() ? options_.step : options_.step / 6.0 * theta(k);
      Eigen::VectorXd plus = theta, minus = theta;
      plus(k) += step;
      minus(k) -= step;
      const Eigen::VectorXd residuals_plus = ResidualsAtPoses(plus, at), residuals_minus = ResidualsAtPoses(minus, at);
      jacobian.col(k) = (residuals_plus - residuals_minus) / (2.0 * step);
      (*gradient)(k) = 0.25 * (residuals_plus.squaredNorm() - residuals_minus.squaredNorm()) / step;
    }
    // Each frame's block off its poses' span.
    const Fitter fitter = MakeFitter(theta);
    const PoseLayout& layout = fitter.rig->layout();
    std::vector<int> free = {PoseLayout::kX, PoseLayout::kY, PoseLayout::kZ};
    if (fit_.fit_yaw) free.push_back(PoseLayout::kYaw);
    if (fit_.fit_pitch) free.push_back(PoseLayout::kPitch);
    if (fit_.fit_roll) free.push_back(PoseLayout::kRoll);
    for (int b = 0; b < (fit_.fit_bend ? layout.num_bend : 0); ++b) free.push_back(PoseLayout::kBend + b);
    for (int b = 0; b < (fit_.fit_dorsoventral ? layout.num_dorsoventral : 0); ++b) {
      free.push_back(layout.DorsoventralIndex() + b);
    }
    std::vector<double> residuals, pose_jacobian;
    for (size_t f = 0; f < frames_.size(); ++f) {
      if (counts_[f] == 0 ||
          !fitter.fitter->ResidualsAt(frames_[f].views, WithScale(at.params[f], theta), &residuals, &pose_jacobian)) {
        continue;
      }
      const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> full(
          pose_jacobian.data(), counts_[f], layout.Size());
      Eigen::MatrixXd poses(counts_[f], Eigen::Index(free.size()));
      for (size_t i = 0; i < free.size(); ++i) poses.col(Eigen::Index(i)) = full.col(free[i]);
      auto block = jacobian.middleRows(offsets_[f], counts_[f]);
      const Eigen::MatrixXd normal = poses.transpose() * poses;
      const Eigen::MatrixXd ridge =
          1e-12 * normal.diagonal().maxCoeff() * Eigen::MatrixXd::Identity(normal.rows(), normal.cols());
      block -= poses * (normal + ridge).ldlt().solve(poses.transpose() * block);
    }
    return jacobian;
  }

 private:
  // A frame fitter of the model shaped by θ's factors.
  struct Fitter {
    std::unique_ptr<FishModel> model;
    std::unique_ptr<FishRig> rig;
    std::unique_ptr<ContourExtractor> extractor;
    std::unique_ptr<FrameFitter> fitter;
  };
  Fitter MakeFitter(const Eigen::VectorXd& theta) const {
    FishShape shape = shape_;
    shape.SetFactors(std::vector<double>(theta.data(), theta.data() + num_factors()));
    Fitter result;
    result.model = std::make_unique<FishModel>(ApplyShape(model_, shape));
    result.rig = std::make_unique<FishRig>(*result.model, rig_options_);
    result.extractor = std::make_unique<ContourExtractor>(*result.model);
    result.fitter = std::make_unique<FrameFitter>(*result.rig, *result.extractor, fit_);
    return result;
  }
  // A pose with θ's scale.
  std::vector<double> WithScale(std::vector<double> params, const Eigen::VectorXd& theta) const {
    const int scale_index = int(params.size()) - 3;  // PoseLayout: the three scale factors last
    for (int k = 0; k < 3; ++k) params[size_t(scale_index + k)] = theta(num_factors());
    return params;
  }
  // The stacked residuals for θ at `at`'s poses, held (a frame whose model
  // shows no contour keeps `at`'s residuals).
  Eigen::VectorXd ResidualsAtPoses(const Eigen::VectorXd& theta, const Evaluation& at) const {
    const Fitter fitter = MakeFitter(theta);
    Eigen::VectorXd stacked = at.residuals;
    std::vector<double> residuals;
    for (size_t f = 0; f < frames_.size(); ++f) {
      if (counts_[f] > 0 && fitter.fitter->ResidualsAt(frames_[f].views, WithScale(at.params[f], theta), &residuals) &&
          int(residuals.size()) == counts_[f]) {
        stacked.segment(offsets_[f], counts_[f]) = Eigen::Map<const Eigen::VectorXd>(residuals.data(), counts_[f]);
      }
    }
    return stacked;
  }

  const FishModel& model_;
  const RigOptions rig_options_;
  FitOptions fit_;
  const std::vector<ShapeFrame>& frames_;
  const ShapeEstimationOptions options_;
  const FishShape shape_;  // the identity: the fin groups
  const double start_scale_;
  std::vector<int> offsets_, counts_;  // of each frame's residuals in the stacked vector
  int num_residuals_ = 0;
};

constexpr double kOutlierRmsRatio = 3.0;

double Rms(const Eigen::VectorXd& residuals) {
  return residuals.size() > 0 ? std::sqrt(residuals.squaredNorm() / double(residuals.size())) : 0.0;
}

bool IsHeld(const ShapeEstimationOptions& options, int k) { return !options.held.empty() && options.held[size_t(k)]; }

// The frames the shape is fitted to. A frame whose fit with the template is
// far worse than the others' (a pose the fit did not find, an occlusion)
// would bend the shape to it: the frames without observed points or with an
// rms above kOutlierRmsRatio times the median frame's, fitted from their
// starts at the template, are left out.
struct KeptFrames {
  Eigen::VectorXd theta;                          // the template: factors 1, the mean start scale
  std::vector<std::vector<double>> first_params;  // every frame's fit at the template
  std::vector<ShapeFrame> frames;                 // the frames kept
  std::vector<size_t> index;                      // of each kept frame in all frames
  std::vector<std::vector<double>> starts;        // each kept frame's fit at the template
};

KeptFrames KeepFrames(const FishModel& model, const RigOptions& rig_options, const FitOptions& fit,
                      const std::vector<ShapeFrame>& frames, const ShapeEstimationOptions& options,
                      double start_scale, const std::vector<std::vector<double>>& starts) {
  KeptFrames kept;
  ShapeObjective all(model, rig_options, fit, frames, options, start_scale);
  kept.theta = Eigen::VectorXd::Ones(all.num_params());
  kept.theta(all.num_factors()) = start_scale;
  const Evaluation first = all.Evaluate(kept.theta, starts, nullptr);
  std::vector<double> frame_rms;
  int offset = 0;
  for (int count : all.counts()) {
    frame_rms.push_back(Rms(first.residuals.segment(offset, count)));
    offset += count;
  }
  std::vector<double> sorted = frame_rms;
  std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  kept.first_params = first.params;
  for (size_t f = 0; f < frames.size(); ++f) {
    if (all.counts()[f] == 0 || frame_rms[f] > kOutlierRmsRatio * median) continue;
    kept.frames.push_back(frames[f]);
    kept.index.push_back(f);
    kept.starts.push_back(first.params[f]);
  }
  if (kept.frames.size() < frames.size()) {
    LogInfo(
        "shape estimation: {} of {} frames left out (no observed points, or a fit with the template more than "
        "{} times the median frame's rms of {:.3f} px)",
        frames.size() - kept.frames.size(), frames.size(), kOutlierRmsRatio, median);
  }
  return kept;
}

// Damped Gauss–Newton (Levenberg–Marquardt) on `objective` from *theta, whose
// evaluation *current is: held entries do not move, a step is taken when it
// lowers the cost. Stops after options.max_iterations, a step that is not
// taken, a largest step below 1e-3 or a relative decrease below 1e-4.
// Returns the iterations run; *jacobian gets the last Jacobian.
int MinimiseShapeCost(const ShapeEstimationOptions& options, ShapeObjective* objective, Eigen::VectorXd* theta,
                      Evaluation* current, Eigen::MatrixXd* jacobian) {
  const Eigen::VectorXd prior_diagonal = objective->PriorDiagonal();
  double damping = 1e-3;
  int iterations = 0;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    Eigen::VectorXd gradient;
    *jacobian = objective->Jacobian(*theta, *current, &gradient);
    Eigen::MatrixXd normal = jacobian->transpose() * *jacobian;
    normal.diagonal() += prior_diagonal.cwiseAbs2();
    gradient += prior_diagonal.cwiseProduct(objective->Prior(*theta));
    for (int k = 0; k < objective->num_params(); ++k) {  // a held parameter does not move
      if (!IsHeld(options, k)) continue;
      normal.row(k).setZero();
      normal.col(k).setZero();
      normal(k, k) = 1.0;
      gradient(k) = 0.0;
    }
    bool accepted = false;
    const double previous_cost = current->cost;
    Eigen::VectorXd step;
    for (int attempt = 0; attempt < 10 && !accepted; ++attempt) {
      Eigen::MatrixXd damped = normal;
      damped.diagonal() *= 1.0 + damping;
      step = objective->Bounded(*theta - damped.ldlt().solve(gradient)) - *theta;
      Evaluation trial = objective->Evaluate(*theta + step, current->params, current);
      if (trial.cost < current->cost) {
        *theta += step;
        *current = std::move(trial);
        damping = std::max(damping / 3.0, 1e-6);
        accepted = true;
      } else {
        damping *= 5.0;
      }
    }
    iterations = iteration + 1;
    LogDebug("shape estimation iteration {}: cost {:.1f}, rms {:.3f} px, largest step {:.4f}", iteration + 1,
             current->cost, Rms(current->residuals), step.cwiseAbs().maxCoeff());
    if (!accepted || step.cwiseAbs().maxCoeff() < 1e-3 || previous_cost - current->cost < 1e-4 * current->cost) break;
  }
  return iterations;
}

// Posterior covariance of θ from the last Jacobian, the residuals' variance
// and their correlation along each view's points (as FitResult's covariance).
Eigen::MatrixXd PosteriorCovariance(const std::vector<ShapeFrame>& kept, const FitOptions& fit,
                                    const Evaluation& current, const Eigen::MatrixXd& jacobian,
                                    const Eigen::VectorXd& prior_diagonal) {
  std::vector<int> runs;
  for (const ShapeFrame& frame : kept) {
    for (const ViewObservation& view : frame.views) {
      runs.push_back(int(view.points.size()));
      if (fit.comparator.symmetric_weight > 0.0) runs.push_back(int(view.points.size()));
    }
  }
  const double variance = current.residuals.squaredNorm() / std::max(1.0, double(current.residuals.size()));
  const double correlation_time = IntegratedCorrelationTime(current.residuals.data(), runs);
  Eigen::MatrixXd information = jacobian.transpose() * jacobian / std::max(variance * correlation_time, 1e-12);
  information.diagonal() += prior_diagonal.cwiseAbs2();
  const int num_params = int(prior_diagonal.size());
  return information.ldlt().solve(Eigen::MatrixXd::Identity(num_params, num_params));
}

}  // namespace

void ShapeEstimationOptions::Check() const {
  FISHMOCAP_CHECK(std::isfinite(prior_sigma) && prior_sigma > 0.0) << "shape estimation: prior_sigma must be > 0";
  FISHMOCAP_CHECK_GE(max_iterations, 1) << "shape estimation: max_iterations must be >= 1";
  FISHMOCAP_CHECK(std::isfinite(step) && step > 0.0) << "shape estimation: step must be > 0";
  FISHMOCAP_CHECK(std::isfinite(factor_bound) && factor_bound > 1.0) << "shape estimation: factor_bound must be > 1";
  FISHMOCAP_CHECK(std::isfinite(min_loss_scale_px) && min_loss_scale_px > 0.0)
      << "shape estimation: min_loss_scale_px must be > 0";
}

std::vector<bool> HeldWithOneView(const FishShape& shape, const std::vector<ShapeFrame>& frames,
                                  const std::vector<Eigen::Vector3d>& line_of_sight) {
  FISHMOCAP_CHECK_EQ(frames.size(), line_of_sight.size()) << "shape estimation: one line of sight per frame";
  double up = 0.0, left = 0.0;  // mean |cos| of the body's up and left axes with the line of sight
  for (size_t f = 0; f < frames.size(); ++f) {
    const std::vector<double>& params = frames[f].params;
    const Eigen::Matrix3d rotation =
        BodyRotation(params[PoseLayout::kYaw], params[PoseLayout::kPitch], params[PoseLayout::kRoll]);
    up += std::abs(rotation.col(2).dot(line_of_sight[f])) / double(frames.size());
    left += std::abs(rotation.col(1).dot(line_of_sight[f])) / double(frames.size());
  }
  std::vector<bool> held(size_t(shape.NumFactors() + 1), false);
  for (int s = 0; s < kShapeStations; ++s) {
    held[size_t(s)] = up > 0.5;
    held[size_t(kShapeStations + s)] = left > 0.5;
  }
  for (int k = 2 * kShapeStations; k <= shape.NumFactors(); ++k) held[size_t(k)] = true;  // the fins, the scale
  return held;
}

ShapeEstimate EstimateShape(const FishModel& model, const RigOptions& rig_options, const FitOptions& fit,
                            const std::vector<ShapeFrame>& frames, const ShapeEstimationOptions& options) {
  options.Check();
  FISHMOCAP_CHECK(!frames.empty()) << "shape estimation: no frames";
  // (Frames left out keep their fit with the template in ShapeEstimate::params.)
  const FishRig template_rig(model, rig_options);
  std::vector<std::vector<double>> starts;
  double start_scale = 0.0;
  for (const ShapeFrame& frame : frames) {
    FISHMOCAP_CHECK_EQ(int(frame.params.size()), template_rig.layout().Size()) << "shape estimation: frame parameters";
    starts.push_back(frame.params);
    start_scale += frame.params[size_t(template_rig.layout().ScaleIndex())] / double(frames.size());
  }
  KeptFrames kept = KeepFrames(model, rig_options, fit, frames, options, start_scale, starts);
  Eigen::VectorXd theta = kept.theta;
  ShapeObjective objective(model, rig_options, fit, kept.frames, options, start_scale);
  const int num_params = objective.num_params();
  Evaluation current = objective.Evaluate(theta, kept.starts, nullptr);
  ShapeEstimate estimate;
  estimate.rms_before_px = Rms(current.residuals);
  estimate.frames_used = int(kept.frames.size());
  FISHMOCAP_CHECK(options.held.empty() || int(options.held.size()) == num_params)
      << "shape estimation: held needs one entry per factor and the scale";
  Eigen::MatrixXd jacobian;
  estimate.iterations = MinimiseShapeCost(options, &objective, &theta, &current, &jacobian);

  const Eigen::VectorXd prior_diagonal = objective.PriorDiagonal();
  const Eigen::MatrixXd covariance = PosteriorCovariance(kept.frames, fit, current, jacobian, prior_diagonal);
  estimate.shape = FishShape::Identity(model);
  estimate.shape.SetFactors(std::vector<double>(theta.data(), theta.data() + objective.num_factors()));
  estimate.scale = theta(objective.num_factors());
  for (int k = 0; k < num_params; ++k) {
    const double sigma = std::sqrt(std::max(0.0, covariance(k, k)));
    estimate.sigmas.push_back(sigma);
    estimate.observable.push_back(!IsHeld(options, k) && sigma < 0.5 / prior_diagonal(k));
  }
  estimate.params = kept.first_params;
  estimate.used.assign(frames.size(), false);
  for (size_t k = 0; k < kept.frames.size(); ++k) {
    estimate.params[kept.index[k]] = current.params[k];
    estimate.used[kept.index[k]] = true;
  }
  estimate.rms_after_px = Rms(current.residuals);
  return estimate;
}

}  // namespace fishmocap
