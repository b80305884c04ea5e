#include "fishmocap/fit/fit_frame.h"

#include <ceres/ceres.h>
#include <ceres/dynamic_autodiff_cost_function.h>
#include <ceres/normal_prior.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>

#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {
namespace {

// Clusters of neighbouring contour residuals for ClusterRobustCovariance:
// per view, its observed points by the square cell of side n_v /
// kClustersPerView pixels (at least 4) that holds them (n_v observed points
// lie along about n_v pixels of contour, so the contour crosses about
// kClustersPerView cells), then the symmetric term's slots, which run along
// the model contour, in runs of n_v / kClustersPerView. Returns the cluster
// of every residual, in residual order; `cells` is scratch.
constexpr double kClustersPerView = 16.0;
std::vector<int> ContourClusters(const std::vector<ViewObservation>& views, bool symmetric,
                                 std::map<std::pair<long, long>, int>* cells) {
  std::vector<int> clusters;
  int num_clusters = 0;
  for (const ViewObservation& view : views) {
    const int n = int(view.points.size());
    const double side = std::max(4.0, n / kClustersPerView);
    cells->clear();
    for (const Eigen::Vector2d& point : view.points) {
      const std::pair<long, long> cell(long(std::floor(point.x() / side)), long(std::floor(point.y() / side)));
      const auto [found, added] = cells->emplace(cell, num_clusters);
      num_clusters += added;
      clusters.push_back(found->second);
    }
    if (!symmetric) continue;
    const int run = std::max(1, int(std::ceil(n / kClustersPerView)));
    for (int i = 0; i < n; ++i) clusters.push_back(num_clusters + i / run);
    num_clusters += (n + run - 1) / run;
  }
  return clusters;
}

// One view sees the fish's length foreshortened by cos α, α the angle of its
// forward axis out of the plane across the line of sight, so a silhouette
// length known to a relative σ (FitOptions::size_uncertainty) leaves α open
// by δα = the larger of α − acos(cos α (1 + σ)) and acos(cos α (1 − σ)) − α:
// about σ cot α, and √(2σ) for a fish across the view, where the length
// depends on α to second order only, which the covariance's linearisation
// misses (a fish seen from above, its pitch). Returns the (yaw, pitch) step,
// radians, that turns α by δα (along its gradient); nullopt where the
// camera does not see the root or α hardly depends on yaw and pitch.
std::optional<Eigen::Vector2d> OutOfPlaneStep(const RefractiveCamera& camera, const std::vector<double>& params,
                                              double size_uncertainty) {
  const Eigen::Vector3d root(params[PoseLayout::kX], params[PoseLayout::kY], params[PoseLayout::kZ]);
  Eigen::Vector3d to_camera;
  if (camera.ViewingDirectionInWater(root, RefractionMethod::kExact, &to_camera) != Visibility::kOk) {
    return std::nullopt;
  }
  const Eigen::Vector3d line_of_sight = to_camera.normalized();
  // β: α signed (towards the camera or away), smooth where α has a kink.
  auto signed_out_of_plane = [&](double yaw, double pitch) {
    return std::asin(std::clamp(ForwardAxis(yaw, pitch).dot(line_of_sight), -1.0, 1.0));
  };
  const double yaw = params[PoseLayout::kYaw], pitch = params[PoseLayout::kPitch];
  const double alpha = std::abs(signed_out_of_plane(yaw, pitch));
  const double spread = std::max(alpha - std::acos(std::min(1.0, std::cos(alpha) * (1.0 + size_uncertainty))),
                                 std::acos(std::max(0.0, std::cos(alpha) * (1.0 - size_uncertainty))) - alpha);
  constexpr double kStep = 1e-5;  // radians, central differences of β
  const Eigen::Vector2d gradient(
      (signed_out_of_plane(yaw + kStep, pitch) - signed_out_of_plane(yaw - kStep, pitch)) / (2 * kStep),
      (signed_out_of_plane(yaw, pitch + kStep) - signed_out_of_plane(yaw, pitch - kStep)) / (2 * kStep));
  if (!(gradient.squaredNorm() > 1e-6)) return std::nullopt;
  return Eigen::Vector2d(spread * gradient / gradient.squaredNorm());
}

// The move of a point in the water (world, metres) along `camera`'s line of
// sight, away from the camera, that changes the apparent size of a small
// object there as a relative change of 1 of its size would: millimetres,
// world axes. A fish scaled by 1 + ε and one moved by ε times this look the
// same to the camera, to first order (for a pinhole, the point's distance
// from the centre; through a flat interface, about the water's index times
// the air-equivalent distance). From the projection's Jacobian at the point
// and 1 mm farther; nullopt where the camera does not see the point.
std::optional<Eigen::Vector3d> DepthPerRelativeSize(const RefractiveCamera& camera, const Eigen::Vector3d& point) {
  Eigen::Vector3d to_camera;
  if (camera.ViewingDirectionInWater(point, RefractionMethod::kExact, &to_camera) != Visibility::kOk) {
    return std::nullopt;
  }
  const Eigen::Vector3d away = -to_camera.normalized();
  const Eigen::Vector3d across = away.unitOrthogonal(), other = away.cross(across);
  // The geometric mean of the image lengths of two unit steps across the line of sight.
  auto apparent_size = [&](const Eigen::Vector3d& at) -> std::optional<double> {
    Eigen::Vector2d pixel;
    Eigen::Matrix<double, 2, 3> jacobian;
    if (camera.ProjectWithJacobian(at, RefractionMethod::kExact, &pixel, &jacobian) != Visibility::kOk) {
      return std::nullopt;
    }
    return std::sqrt((jacobian * across).norm() * (jacobian * other).norm());
  };
  constexpr double kStep = 1e-3;  // metres
  const std::optional<double> near = apparent_size(point), far = apparent_size(point + kStep * away);
  if (!near || !far || !(*near > *far)) return std::nullopt;
  const double distance = kStep * *near / (*near - *far);  // metres per unit relative size
  return 1000.0 * distance * away;
}

// The free parameters of one fish as one Ceres parameter block, in scaled units.
struct FishBlock {
  std::vector<int> free;      // pose parameter index of each free entry
  std::vector<double> unit;   // SI value of one scaled unit of each free entry
  std::vector<double> lower;  // bounds of each free entry, SI units (±infinity: none)
  std::vector<double> upper;
  std::vector<double> full;    // all pose parameters; fixed ones keep their start values
  std::vector<double> scaled;  // the block Ceres optimises

  void ToFull(const double* values) {
    for (size_t k = 0; k < free.size(); ++k) full[free[k]] = values[k] * unit[k];
  }
};

// The parameters a fit frees (PoseLayout indices, ascending): the root's
// position, and the angles, bends and scales that `options` fits.
std::vector<int> FreeParameters(const PoseLayout& layout, const FitOptions& options) {
  std::vector<int> free = {PoseLayout::kX, PoseLayout::kY, PoseLayout::kZ};
  if (options.fit_yaw) free.push_back(PoseLayout::kYaw);
  if (options.fit_pitch) free.push_back(PoseLayout::kPitch);
  if (options.fit_roll) free.push_back(PoseLayout::kRoll);
  if (options.fit_bend) {
    for (int k = 0; k < layout.num_bend; ++k) free.push_back(PoseLayout::kBend + k);
  }
  if (options.fit_dorsoventral) {
    for (int k = 0; k < layout.num_dorsoventral; ++k) free.push_back(layout.DorsoventralIndex() + k);
  }
  if (options.fit_scale) {
    for (int k = 0; k < 3; ++k) free.push_back(layout.ScaleIndex() + k);
  }
  return free;
}

// Exact-Jacobian cost (FitMethod::kFast): one residual block over all fish.
// Every evaluation computes the Jacobian too (it costs little beside the
// contour extraction) and keeps it: Ceres evaluates the residuals at a
// candidate step and, once the step is accepted, the Jacobian at the same
// point, which is then served from the cache without a second extraction.
class FastCost final : public ceres::CostFunction {
 public:
  FastCost(ContourResidual* residual, std::vector<FishBlock>* blocks)
      : residual_(residual),
        blocks_(blocks),
        full_params_(blocks->size()),
        full_jacobians_(blocks->size()),
        jacobian_pointers_(blocks->size()),
        cached_params_(blocks->size()) {
    set_num_residuals(residual->num_residuals());
    cached_residuals_.resize(residual->num_residuals());
    for (size_t f = 0; f < blocks->size(); ++f) {
      mutable_parameter_block_sizes()->push_back(int((*blocks)[f].free.size()));
      full_jacobians_[f].resize(size_t(residual->num_residuals()) * residual->num_params(int(f)));
      jacobian_pointers_[f] = full_jacobians_[f].data();
      cached_params_[f].resize((*blocks)[f].free.size());
    }
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const int num_fish = int(blocks_->size());
    if (!IsCached(parameters)) {
      cache_valid_ = false;
      for (int f = 0; f < num_fish; ++f) {
        FishBlock& block = (*blocks_)[f];
        block.ToFull(parameters[f]);
        full_params_[f] = block.full.data();
        std::copy(parameters[f], parameters[f] + block.free.size(), cached_params_[f].begin());
      }
      if (!residual_->Evaluate(full_params_.data(), cached_residuals_.data(), jacobian_pointers_.data())) {
        return false;
      }
      cache_valid_ = true;
    }
    std::copy(cached_residuals_.begin(), cached_residuals_.end(), residuals);
    if (jacobians == nullptr) return true;
    const int num_rows = residual_->num_residuals();
    for (int f = 0; f < num_fish; ++f) {
      if (jacobians[f] == nullptr) continue;
      const FishBlock& block = (*blocks_)[f];
      const int num_free = int(block.free.size());
      const int num_params = residual_->num_params(f);
      for (int i = 0; i < num_rows; ++i) {
        const double* in = full_jacobians_[f].data() + size_t(i) * num_params;
        double* out = jacobians[f] + size_t(i) * num_free;
        for (int k = 0; k < num_free; ++k) out[k] = in[block.free[k]] * block.unit[k];
      }
      if (loss_curvature_) ModelLossCurvature(num_free, jacobians[f]);
    }
    return true;
  }

  // While on, Jacobians model the robust loss's own curvature (for the
  // solver); off, they are dr̃/dθ (for the covariance). See ModelLossCurvature.
  void set_loss_curvature(bool on) const { loss_curvature_ = on; }

 private:
  // Rewrites the Jacobian J (rows J_i of the cached residuals r̃, num_rows ×
  // num_free, row-major) into J' = K J − r̃ dᵀ / |r̃|², with K = diag(k_i),
  // k_i the residual's curvature_ratios() entry, and d = (K J − J)ᵀ r̃. The
  // cost is unchanged, and so is its gradient g (J'ᵀ r̃ = Jᵀ r̃); the model's
  // curvature J'ᵀJ' becomes K JᵀJ K − (g dᵀ + d gᵀ + d dᵀ) / |r̃|²: the
  // robust loss's own curvature for the residuals within its scale, up to a
  // term of order |d|² / |r̃|². The Gauss–Newton curvature of r̃ exceeds the
  // loss's own as residuals approach the scale, so that steps fall short and
  // the fit converges slowly on noisy contours (docs/validation.md, "Speed
  // from video"). Beyond the scale, where Cauchy is concave, the ratios are
  // 1: a model without curvature there lets steps run off when most points
  // lie beyond it.
  void ModelLossCurvature(int num_free, double* jacobian) const {
    const std::vector<double>& ratio = residual_->curvature_ratios();
    const int num_rows = int(cached_residuals_.size());
    const double squared_norm = std::inner_product(cached_residuals_.begin(), cached_residuals_.end(),
                                                   cached_residuals_.begin(), 0.0);
    if (!(squared_norm > 0.0)) return;
    correction_.assign(size_t(num_free), 0.0);
    for (int i = 0; i < num_rows; ++i) {
      const double scale = (ratio[size_t(i)] - 1.0) * cached_residuals_[size_t(i)];
      const double* row = jacobian + size_t(i) * num_free;
      for (int k = 0; k < num_free; ++k) correction_[size_t(k)] += scale * row[k];
    }
    for (int i = 0; i < num_rows; ++i) {
      const double share = cached_residuals_[size_t(i)] / squared_norm;
      double* row = jacobian + size_t(i) * num_free;
      for (int k = 0; k < num_free; ++k) row[k] = ratio[size_t(i)] * row[k] - share * correction_[size_t(k)];
    }
  }

  bool IsCached(double const* const* parameters) const {
    if (!cache_valid_) return false;
    for (size_t f = 0; f < cached_params_.size(); ++f) {
      if (!std::equal(cached_params_[f].begin(), cached_params_[f].end(), parameters[f])) return false;
    }
    return true;
  }

  ContourResidual* residual_;
  std::vector<FishBlock>* blocks_;
  mutable std::vector<const double*> full_params_;
  mutable std::vector<std::vector<double>> full_jacobians_;
  mutable std::vector<double*> jacobian_pointers_;
  // The last successful evaluation: its parameters (per fish block), residuals and full_jacobians_.
  mutable bool cache_valid_ = false;
  mutable std::vector<std::vector<double>> cached_params_;
  mutable std::vector<double> cached_residuals_;
  mutable bool loss_curvature_ = false;
  mutable std::vector<double> correction_;  // d of ModelLossCurvature
};

// FitOptions::keep_joints_in_water for one fish: 6 residuals per joint, one
// per face of the water box, w · max(0, margin − distance inside the face).
class InsideWaterCost {
 public:
  // `root_heights`: the depth prior's [A, B] for the root (FitOptions::
  // depth_prior_low, _high), two more residuals w · max(0, A − z) and
  // w · max(0, z − B); NaN: none.
  InsideWaterCost(const FishRig* rig, const FishBlock& block, const Eigen::AlignedBox3d& water, double margin,
                  double weight, const Eigen::Vector2d& root_heights)
      : rig_(rig),
        free_(block.free),
        unit_(block.unit),
        fixed_(block.full),
        water_(water),
        margin_(margin),
        weight_(weight),
        root_heights_(root_heights) {}

  int num_residuals() const { return 6 * rig_->num_joints() + (root_heights_.allFinite() ? 2 : 0); }

  template <typename T>
  bool operator()(T const* const* parameters, T* residuals) const {
    std::vector<T> full(fixed_.begin(), fixed_.end());
    for (size_t k = 0; k < free_.size(); ++k) full[free_[k]] = parameters[0][k] * unit_[k];
    std::vector<Affine34<T>> world_from_joint(size_t(rig_->num_joints()));
    rig_->WorldFromJoint(full.data(), world_from_joint.data());
    for (int j = 0; j < rig_->num_joints(); ++j) {
      for (int i = 0; i < 3; ++i) {
        const T& position = world_from_joint[size_t(j)](i, 3);
        const T below = T(water_.min()(i) + margin_) - position;  // > 0: too close to the low face
        const T above = position - T(water_.max()(i) - margin_);  // > 0: too close to the high face
        residuals[6 * j + 2 * i] = below > T(0) ? T(weight_) * below : T(0);
        residuals[6 * j + 2 * i + 1] = above > T(0) ? T(weight_) * above : T(0);
      }
    }
    if (root_heights_.allFinite()) {
      const T& z = world_from_joint[0](2, 3);
      const T below = T(root_heights_.x()) - z, above = z - T(root_heights_.y());
      residuals[6 * rig_->num_joints()] = below > T(0) ? T(weight_) * below : T(0);
      residuals[6 * rig_->num_joints() + 1] = above > T(0) ? T(weight_) * above : T(0);
    }
    return true;
  }

 private:
  const FishRig* rig_;
  std::vector<int> free_;
  std::vector<double> unit_, fixed_;
  Eigen::AlignedBox3d water_;
  double margin_, weight_;
  Eigen::Vector2d root_heights_;
};

// Residual-only functor differentiated by Ceres' central differences
// (FitMethod::kPaper, reference eq. 9).
class PaperFunctor {
 public:
  PaperFunctor(ContourResidual* residual, std::vector<FishBlock>* blocks)
      : residual_(residual), blocks_(blocks), full_params_(blocks->size()) {}

  bool operator()(double const* const* parameters, double* residuals) const {
    for (size_t f = 0; f < blocks_->size(); ++f) {
      FishBlock& block = (*blocks_)[f];
      block.ToFull(parameters[f]);
      full_params_[f] = block.full.data();
    }
    return residual_->Evaluate(full_params_.data(), residuals, nullptr);
  }

 private:
  ContourResidual* residual_;
  std::vector<FishBlock>* blocks_;
  mutable std::vector<const double*> full_params_;
};

}  // namespace

FitMethod ParseFitMethod(const std::string& name) {
  if (name == "fast") return FitMethod::kFast;
  if (name == "paper") return FitMethod::kPaper;
  FISHMOCAP_THROW("unknown fit method '" << name << "' (expected fast or paper)");
}

const char* FitMethodName(FitMethod method) { return method == FitMethod::kFast ? "fast" : "paper"; }

const char* FitStatusName(FitStatus status) {
  switch (status) {
    case FitStatus::kConverged:
      return "converged";
    case FitStatus::kNotConverged:
      return "not_converged";
    case FitStatus::kNoSilhouette:
      return "no_silhouette";
  }
  return "unknown";
}

void FitOptions::Check() const {
  FISHMOCAP_REQUIRE(!(method == FitMethod::kFast && refraction == RefractionMethod::kPaper))
      << "refraction 'paper' has no derivatives: use it with method 'paper'";
  FISHMOCAP_REQUIRE(max_iterations >= 1) << "max_iterations must be >= 1, got " << max_iterations;
  FISHMOCAP_REQUIRE(function_tolerance > 0.0 && gradient_tolerance > 0.0 && parameter_tolerance > 0.0)
      << "tolerances must be > 0";
  FISHMOCAP_REQUIRE(std::isfinite(numeric_relative_step) && numeric_relative_step > 0.0)
      << "numeric_relative_step must be > 0";
  FISHMOCAP_REQUIRE(std::isfinite(bend_limit) && bend_limit > 0.0) << "bend_limit must be > 0";
  FISHMOCAP_REQUIRE(pitch_limit > 0.0 && pitch_limit <= kPi / 2) << "pitch_limit must be in (0, pi/2]";
  FISHMOCAP_REQUIRE(std::isfinite(pitch_prior) && pitch_prior >= 0.0) << "the pitch prior (--pitch-prior) must be >= 0";
  if (std::isnan(depth_prior_low) != std::isnan(depth_prior_high) ||
      (has_depth_prior() && !(depth_prior_low < depth_prior_high))) {
    FISHMOCAP_THROW("--depth-prior " << depth_prior_low << ":" << depth_prior_high << ": needs A < B (metres)");
  }
  FISHMOCAP_REQUIRE(std::isfinite(bend_prior_turn) && bend_prior_turn >= 0.0)
      << "the bend prior (--bend-prior) must be >= 0";
  FISHMOCAP_REQUIRE(scale_min > 0.0 && scale_min < scale_max && std::isfinite(scale_max))
      << "scale bounds must satisfy 0 < scale_min < scale_max";
  FISHMOCAP_REQUIRE(num_threads >= 1) << "num_threads (--threads) must be >= 1, got " << num_threads;
  FISHMOCAP_REQUIRE(std::isfinite(contour_spacing_px) && contour_spacing_px > 0.0) << "contour_spacing_px must be > 0";
  FISHMOCAP_REQUIRE(std::isfinite(size_uncertainty) && size_uncertainty >= 0.0)
      << "the size uncertainty (--size-uncertainty) must be >= 0";
  comparator.Check();
  FISHMOCAP_REQUIRE(comparator.symmetric_weight == 0.0 || method == FitMethod::kFast)
      << "the symmetric term needs method 'fast'";
  FISHMOCAP_REQUIRE(comparator.symmetric_weight == 0.0 || optional_groups.empty())
      << "the symmetric term (--symmetric) does not combine with optional mesh groups (--optional-groups): their own "
         "contours lie partly inside the body";
}

double DevianceDrop(const FitResult& a, const FitResult& b) {
  if (a.num_residuals == 0 || b.num_residuals == 0) return std::numeric_limits<double>::quiet_NaN();
  const FitResult& better = a.rms_px <= b.rms_px ? a : b;
  const double variance = better.rms_px * better.rms_px;
  if (!(variance > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  const auto sum_of_squares = [](const FitResult& fit) { return fit.rms_px * fit.rms_px * fit.num_residuals; };
  return (sum_of_squares(a) - sum_of_squares(b)) / (variance * better.residual_correlation_time);
}

std::string FitResult::BriefReport() const {
  char text[160];
  std::snprintf(text, sizeof(text), "%s: %d iterations, %d residuals, rms %.3f px, model median %.3f px, cost %.4g",
                FitStatusName(status), iterations, num_residuals, rms_px, model_median_px, final_cost);
  return text;
}

// One FitJointly call's problem: Ceres' parameter blocks (the fish blocks'
// scaled values), the contour cost and the priors.
struct JointProblem {
  std::vector<double*> scaled_blocks;  // FrameFitter::Impl::blocks' scaled values
  std::vector<int> offsets;            // of each fish's free entries in the stacked free vector
  int num_free = 0;
  ceres::CostFunction* cost = nullptr;  // owned by `problem`
  FastCost* fast_cost = nullptr;        // == cost for FitMethod::kFast
  // Per fish: the bend and pitch priors, one row value / σ per free bend
  // value and pitch (Impl::Priors); the start prior, one row (p − start) / σ
  // per free value (start_sigmas); the scaled starts the latter is centred on.
  std::vector<Eigen::MatrixXd> priors, start_priors;
  std::vector<Eigen::VectorXd> prior_centres;
  std::vector<ceres::CostFunction*> water_costs;  // per fish with keep_joints_in_water (owned by `problem`)
  ceres::Problem problem;
};

struct FrameFitter::Impl {
  // Fish 0's model: its layout is every fish's (the constructor checks).
  const FishRig* rig;
  const ContourExtractor* extractor;
  std::vector<FishModelRef> fish_models;  // per fish
  FitOptions options;
  ContourResidual residual;
  std::vector<FishBlock> blocks;  // one per fish
  std::vector<double> residual_buffer;
  std::vector<std::vector<double>> jacobian_buffers;    // per fish, row-major residuals × free entries
  std::map<std::pair<long, long>, int> cluster_buffer;  // ContourClusters' cells

  // The bends the fit's profile cannot take (UnmodelledBendBasis), for the
  // covariance: the rig with every chain joint bending on its own, its
  // parameter indices of those bends, and the orthonormal basis (n−1)×D of
  // the joint bends that the fit leaves out. Null and empty (D = 0) when the
  // fit's bends span every joint's, or for FitMethod::kPaper.
  // joint_bend_rig is fish 0's; joint_bend_rig_of_fish[f] fish f's (fish
  // with another rig than fish 0's own theirs in other_joint_bend_rigs).
  std::unique_ptr<FishRig> joint_bend_rig;
  std::vector<std::unique_ptr<FishRig>> other_joint_bend_rigs;
  std::vector<const FishRig*> joint_bend_rig_of_fish;
  std::vector<int> joint_bend_indices;
  Eigen::MatrixXd unmodelled_bends;
  std::vector<std::vector<double>> joint_bend_params, joint_bend_jacobians;  // per fish

  // FitResult::covariance of the free parameters, scaled units, the fish's
  // blocks side by side: from `jacobian` and `residuals` (the contour
  // residuals' at the solution, view after view) and the priors'
  // information; nullopt when the information is singular. *correlation_time
  // gets τ.
  // `unmodelled`: the contour residuals' Jacobian along the bends the fit
  // cannot take (UnmodelledBendJacobian; no columns: none), radians.
  // *error_covariance gets FitResult::error_sigmas' covariance (the same units).
  std::optional<Eigen::MatrixXd> Covariance(const std::vector<ViewObservation>& views, const Eigen::MatrixXd& jacobian,
                                            const Eigen::VectorXd& residuals, const std::vector<int>& offsets,
                                            const Eigen::MatrixXd& prior_information, const Eigen::MatrixXd& unmodelled,
                                            double* correlation_time, Eigen::MatrixXd* error_covariance) {
    // The residuals run view after view: the observed points along their
    // contours, then the symmetric term's slots along the model contour.
    const bool symmetric = options.comparator.symmetric_weight > 0.0;
    std::vector<int> runs;
    for (const ViewObservation& view : views) {
      runs.push_back(int(view.points.size()));
      if (symmetric) runs.push_back(int(view.points.size()));
    }
    *correlation_time = IntegratedCorrelationTime(residuals.data(), runs);
    const double variance = residuals.squaredNorm() / double(jacobian.rows() - jacobian.cols());
    const double scale = variance * *correlation_time;  // the residuals' variance, τ included
    const Eigen::MatrixXd plain_information = jacobian.transpose() * jacobian / scale + prior_information;
    Eigen::MatrixXd information = plain_information;
    if (options.size_uncertainty > 0.0) MarginaliseSizes(views, jacobian, offsets, scale, &information);
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(information);
    if (!(variance > 0.0 && ldlt.info() == Eigen::Success && ldlt.isPositive() && ldlt.vectorD().minCoeff() > 0.0)) {
      return std::nullopt;
    }
    const Eigen::Index n = jacobian.cols();
    const Eigen::MatrixXd identity = Eigen::MatrixXd::Identity(n, n);
    const Eigen::MatrixXd model_covariance = ldlt.solve(identity);
    const std::vector<int> clusters = ContourClusters(views, symmetric, &cluster_buffer);
    const Eigen::MatrixXd robust = ClusterRobustCovariance(jacobian, residuals, clusters, scale, prior_information,
                                                           LossCurvatures(jacobian, scale, prior_information));
    // The tracker's (FitResult::sigmas): C raised to the sandwich with the
    // Gauss–Newton curvature (c = 1), which its gates and its filter's
    // weights were measured with (docs/validation.md, the robust
    // covariance's own curvature). Without a loss the two are the same.
    Eigen::MatrixXd covariance = LargerInEveryDirection(
        model_covariance, options.comparator.loss == RobustLoss::kNone
                              ? robust
                              : ClusterRobustCovariance(jacobian, residuals, clusters, scale, prior_information,
                                                        Eigen::VectorXd::Ones(jacobian.rows())));
    // The error's own: the cluster-robust covariance, with what the size
    // nuisances add to the model covariance (the size a view's segmentation
    // gives is off the same way all around the silhouette, which the
    // clusters' scores cannot show).
    *error_covariance = robust;
    if (options.size_uncertainty > 0.0)
      *error_covariance += model_covariance - plain_information.ldlt().solve(identity);
    if (unmodelled.cols() > 0) {
      const Eigen::MatrixXd bends = UnmodelledBendCovariance(jacobian, residuals, unmodelled, model_covariance, scale);
      covariance += bends;
      *error_covariance += bends;
    }
    if (options.size_uncertainty > 0.0 && views.size() == 1) {
      AddOutOfPlaneSpread(*views[0].camera, offsets, &covariance);
      AddOutOfPlaneSpread(*views[0].camera, offsets, error_covariance);
    }
    return covariance;
  }

  // ClusterRobustCovariance's curvature weights: the residual's
  // loss_curvatures() of the covariance's evaluation, or, where some are
  // negative (beyond a Cauchy loss's scale) and the curvature they give is
  // not positive definite, the same clamped at 0. FitMethod::kPaper's
  // residual has no Jacobians, and so no curvatures: 1 (Gauss–Newton).
  Eigen::VectorXd LossCurvatures(const Eigen::MatrixXd& jacobian, double scale,
                                 const Eigen::MatrixXd& prior_information) const {
    const Eigen::Index n = jacobian.rows();
    if (options.method == FitMethod::kPaper) return Eigen::VectorXd::Ones(n);
    Eigen::VectorXd curvatures = Eigen::Map<const Eigen::VectorXd>(residual.loss_curvatures().data(), n);
    if (curvatures.minCoeff() >= 0.0) return curvatures;
    const Eigen::LDLT<Eigen::MatrixXd> curvature(jacobian.transpose() * curvatures.asDiagonal() * jacobian / scale +
                                                 prior_information);
    if (curvature.info() != Eigen::Success || !curvature.isPositive() || !(curvature.vectorD().minCoeff() > 0.0)) {
      curvatures = curvatures.cwiseMax(0.0);
    }
    return curvatures;
  }

  // The spread of the estimate that the bends the fit cannot take cause
  // (with more joints than bend values, a tail bent otherwise than the
  // profile allows is explained by a turned or moved pose instead). With A
  // the contour Jacobian, U its D columns along those bends δ (radians, the
  // basis of UnmodelledBends per fish), C the covariance of the fit and s
  // the residuals' variance (τ included):
  //   G = C Aᵀ U / s           the pose's response to δ,
  //   R = U − A G              what the pose cannot absorb of δ,
  //   δ̂ = (Rᵀ R / s + I / σ_b²)⁻¹ Rᵀ r / s
  // is the unmodelled bend that the residuals r show (σ_b: the bend prior
  // per joint, FitOptions::bend_prior_turn / (n−1), which keeps δ̂ finite
  // where R is small). Residual noise alone gives q = δ̂ᵀ Rᵀ R δ̂ / s about
  // D, so w = max(0, 1 − D / q) of δ̂ δ̂ᵀ is the bend's own share (a
  // positive-part James–Stein estimate of its second moment), and the error
  // G δ it causes has the second moment
  //   w G δ̂ δ̂ᵀ Gᵀ,
  // which is returned (free parameters, scaled units).
  Eigen::MatrixXd UnmodelledBendCovariance(const Eigen::MatrixXd& jacobian, const Eigen::VectorXd& residuals,
                                           const Eigen::MatrixXd& unmodelled, const Eigen::MatrixXd& model_covariance,
                                           double scale) const {
    const Eigen::MatrixXd response = model_covariance * (jacobian.transpose() * unmodelled) / scale;
    const Eigen::MatrixXd left = unmodelled - jacobian * response;
    const double num_joints = double(joint_bend_rig->layout().num_bend);
    const double prior_sigma = options.bend_prior_turn > 0.0 ? options.bend_prior_turn / num_joints : kPi / 2;
    const Eigen::MatrixXd left_information = left.transpose() * left / scale;
    Eigen::MatrixXd information = left_information;
    information.diagonal().array() += 1.0 / (prior_sigma * prior_sigma);
    const Eigen::VectorXd bend = information.llt().solve(left.transpose() * residuals / scale);
    const double statistic = bend.dot(left_information * bend);
    const double share = statistic > 0.0 ? std::max(0.0, 1.0 - double(unmodelled.cols()) / statistic) : 0.0;
    const Eigen::VectorXd error = response * bend;
    return share * error * error.transpose();
  }

  // The contour residuals' Jacobian along UnmodelledBendBasis (N rows, D
  // columns per fish side by side, radians) at the fit's solution (the
  // blocks' full values), which `residual` must have been evaluated at last
  // (ContourResidual::JacobianForRigs with the joint-bend rig); false when
  // it cannot be computed.
  bool UnmodelledBendJacobian(Eigen::Index num_residuals, Eigen::MatrixXd* columns) {
    const PoseLayout& fit_layout = rig->layout();
    const PoseLayout& joint_layout = joint_bend_rig->layout();
    joint_bend_params.resize(blocks.size());
    joint_bend_jacobians.resize(blocks.size());
    std::vector<const double*> params;
    std::vector<double*> jacobians;
    for (size_t f = 0; f < blocks.size(); ++f) {
      const std::vector<double>& full = blocks[f].full;
      std::vector<double>& joint = joint_bend_params[f];
      joint.assign(size_t(joint_layout.Size()), 0.0);
      std::copy(full.begin(), full.begin() + PoseLayout::kBend, joint.begin());
      const Eigen::VectorXd joint_bends =
          fish_models[f].rig->bend_profile() *
          Eigen::Map<const Eigen::VectorXd>(full.data() + PoseLayout::kBend, fit_layout.num_bend);
      std::copy(joint_bends.data(), joint_bends.data() + joint_bends.size(), joint.begin() + PoseLayout::kBend);
      std::copy(full.begin() + fit_layout.DorsoventralIndex(), full.end(),
                joint.begin() + joint_layout.DorsoventralIndex());
      joint_bend_jacobians[f].resize(size_t(num_residuals) * size_t(joint_layout.Size()));
      params.push_back(joint.data());
      jacobians.push_back(joint_bend_jacobians[f].data());
    }
    if (!residual.JacobianForRigs(joint_bend_rig_of_fish, params.data(), joint_bend_indices, jacobians.data()))
      return false;
    const Eigen::Index width = unmodelled_bends.cols();
    columns->resize(num_residuals, width * Eigen::Index(blocks.size()));
    for (size_t f = 0; f < blocks.size(); ++f) {
      const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> joint_jacobian(
          joint_bend_jacobians[f].data(), num_residuals, joint_layout.Size());
      columns->middleCols(Eigen::Index(f) * width, width) =
          joint_jacobian.middleCols(PoseLayout::kBend, joint_layout.num_bend) * unmodelled_bends;
    }
    return true;
  }

  // FitOptions::size_uncertainty: one nuisance per view and fish, the root
  // moved along the view's line of sight by as much as the fish's apparent
  // size there changes by the nuisance (the column J_v g of that view's
  // rows), marginalised out of *information. `scale`: the residuals' variance.
  void MarginaliseSizes(const std::vector<ViewObservation>& views, const Eigen::MatrixXd& jacobian,
                        const std::vector<int>& offsets, double scale, Eigen::MatrixXd* information) const {
    int row = 0;
    for (const ViewObservation& view : views) {
      const int length = int(view.points.size()) * (options.comparator.symmetric_weight > 0.0 ? 2 : 1);
      for (size_t f = 0; f < blocks.size(); ++f) {
        const Eigen::Vector3d root(blocks[f].full.data() + PoseLayout::kX);
        const std::optional<Eigen::Vector3d> step_mm = DepthPerRelativeSize(*view.camera, root);
        if (!step_mm) continue;
        const Eigen::VectorXd column = jacobian.block(row, offsets[f], length, 3) * *step_mm;
        const Eigen::VectorXd b = jacobian.middleRows(row, length).transpose() * column / scale;
        const double d = column.squaredNorm() / scale + 1.0 / (options.size_uncertainty * options.size_uncertainty);
        *information -= b * b.transpose() / d;
      }
      row += length;
    }
  }

  // One view with FitOptions::size_uncertainty: each fish's out-of-plane
  // angle gets its second-order spread (OutOfPlaneStep) in *covariance.
  void AddOutOfPlaneSpread(const RefractiveCamera& camera, const std::vector<int>& offsets,
                           Eigen::MatrixXd* covariance) const {
    for (size_t f = 0; f < blocks.size(); ++f) {
      const FishBlock& block = blocks[f];
      const auto yaw = std::find(block.free.begin(), block.free.end(), int(PoseLayout::kYaw));
      const auto pitch = std::find(block.free.begin(), block.free.end(), int(PoseLayout::kPitch));
      if (yaw == block.free.end() || pitch == block.free.end()) continue;
      const std::optional<Eigen::Vector2d> step = OutOfPlaneStep(camera, block.full, options.size_uncertainty);
      if (!step) continue;
      const size_t k_yaw = size_t(yaw - block.free.begin()), k_pitch = size_t(pitch - block.free.begin());
      Eigen::VectorXd direction = Eigen::VectorXd::Zero(covariance->rows());
      direction(offsets[f] + Eigen::Index(k_yaw)) = step->x() / block.unit[k_yaw];
      direction(offsets[f] + Eigen::Index(k_pitch)) = step->y() / block.unit[k_pitch];
      *covariance += direction * direction.transpose();
    }
  }
  // FreeParameters of the rig's layout and the options (ascending).
  std::vector<int> free_parameters;
  // Per fish: its model's FishLength, metres, and the sides of its rest
  // bounding box (body axes), metres.
  std::vector<double> rest_lengths;
  std::vector<Eigen::Vector3d> rest_sides;

  // `fish_in`: one model per fish (at least one), all with fish 0's layout.
  Impl(const std::vector<FishModelRef>& fish_in, const FitOptions& options_in)
      : rig(CheckedModels(fish_in).front().rig),
        extractor(fish_in.front().extractor),
        fish_models(fish_in),
        options(options_in),
        residual(fish_in, MakeComparatorOptions(options_in), MakeContourOptions(rig->layout(), options_in),
                 options_in.method == FitMethod::kFast ? Association::kPointToSegment
                                                       : Association::kBruteForcePointToSample,
                 options_in.num_threads),
        blocks(fish_in.size()),
        free_parameters(FreeParameters(rig->layout(), options_in)) {
    for (const FishModelRef& fish : fish_models) {
      Eigen::AlignedBox3d box;
      for (const Eigen::Vector3d& p : fish.rig->rest_positions()) box.extend(p);
      rest_lengths.push_back(FishLength(fish.rig->rest_positions()));
      rest_sides.push_back(box.sizes());
      FISHMOCAP_CHECK_GT(rest_lengths.back(), 0.0) << "the model has no extent along its body x axis";
    }
    unmodelled_bends = UnmodelledBendBasis(*rig, options_in);
    if (unmodelled_bends.cols() > 0) {
      joint_bend_rig = std::make_unique<FishRig>(rig->WithJointBends());
      for (int k = 0; k < joint_bend_rig->layout().num_bend; ++k) joint_bend_indices.push_back(PoseLayout::kBend + k);
      for (const FishModelRef& fish : fish_models) {
        if (fish.rig != rig) {
          other_joint_bend_rigs.push_back(std::make_unique<FishRig>(fish.rig->WithJointBends()));
          joint_bend_rig_of_fish.push_back(other_joint_bend_rigs.back().get());
        } else {
          joint_bend_rig_of_fish.push_back(joint_bend_rig.get());
        }
      }
    }
  }

  // Throws unless there is a model and every model has fish 0's layout and chain.
  static const std::vector<FishModelRef>& CheckedModels(const std::vector<FishModelRef>& fish) {
    FISHMOCAP_CHECK_GE(int(fish.size()), 1) << "a fit needs at least one fish";
    for (const FishModelRef& one : fish) {
      FISHMOCAP_CHECK(one.rig != nullptr && one.extractor != nullptr) << "null fish model";
      const PoseLayout& layout = one.rig->layout();
      const PoseLayout& first = fish.front().rig->layout();
      FISHMOCAP_CHECK(layout.num_bend == first.num_bend && layout.num_dorsoventral == first.num_dorsoventral &&
                      layout.Size() == first.Size() && one.rig->chain().size() == fish.front().rig->chain().size())
          << "every fish of a fit needs the same pose layout and spine chain";
    }
    return fish;
  }

  // An orthonormal basis of the chain joints' lateral bends that the fit
  // cannot take: the complement of its profile's columns when it fits its
  // bends, all of them when it holds them fixed; no columns when the profile
  // spans every joint or for FitMethod::kPaper (whose fits run without
  // Jacobians).
  static Eigen::MatrixXd UnmodelledBendBasis(const FishRig& rig, const FitOptions& options) {
    const Eigen::Index num_bent = Eigen::Index(rig.chain().size()) - 1;
    if (options.method != FitMethod::kFast || num_bent <= 0) return Eigen::MatrixXd(0, 0);
    if (!options.fit_bend || rig.layout().num_bend == 0) return Eigen::MatrixXd::Identity(num_bent, num_bent);
    // The left singular vectors beyond the profile's rank.
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(rig.bend_profile(), Eigen::ComputeFullU);
    const Eigen::Index rank = svd.rank();
    return svd.matrixU().rightCols(num_bent - rank);
  }

  // The comparator of the method (fit_frame.h: FitMethod::kPaper's loss scale).
  static ComparatorOptions MakeComparatorOptions(const FitOptions& options) {
    ComparatorOptions comparator = options.comparator;
    if (options.method == FitMethod::kPaper) {
      comparator.loss_scale_px = std::max(comparator.loss_scale_px, kQuantisationLossScalePx);
    }
    return comparator;
  }

  static ContourOptions MakeContourOptions(const PoseLayout& layout, const FitOptions& options) {
    options.Check();
    ContourOptions contour;
    contour.max_spacing_px = options.contour_spacing_px;
    contour.refraction = options.refraction;
    contour.groups = options.groups;
    contour.separate_groups = options.optional_groups;
    // Sub-pixel notches and holes do not show in segmented silhouettes (their
    // holes are filled); with them, the D1 fits from video took 10 % more
    // iterations and were no more accurate.
    contour.find_narrow_gaps = false;
    if (options.method == FitMethod::kFast) contour.jacobian_params = FreeParameters(layout, options);
    return contour;
  }

  // The priors' Jacobian of one fish's block in scaled units: one row per
  // free bend value b, b / σ (FitOptions::bend_prior_turn), one for a free
  // pitch, pitch / pitch_prior; no rows without priors or free values.
  // After SetUpBlock.
  Eigen::MatrixXd Priors(const FishBlock& block) const {
    const PoseLayout& layout = rig->layout();
    std::vector<std::pair<int, double>> rows;  // free entry, 1 / σ
    for (size_t k = 0; k < block.free.size(); ++k) {
      const int index = block.free[k];
      const bool lateral = index >= PoseLayout::kBend && index < PoseLayout::kBend + layout.num_bend;
      const bool dorsoventral =
          index >= layout.DorsoventralIndex() && index < layout.DorsoventralIndex() + layout.num_dorsoventral;
      if (options.bend_prior_turn > 0.0 && lateral)
        rows.emplace_back(int(k), layout.num_bend / options.bend_prior_turn);
      if (options.bend_prior_turn > 0.0 && dorsoventral) {
        rows.emplace_back(int(k), layout.num_dorsoventral / options.bend_prior_turn);
      }
      if (options.pitch_prior > 0.0 && index == PoseLayout::kPitch)
        rows.emplace_back(int(k), 1.0 / options.pitch_prior);
    }
    Eigen::MatrixXd prior = Eigen::MatrixXd::Zero(Eigen::Index(rows.size()), Eigen::Index(block.free.size()));
    for (size_t r = 0; r < rows.size(); ++r) {
      prior(Eigen::Index(r), rows[r].first) = rows[r].second * block.unit[size_t(rows[r].first)];
    }
    return prior;
  }

  // The free parameters and their units at a start.
  // Fish f's block.
  void SetUpBlock(size_t f, const std::vector<double>& start, const Eigen::AlignedBox3d& water,
                  FishBlock* block) const {
    const PoseLayout& layout = rig->layout();
    block->full = start;
    block->free.clear();
    block->unit.clear();
    block->lower.clear();
    block->upper.clear();
    const double length = rest_lengths[f] * std::abs(start[layout.ScaleIndex()]);
    const double rotation_unit = 1e-3 / length;  // radians (and scale) per unit
    constexpr double kUnbounded = std::numeric_limits<double>::infinity();
    const double bend = options.bend_limit;
    for (const int index : free_parameters) {
      double unit = rotation_unit, lower = -kUnbounded, upper = kUnbounded;
      if (index <= PoseLayout::kZ) {
        unit = 1e-3;
        lower = water.min()[index];
        upper = water.max()[index];
      } else if (index == PoseLayout::kPitch) {
        lower = -options.pitch_limit;
        upper = options.pitch_limit;
      } else if (index >= PoseLayout::kBend && index < layout.ScaleIndex()) {
        lower = -bend;
        upper = bend;
      } else if (index >= layout.ScaleIndex()) {
        lower = options.scale_min;
        upper = options.scale_max;
      }
      block->free.push_back(index);
      block->unit.push_back(unit);
      block->lower.push_back(lower);
      block->upper.push_back(upper);
    }
    block->scaled.resize(block->free.size());
    for (size_t k = 0; k < block->free.size(); ++k) {
      block->full[block->free[k]] = std::clamp(start[block->free[k]], block->lower[k], block->upper[k]);
      block->scaled[k] = block->full[block->free[k]] / block->unit[k];
    }
  }

  // Throws unless FitJointly's inputs fit this fitter.
  void CheckFitInputs(const std::vector<ViewObservation>& views, const std::vector<std::vector<double>>& start_params,
                      const std::vector<std::vector<double>>& start_sigmas) const {
    const PoseLayout& layout = rig->layout();
    const int num_fish = int(blocks.size());
    FISHMOCAP_CHECK_EQ(int(start_params.size()), num_fish) << "start parameter vectors (one per fish)";
    for (const std::vector<double>& start : start_params) {
      FISHMOCAP_CHECK_EQ(int(start.size()), layout.Size()) << "start parameters";
    }
    FISHMOCAP_CHECK(start_sigmas.empty() || int(start_sigmas.size()) == num_fish)
        << "start sigmas (one vector per fish)";
    for (const std::vector<double>& sigmas : start_sigmas) {
      FISHMOCAP_CHECK_EQ(int(sigmas.size()), layout.Size()) << "start sigmas";
      for (double sigma : sigmas) FISHMOCAP_CHECK(sigma > 0.0 && std::isfinite(sigma)) << "start sigmas must be > 0";
    }
    FISHMOCAP_CHECK(!views.empty()) << "no views";
    for (const ViewObservation& view : views) FISHMOCAP_CHECK(view.camera != nullptr) << "null camera";
  }

  // Sets every fish's block up at its start, moved into the bounds, and the
  // problem's parameter blocks and offsets.
  void SetUpBlocks(const std::vector<std::vector<double>>& start_params, const Eigen::AlignedBox3d& water,
                   JointProblem* joint) {
    for (size_t f = 0; f < blocks.size(); ++f) {
      SetUpBlock(f, start_params[f], water, &blocks[f]);
      joint->scaled_blocks.push_back(blocks[f].scaled.data());
      joint->offsets.push_back(joint->num_free);
      joint->num_free += int(blocks[f].free.size());
    }
  }

  // Adds the contour residuals: FastCost, or FitMethod::kPaper's central differences.
  void AddContourCost(int num_residuals, JointProblem* joint) {
    if (options.method == FitMethod::kFast) {
      auto* fast = new FastCost(&residual, &blocks);
      joint->cost = joint->fast_cost = fast;
    } else {
      ceres::NumericDiffOptions numeric;
      numeric.relative_step_size = options.numeric_relative_step;
      auto* numeric_cost = new ceres::DynamicNumericDiffCostFunction<PaperFunctor, ceres::CENTRAL>(
          new PaperFunctor(&residual, &blocks), ceres::TAKE_OWNERSHIP, numeric);
      for (const FishBlock& block : blocks) numeric_cost->AddParameterBlock(int(block.free.size()));
      numeric_cost->SetNumResiduals(num_residuals);
      joint->cost = numeric_cost;
    }
    joint->problem.AddResidualBlock(joint->cost, nullptr, joint->scaled_blocks);
  }

  // Adds each fish's priors, its in-water cost (keep_joints_in_water) and
  // the bounds of its free entries.
  void AddPriorsAndBounds(const Eigen::AlignedBox3d& water, const std::vector<std::vector<double>>& start_params,
                          const std::vector<std::vector<double>>& start_sigmas, int num_residuals,
                          JointProblem* joint) {
    const PoseLayout& layout = rig->layout();
    ceres::Problem& problem = joint->problem;
    for (size_t f = 0; f < blocks.size(); ++f) {
      FishBlock& block = blocks[f];
      joint->priors.push_back(Priors(block));
      const int num_block = int(block.free.size());
      if (joint->priors.back().rows() > 0) {
        problem.AddResidualBlock(new ceres::NormalPrior(joint->priors.back(), Eigen::VectorXd::Zero(num_block)),
                                 nullptr, block.scaled.data());
      }
      joint->start_priors.push_back(Eigen::MatrixXd::Zero(start_sigmas.empty() ? 0 : num_block, num_block));
      joint->prior_centres.push_back(Eigen::Map<const Eigen::VectorXd>(block.scaled.data(), num_block));
      Eigen::MatrixXd& start_prior = joint->start_priors.back();
      for (int k = 0; k < start_prior.rows(); ++k) {
        start_prior(k, k) = block.unit[size_t(k)] / start_sigmas[f][size_t(block.free[size_t(k)])];
      }
      if (start_prior.rows() > 0) {
        problem.AddResidualBlock(new ceres::NormalPrior(start_prior, joint->prior_centres.back()), nullptr,
                                 block.scaled.data());
      }
      if (options.keep_joints_in_water) {
        const Eigen::Vector3d scale(start_params[f].data() + layout.ScaleIndex());
        const double margin = 0.5 * rest_sides[f].cwiseProduct(scale.cwiseAbs()).minCoeff();
        auto* functor =
            new InsideWaterCost(fish_models[f].rig, block, water, margin, std::sqrt(double(num_residuals)) / margin,
                                Eigen::Vector2d(options.depth_prior_low, options.depth_prior_high));
        auto* water_cost = new ceres::DynamicAutoDiffCostFunction<InsideWaterCost, 4>(functor);
        water_cost->AddParameterBlock(num_block);
        water_cost->SetNumResiduals(functor->num_residuals());
        problem.AddResidualBlock(water_cost, nullptr, block.scaled.data());
        joint->water_costs.push_back(water_cost);
      }
      for (int k = 0; k < num_block; ++k) {
        if (std::isfinite(block.lower[k]))
          problem.SetParameterLowerBound(block.scaled.data(), k, block.lower[k] / block.unit[k]);
        if (std::isfinite(block.upper[k]))
          problem.SetParameterUpperBound(block.scaled.data(), k, block.upper[k] / block.unit[k]);
      }
    }
  }

  // Ceres' options: Levenberg–Marquardt with the tolerances of `options`.
  static ceres::Solver::Options SolverOptions(const FitOptions& options) {
    ceres::Solver::Options solver_options;
    solver_options.minimizer_type = ceres::TRUST_REGION;
    solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    solver_options.max_num_iterations = options.max_iterations;
    solver_options.function_tolerance = options.function_tolerance;
    solver_options.gradient_tolerance = options.gradient_tolerance;
    solver_options.parameter_tolerance = options.parameter_tolerance;
    // With bounds, Ceres' trust-region minimizer runs a projected Armijo line
    // search along every step (up to this many cost-and-gradient evaluations).
    // Near convergence it contracted the step ten times or more per iteration
    // (45 % of all evaluations in a video run); the bounds themselves are kept
    // by Ceres' projecting Plus. One trial, at the full step, costs no extra
    // evaluation (FastCost caches it for the candidate's cost).
    solver_options.max_num_line_search_step_size_iterations = 1;
    solver_options.logging_type = ceres::SILENT;
    solver_options.minimizer_progress_to_stdout = false;
    return solver_options;
  }

  // The cost of the priors and of the in-water residuals (one cost per fish,
  // in fish order) at the blocks' scaled values: the part of the final cost
  // that is not the contour residuals'.
  double PriorCost(const JointProblem& joint) {
    double prior_cost = 0.0;
    for (size_t f = 0; f < blocks.size(); ++f) {
      const Eigen::Map<const Eigen::VectorXd> solution(blocks[f].scaled.data(), Eigen::Index(blocks[f].free.size()));
      prior_cost += 0.5 * (joint.priors[f] * solution).squaredNorm();
      prior_cost += 0.5 * (joint.start_priors[f] * (solution - joint.prior_centres[f])).squaredNorm();
    }
    for (size_t f = 0; f < joint.water_costs.size(); ++f) {
      std::vector<double> water_residuals(size_t(joint.water_costs[f]->num_residuals()));
      double* block = blocks[f].scaled.data();
      if (joint.water_costs[f]->Evaluate(&block, water_residuals.data(), nullptr)) {
        for (double r : water_residuals) prior_cost += 0.5 * r * r;
      }
    }
    return prior_cost;
  }

  // Sets the results' sigmas, covariances and position covariances from the
  // final Jacobian (scaled units: mm for the position), the fish's blocks
  // side by side; leaves them when the Jacobian or the covariance cannot be
  // computed.
  void SetCovariances(const std::vector<ViewObservation>& views, int num_residuals, const JointProblem& joint,
                      std::vector<FitResult>* results) {
    const int num_free = joint.num_free;
    jacobian_buffers.resize(blocks.size());
    std::vector<double*> jacobians;
    for (size_t f = 0; f < blocks.size(); ++f) {
      jacobian_buffers[f].resize(size_t(num_residuals) * blocks[f].free.size());
      jacobians.push_back(jacobian_buffers[f].data());
    }
    if (!options.compute_covariance || num_residuals <= num_free ||
        !joint.cost->Evaluate(joint.scaled_blocks.data(), residual_buffer.data(), jacobians.data())) {
      return;
    }
    Eigen::MatrixXd jacobian(num_residuals, num_free);
    // PᵀP is block diagonal: each fish's priors involve its own block only.
    Eigen::MatrixXd prior_information = Eigen::MatrixXd::Zero(num_free, num_free);
    for (size_t f = 0; f < blocks.size(); ++f) {
      const Eigen::Index width = Eigen::Index(blocks[f].free.size());
      const int offset = joint.offsets[f];
      jacobian.middleCols(offset, width) =
          Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
              jacobian_buffers[f].data(), num_residuals, width);
      prior_information.block(offset, offset, width, width) = joint.priors[f].transpose() * joint.priors[f] +
                                                              joint.start_priors[f].transpose() * joint.start_priors[f];
    }
    const Eigen::VectorXd residuals = Eigen::Map<const Eigen::VectorXd>(residual_buffer.data(), num_residuals);
    Eigen::MatrixXd unmodelled(num_residuals, 0);
    if (joint_bend_rig && !UnmodelledBendJacobian(num_residuals, &unmodelled)) unmodelled.resize(num_residuals, 0);
    double correlation_time = 1.0;
    Eigen::MatrixXd error_covariance;
    const std::optional<Eigen::MatrixXd> covariance = Covariance(
        views, jacobian, residuals, joint.offsets, prior_information, unmodelled, &correlation_time, &error_covariance);
    if (!covariance) return;
    const int size = rig->layout().Size();
    for (size_t f = 0; f < blocks.size(); ++f) {
      const FishBlock& block = blocks[f];
      const int offset = joint.offsets[f];
      FitResult& result = (*results)[f];
      result.position_covariance = covariance->block<3, 3>(offset, offset);
      result.residual_correlation_time = correlation_time;
      result.sigmas.assign(size_t(size), 0.0);
      result.error_sigmas.assign(size_t(size), 0.0);
      result.covariance = Eigen::MatrixXd::Zero(size, size);
      for (size_t k = 0; k < block.free.size(); ++k) {
        const Eigen::Index i = offset + Eigen::Index(k);
        result.sigmas[size_t(block.free[k])] = std::sqrt(std::max(0.0, (*covariance)(i, i))) * block.unit[k];
        result.error_sigmas[size_t(block.free[k])] = std::sqrt(std::max(0.0, error_covariance(i, i))) * block.unit[k];
        for (size_t l = 0; l < block.free.size(); ++l) {
          result.covariance(block.free[k], block.free[l]) =
              (*covariance)(i, offset + Eigen::Index(l)) * block.unit[k] * block.unit[l];
        }
      }
    }
  }

  // Sets the results' model_median_px from the model contours at the
  // solution: the fast cost's cache holds them; the numeric Jacobian
  // evaluated at perturbed parameters last, so FitMethod::kPaper evaluates
  // the residual again.
  void SetModelMedian(const JointProblem& joint, std::vector<FitResult>* results) {
    std::vector<const double*> full;
    for (FishBlock& block : blocks) {
      block.ToFull(block.scaled.data());
      full.push_back(block.full.data());
    }
    const bool at_solution = options.method == FitMethod::kFast
                                 ? joint.cost->Evaluate(joint.scaled_blocks.data(), residual_buffer.data(), nullptr)
                                 : residual.Evaluate(full.data(), residual_buffer.data(), nullptr);
    if (at_solution) {
      const double median = residual.ModelToObservedMedian();
      for (FitResult& result : *results) result.model_median_px = median;
    }
  }
};

FrameFitter::FrameFitter(const FishRig& rig, const ContourExtractor& extractor, const FitOptions& options, int num_fish)
    : FrameFitter(std::vector<FishModelRef>(size_t(std::max(num_fish, 0)), FishModelRef{&rig, &extractor}), options) {}

FrameFitter::FrameFitter(const std::vector<FishModelRef>& fish, const FitOptions& options)
    : impl_(std::make_unique<Impl>(fish, options)) {}

FrameFitter::~FrameFitter() = default;

const FishRig& FrameFitter::rig() const { return *impl_->rig; }
const ContourExtractor& FrameFitter::extractor() const { return *impl_->extractor; }
const FitOptions& FrameFitter::options() const { return impl_->options; }
const std::vector<double>& FrameFitter::residuals() const { return impl_->residual_buffer; }
std::vector<std::vector<Eigen::Vector2d>> FrameFitter::UnexplainedPoints(double fraction) const {
  return impl_->residual.UnexplainedPoints(fraction);
}
int FrameFitter::num_fish() const { return int(impl_->blocks.size()); }

bool FrameFitter::ResidualsAt(const std::vector<ViewObservation>& views, const std::vector<double>& params,
                              std::vector<double>* residuals, std::vector<double>* jacobian) {
  Impl& m = *impl_;
  FISHMOCAP_CHECK_EQ(num_fish(), 1) << "ResidualsAt is for a fitter of one fish";
  FISHMOCAP_CHECK_EQ(int(params.size()), m.rig->layout().Size()) << "parameters";
  m.residual.SetViews(views);
  residuals->resize(size_t(m.residual.num_residuals()));
  const double* fish_params = params.data();
  double* jacobian_rows = nullptr;
  if (jacobian != nullptr) {
    jacobian->resize(residuals->size() * params.size());
    jacobian_rows = jacobian->data();
  }
  return m.residual.Evaluate(&fish_params, residuals->data(), jacobian != nullptr ? &jacobian_rows : nullptr);
}

FitResult FrameFitter::Fit(const std::vector<ViewObservation>& views, const std::vector<double>& start_params) {
  FISHMOCAP_CHECK_EQ(num_fish(), 1) << "Fit is for a fitter of one fish; use FitJointly";
  return FitJointly(views, {start_params}).front();
}

std::vector<FitResult> FrameFitter::FitJointly(const std::vector<ViewObservation>& views,
                                               const std::vector<std::vector<double>>& start_params,
                                               const std::vector<std::vector<double>>& start_sigmas) {
  Impl& m = *impl_;
  m.CheckFitInputs(views, start_params, start_sigmas);
  std::vector<FitResult> results(m.blocks.size());
  for (size_t f = 0; f < results.size(); ++f) results[f].params = start_params[f];
  m.residual.SetViews(views);
  const int num_residuals = m.residual.num_residuals();
  for (FitResult& result : results) result.num_residuals = num_residuals;
  if (num_residuals == 0) return results;

  const Eigen::AlignedBox3d& water = views[0].camera->interface().water_volume;
  JointProblem joint;
  m.SetUpBlocks(start_params, water, &joint);
  m.residual_buffer.resize(num_residuals);
  m.AddContourCost(num_residuals, &joint);
  m.AddPriorsAndBounds(water, start_params, start_sigmas, num_residuals, &joint);
  // The start must show a contour in every view with observed points (the
  // fast cost keeps this evaluation for the solver's first one).
  if (!joint.cost->Evaluate(joint.scaled_blocks.data(), m.residual_buffer.data(), nullptr)) return results;

  ceres::Solver::Summary summary;
  if (joint.fast_cost != nullptr) joint.fast_cost->set_loss_curvature(m.options.model_loss_curvature);
  ceres::Solve(Impl::SolverOptions(m.options), &joint.problem, &summary);
  if (joint.fast_cost != nullptr) joint.fast_cost->set_loss_curvature(false);
  LogDebug("fit: {}", summary.BriefReport());

  if (!summary.IsSolutionUsable()) {
    for (FitResult& result : results) result.status = FitStatus::kNotConverged;
    return results;
  }
  for (FishBlock& block : m.blocks) block.ToFull(block.scaled.data());
  const double rms_px = std::sqrt(std::max(0.0, 2.0 * (summary.final_cost - m.PriorCost(joint))) / num_residuals);
  for (size_t f = 0; f < results.size(); ++f) {
    FitResult& result = results[f];
    result.params = m.blocks[f].full;
    result.status = summary.termination_type == ceres::CONVERGENCE ? FitStatus::kConverged : FitStatus::kNotConverged;
    result.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
    result.final_cost = summary.final_cost;
    result.rms_px = rms_px;
  }
  m.SetCovariances(views, num_residuals, joint, &results);
  m.SetModelMedian(joint, &results);
  return results;
}

Eigen::MatrixXd ClusterRobustCovariance(const Eigen::MatrixXd& jacobian, const Eigen::VectorXd& residuals,
                                        const std::vector<int>& clusters, double s,
                                        const Eigen::MatrixXd& prior_information,
                                        const Eigen::VectorXd& curvature_weights) {
  const Eigen::Index num_free = jacobian.cols();
  const int num_clusters = clusters.empty() ? 0 : *std::max_element(clusters.begin(), clusters.end()) + 1;
  Eigen::MatrixXd scores = Eigen::MatrixXd::Zero(num_free, num_clusters);
  for (Eigen::Index i = 0; i < jacobian.rows(); ++i) {
    scores.col(clusters[size_t(i)]) += jacobian.row(i).transpose() * residuals(i);
  }
  const double correction = num_clusters > num_free ? double(num_clusters) / double(num_clusters - num_free) : 1.0;
  const Eigen::MatrixXd middle = correction * scores * scores.transpose() / (s * s) + prior_information;
  const Eigen::MatrixXd curvature =
      jacobian.transpose() * curvature_weights.asDiagonal() * jacobian / s + prior_information;
  const Eigen::MatrixXd bread = curvature.ldlt().solve(Eigen::MatrixXd::Identity(num_free, num_free));
  return bread * middle * bread;
}

Eigen::MatrixXd LargerInEveryDirection(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const Eigen::LLT<Eigen::MatrixXd> factor(a);
  const Eigen::MatrixXd l = factor.matrixL();
  const auto lower = l.triangularView<Eigen::Lower>();
  const Eigen::MatrixXd left = lower.solve(b);
  const Eigen::MatrixXd whitened = lower.solve(left.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(0.5 * (whitened + whitened.transpose()));
  return l * eigen.eigenvectors() * eigen.eigenvalues().cwiseMax(1.0).asDiagonal() * eigen.eigenvectors().transpose() *
         l.transpose();
}

double IntegratedCorrelationTime(const double* values, const std::vector<int>& run_lengths) {
  int total = 0, longest = 0;
  for (int length : run_lengths) {
    FISHMOCAP_CHECK_GE(length, 0) << "run lengths must be >= 0";
    total += length;
    longest = std::max(longest, length);
  }
  if (total < 4) return 1.0;
  // γ_k pooled over the runs: Σ r_i r_{i+k} / (number of such pairs).
  auto autocovariance = [&](int lag) {
    double sum = 0.0;
    long pairs = 0;
    const double* run = values;
    for (int length : run_lengths) {
      for (int i = 0; i + lag < length; ++i) sum += run[i] * run[i + lag];
      pairs += std::max(0, length - lag);
      run += length;
    }
    return pairs > 0 ? sum / double(pairs) : 0.0;
  };
  const double gamma0 = autocovariance(0);
  if (!(gamma0 > 0.0)) return 1.0;
  // Geyer's initial positive sequence: Γ_m = ρ_{2m} + ρ_{2m+1}, summed while
  // positive; τ = 2 Σ Γ_m − 1.
  double sum = 0.0;
  for (int m = 0; 2 * m + 1 <= longest / 2; ++m) {
    const double pair = (m == 0 ? 1.0 : autocovariance(2 * m) / gamma0) + autocovariance(2 * m + 1) / gamma0;
    if (pair <= 0.0) break;
    sum += pair;
  }
  return std::max(1.0, 2.0 * sum - 1.0);
}

FitResult FitFrame(const FishRig& rig, const ContourExtractor& extractor, const std::vector<ViewObservation>& views,
                   const std::vector<double>& start_params, const FitOptions& options) {
  FrameFitter fitter(rig, extractor, options);
  return fitter.Fit(views, start_params);
}

}  // namespace fishmocap
