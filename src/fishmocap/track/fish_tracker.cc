#include "fishmocap/track/fish_tracker.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "fishmocap/geometry/ray.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"
#include "fishmocap/util/timer.h"

namespace fishmocap {
namespace {

// A fit made with the prior N(predicted, prior_sigmas²) on each parameter,
// as a measurement without it (Gaussian information per parameter, the
// covariance's diagonal): 1 / v_m = 1 / v − 1 / σ², z = v_m (x / v − x̂ / σ²).
// A parameter to which the contours add less than 1 % of the prior's
// information is left unmeasured (z = x̂ with a variance 10⁶ σ²).
void WithoutPrior(const std::vector<double>& predicted, const std::vector<double>& prior_sigmas,
                  std::vector<double>* measurement, std::vector<double>* variances) {
  for (size_t i = 0; i < variances->size(); ++i) {
    double& variance = (*variances)[i];
    if (variance <= 0.0) continue;  // held fixed: the filter's own r_i
    const double prior_information = 1.0 / (prior_sigmas[i] * prior_sigmas[i]);
    const double posterior_information = 1.0 / variance;
    const double information = posterior_information - prior_information;
    if (information <= 0.01 * prior_information) {
      (*measurement)[i] = predicted[i];
      variance = 1e6 * prior_sigmas[i] * prior_sigmas[i];
      continue;
    }
    variance = 1.0 / information;
    (*measurement)[i] = variance * ((*measurement)[i] * posterior_information - predicted[i] * prior_information);
  }
}

// The fit's variance of each parameter, the filter's measurement variance
// (0 for a parameter held fixed: the filter's own r_i); empty when unknown.
std::vector<double> Variances(const FitResult& fit) {
  std::vector<double> variances;
  for (double sigma : fit.sigmas) variances.push_back(sigma * sigma);
  return variances;
}

ConstantVelocityOptions FilterOptions(const FishTrackerOptions& options, double frame_rate, const FishRig& rig) {
  const PoseLayout& layout = rig.layout();
  ConstantVelocityOptions filter;
  filter.frame_interval = 1.0 / frame_rate;
  filter.keep_history = options.keep_filter_history;
  for (int i = 0; i < layout.Size(); ++i) {
    const bool position = i < PoseLayout::kYaw, angle = i >= PoseLayout::kYaw && i < PoseLayout::kBend;
    const bool scale = i >= layout.ScaleIndex();
    filter.process_noise.push_back(position ? options.position_process_noise
                                   : angle  ? options.angle_process_noise
                                   : scale  ? 1e-9
                                            : options.bend_process_noise);
    filter.measurement_noise.push_back(position ? options.position_measurement_noise
                                       : angle  ? options.angle_measurement_noise
                                       : scale  ? 1e-6
                                                : options.bend_measurement_noise);
  }
  return filter;
}

// The views with observed points. A view whose blob other fish share is
// left out of the trust test (ViewObservation::in_model_median) when
// another view shows the fish alone: behind the other fish, the model's
// contour lies inside the blob.
std::vector<ViewObservation> FitViews(const std::vector<const RefractiveCamera*>& cameras,
                                      const std::vector<FishObservation>& observed) {
  std::vector<ViewObservation> fit_views;
  bool any_alone = false;
  for (const FishObservation& observation : observed) {
    any_alone = any_alone || (!observation.points.empty() && !observation.shared);
  }
  for (size_t v = 0; v < cameras.size(); ++v) {
    if (observed[v].points.empty()) continue;
    fit_views.push_back({cameras[v], observed[v].points, !observed[v].shared || !any_alone});
  }
  return fit_views;
}

}  // namespace

std::vector<double> MirrorAcrossLineOfSight(const std::vector<double>& params, const PoseLayout& layout,
                                            const Eigen::Vector3d& line_of_sight) {
  // Body axes as columns (forward, left, up): world = Rz(yaw) Ry(−pitch) Rx(roll) body.
  const Eigen::Matrix3d body =
      BodyRotation(params[PoseLayout::kYaw], params[PoseLayout::kPitch], params[PoseLayout::kRoll]);
  const Eigen::Vector3d d = line_of_sight.normalized();
  const Eigen::Matrix3d reflection = Eigen::Matrix3d::Identity() - 2.0 * d * d.transpose();
  Eigen::Matrix3d mirrored = reflection * body;
  mirrored.col(1) = -mirrored.col(1);  // a right-handed frame: the fish's left is the mirror image's right
  std::vector<double> result = params;
  result[PoseLayout::kYaw] = std::atan2(mirrored(1, 0), mirrored(0, 0));
  result[PoseLayout::kPitch] = std::asin(std::clamp(mirrored(2, 0), -1.0, 1.0));
  result[PoseLayout::kRoll] = std::atan2(mirrored(2, 1), mirrored(2, 2));
  for (int k = 0; k < layout.num_bend; ++k) result[size_t(PoseLayout::kBend + k)] *= -1.0;
  return result;
}

std::vector<double> TurnedEndForEnd(const std::vector<double>& params, const FishRig& rig) {
  const PoseLayout& layout = rig.layout();
  std::vector<double> turned = params;
  turned[PoseLayout::kYaw] += kPi;
  turned[PoseLayout::kPitch] = -turned[PoseLayout::kPitch];
  for (int k = 0; k < layout.num_bend; ++k) turned[size_t(PoseLayout::kBend + k)] *= -1.0;
  const auto mean_joint = [&](const std::vector<double>& pose) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    const std::vector<Eigen::Vector3d> joints = rig.JointPositions(layout.Unpack(pose));
    for (const Eigen::Vector3d& joint : joints) sum += joint;
    return Eigen::Vector3d(sum / double(joints.size()));
  };
  const Eigen::Vector3d shift = mean_joint(params) - mean_joint(turned);
  for (int k = 0; k < 3; ++k) turned[size_t(PoseLayout::kX + k)] += shift[k];
  return turned;
}

FishObservation ObserveBlobs(const std::vector<ObservedBlob>& blobs, const std::vector<int>& indices) {
  FishObservation observation;
  for (int blob : indices) {
    const std::vector<Eigen::Vector2d>& points = blobs[size_t(blob)].points;
    observation.points.insert(observation.points.end(), points.begin(), points.end());
  }
  for (const Eigen::Vector2d& p : observation.points) observation.centroid += p;
  if (!observation.points.empty()) observation.centroid /= double(observation.points.size());
  return observation;
}

Eigen::Vector3d InsideWater(const Eigen::Vector3d& point, const Tank& tank) {
  const Eigen::AlignedBox3d water = tank.WaterVolume();
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(0.002);
  return point.cwiseMax(water.min() + margin).cwiseMin(water.max() - margin);
}

std::optional<Eigen::Vector3d> InitialPosition(const std::vector<const RefractiveCamera*>& cameras,
                                               const std::vector<FishObservation>& observed, const Tank& tank) {
  std::vector<Ray3d> rays;
  for (size_t v = 0; v < cameras.size(); ++v) {
    if (observed[v].points.empty()) continue;
    Ray3d ray;
    if (cameras[v]->BackProject(observed[v].centroid, RefractionMethod::kExact, &ray) == Visibility::kOk) {
      rays.push_back(ray);
    }
  }
  if (rays.empty()) return std::nullopt;
  const Eigen::AlignedBox3d water = tank.WaterVolume();
  Eigen::Vector3d point = water.center();
  const bool intersected =
      rays.size() >= 2 && IntersectRaysLeastSquares(rays.data(), static_cast<int>(rays.size()), &point);
  if (!intersected) point = rays[0].At(std::max(0.0, (water.center() - rays[0].origin).dot(rays[0].direction)));
  return InsideWater(point, tank);
}

void FishTrackerOptions::Check() const {
  FISHMOCAP_CHECK(lost_distance_px > 0 && init_yaw_step_deg > 0 && init_pitch_step_deg > 0)
      << "the lost distance and the initialisation grid's steps must be > 0";
  FISHMOCAP_CHECK(init_candidates >= 0 && init_candidate_separation_deg >= 0)
      << "--init-candidates and the candidates' separation must be >= 0";
  init_database.Check();
  FISHMOCAP_CHECK(own_size_frames >= 0) << "own_size_frames must be >= 0";
  FISHMOCAP_CHECK(mirror_distinct_deg >= 0 && mirror_rms_ratio >= 1)
      << "the mirror test needs an angle >= 0 and a ratio >= 1";
  FISHMOCAP_CHECK(tail_first_lengths_per_s >= 0 && tail_first_deviance >= 0 && tail_first_frames >= 1)
      << "the tail-first test needs a speed >= 0, a deviance >= 0 and at least 1 frame";
}

FishTracker::FishTracker(const FishTrackerOptions& options, double frame_rate, const FishRig& rig,
                         const ContourExtractor& extractor, const FitOptions& fit, const Tank& tank,
                         SharedInitialisationDatabase* database)
    : options_(options),
      fit_options_(fit),
      rig_(rig),
      fitter_(rig, extractor, fit),
      tank_(tank),
      filter_(FilterOptions(options, frame_rate, rig)),
      database_(database) {
  double low = 0.0, high = 0.0;
  for (const Eigen::Vector3d& p : rig.rest_positions()) {
    low = std::min(low, p.x());
    high = std::max(high, p.x());
  }
  rest_length_ = high - low;
  if (options.own_size_frames > 0 && !fit.fit_scale) {
    FitOptions size_fit = fit;
    size_fit.fit_scale = true;
    size_fitter_ = std::make_unique<FrameFitter>(rig, extractor, size_fit);
  }
}

std::optional<FishTracker::Frame> FishTracker::Step(const std::vector<const RefractiveCamera*>& cameras,
                                                    const std::vector<FishObservation>& observed,
                                                    const std::vector<double>& defaults) {
  const std::vector<ViewObservation> fit_views = FitViews(cameras, observed);
  if (fit_views.empty()) {
    if (!filter_.initialized()) return std::nullopt;
    return Coast(TrackStatus::kNoSilhouette);
  }
  Frame frame;
  if (filter_.initialized()) {
    // While the fish's own size is learnt, its trusted fits from the
    // prediction fit the scale too.
    const bool learning_size = size_fitter_ && size_fits_ < options_.own_size_frames;
    // A fit is kept when it is Trusted and, placed (its σ along an open line
    // of sight spread over the water), does not jump from the prediction.
    auto placed_if_kept = [&](FitResult* fit) -> std::optional<TrackStatus> {
      if (!Trusted(*fit)) return std::nullopt;
      const TrackStatus placed = PlacePose(fit_views, fit);
      if (Jumps(*fit)) return std::nullopt;
      return placed;
    };
    frame.fit = (learning_size ? *size_fitter_ : fitter_).Fit(fit_views, filter_.PredictNext());
    std::optional<TrackStatus> placed = placed_if_kept(&frame.fit);
    size_fits_ += learning_size && placed.has_value();
    bool from_database = false;
    if (placed) {
      // Turned, the track starts again there.
      if (const std::optional<FitResult> turned = TurnedIfTailFirst(fit_views, frame.fit)) {
        return Restart(*turned, cameras, observed);
      }
      frame.status = *placed;
      failed_reinitialisations_ = reinitialisation_wait_ = 0;
    } else if (reinitialisation_wait_ > 0) {
      // The last re-initialisations failed: the frames between attempts
      // coast (each attempt fits about twenty starts).
      --reinitialisation_wait_;
      frame.status = TrackStatus::kLost;
    } else {
      frame.fit = Initialise(cameras, observed, fit_views, defaults);
      from_database = true;
      placed = placed_if_kept(&frame.fit);
      frame.status = !placed ? TrackStatus::kLost : *placed == TrackStatus::kOk ? TrackStatus::kReinitialised : *placed;
      if (placed) {
        failed_reinitialisations_ = 0;
      } else {
        // After n failed attempts in a row, the next comes 2^(n-1) frames
        // later, at most 4.
        ++failed_reinitialisations_;
        reinitialisation_wait_ = std::min(4, 1 << std::min(failed_reinitialisations_ - 1, 2)) - 1;
      }
    }
    const bool trusted = frame.status != TrackStatus::kLost;
    const std::vector<double> variances = Variances(frame.fit);
    if (trusted && from_database && coasting_) {
      // A fresh look at a fish the filter had lost: fused, the gap since
      // its last trusted pose would become a speed that overshoots the next
      // prediction (a fish that reappears elsewhere), so the filter starts
      // again here.
      filter_.Initialize(frame.fit.params, variances.empty() ? nullptr : &variances);
      tail_first_frames_ = 0;
    } else {
      filter_.Step(trusted ? &frame.fit.params : nullptr, variances.empty() ? nullptr : &variances);
      CountTailFirst();
    }
    coasting_ = !trusted;
    frame.params = trusted ? frame.fit.params : filter_.Current();
    frame.sigmas = trusted ? frame.fit.sigmas : filter_.CurrentSigma();
    return frame;
  }
  if (next_start_) {
    frame.fit = *next_start_;
    next_start_.reset();
  } else {
    frame.fit = Initialise(cameras, observed, fit_views, defaults);
  }
  if (!Trusted(frame.fit)) return Frame{frame.fit.params, frame.fit, TrackStatus::kLost, {}};
  frame.status = PlacePose(fit_views, &frame.fit);
  ResolveMirror(fit_views, &frame);
  ResolveEndForEnd(fit_views, &frame);
  std::vector<double> variances = Variances(frame.fit);
  // Fitted alone to a silhouette merged with another fish's, the start may
  // lie on the other's part: the row is uncertain (the filter keeps the
  // fit's σ).
  if (StartsOnAMergedBlob(observed) && HasTrustedPose(frame.status)) frame.status = TrackStatus::kUncertain;
  if (size_fitter_ && !variances.empty()) {
    // The own size is yet to be learnt: its start (the shoal's) is as
    // uncertain as a quarter of it.
    for (int k = 0; k < 3; ++k) {
      const size_t i = size_t(rig_.layout().ScaleIndex() + k);
      variances[i] = std::pow(0.25 * frame.fit.params[i], 2);
    }
  }
  filter_.Initialize(frame.fit.params, variances.empty() ? nullptr : &variances);
  tail_first_frames_ = 0;
  coasting_ = false;
  frame.params = frame.fit.params;
  frame.sigmas = frame.fit.sigmas;
  return frame;
}

FitResult FishTracker::TrialInitialisation(const std::vector<const RefractiveCamera*>& cameras,
                                           const std::vector<FishObservation>& observed,
                                           const std::vector<double>& defaults) {
  const std::vector<ViewObservation> fit_views = FitViews(cameras, observed);
  if (fit_views.empty()) return FitResult{};
  return Initialise(cameras, observed, fit_views, defaults);
}

FitResult FishTracker::TrialFit(const std::vector<const RefractiveCamera*>& cameras,
                                const std::vector<FishObservation>& observed, const std::vector<double>& start) {
  const std::vector<ViewObservation> fit_views = FitViews(cameras, observed);
  if (fit_views.empty()) return FitResult{};
  return fitter_.Fit(fit_views, start);
}

FishTracker::Frame FishTracker::Restart(const FitResult& fit, const std::vector<const RefractiveCamera*>& cameras,
                                        const std::vector<FishObservation>& observed) {
  Frame frame{{}, fit, TrackStatus::kOk, {}};
  const TrackStatus placed = PlacePose(FitViews(cameras, observed), &frame.fit);
  frame.status = placed == TrackStatus::kOk ? TrackStatus::kReinitialised : placed;
  const std::vector<double> variances = Variances(frame.fit);
  filter_.Initialize(frame.fit.params, variances.empty() ? nullptr : &variances);
  tail_first_frames_ = 0;
  coasting_ = false;
  failed_reinitialisations_ = reinitialisation_wait_ = 0;
  frame.params = frame.fit.params;
  frame.sigmas = frame.fit.sigmas;
  return frame;
}

FishTracker::Frame FishTracker::Coast(TrackStatus status) {
  filter_.Step(nullptr);
  CountTailFirst();
  coasting_ = true;
  return Frame{filter_.Current(), FitResult{}, status, filter_.CurrentSigma()};
}

FishTracker::Frame FishTracker::Accept(const FitResult& fit, const std::vector<double>& prior_sigmas,
                                       const std::vector<ViewObservation>& views) {
  FitResult placed = fit;
  const TrackStatus status = PlacePose(views, &placed);
  std::vector<double> measurement = fit.params, variances = Variances(placed);
  WithoutPrior(filter_.PredictNext(), prior_sigmas, &measurement, &variances);
  filter_.Step(&measurement, variances.empty() ? nullptr : &variances);
  CountTailFirst();
  coasting_ = false;
  return Frame{fit.params, placed, status, placed.sigmas};
}

TrackStatus FishTracker::PlacePose(const std::vector<ViewObservation>& views, FitResult* fit) const {
  if (fit->sigmas.empty()) {
    LogDebug("fit marked uncertain: its covariance could not be computed");
    return TrackStatus::kUncertain;
  }
  const double limit_mm =
      1000.0 * kUncertainLengths * rest_length_ * std::abs(fit->params[size_t(rig_.layout().ScaleIndex())]);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> axes(fit->position_covariance);
  const Eigen::Vector3d sigma_mm = axes.eigenvalues().cwiseMax(0.0).cwiseSqrt();  // ascending
  if (sigma_mm.z() <= limit_mm) return TrackStatus::kOk;
  if (sigma_mm.y() > limit_mm) return TrackStatus::kUncertain;
  const Eigen::Vector3d root(fit->params[PoseLayout::kX], fit->params[PoseLayout::kY], fit->params[PoseLayout::kZ]);
  const Eigen::Vector3d axis = axes.eigenvectors().col(2);
  for (const ViewObservation& view : views) {
    Eigen::Vector3d to_camera;
    if (view.points.empty() ||
        view.camera->ViewingDirectionInWater(root, RefractionMethod::kExact, &to_camera) != Visibility::kOk) {
      continue;
    }
    if (std::abs(to_camera.normalized().dot(axis)) >= std::cos(Radians(kLineOfSightDeg))) {
      SpreadDepthOverTheWater(axis, fit);
      return TrackStatus::kDepthUncertain;
    }
  }
  return TrackStatus::kUncertain;
}

// Along a line of sight the contours fix the position only locally: other
// depths may explain them about as well (another basin of the fit), and
// the fish is somewhere on the line's piece inside the water. So the
// variance along `axis` (unit, world) becomes that of a uniform position on
// that piece, s² = ℓ² / 12 (ℓ the piece's length): raised when the fit's is
// smaller, lowered when it is larger (a fish seen from far above, whose size
// and depth trade off, is still in the water). Every other parameter
// follows by its regression on that depth d: C += (s² − Var d) β βᵀ with
// β = C u / Var d (u the position part of `axis`); lowered, this is the
// conditioning on a measurement of d, so C stays positive semi-definite,
// and the scale, which trades off with the depth, is as determined as the
// water makes it. Updates sigmas, position_covariance and covariance, which
// the track's filter weighs. The σ written (error_sigmas) are the same with
// s² = ℓ² / 12 + m², the mean square distance from the fit's position to a
// uniform one on the piece (m the distance to the piece's middle): a fit
// near one end of the piece is up to ℓ off.
void FishTracker::SpreadDepthOverTheWater(const Eigen::Vector3d& axis, FitResult* fit) const {
  if (fit->covariance.size() == 0) return;
  const Eigen::Vector3d root(fit->params[PoseLayout::kX], fit->params[PoseLayout::kY], fit->params[PoseLayout::kZ]);
  Eigen::AlignedBox3d water = tank_.WaterVolume();
  if (fit_options_.has_depth_prior()) {  // the heights the fish is known to keep to
    water.min().z() = std::max(water.min().z(), fit_options_.depth_prior_low);
    water.max().z() = std::min(water.max().z(), fit_options_.depth_prior_high);
  }
  double t_low = -std::numeric_limits<double>::infinity(), t_high = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    if (std::abs(axis[i]) < 1e-12) continue;
    const double a = (water.min()[i] - root[i]) / axis[i], b = (water.max()[i] - root[i]) / axis[i];
    t_low = std::max(t_low, std::min(a, b));
    t_high = std::min(t_high, std::max(a, b));
  }
  if (!(t_high > t_low)) return;
  const Eigen::Index n = fit->covariance.rows();
  Eigen::VectorXd u = Eigen::VectorXd::Zero(n);
  u.segment<3>(PoseLayout::kX) = axis;
  const Eigen::VectorXd c_u = fit->covariance * u;
  const double depth_variance = u.dot(c_u);
  if (!(depth_variance > 0.0)) return;
  const Eigen::VectorXd beta = c_u / depth_variance;
  const double uniform = (t_high - t_low) * (t_high - t_low) / 12.0;
  const double middle = 0.5 * (t_low + t_high);  // along the axis from the fit's root, metres
  const Eigen::VectorXd written =
      (fit->covariance.diagonal() + (uniform + middle * middle - depth_variance) * beta.cwiseAbs2())
          .cwiseMax(0.0)
          .cwiseSqrt();
  fit->covariance += (uniform - depth_variance) * beta * beta.transpose();
  for (Eigen::Index i = 0; i < n; ++i) fit->sigmas[size_t(i)] = std::sqrt(std::max(0.0, fit->covariance(i, i)));
  fit->error_sigmas.assign(written.data(), written.data() + n);
  fit->position_covariance = 1e6 * fit->covariance.block<3, 3>(PoseLayout::kX, PoseLayout::kX);
}

void FishTracker::ResolveMirror(const std::vector<ViewObservation>& fit_views, Frame* frame) {
  if (fit_views.size() != 1 || frame->fit.params.empty()) return;
  const FitResult& fit = frame->fit;
  const Eigen::Vector3d root(fit.params[PoseLayout::kX], fit.params[PoseLayout::kY], fit.params[PoseLayout::kZ]);
  Eigen::Vector3d to_camera;
  if (fit_views[0].camera->ViewingDirectionInWater(root, RefractionMethod::kExact, &to_camera) != Visibility::kOk) {
    return;
  }
  auto heading = [](const std::vector<double>& params) {
    return ForwardAxis(params[PoseLayout::kYaw], params[PoseLayout::kPitch]);
  };
  auto angle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::acos(std::clamp(a.dot(b), -1.0, 1.0));
  };
  const std::vector<double> start = MirrorAcrossLineOfSight(fit.params, rig_.layout(), to_camera);
  if (angle(heading(fit.params), heading(start)) <= Radians(options_.mirror_distinct_deg)) return;
  FitResult mirror = fitter_.Fit(fit_views, start);
  if (!Trusted(mirror)) return;
  const bool take_mirror = mirror.rms_px < fit.rms_px;
  const double ratio = take_mirror ? fit.rms_px / mirror.rms_px : mirror.rms_px / fit.rms_px;
  LogDebug("a track's start and its mirror about the line of sight fit with rms {:.3f} and {:.3f} px: the {} is kept",
           fit.rms_px, mirror.rms_px, take_mirror ? "mirror" : "first");
  if (take_mirror) {
    const TrackStatus placed = PlacePose(fit_views, &mirror);
    frame->fit = std::move(mirror);
    frame->status = placed;
  }
  if (ratio <= options_.mirror_rms_ratio) frame->status = TrackStatus::kAmbiguous;
}

FitResult FishTracker::FitTurnedEndForEnd(const std::vector<ViewObservation>& fit_views, const FitResult& fit,
                                          double* drop) {
  FitResult turned = fitter_.Fit(fit_views, TurnedEndForEnd(fit.params, rig_));
  *drop = DevianceDrop(fit, turned);
  return turned;
}

bool FishTracker::StartsOnAMergedBlob(const std::vector<FishObservation>& observed) {
  for (const FishObservation& observation : observed) {
    if (observation.shared && !observation.points.empty()) return true;
  }
  return false;
}

void FishTracker::ResolveEndForEnd(const std::vector<ViewObservation>& fit_views, Frame* frame) {
  if (frame->fit.params.empty() || options_.tail_first_lengths_per_s <= 0) return;
  double drop = 0.0;
  FitResult turned = FitTurnedEndForEnd(fit_views, frame->fit, &drop);
  if (!Trusted(turned) || !std::isfinite(drop)) return;
  LogDebug("a track's start and the start turned end for end: the turned fit's deviance is {:.1f} lower", drop);
  const bool mirror_ambiguous = frame->status == TrackStatus::kAmbiguous;  // ResolveMirror's
  if (drop > 0.0) {
    const TrackStatus placed = PlacePose(fit_views, &turned);
    frame->fit = std::move(turned);
    frame->status = placed;
  }
  if (mirror_ambiguous || std::abs(drop) <= options_.tail_first_deviance) frame->status = TrackStatus::kAmbiguous;
}

double FishTracker::MotionCost(const FitResult& fit) const {
  const std::vector<double> predicted = filter_.PredictNext(), sigma = filter_.PredictNextSigma();
  double cost = 0.0;
  for (int i : {int(PoseLayout::kX), int(PoseLayout::kY), int(PoseLayout::kZ), int(PoseLayout::kYaw)}) {
    double step = fit.params[size_t(i)] - predicted[size_t(i)];
    if (i == PoseLayout::kYaw) step = std::remainder(step, 2.0 * kPi);
    const double spread = std::hypot(sigma[size_t(i)], fit.sigmas.empty() ? 0.0 : fit.sigmas[size_t(i)]);
    if (spread > 0.0) cost += 0.5 * (step / spread) * (step / spread);
  }
  return cost;
}

bool FishTracker::Jumps(const FitResult& fit) const {
  if (!filter_.initialized() || fit.sigmas.empty() || options_.max_jump_sigmas <= 0) return false;
  const std::vector<double> predicted = filter_.PredictNext(), sigma = filter_.PredictNextSigma();
  for (int i : {int(PoseLayout::kX), int(PoseLayout::kY), int(PoseLayout::kZ), int(PoseLayout::kYaw)}) {
    double step = fit.params[size_t(i)] - predicted[size_t(i)];
    if (i == PoseLayout::kYaw) step = std::remainder(step, 2.0 * kPi);
    const double allowed = options_.max_jump_sigmas * std::hypot(sigma[size_t(i)], fit.sigmas[size_t(i)]);
    if (std::abs(step) > allowed) {
      LogDebug("fit not trusted: parameter {} moved {:.4g} from the prediction, beyond {:.4g}", i, step, allowed);
      return true;
    }
  }
  return false;
}

bool FishTracker::MovesTailFirst() const {
  if (!filter_.initialized() || options_.tail_first_lengths_per_s <= 0) return false;
  const std::vector<double> current = filter_.Current();
  std::vector<double> rate_sigmas;
  const std::vector<double> rates = filter_.CurrentRates(&rate_sigmas);
  const Eigen::Vector3d heading = ForwardAxis(current[PoseLayout::kYaw], current[PoseLayout::kPitch]);
  const double backwards = -Eigen::Vector3d(rates.data()).dot(heading);  // m/s
  const double backwards_sigma =
      Eigen::Vector3d(rate_sigmas.data()).cwiseProduct(heading).norm();  // the rates' errors taken as independent
  const double length = rest_length_ * std::abs(current[size_t(rig_.layout().ScaleIndex())]);
  return backwards - 2.0 * backwards_sigma > options_.tail_first_lengths_per_s * length;
}

void FishTracker::CountTailFirst() { tail_first_frames_ = MovesTailFirst() ? tail_first_frames_ + 1 : 0; }

bool FishTracker::SwimsTailFirst() const {
  const bool learning_size = size_fitter_ && size_fits_ < options_.own_size_frames;
  return !learning_size && options_.tail_first_lengths_per_s > 0 && tail_first_frames_ >= options_.tail_first_frames;
}

std::optional<FitResult> FishTracker::TurnedIfTailFirst(const std::vector<ViewObservation>& fit_views,
                                                        const FitResult& fit) {
  if (!SwimsTailFirst()) return std::nullopt;
  double drop = 0.0;
  FitResult turned = FitTurnedEndForEnd(fit_views, fit, &drop);
  const bool take = Trusted(turned) && drop >= -options_.tail_first_deviance;
  LogDebug("the track swims tail first: turned end for end, its fit's deviance is {:.1f} lower ({} needed): {}", drop,
           -options_.tail_first_deviance, take ? "turned" : "kept");
  if (!take) return std::nullopt;
  return turned;
}

bool FishTracker::Trusted(const FitResult& fit) const {
  const bool trusted = fit.status != FitStatus::kNoSilhouette && fit.model_median_px <= options_.lost_distance_px;
  if (!trusted) LogDebug("fit not trusted ({} px allowed): {}", options_.lost_distance_px, fit.BriefReport());
  return trusted;
}

void SharedInitialisationDatabase::Close() {
  if (!database) return;
  LogInfo("initialisation database: {} of {} entries × {} cameras rendered in {:.2f} s", database->num_rendered(),
          database->num_entries(), database->cameras().size(), database->render_seconds());
  database->WriteCache();
  closed_seconds_ += database->read_seconds() + database->render_seconds();
  database.reset();
}

double SharedInitialisationDatabase::Seconds() const {
  return closed_seconds_ + (database ? database->read_seconds() + database->render_seconds() : 0.0);
}

// Position from the centroid rays, then the fits from the database's
// candidates; without a database (init_candidates 0), the best of a yaw ×
// pitch grid of short fits, refined by a full fit.
FitResult FishTracker::Initialise(const std::vector<const RefractiveCamera*>& cameras,
                                  const std::vector<FishObservation>& observed,
                                  const std::vector<ViewObservation>& fit_views, const std::vector<double>& defaults) {
  const std::optional<Eigen::Vector3d> position = InitialPosition(cameras, observed, tank_);
  FitResult best;
  best.rms_px = std::numeric_limits<double>::infinity();
  if (!position) return best;
  if (options_.init_candidates > 0) {
    std::unique_lock<std::mutex> lock(database_->mutex);
    std::shared_ptr<const InitialisationDatabase>& database = database_->database;
    if (!database || database->cameras() != cameras || database->layout().Size() != rig_.layout().Size()) {
      database_->Close();
      const Eigen::Vector3d scale(defaults.data() + rig_.layout().ScaleIndex());
      // The database renders the groups that the fit compares.
      InitialisationDatabaseOptions database_options = options_.init_database;
      database_options.groups = fit_options_.groups;
      const bool own_model = database_->model.rig == nullptr;
      database = std::make_shared<const InitialisationDatabase>(
          own_model ? rig_ : *database_->model.rig, own_model ? fitter_.extractor() : *database_->model.extractor,
          cameras, tank_.WaterVolume().center(), scale, database_options, options_.init_database_cache);
    }
    const std::shared_ptr<const InitialisationDatabase> built = database;
    lock.unlock();
    // The database covers every orientation: when none of its candidates
    // fits, the observation (not the start) is at fault, and a grid of
    // starts would cost seconds for nothing.
    // A track's re-initialisation prefers the fits its motion supports.
    std::function<double(const FitResult&)> motion_cost;
    if (filter_.initialized()) motion_cost = [this](const FitResult& fit) { return MotionCost(fit); };
    return FitFromDatabase(*built, fit_views, *position, defaults, options_.init_candidates,
                           Radians(options_.init_candidate_separation_deg), &fitter_, motion_cost);
  }
  std::vector<double> start = defaults;
  for (int k = 0; k < 3; ++k) start[k] = (*position)(k);
  for (double pitch = -60.0; pitch <= 60.0 + 1e-9; pitch += options_.init_pitch_step_deg) {
    for (double yaw = 0.0; yaw < 360.0 - 1e-9; yaw += options_.init_yaw_step_deg) {
      start[PoseLayout::kYaw] = Radians(yaw);
      start[PoseLayout::kPitch] = Radians(pitch);
      const FitResult candidate = fitter_.Fit(fit_views, start);
      if (candidate.status != FitStatus::kNoSilhouette && candidate.rms_px < best.rms_px) best = candidate;
    }
  }
  if (best.params.empty()) return best;
  return fitter_.Fit(fit_views, best.params);
}

}  // namespace fishmocap
