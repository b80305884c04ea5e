// Tests of the comparator and the frame fit against independent
// computations: central differences of re-skinned, re-projected points for
// the Jacobian, and ray-traced masks (synth) for recovery.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>

#include "fishmocap/fit/contour_residual.h"
#include "fishmocap/fit/fit_frame.h"
#include "fishmocap/fit/ray_traced_contours.h"
#include "fishmocap/imaging/observed_contour.h"
#include "fishmocap/model/fish_shape.h"
#include "fishmocap/model/species.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/mask_renderer.h"
#include "fishmocap/synth/swim_motion.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// One synthetic frame of the paper-dataset-1-small preset: the female molly on
// its full joint chain at a swimming pose, ray-traced masks of both cameras
// (640×360) and their observed contours.
struct SyntheticFrame {
  Scene scene;
  FishModel model;
  std::unique_ptr<FishRig> rig;
  std::unique_ptr<ContourExtractor> extractor;
  std::vector<RefractiveCamera> cameras;
  FishPose pose;
  std::vector<double> params;
  std::vector<std::vector<Eigen::Vector2d>> observed;  // per camera
};

const SyntheticFrame& Frame() {
  static const SyntheticFrame* frame = [] {
    auto* f = new SyntheticFrame;
    const DatasetPreset& preset = FindDatasetPreset("paper-dataset-1-small");
    f->scene = PresetScene(preset);
    f->model = MakeSpeciesModel("sailfin_molly_female");
    RigOptions rig_options;
    rig_options.num_bend = int(FishRig(f->model).chain().size()) - 1;
    f->rig = std::make_unique<FishRig>(f->model, rig_options);
    f->extractor = std::make_unique<ContourExtractor>(f->model);
    const std::array<Eigen::Vector3d, 2> bounds = f->model.Bounds();
    const double scale = preset.fish_length / (bounds[1].x() - bounds[0].x());
    SwimOptions swim;
    swim.frame_rate = preset.frame_rate;
    swim.seed = 3;
    const std::vector<FishMotion> motion =
        GenerateSwimming(*f->rig, Eigen::Vector3d::Constant(scale), f->scene.tank, 1, 20, swim);
    f->pose = motion[0].poses[15];
    f->params = f->rig->layout().Pack(f->pose);

    for (int c = 0; c < int(f->scene.cameras.size()); ++c) f->cameras.push_back(f->scene.MakeRefractiveCamera(c));
    f->observed = RayTracedContours(f->scene, f->model, *f->rig, f->pose);
    return f;
  }();
  return *frame;
}

std::vector<ViewObservation> FrameViews(const SyntheticFrame& frame) {
  return MakeViews(frame.cameras, frame.observed);
}

// The start of the recovery tests: about 3 mm, 10° and a quarter of the
// bending off the ground truth.
std::vector<double> PerturbedStart(const SyntheticFrame& frame) {
  std::vector<double> start = frame.params;
  start[PoseLayout::kX] += 0.002;
  start[PoseLayout::kY] -= 0.0015;
  start[PoseLayout::kZ] += 0.0015;
  start[PoseLayout::kYaw] += Radians(10.0);
  start[PoseLayout::kPitch] -= Radians(7.0);
  for (int k = 0; k < frame.rig->layout().num_bend; ++k) start[PoseLayout::kBend + k] *= 0.75;
  return start;
}

struct PoseError {
  double position_mm, yaw_deg, pitch_deg;
  double mean_joint_mm, tail_tip_mm;  // world positions of the skeleton joints
};

PoseError Error(const SyntheticFrame& frame, const std::vector<double>& params) {
  PoseError error;
  error.position_mm = 1e3 * (Eigen::Vector3d(params.data()) - Eigen::Vector3d(frame.params.data())).norm();
  error.yaw_deg = Degrees(std::abs(params[PoseLayout::kYaw] - frame.params[PoseLayout::kYaw]));
  error.pitch_deg = Degrees(std::abs(params[PoseLayout::kPitch] - frame.params[PoseLayout::kPitch]));
  const std::vector<Eigen::Vector3d> truth = frame.rig->JointPositions(frame.pose);
  const std::vector<Eigen::Vector3d> fitted = frame.rig->JointPositions(frame.rig->layout().Unpack(params));
  error.mean_joint_mm = 0.0;
  for (size_t j = 0; j < truth.size(); ++j) error.mean_joint_mm += 1e3 * (truth[j] - fitted[j]).norm() / truth.size();
  const int tip = frame.rig->chain().back();
  error.tail_tip_mm = 1e3 * (truth[tip] - fitted[tip]).norm();
  return error;
}

void Report(const char* name, const SyntheticFrame& frame, const FitResult& result) {
  const PoseError e = Error(frame, result.params);
  std::printf(
      "[ figures ] %s: position error %.3f mm, yaw %.3f deg, pitch %.3f deg, mean joint %.3f mm, "
      "tail tip %.3f mm; %s; position sigma (%.3f, %.3f, %.3f) mm\n",
      name, e.position_mm, e.yaw_deg, e.pitch_deg, e.mean_joint_mm, e.tail_tip_mm, result.BriefReport().c_str(),
      std::sqrt(result.position_covariance(0, 0)), std::sqrt(result.position_covariance(1, 1)),
      std::sqrt(result.position_covariance(2, 2)));
}

TEST(FitFrame, Nominal) {
  const SyntheticFrame& frame = Frame();
  ASSERT_GT(frame.observed[0].size(), 50u);
  ASSERT_GT(frame.observed[1].size(), 50u);
  FitOptions options;
  const FitResult result = FitFrame(*frame.rig, *frame.extractor, FrameViews(frame), PerturbedStart(frame), options);
  Report("exact refraction, fast", frame, result);
  EXPECT_EQ(result.status, FitStatus::kConverged);
  const PoseError e = Error(frame, result.params);
  EXPECT_LT(e.position_mm, 0.5);
  EXPECT_LT(e.yaw_deg, 1.0);
  EXPECT_LT(e.pitch_deg, 1.0);
  EXPECT_LT(result.rms_px, 0.5);
  EXPECT_GT(result.position_covariance.trace(), 0.0);
}

// AR(1) noise along a sequence: x_i = ρ x_{i−1} + √(1 − ρ²) σ ε_i, with
// marginal standard deviation σ; its integrated autocorrelation time is
// (1 + ρ) / (1 − ρ).
std::vector<double> AutoregressiveNoise(int n, double rho, double sigma, std::mt19937* random) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> x(size_t(std::max(n, 0)));
  double previous = sigma * normal(*random);
  for (double& value : x) {
    value = previous;
    previous = rho * previous + std::sqrt(1.0 - rho * rho) * sigma * normal(*random);
  }
  return x;
}

TEST(IntegratedCorrelationTime, MatchesAutoregressiveSequences) {
  std::mt19937 random(11);
  for (const double rho : {0.0, 0.5, 0.8, 0.95}) {
    // Eight runs of 4000 values, as eight views' contours.
    std::vector<double> values;
    const std::vector<int> runs(8, 4000);
    for (int run : runs) {
      const std::vector<double> x = AutoregressiveNoise(run, rho, 0.3, &random);
      values.insert(values.end(), x.begin(), x.end());
    }
    const double expected = (1.0 + rho) / (1.0 - rho);
    const double tau = IntegratedCorrelationTime(values.data(), runs);
    std::printf("[ figures ] AR(1) rho %.2f: tau %.2f (expected %.2f)\n", rho, tau, expected);
    EXPECT_NEAR(tau, expected, 0.15 * expected + 0.1) << "rho " << rho;
  }
  // An offset shared along a run is as good as one value per run: τ of the
  // order of half the run.
  const std::vector<double> offset(200, 0.7);
  EXPECT_GT(IntegratedCorrelationTime(offset.data(), {100, 100}), 40.0);
  // Too few values, or all zero: 1.
  const std::vector<double> zeros(10, 0.0);
  EXPECT_EQ(IntegratedCorrelationTime(zeros.data(), {10}), 1.0);
  EXPECT_EQ(IntegratedCorrelationTime(offset.data(), {3}), 1.0);
}

// The fit's covariance against the spread of the fits themselves: the
// ray-traced contour points of both views displaced by noise that is
// correlated along the observed points' order (AR(1), ρ = 0.9, 0.3 px in u
// and in v), 40
// times. The predicted 1σ of each root coordinate must match the observed
// spread of the fitted positions about the truth within a factor of 2, and
// τ must matter: without it the prediction is more than twice too small on
// average. (The fitted residuals show less correlation than the noise, since
// the pose absorbs its smoothest part: τ comes out near 3 where the noise's
// own is 19, and the prediction stays somewhat small.)
// Linear least squares y = X β + e whose errors share an offset per
// cluster (as a contour stretch that the model cannot follow shifts together):
// over many draws the spread of β̂ against the mean cluster-robust
// covariance, and against the model-based σ² (XᵀX)⁻¹, which misses the
// shared offsets.
TEST(ClusterRobustCovariance, MatchesTheSpreadOfFitsWithClusteredErrors) {
  constexpr int kClusters = 40, kPerCluster = 25, kDraws = 3000;
  const int n = kClusters * kPerCluster;
  std::mt19937 random(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd x(n, 2);
  std::vector<int> clusters(n);
  for (int i = 0; i < n; ++i) {
    clusters[i] = i / kPerCluster;
    // A regressor that varies slowly along the clusters, as a contour's
    // Jacobian does along the contour.
    x(i, 0) = 1.0;
    x(i, 1) = std::sin(0.3 * clusters[i]) + 0.2 * normal(random);
  }
  const Eigen::MatrixXd xtx_inverse = (x.transpose() * x).inverse();
  Eigen::Matrix2d spread = Eigen::Matrix2d::Zero(), robust = Eigen::Matrix2d::Zero(), model = Eigen::Matrix2d::Zero();
  for (int draw = 0; draw < kDraws; ++draw) {
    Eigen::VectorXd e(n);
    std::vector<double> offsets(kClusters);
    for (double& offset : offsets) offset = normal(random);
    for (int i = 0; i < n; ++i) e(i) = offsets[size_t(clusters[i])] + 0.5 * normal(random);
    const Eigen::Vector2d beta = xtx_inverse * x.transpose() * e;  // the truth is 0
    const Eigen::VectorXd residuals = e - x * beta;
    spread += beta * beta.transpose() / kDraws;
    // The jacobian of the residuals r = Xβ − y is X; s = 1 (unscaled).
    robust += ClusterRobustCovariance(x, residuals, clusters, 1.0, Eigen::Matrix2d::Zero(), Eigen::VectorXd::Ones(n)) /
              kDraws;
    model += residuals.squaredNorm() / (n - 2) * xtx_inverse / kDraws;
  }
  for (int k = 0; k < 2; ++k) {
    std::printf("[ figures ] parameter %d: spread of the fits %.3g, cluster-robust %.3g, model-based %.3g\n", k,
                spread(k, k), robust(k, k), model(k, k));
    EXPECT_NEAR(robust(k, k) / spread(k, k), 1.0, 0.15) << k;
    EXPECT_LT(model(k, k), 0.2 * spread(k, k)) << k;
  }
}

// A robust fit (Cauchy loss) of y = X β + e, its noise about the loss's
// scale (as a contour's is: the quantisation of a mask or a segmentation's
// ¼ px against the ¼ px of track's Cauchy) with a share of outliers, solved
// by iteratively reweighted least squares: over many draws the spread of β̂
// against the mean cluster-robust covariance from the robust residuals
// r̃ = sign(r)·sqrt(ρ(r²)), their Jacobian and the loss's own curvature
// (c from central differences of ρ), and against the same with the
// Gauss–Newton curvature (c = 1), which reads the residuals near the scale
// as too informative.
TEST(ClusterRobustCovariance, WithTheLossOwnCurvatureMatchesTheSpreadOfRobustFits) {
  constexpr int kClusters = 40, kPerCluster = 20, kDraws = 2000;
  constexpr double kScale = 0.25;  // the loss's, a
  const int n = kClusters * kPerCluster;
  std::mt19937 random(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  Eigen::MatrixXd x(n, 2);
  std::vector<int> clusters(n);
  for (int i = 0; i < n; ++i) {
    clusters[i] = i / kPerCluster;
    x(i, 0) = 1.0;
    x(i, 1) = std::sin(0.3 * clusters[i]) + 0.3 * normal(random);
  }
  auto rho = [&](double s) { return kScale * kScale * std::log1p(s / (kScale * kScale)); };
  Eigen::Matrix2d spread = Eigen::Matrix2d::Zero(), own = Eigen::Matrix2d::Zero(),
                  gauss_newton = Eigen::Matrix2d::Zero();
  for (int draw = 0; draw < kDraws; ++draw) {
    Eigen::VectorXd y(n);
    for (int i = 0; i < n; ++i) y(i) = uniform(random) < 0.05 ? 3.0 * normal(random) : 0.25 * normal(random);
    Eigen::Vector2d beta = Eigen::Vector2d::Zero();  // the truth is 0
    for (int iteration = 0; iteration < 50; ++iteration) {
      const Eigen::VectorXd r = x * beta - y;
      const Eigen::VectorXd w = (1.0 + r.array().square() / (kScale * kScale)).inverse().matrix();
      beta = (x.transpose() * w.asDiagonal() * x).ldlt().solve(x.transpose() * w.asDiagonal() * y);
    }
    spread += beta * beta.transpose() / kDraws;
    const Eigen::VectorXd r = x * beta - y;
    Eigen::VectorXd robust(n), curvatures(n);
    Eigen::MatrixXd jacobian(n, 2);
    for (int i = 0; i < n; ++i) {
      const double h = 1e-4, v = r(i);
      robust(i) = std::copysign(std::sqrt(rho(v * v)), v);
      // dr̃/dr and f''(r) of f(r) = ½ρ(r²), by central differences.
      const double derivative = (std::copysign(std::sqrt(rho((v + h) * (v + h))), v + h) -
                                 std::copysign(std::sqrt(rho((v - h) * (v - h))), v - h)) /
                                (2 * h);
      const double second = (0.5 * rho((v + h) * (v + h)) - rho(v * v) + 0.5 * rho((v - h) * (v - h))) / (h * h);
      jacobian.row(i) = derivative * x.row(i);
      curvatures(i) = second / (derivative * derivative);
    }
    own += ClusterRobustCovariance(jacobian, robust, clusters, 1.0, Eigen::Matrix2d::Zero(), curvatures) / kDraws;
    gauss_newton +=
        ClusterRobustCovariance(jacobian, robust, clusters, 1.0, Eigen::Matrix2d::Zero(), Eigen::VectorXd::Ones(n)) /
        kDraws;
  }
  for (int k = 0; k < 2; ++k) {
    std::printf(
        "[ figures ] parameter %d: spread of the fits %.3g, with the loss's curvature %.3g, "
        "Gauss-Newton %.3g\n",
        k, spread(k, k), own(k, k), gauss_newton(k, k));
    EXPECT_NEAR(own(k, k) / spread(k, k), 1.0, 0.15) << k;
    EXPECT_LT(gauss_newton(k, k), 0.7 * spread(k, k)) << k;
  }
}

TEST(LargerInEveryDirection, IsTheSmallestCovarianceAboveBoth) {
  const Eigen::Matrix2d a = Eigen::Vector2d(1.0, 4.0).asDiagonal();
  const Eigen::Matrix2d b = Eigen::Vector2d(2.0, 1.0).asDiagonal();
  EXPECT_TRUE(LargerInEveryDirection(a, b).isApprox(Eigen::Matrix2d(Eigen::Vector2d(2.0, 4.0).asDiagonal())));
  const Eigen::Matrix2d rotation = Eigen::Rotation2Dd(0.7).toRotationMatrix();
  const Eigen::Matrix2d c = rotation * b * rotation.transpose();
  const Eigen::MatrixXd larger = LargerInEveryDirection(a, c);
  for (const Eigen::Matrix2d& below : {a, c}) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> difference(larger - below);
    EXPECT_GT(difference.eigenvalues().minCoeff(), -1e-12);
  }
  EXPECT_TRUE(LargerInEveryDirection(a, 0.5 * a).isApprox(a));
}

TEST(FitFrame, CovarianceMatchesTheSpreadOfFitsUnderCorrelatedNoise) {
  const SyntheticFrame& frame = Frame();
  std::mt19937 random(5);
  const int num_trials = 40;
  Eigen::Vector3d squared_error = Eigen::Vector3d::Zero(), predicted_variance = Eigen::Vector3d::Zero();
  double tau_sum = 0.0;
  FrameFitter fitter(*frame.rig, *frame.extractor, FitOptions{});
  for (int trial = 0; trial < num_trials; ++trial) {
    std::vector<std::vector<Eigen::Vector2d>> noisy = frame.observed;
    for (std::vector<Eigen::Vector2d>& points : noisy) {
      const std::vector<double> du = AutoregressiveNoise(int(points.size()), 0.9, 0.3, &random);
      const std::vector<double> dv = AutoregressiveNoise(int(points.size()), 0.9, 0.3, &random);
      for (size_t i = 0; i < points.size(); ++i) points[i] += Eigen::Vector2d(du[i], dv[i]);
    }
    const FitResult result = fitter.Fit(MakeViews(frame.cameras, noisy), frame.params);
    ASSERT_EQ(result.sigmas.size(), frame.params.size());
    for (int i = 0; i < 3; ++i) {
      squared_error(i) += std::pow(result.params[size_t(i)] - frame.params[size_t(i)], 2);
      predicted_variance(i) += std::pow(result.sigmas[size_t(i)], 2);
    }
    tau_sum += result.residual_correlation_time;
  }
  const Eigen::Vector3d observed = (squared_error / num_trials).cwiseSqrt();
  const Eigen::Vector3d predicted = (predicted_variance / num_trials).cwiseSqrt();
  std::printf(
      "[ figures ] correlated contour noise, %d fits: observed spread (%.4f, %.4f, %.4f) mm, predicted 1 sigma "
      "(%.4f, %.4f, %.4f) mm, mean tau %.1f\n",
      num_trials, 1e3 * observed.x(), 1e3 * observed.y(), 1e3 * observed.z(), 1e3 * predicted.x(), 1e3 * predicted.y(),
      1e3 * predicted.z(), tau_sum / num_trials);
  const double tau = tau_sum / num_trials;
  double ratio_without_tau = 0.0;
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(observed(i) / predicted(i), 0.5) << "axis " << i;
    EXPECT_LT(observed(i) / predicted(i), 2.0) << "axis " << i;
    ratio_without_tau += observed(i) / predicted(i) * std::sqrt(tau) / 3.0;
  }
  EXPECT_GT(ratio_without_tau, 2.0);
}

TEST(FitFrame, WithoutRefractionIsClearlyWorse) {
  const SyntheticFrame& frame = Frame();
  FitOptions options;
  const FitResult exact = FitFrame(*frame.rig, *frame.extractor, FrameViews(frame), PerturbedStart(frame), options);
  options.refraction = RefractionMethod::kNone;
  const FitResult none = FitFrame(*frame.rig, *frame.extractor, FrameViews(frame), PerturbedStart(frame), options);
  Report("exact refraction", frame, exact);
  Report("no refraction", frame, none);
  const double exact_error = Error(frame, exact.params).position_mm;
  const double none_error = Error(frame, none.params).position_mm;
  EXPECT_GT(none_error, 1.0);
  EXPECT_GT(none_error, 5.0 * exact_error);
}

TEST(FitFrame, PaperMethodAgreesWithFast) {
  const SyntheticFrame& frame = Frame();
  FitOptions options;
  const FitResult fast = FitFrame(*frame.rig, *frame.extractor, FrameViews(frame), PerturbedStart(frame), options);
  options.method = FitMethod::kPaper;
  const FitResult paper = FitFrame(*frame.rig, *frame.extractor, FrameViews(frame), PerturbedStart(frame), options);
  options.refraction = RefractionMethod::kPaper;
  const FitResult paper_refraction =
      FitFrame(*frame.rig, *frame.extractor, FrameViews(frame), PerturbedStart(frame), options);
  Report("fast, exact refraction", frame, fast);
  Report("paper method, exact refraction", frame, paper);
  Report("paper method, paper refraction", frame, paper_refraction);
  const double difference_mm =
      1e3 * (Eigen::Vector3d(fast.params.data()) - Eigen::Vector3d(paper.params.data())).norm();
  std::printf("[ figures ] fast vs paper (exact refraction): position difference %.3f mm\n", difference_mm);
  EXPECT_LT(difference_mm, 0.5);
  EXPECT_LT(std::abs(fast.params[PoseLayout::kYaw] - paper.params[PoseLayout::kYaw]), Radians(1.0));
  EXPECT_LT(std::abs(fast.params[PoseLayout::kPitch] - paper.params[PoseLayout::kPitch]), Radians(1.0));
  EXPECT_LT(Error(frame, paper.params).position_mm, 1.0);
}

// The reference's central differences of distances to the nearest contour
// sample, with the robust loss at its default scale (fit_frame.h: the paper
// method raises it to kQuantisationLossScalePx), recover the pose from the
// perturbed start.
TEST(FitFrame, PaperMethodWithTheDefaultRobustLoss) {
  const SyntheticFrame& frame = Frame();
  FitOptions options;
  options.method = FitMethod::kPaper;
  options.comparator.loss = RobustLoss::kCauchy;
  const FitResult result = FitFrame(*frame.rig, *frame.extractor, FrameViews(frame), PerturbedStart(frame), options);
  Report("paper method, default Cauchy", frame, result);
  EXPECT_LT(Error(frame, result.params).position_mm, 0.5);
}

TEST(FitFrame, SymmetricTermAndRobustLoss) {
  const SyntheticFrame& frame = Frame();
  FitOptions options;
  options.comparator.symmetric_weight = 1.0;
  options.comparator.loss = RobustLoss::kCauchy;
  options.comparator.loss_scale_px = 1.0;
  const FitResult result = FitFrame(*frame.rig, *frame.extractor, FrameViews(frame), PerturbedStart(frame), options);
  Report("exact refraction, symmetric term, Cauchy 1 px", frame, result);
  EXPECT_EQ(result.num_residuals, 2 * int(frame.observed[0].size() + frame.observed[1].size()));
  // Looser than without the term: in the top view a fin seen edge-on is a
  // thin spike of model contour that the binary mask does not show.
  const PoseError e = Error(frame, result.params);
  EXPECT_LT(e.position_mm, 0.5);
  EXPECT_LT(e.yaw_deg, 2.0);
  EXPECT_LT(e.pitch_deg, 2.0);
}

// Misclassified edge pixels: 30 % of the top view's contour points moved a
// whole pixel down the image, as where a segmentation loses a pale rim on one
// side and adds a blurred fringe on the other. The default robust loss
// (Cauchy at ¼ px, contour_residual.h) follows the edge that the other 70 %
// agree on; Cauchy's 95 %-efficiency constant for the ±½ px quantisation
// alone (0.688 px) is pulled towards the moved points.
TEST(FitFrame, DefaultRobustLossFollowsTheEdgeMostPointsAgreeOn) {
  const SyntheticFrame& frame = Frame();
  std::vector<std::vector<Eigen::Vector2d>> observed = frame.observed;
  for (size_t i = 0; i < observed[1].size(); ++i) {
    if (i % 10 < 3) observed[1][i].y() += 1.0;
  }
  const std::vector<ViewObservation> views = MakeViews(frame.cameras, observed);
  FitOptions options;
  options.comparator.loss = RobustLoss::kCauchy;
  const FitResult clean = FitFrame(*frame.rig, *frame.extractor, FrameViews(frame), PerturbedStart(frame), options);
  const FitResult by_default = FitFrame(*frame.rig, *frame.extractor, views, PerturbedStart(frame), options);
  options.comparator.loss_scale_px = kQuantisationLossScalePx;
  const FitResult by_quantisation = FitFrame(*frame.rig, *frame.extractor, views, PerturbedStart(frame), options);
  Report("clean contours, default Cauchy", frame, clean);
  Report("30 % of the top view 1 px off, default Cauchy", frame, by_default);
  Report("30 % of the top view 1 px off, Cauchy 0.688 px", frame, by_quantisation);
  const double clean_mm = Error(frame, clean.params).position_mm;
  const double default_mm = Error(frame, by_default.params).position_mm;
  const double quantisation_mm = Error(frame, by_quantisation.params).position_mm;
  EXPECT_LT(clean_mm, 0.5);
  EXPECT_LT(default_mm, clean_mm + 0.5 * (quantisation_mm - clean_mm));
}

// Brute force: the median distance from the model contour samples at
// `params` (both views, or only view `only_view` when >= 0; every
// MedianSampleStride-th) to the nearest of `observed`, pixels.
double BruteForceModelToObservedMedian(const SyntheticFrame& frame, const std::vector<double>& params,
                                       const std::vector<std::vector<Eigen::Vector2d>>& observed, int only_view = -1) {
  const FishRig& rig = *frame.rig;
  std::vector<Affine34<double>> skinning(rig.num_joints());
  std::vector<Eigen::Vector3d> vertices(rig.num_vertices());
  rig.SkinningMatrices(params.data(), skinning.data());
  rig.SkinVertices(skinning.data(), vertices.data());
  ContourWorkspace workspace;
  std::vector<double> distances;
  ContourOptions options;
  options.find_narrow_gaps = false;  // as the fits extract it
  for (size_t v = 0; v < frame.cameras.size(); ++v) {
    if (only_view >= 0 && int(v) != only_view) continue;
    ModelContour contour;
    frame.extractor->Extract(frame.cameras[v], vertices, options, &workspace, &contour);
    for (size_t i = 0; i < contour.samples.size(); i += MedianSampleStride(contour.samples.size())) {
      double nearest = std::numeric_limits<double>::infinity();
      for (const Eigen::Vector2d& q : observed[v]) nearest = std::min(nearest, (q - contour.samples[i].pixel).norm());
      distances.push_back(nearest);
    }
  }
  std::sort(distances.begin(), distances.end());
  return distances.empty() ? std::numeric_limits<double>::infinity() : distances[distances.size() / 2];
}

// The frame's observation, where the front view also observes every other
// point of a copy of the fish's contour 30 px higher, as of a mirror image at
// the water surface: an observed extra that the model does not explain.
std::vector<std::vector<Eigen::Vector2d>> WithACopyAboveInFront(const SyntheticFrame& frame) {
  std::vector<std::vector<Eigen::Vector2d>> observed = frame.observed;
  for (size_t i = 0; i < frame.observed[0].size(); i += 2) {
    observed[0].push_back(frame.observed[0][i] - Eigen::Vector2d(0.0, 30.0));
  }
  return observed;
}

TEST(FitFrame, ModelMedianStaysSmallWhenTheObservationHoldsMore) {
  const SyntheticFrame& frame = Frame();
  const std::vector<std::vector<Eigen::Vector2d>> observed = WithACopyAboveInFront(frame);
  FitOptions options;
  options.comparator.loss = RobustLoss::kCauchy;
  options.comparator.loss_scale_px = 1.0;
  const FitResult result =
      FitFrame(*frame.rig, *frame.extractor, MakeViews(frame.cameras, observed), PerturbedStart(frame), options);
  Report("front view with a partial copy 30 px up, Cauchy 1 px", frame, result);
  EXPECT_LT(Error(frame, result.params).position_mm, 0.5);
  EXPECT_LT(result.model_median_px, 0.5);
  EXPECT_NEAR(result.model_median_px, BruteForceModelToObservedMedian(frame, result.params, observed), 1e-6);

  // 8 mm along the tank most of the model contour lies off the observed one.
  std::vector<double> shifted = frame.params;
  shifted[PoseLayout::kX] += 0.008;
  ContourOptions contour_options;
  contour_options.find_narrow_gaps = false;  // as the fits and the brute force extract it
  ContourResidual residual({{frame.rig.get(), frame.extractor.get()}}, ComparatorOptions{}, contour_options,
                           Association::kPointToSegment);
  residual.SetViews(MakeViews(frame.cameras, observed));
  std::vector<double> residuals(residual.num_residuals());
  const double* params[] = {shifted.data()};
  ASSERT_TRUE(residual.Evaluate(params, residuals.data(), nullptr));
  const double median = residual.ModelToObservedMedian();
  EXPECT_NEAR(median, BruteForceModelToObservedMedian(frame, shifted, observed), 1e-6);
  EXPECT_GT(median, 3.0);
}

// The observed points that no model contour explains: WithACopyAboveInFront
// at the fish's true pose. Brute force: each point's
// distance to the nearest segment between consecutive samples of the
// model's outer contours, extracted on their own; the tolerance is a
// fraction of the contour's bounding box diagonal. Points within half a pixel of
// the tolerance are not compared (the brute force joins contours' ends).
TEST(ContourResidual, UnexplainedPointsAreTheObservedPointsFarFromEveryModelContour) {
  const SyntheticFrame& frame = Frame();
  const std::vector<std::vector<Eigen::Vector2d>> observed = WithACopyAboveInFront(frame);
  ContourOptions contour_options;
  contour_options.find_narrow_gaps = false;  // as the brute force extracts it
  ContourResidual residual({{frame.rig.get(), frame.extractor.get()}}, ComparatorOptions{}, contour_options,
                           Association::kPointToSegment);
  residual.SetViews(MakeViews(frame.cameras, observed));
  std::vector<double> residuals(residual.num_residuals());
  const double* params[] = {frame.params.data()};
  ASSERT_TRUE(residual.Evaluate(params, residuals.data(), nullptr));
  const double fraction = 0.05;
  const std::vector<std::vector<Eigen::Vector2d>> unexplained = residual.UnexplainedPoints(fraction);
  ASSERT_EQ(unexplained.size(), 2u);

  const FishRig& rig = *frame.rig;
  std::vector<Affine34<double>> skinning(rig.num_joints());
  std::vector<Eigen::Vector3d> vertices(rig.num_vertices());
  rig.SkinningMatrices(frame.params.data(), skinning.data());
  rig.SkinVertices(skinning.data(), vertices.data());
  ContourWorkspace workspace;
  int compared = 0;
  for (size_t v = 0; v < 2; ++v) {
    ModelContour contour;
    frame.extractor->Extract(frame.cameras[v], vertices, contour_options, &workspace, &contour);
    Eigen::AlignedBox2d extent;
    for (int i = 0; i < contour.num_outer_samples; ++i) extent.extend(contour.samples[size_t(i)].pixel);
    const double tolerance = fraction * extent.diagonal().norm();
    for (const Eigen::Vector2d& q : observed[v]) {
      double nearest = std::numeric_limits<double>::infinity();
      for (int i = 0; i + 1 < contour.num_outer_samples; ++i) {
        const Eigen::Vector2d a = contour.samples[size_t(i)].pixel, b = contour.samples[size_t(i) + 1].pixel;
        const double t = std::clamp((q - a).dot(b - a) / std::max((b - a).squaredNorm(), 1e-12), 0.0, 1.0);
        nearest = std::min(nearest, (q - (a + t * (b - a))).norm());
      }
      if (std::abs(nearest - tolerance) < 0.5) continue;
      const bool listed = std::find(unexplained[v].begin(), unexplained[v].end(), q) != unexplained[v].end();
      EXPECT_EQ(listed, nearest > tolerance) << "view " << v << ", point " << q.transpose() << ", " << nearest
                                             << " px from the contour, tolerance " << tolerance << " px";
      ++compared;
    }
  }
  EXPECT_GT(compared, int(0.9 * (observed[0].size() + observed[1].size())));
  // The copy is unexplained (but where it crosses the fish's own contour), the fish's own contour is not.
  EXPECT_GT(unexplained[0].size(), frame.observed[0].size() / 4);
  EXPECT_LT(unexplained[1].size(), frame.observed[1].size() / 100 + 1);
}

// Reference 4.8: the front view does not show the caudal fin (as a
// semi-transparent fin that the segmentation misses), the top view does.
// Fitting the whole model pulls the tail towards where the front view's
// silhouette ends; with the fin optional, the front view's tail end matches
// the body's own contour and the top view's fin the fin's.
TEST(FitFrame, OptionalFinThatOneViewDoesNotShow) {
  const SyntheticFrame& frame = Frame();
  FishModel without_fin = frame.model;
  for (MeshGroup& group : without_fin.groups) group.enabled = group.name != "caudal_fin";
  std::vector<std::vector<Eigen::Vector2d>> observed = frame.observed;
  observed[0] = RayTracedContours(frame.scene, without_fin, *frame.rig, frame.pose)[0];
  ASSERT_LT(observed[0].size(), frame.observed[0].size());

  FitOptions options;
  const FitResult whole =
      FitFrame(*frame.rig, *frame.extractor, MakeViews(frame.cameras, observed), PerturbedStart(frame), options);
  Report("front view without the caudal fin, whole model", frame, whole);
  options.optional_groups = {"caudal_fin"};
  const FitResult optional =
      FitFrame(*frame.rig, *frame.extractor, MakeViews(frame.cameras, observed), PerturbedStart(frame), options);
  Report("front view without the caudal fin, caudal fin optional", frame, optional);
  const PoseError e = Error(frame, optional.params);
  EXPECT_LT(e.position_mm, 0.5);
  EXPECT_LT(e.mean_joint_mm, Error(frame, whole.params).mean_joint_mm);
}

// The top view does not show the caudal fin: seen edge-on from above it is
// thinner than a pixel (as a segmentation of video loses a thin, translucent
// fin), so only the front view's foreshortening constrains the fin's joint.
// From a start with that joint turned by 50°, the bend prior brings the tail
// back to the ground truth; without it the fin stays turned.
TEST(FitFrame, BendPriorHoldsAJointThatTheViewsHardlyConstrain) {
  const SyntheticFrame& frame = Frame();
  FishModel without_fin = frame.model;
  for (MeshGroup& group : without_fin.groups) group.enabled = group.name != "caudal_fin";
  const std::vector<std::vector<Eigen::Vector2d>>& observed = frame.observed;
  ASSERT_EQ(RayTracedContours(frame.scene, without_fin, *frame.rig, frame.pose)[1], observed[1]);
  std::vector<double> start = PerturbedStart(frame);
  const int last_bend = PoseLayout::kBend + frame.rig->layout().num_bend - 1;
  start[last_bend] = frame.params[last_bend] + Radians(50.0);

  FitOptions options;
  const FitResult with_prior =
      FitFrame(*frame.rig, *frame.extractor, MakeViews(frame.cameras, observed), start, options);
  Report("top view without the caudal fin, bend prior", frame, with_prior);
  options.bend_prior_turn = 0.0;
  const FitResult without_prior =
      FitFrame(*frame.rig, *frame.extractor, MakeViews(frame.cameras, observed), start, options);
  Report("top view without the caudal fin, no bend prior", frame, without_prior);
  std::printf("[ figures ] last bend: truth %.2f deg, with the prior %.2f deg, without %.2f deg\n",
              Degrees(frame.params[last_bend]), Degrees(with_prior.params[last_bend]),
              Degrees(without_prior.params[last_bend]));
  const PoseError with = Error(frame, with_prior.params), without = Error(frame, without_prior.params);
  EXPECT_LT(with.position_mm, 0.5);
  EXPECT_LT(std::abs(with_prior.params[last_bend] - frame.params[last_bend]), Radians(5.0));
  EXPECT_GT(std::abs(without_prior.params[last_bend] - frame.params[last_bend]), Radians(10.0));
  EXPECT_LT(with.tail_tip_mm, 0.5 * without.tail_tip_mm);
}

// From the nominal start, the prior makes no error against the truth larger
// (by more than 0.02 mm).
TEST(FitFrame, BendPriorMakesTheNominalFitNoWorse) {
  const SyntheticFrame& frame = Frame();
  FitOptions options;
  const FitResult with_prior =
      FitFrame(*frame.rig, *frame.extractor, FrameViews(frame), PerturbedStart(frame), options);
  options.bend_prior_turn = 0.0;
  const FitResult without_prior =
      FitFrame(*frame.rig, *frame.extractor, FrameViews(frame), PerturbedStart(frame), options);
  const PoseError with = Error(frame, with_prior.params), without = Error(frame, without_prior.params);
  std::printf(
      "[ figures ] bend prior, nominal start: mean joint error %.4f mm with the prior, %.4f mm without; "
      "position %.4f / %.4f mm\n",
      with.mean_joint_mm, without.mean_joint_mm, with.position_mm, without.position_mm);
  EXPECT_LT(with.mean_joint_mm, without.mean_joint_mm + 0.02);
  EXPECT_LT(with.position_mm, without.position_mm + 0.02);
}

TEST(FitFrame, NoSilhouette) {
  const SyntheticFrame& frame = Frame();
  std::vector<ViewObservation> views = FrameViews(frame);
  for (ViewObservation& view : views) view.points.clear();
  const FitResult result = FitFrame(*frame.rig, *frame.extractor, views, frame.params);
  EXPECT_EQ(result.status, FitStatus::kNoSilhouette);
  EXPECT_EQ(result.params, frame.params);
}

// Two fish of the frame's model in the frame's scene: fish 1 is fish 0 moved
// 20 mm away from the front camera, 18 mm along the tank and 4 mm up, so that
// in the front view it is partly behind fish 0 (one merged blob; a third of
// either mask overlaps the other) and in the top view the two are apart.
// Masks are ray-traced (synth) for both meshes together and for each alone.
struct TwoFishFrame {
  std::array<std::vector<double>, 2> params;
  std::vector<std::vector<uint8_t>> together;              // [camera]: binary mask (0/255) of both fish
  std::array<std::vector<std::vector<uint8_t>>, 2> alone;  // [fish][camera]: of that fish alone
  std::vector<std::vector<Eigen::Vector2d>> observed;      // [camera]: contour points of `together`
  int width = 0, height = 0;
};

// Binary masks (0/255) of the meshes, per camera of the scene.
std::vector<std::vector<uint8_t>> RenderBinaryMasks(const Scene& scene, const std::vector<TriangleMesh>& meshes,
                                                    int* width, int* height) {
  MeshIntersector intersector;
  intersector.SetMeshes(meshes);
  std::vector<std::vector<uint8_t>> binary;
  for (const SceneCamera& camera : scene.cameras) {
    const RenderedMasks masks = RenderMasks(TankMedia(scene.tank), camera, intersector, MaskRenderOptions{});
    binary.emplace_back(masks.fish_id.size());
    for (size_t i = 0; i < masks.fish_id.size(); ++i) binary.back()[i] = masks.fish_id[i] != 0 ? 255 : 0;
    *width = masks.width;
    *height = masks.height;
  }
  return binary;
}

const TwoFishFrame& TwoFish() {
  static const TwoFishFrame* two = [] {
    const SyntheticFrame& frame = Frame();
    auto* t = new TwoFishFrame;
    std::array<FishPose, 2> poses = {frame.pose, frame.pose};
    poses[1].root_position += Eigen::Vector3d(0.018, 0.020, 0.004);
    std::array<TriangleMesh, 2> meshes;
    for (int f = 0; f < 2; ++f) {
      t->params[f] = frame.rig->layout().Pack(poses[f]);
      frame.rig->PoseVertices(poses[f], &meshes[f].vertices);
      for (const MeshGroup& group : frame.model.groups) {
        if (!group.enabled) continue;
        meshes[f].triangles.insert(meshes[f].triangles.end(), group.triangles.begin(), group.triangles.end());
      }
      t->alone[f] = RenderBinaryMasks(frame.scene, {meshes[f]}, &t->width, &t->height);
    }
    t->together = RenderBinaryMasks(frame.scene, {meshes[0], meshes[1]}, &t->width, &t->height);
    for (const std::vector<uint8_t>& mask : t->together) {
      t->observed.push_back(AllContourPoints(ExtractObservedContours(mask.data(), t->width, t->height)));
    }
    return t;
  }();
  return *two;
}

// Whether some pixel centre of the image within `radius` of p is on the mask
// (on = true) or off it (on = false).
bool SomePixelNear(const std::vector<uint8_t>& mask, int width, int height, const Eigen::Vector2d& p, double radius,
                   bool on) {
  const int v_end = std::min(height - 1, int(std::ceil(p.y() + radius)));
  const int u_end = std::min(width - 1, int(std::ceil(p.x() + radius)));
  for (int v = std::max(0, int(std::floor(p.y() - radius))); v <= v_end; ++v) {
    for (int u = std::max(0, int(std::floor(p.x() - radius))); u <= u_end; ++u) {
      if ((mask[size_t(v) * width + u] != 0) == on && (Eigen::Vector2d(u, v) - p).norm() <= radius) return true;
    }
  }
  return false;
}

double PositionErrorMm(const std::vector<double>& params, const std::vector<double>& truth) {
  return 1e3 * (Eigen::Vector3d(params.data()) - Eigen::Vector3d(truth.data())).norm();
}

// Starts a few mm and degrees off each fish's true pose.
std::vector<std::vector<double>> TwoFishStarts(const TwoFishFrame& two) {
  std::vector<std::vector<double>> starts(two.params.begin(), two.params.end());
  const double offsets[2][5] = {{0.002, -0.0015, 0.0015, 5.0, -4.0}, {-0.0015, 0.002, -0.001, -5.0, 3.0}};
  for (int f = 0; f < 2; ++f) {
    for (int i = 0; i < 3; ++i) starts[f][PoseLayout::kX + i] += offsets[f][i];
    starts[f][PoseLayout::kYaw] += Radians(offsets[f][3]);
    starts[f][PoseLayout::kPitch] += Radians(offsets[f][4]);
  }
  return starts;
}

// The merged blob of the front view and the two blobs of the top view:
// fitting both fish jointly recovers both poses, also with the symmetric term
// (whose model points must skip the contour inside the other fish: with
// nothing hidden, fish 0 ended 0.50 mm off). Control: either fish fitted
// alone to the same points (no robust loss) is pulled towards the other's.
TEST(FitJointly, RecoversTwoFishThatMergeInOneView) {
  const SyntheticFrame& frame = Frame();
  const TwoFishFrame& two = TwoFish();
  ASSERT_EQ(ExtractObservedContours(two.together[0].data(), two.width, two.height).size(), 1u);
  ASSERT_EQ(ExtractObservedContours(two.together[1].data(), two.width, two.height).size(), 2u);
  const std::vector<ViewObservation> views = MakeViews(frame.cameras, two.observed);
  const std::vector<std::vector<double>> starts = TwoFishStarts(two);
  FitOptions options;
  FrameFitter fitter(*frame.rig, *frame.extractor, options, 2);
  EXPECT_EQ(fitter.num_fish(), 2);
  const std::vector<FitResult> joint = fitter.FitJointly(views, starts);
  ASSERT_EQ(joint.size(), 2u);
  FitOptions symmetric_options;
  symmetric_options.comparator.symmetric_weight = 1.0;
  symmetric_options.comparator.loss = RobustLoss::kCauchy;
  symmetric_options.comparator.loss_scale_px = 1.0;
  const std::vector<FitResult> symmetric =
      FrameFitter(*frame.rig, *frame.extractor, symmetric_options, 2).FitJointly(views, starts);
  for (int f = 0; f < 2; ++f) {
    const FitResult alone = FitFrame(*frame.rig, *frame.extractor, views, starts[f], options);
    const double joint_mm = PositionErrorMm(joint[f].params, two.params[f]);
    const double symmetric_mm = PositionErrorMm(symmetric[f].params, two.params[f]);
    const double alone_mm = PositionErrorMm(alone.params, two.params[f]);
    const double yaw_deg = Degrees(std::abs(joint[f].params[PoseLayout::kYaw] - two.params[f][PoseLayout::kYaw]));
    std::printf(
        "[ figures ] two fish, fish %d: jointly %.3f mm (yaw %.2f deg; %s), with the symmetric term %.3f mm; "
        "alone %.2f mm (%s)\n",
        f, joint_mm, yaw_deg, joint[f].BriefReport().c_str(), symmetric_mm, alone_mm, alone.BriefReport().c_str());
    EXPECT_EQ(joint[f].status, FitStatus::kConverged);
    EXPECT_LT(joint_mm, 0.2);
    EXPECT_LT(yaw_deg, 2.0);
    EXPECT_LT(symmetric_mm, 0.35);
    EXPECT_GT(alone_mm, 5.0);
    EXPECT_GT(alone_mm, 20.0 * joint_mm);
    EXPECT_GT(joint[f].position_covariance.trace(), 0.0);
  }
  EXPECT_LT(joint[0].rms_px, 0.5);
  EXPECT_LT(joint[0].model_median_px, 0.5);
  // One solve: the fish share its figures.
  EXPECT_EQ(joint[0].iterations, joint[1].iterations);
  EXPECT_EQ(joint[0].final_cost, joint[1].final_cost);
  EXPECT_EQ(joint[0].model_median_px, joint[1].model_median_px);
}

// Two fish of different shapes, merged in the front view as in TwoFish:
// fish 1 is an individual of the template (body 20 % higher and 15 % narrower,
// fins 25 % larger), and the masks are ray-traced from each fish's own mesh.
// A fitter given each fish's own model recovers both poses and explains the
// silhouettes; control: the template for both leaves fish 1's contour
// unexplained.
TEST(FitJointly, EachFishWithItsOwnModel) {
  const SyntheticFrame& frame = Frame();
  const TwoFishFrame& two = TwoFish();
  FishShape shape = FishShape::Identity(frame.model);
  for (int k = 0; k < kShapeStations; ++k) {
    shape.height[size_t(k)] = 1.2;
    shape.width[size_t(k)] = 0.85;
  }
  for (double& fin : shape.fins) fin = 1.25;
  const FishModel individual = ApplyShape(frame.model, shape);
  RigOptions rig_options;
  rig_options.num_bend = frame.rig->layout().num_bend;
  const FishRig individual_rig(individual, rig_options);
  const ContourExtractor individual_extractor(individual);
  std::array<TriangleMesh, 2> meshes;
  frame.rig->PoseVertices(frame.rig->layout().Unpack(two.params[0]), &meshes[0].vertices);
  individual_rig.PoseVertices(individual_rig.layout().Unpack(two.params[1]), &meshes[1].vertices);
  for (int f = 0; f < 2; ++f) {
    for (const MeshGroup& group : (f == 0 ? frame.model : individual).groups) {
      if (group.enabled)
        meshes[f].triangles.insert(meshes[f].triangles.end(), group.triangles.begin(), group.triangles.end());
    }
  }
  int width = 0, height = 0;
  std::vector<std::vector<Eigen::Vector2d>> observed;
  for (const std::vector<uint8_t>& mask : RenderBinaryMasks(frame.scene, {meshes[0], meshes[1]}, &width, &height)) {
    observed.push_back(AllContourPoints(ExtractObservedContours(mask.data(), width, height)));
  }
  const std::vector<ViewObservation> views = MakeViews(frame.cameras, observed);
  const std::vector<std::vector<double>> starts = TwoFishStarts(two);
  const FitOptions options;
  FrameFitter own({{frame.rig.get(), frame.extractor.get()}, {&individual_rig, &individual_extractor}}, options);
  EXPECT_EQ(own.num_fish(), 2);
  EXPECT_EQ(&own.rig(), frame.rig.get());
  const std::vector<FitResult> fits = own.FitJointly(views, starts);
  const std::vector<FitResult> template_fits =
      FrameFitter(*frame.rig, *frame.extractor, options, 2).FitJointly(views, starts);
  for (int f = 0; f < 2; ++f) {
    std::printf(
        "[ figures ] two fish of different shapes, fish %d: own models %.3f mm, the template for both %.3f mm\n", f,
        PositionErrorMm(fits[f].params, two.params[f]), PositionErrorMm(template_fits[f].params, two.params[f]));
    EXPECT_EQ(fits[f].status, FitStatus::kConverged);
    EXPECT_LT(PositionErrorMm(fits[f].params, two.params[f]), 0.2);
    EXPECT_LT(Degrees(std::abs(fits[f].params[PoseLayout::kYaw] - two.params[f][PoseLayout::kYaw])), 2.0);
  }
  std::printf("[ figures ] rms: own models %.3f px, the template for both %.3f px\n", fits[0].rms_px,
              template_fits[0].rms_px);
  EXPECT_LT(fits[0].model_median_px, 0.5);
  EXPECT_LT(fits[0].rms_px, 0.5);
  EXPECT_GT(template_fits[0].rms_px, 2.0 * fits[0].rms_px);
  EXPECT_GT(PositionErrorMm(template_fits[1].params, two.params[1]),
            4.0 * PositionErrorMm(fits[1].params, two.params[1]));
}

// A fitter of fish with their own models needs one layout and chain.
TEST(FitJointly, ModelsOfAnotherLayoutThrow) {
  const SyntheticFrame& frame = Frame();
  RigOptions fewer;
  fewer.num_bend = 1;
  const FishRig other(frame.model, fewer);
  EXPECT_THROW(FrameFitter({{frame.rig.get(), frame.extractor.get()}, {&other, frame.extractor.get()}}, FitOptions{}),
               fishmocap::Error);
  EXPECT_THROW(FrameFitter(std::vector<FishModelRef>{}, FitOptions{}), fishmocap::Error);
  EXPECT_THROW(FrameFitter({{frame.rig.get(), nullptr}}, FitOptions{}), fishmocap::Error);
}

// At the true poses every observed point of the merged blob lies on the outer
// contour of the union of the two fish's silhouettes, which is what the
// comparator of two fish matches: the contour samples of each fish inside the
// other's silhouette are hidden. Checked against the ray-traced mask of each
// fish alone; one fish alone leaves the other's points unexplained.
TEST(ContourResidual, SeveralFishCompareTheOuterContourOfTheirUnion) {
  const SyntheticFrame& frame = Frame();
  const TwoFishFrame& two = TwoFish();
  const std::vector<ViewObservation> views = MakeViews(frame.cameras, two.observed);
  const FishModelRef fish{frame.rig.get(), frame.extractor.get()};
  ComparatorOptions comparator;
  comparator.symmetric_weight = 1.0;
  ContourResidual joint({fish, fish}, comparator, ContourOptions{}, Association::kPointToSegment);
  ContourResidual single({fish}, ComparatorOptions{}, ContourOptions{}, Association::kPointToSegment);
  joint.SetViews(views);
  single.SetViews(views);
  std::vector<double> r(joint.num_residuals()), r_single(single.num_residuals());
  const double* truth[] = {two.params[0].data(), two.params[1].data()};
  ASSERT_TRUE(joint.Evaluate(truth, r.data(), nullptr));
  ASSERT_TRUE(single.Evaluate(truth, r_single.data(), nullptr));
  // A point of fish f's contour deep inside the other fish: every pixel
  // centre within `radius` (1 px for a sample) of it is on that fish's mask.
  const auto hidden_by_other = [&](int view, int f, const Eigen::Vector2d& p, double radius = 1.0) {
    return !SomePixelNear(two.alone[1 - f][size_t(view)], two.width, two.height, p, radius, false);
  };
  // A match is on a segment with at least one shown sample, so its point is
  // at most one sample spacing (1 px) inside the other fish.
  const auto match_hidden = [&](int view, const PointMatch& match) {
    const ModelContour& contour = joint.contour(view, match.fish);
    const Eigen::Vector2d& a = contour.samples[size_t(match.sample_a)].pixel;
    const Eigen::Vector2d& b = contour.samples[size_t(match.sample_b)].pixel;
    return (hidden_by_other(view, match.fish, a) && hidden_by_other(view, match.fish, b)) ||
           hidden_by_other(view, match.fish, (1.0 - match.lambda) * a + match.lambda * b, 2.0);
  };
  int row = 0, single_row = 0;
  for (int v = 0; v < 2; ++v) {
    const int n = int(two.observed[v].size());
    double worst = 0.0, worst_symmetric = 0.0, nearest_other_single = std::numeric_limits<double>::infinity();
    int other_points = 0, matched_hidden = 0, hidden_samples[2] = {0, 0};
    for (int i = 0; i < n; ++i, ++row, ++single_row) {
      worst = std::max(worst, std::abs(r[size_t(row)]));
      // Points of fish 1's part of the blob, 3 px or more from fish 0's mask.
      if (!SomePixelNear(two.alone[0][size_t(v)], two.width, two.height, two.observed[v][size_t(i)], 3.0, true)) {
        ++other_points;
        nearest_other_single = std::min(nearest_other_single, std::abs(r_single[size_t(single_row)]));
      }
      matched_hidden += match_hidden(v, joint.match(v, i));
    }
    // The symmetric term's model points: only on the union's outer contour.
    for (int k = 0; k < n; ++k, ++row) {
      worst_symmetric = std::max(worst_symmetric, std::abs(r[size_t(row)]));
      matched_hidden += match_hidden(v, joint.symmetric_match(v, k));
    }
    for (int f = 0; f < 2; ++f) {
      for (const ContourSample& sample : joint.contour(v, f).samples) {
        hidden_samples[f] += hidden_by_other(v, f, sample.pixel);
      }
    }
    std::printf(
        "[ figures ] two fish at the truth, view %d: %d points, worst residual %.3f px (symmetric %.3f px); "
        "samples inside the other fish %d, %d; of the %d points of fish 1 only, one fish's nearest residual "
        "%.2f px\n",
        v, n, worst, worst_symmetric, hidden_samples[0], hidden_samples[1], other_points, nearest_other_single);
    EXPECT_LT(worst, 0.75) << "view " << v;
    EXPECT_EQ(matched_hidden, 0) << "view " << v;
    EXPECT_GT(other_points, 50) << "view " << v;
    EXPECT_GT(nearest_other_single, 2.0) << "view " << v;
    // Not in the top view: there thin fins seen edge-on make spikes of model
    // contour that the mask does not show (FitFrame.SymmetricTermAndRobustLoss).
    if (v == 0) {
      EXPECT_LT(worst_symmetric, 1.5);
      EXPECT_GT(hidden_samples[0], 20);
      EXPECT_GT(hidden_samples[1], 20);
    }
  }
  // The reference's association, to the nearest sample of either fish (front view).
  ContourResidual samples({fish, fish}, ComparatorOptions{}, ContourOptions{}, Association::kBruteForcePointToSample);
  samples.SetViews(views);
  std::vector<double> r_samples(samples.num_residuals());
  ASSERT_TRUE(samples.Evaluate(truth, r_samples.data(), nullptr));
  double worst_sample = 0.0;
  int sample_matched_hidden = 0;
  for (int i = 0; i < int(two.observed[0].size()); ++i) {
    const PointMatch& match = samples.match(0, i);
    const Eigen::Vector2d& sample = samples.contour(0, match.fish).samples[size_t(match.sample_a)].pixel;
    worst_sample = std::max(worst_sample, std::abs(r_samples[size_t(i)]));
    sample_matched_hidden += hidden_by_other(0, match.fish, sample);
  }
  std::printf("[ figures ] two fish at the truth, nearest samples: worst distance %.3f px, %d matched hidden\n",
              worst_sample, sample_matched_hidden);
  EXPECT_LT(worst_sample, 1.0);
  EXPECT_EQ(sample_matched_hidden, 0);

  // The model median over the samples that are not hidden, by brute force (a
  // sample counts as hidden when its nearest pixel is on the other fish's
  // mask), and over all samples: both views, then the front view alone (the
  // top view left out of the median), where a quarter of the samples are hidden.
  const auto median = [](std::vector<double> values) {
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    return values[values.size() / 2];
  };
  for (const int num_views : {2, 1}) {
    std::vector<double> shown, all;
    for (int v = 0; v < num_views; ++v) {
      for (int f = 0; f < 2; ++f) {
        const ModelContour& contour = joint.contour(v, f);
        for (size_t s = 0; s < contour.samples.size(); s += MedianSampleStride(contour.samples.size())) {
          const Eigen::Vector2d& p = contour.samples[s].pixel;
          double nearest = std::numeric_limits<double>::infinity();
          for (const Eigen::Vector2d& q : two.observed[size_t(v)]) nearest = std::min(nearest, (q - p).norm());
          all.push_back(nearest);
          const size_t pixel = size_t(std::lround(p.y())) * two.width + size_t(std::lround(p.x()));
          if (two.alone[1 - f][size_t(v)][pixel] == 0) shown.push_back(nearest);
        }
      }
    }
    std::vector<ViewObservation> counted = views;
    counted[1].in_model_median = num_views == 2;
    joint.SetViews(counted);
    ASSERT_TRUE(joint.Evaluate(truth, r.data(), nullptr));
    const double model_median = joint.ModelToObservedMedian();
    std::printf(
        "[ figures ] two fish at the truth, %s: model median %.3f px (brute force over the shown samples "
        "%.3f px, over all %.3f px)\n",
        num_views == 2 ? "both views" : "front view", model_median, median(shown), median(all));
    EXPECT_LT(model_median, 1.0);
    EXPECT_NEAR(model_median, median(shown), 0.01);
  }
}

// The rms of the contour residuals alone (no loss, no prior) at params, with
// the model contour extracted as the fit extracts it.
double ContourRmsPx(const SyntheticFrame& frame, const std::vector<double>& params) {
  ContourOptions contour_options;
  contour_options.find_narrow_gaps = false;
  ContourResidual residual({{frame.rig.get(), frame.extractor.get()}}, ComparatorOptions{}, contour_options,
                           Association::kPointToSegment);
  residual.SetViews(FrameViews(frame));
  std::vector<double> r(residual.num_residuals());
  const double* blocks[] = {params.data()};
  EXPECT_TRUE(residual.Evaluate(blocks, r.data(), nullptr));
  double sum = 0.0;
  for (double x : r) sum += x * x;
  return std::sqrt(sum / r.size());
}

// start_sigmas: a prior (p − start) / σ on every free parameter. With σ of a
// micrometre and a microradian the fit stays at the start; with σ = 1000 the
// prior is negligible and FitJointly ends where Fit does; with σ = 0.2 mm on
// the position it is held part of the way. A tiny σ of one parameter holds
// that one only. The cost holds the prior, rms_px does not; the position
// covariance takes it in.
TEST(FitJointly, StartSigmas) {
  const SyntheticFrame& frame = Frame();
  const std::vector<ViewObservation> views = FrameViews(frame);
  const std::vector<double> start = PerturbedStart(frame);
  const size_t size = size_t(frame.rig->layout().Size());
  const int num_bend = frame.rig->layout().num_bend;
  std::vector<size_t> free = {0, 1, 2, PoseLayout::kYaw, PoseLayout::kPitch};  // FitOptions{}
  for (int k = 0; k < num_bend; ++k) free.push_back(size_t(PoseLayout::kBend + k));
  FrameFitter fitter(*frame.rig, *frame.extractor, FitOptions{});
  const auto fit = [&](const std::vector<double>& sigmas) {
    return fitter.FitJointly(views, {start}, {sigmas}).front();
  };
  const auto moved = [&](const FitResult& result, size_t i) { return std::abs(result.params[i] - start[i]); };
  // ½ (Σ r² + Σ (b K / bend_prior_turn)² + (pitch / pitch_prior)² + Σ ((p − start) / σ)²), pixels².
  const auto expected_cost = [&](const FitResult& result, const std::vector<double>& sigmas) {
    const double rms = ContourRmsPx(frame, result.params);
    double cost = rms * rms * result.num_residuals;
    for (int k = 0; k < num_bend; ++k) {
      cost += std::pow(result.params[size_t(PoseLayout::kBend + k)] * num_bend / FitOptions{}.bend_prior_turn, 2);
    }
    cost += std::pow(result.params[size_t(PoseLayout::kPitch)] / FitOptions{}.pitch_prior, 2);
    for (const size_t i : free) cost += std::pow(moved(result, i) / sigmas[i], 2);
    return 0.5 * cost;
  };

  const FitResult plain = fitter.Fit(views, start);
  const FitResult tight = fit(std::vector<double>(size, 1e-6));
  const FitResult loose = fit(std::vector<double>(size, 1e3));
  std::vector<double> position_sigmas(size, 1e3);
  for (int i = 0; i < 3; ++i) position_sigmas[size_t(i)] = 2e-4;
  const FitResult held = fit(position_sigmas);
  double tight_mm = 0.0, tight_rad = 0.0, loose_difference = 0.0;
  for (size_t i = 0; i < size; ++i) {
    if (i < 3) tight_mm = std::max(tight_mm, 1e3 * moved(tight, i));
    if (i >= 3) tight_rad = std::max(tight_rad, moved(tight, i));
    loose_difference = std::max(loose_difference, std::abs(loose.params[i] - plain.params[i]));
  }
  const double tight_rms = ContourRmsPx(frame, tight.params), held_rms = ContourRmsPx(frame, held.params);
  // (JᵀJ / (σ² τ) + PᵀP)⁻¹ with the prior's PᵀP, 1 / (1 µm)² per
  // coordinate, far above the contours' information: the prior's own
  // variance, 3 (1 µm)² over the three coordinates.
  const double prior_variance_mm2 = 3.0 * 1e-6;
  const double plain_mm = PositionErrorMm(plain.params, start), held_mm = PositionErrorMm(held.params, start);
  std::printf(
      "[ figures ] start sigmas: 1e-6 moves the start by %.1e mm and %.1e rad at most (the plain fit %.3f "
      "mm), rms %.3f px, position variance %.3e mm² (3 (1 µm)² = %.3e mm²); 1e3 ends %.1e (SI) from Fit "
      "at most; 0.2 mm on the position moves it %.3f mm, rms %.4f px, cost %.3f px² (expected %.3f px²)\n",
      tight_mm, tight_rad, plain_mm, tight.rms_px, tight.position_covariance.trace(), prior_variance_mm2,
      loose_difference, held_mm, held.rms_px, held.final_cost, expected_cost(held, position_sigmas));
  EXPECT_GT(plain_mm, 2.0);
  EXPECT_LT(tight_mm, 1e-3);
  EXPECT_LT(tight_rad, 1e-4);
  EXPECT_NEAR(tight.rms_px, tight_rms, 1e-3 * tight_rms);
  EXPECT_GT(tight.rms_px, 3.0 * plain.rms_px);
  EXPECT_LT(tight.position_covariance.trace(), prior_variance_mm2);
  EXPECT_GT(tight.position_covariance.trace(), 0.8 * prior_variance_mm2);
  EXPECT_LT(loose_difference, 1e-6);
  EXPECT_NEAR(loose.rms_px, plain.rms_px, 1e-4);
  EXPECT_LT(held_mm, 0.9 * plain_mm);
  EXPECT_GT(held_mm, 0.1 * plain_mm);
  EXPECT_NEAR(held.rms_px, held_rms, 1e-3 * held_rms);
  EXPECT_NEAR(held.final_cost, expected_cost(held, position_sigmas), 1e-3 * held.final_cost);

  // x alone, yaw alone, then the second bend value alone (past the roll,
  // which is not free: sigmas are indexed by parameter, not by free entry).
  for (const size_t one : {size_t(PoseLayout::kX), size_t(PoseLayout::kYaw), size_t(PoseLayout::kBend + 1)}) {
    std::vector<double> sigmas(size, 1e3);
    sigmas[one] = 1e-6;
    const FitResult result = fit(sigmas);
    const size_t other = one == PoseLayout::kX ? PoseLayout::kYaw : PoseLayout::kX;
    const double start_error = std::abs(frame.params[other] - start[other]);
    std::printf(
        "[ figures ] start sigma 1e-6 on parameter %zu only: it moved %.1e (%.1e in the plain fit), "
        "parameter %zu %.2e (start off by %.2e)\n",
        one, moved(result, one), moved(plain, one), other, moved(result, other), start_error);
    EXPECT_LT(moved(result, one), 1e-5);
    EXPECT_GT(moved(plain, one), 1e-3);
    EXPECT_GT(moved(result, other), 0.5 * start_error);
  }
}

TEST(FitJointly, InvalidArgumentsThrow) {
  const SyntheticFrame& frame = Frame();
  const std::vector<ViewObservation> views = FrameViews(frame);
  const size_t size = size_t(frame.rig->layout().Size());
  FrameFitter fitter(*frame.rig, *frame.extractor, FitOptions{});
  const std::vector<double> good(size, 0.01);
  for (const std::vector<double>& sigmas :
       {std::vector<double>(size, 0.0), std::vector<double>(size - 1, 0.01), std::vector<double>(size + 1, 0.01)}) {
    EXPECT_THROW(fitter.FitJointly(views, {frame.params}, {sigmas}), fishmocap::Error);
  }
  std::vector<double> bad = good;
  bad[PoseLayout::kYaw] = -0.01;
  EXPECT_THROW(fitter.FitJointly(views, {frame.params}, {bad}), fishmocap::Error);
  bad[PoseLayout::kYaw] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(fitter.FitJointly(views, {frame.params}, {bad}), fishmocap::Error);
  bad[PoseLayout::kYaw] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fitter.FitJointly(views, {frame.params}, {bad}), fishmocap::Error);
  EXPECT_THROW(fitter.FitJointly(views, {frame.params}, {good, good}), fishmocap::Error);  // two for one fish
  EXPECT_THROW(fitter.FitJointly(views, {frame.params, frame.params}), fishmocap::Error);  // two starts
  EXPECT_NO_THROW(fitter.FitJointly(views, {frame.params}, {good}));
  FrameFitter pair(*frame.rig, *frame.extractor, FitOptions{}, 2);
  EXPECT_THROW(pair.Fit(views, frame.params), fishmocap::Error);
  EXPECT_THROW(pair.FitJointly(views, {frame.params}), fishmocap::Error);
  EXPECT_THROW(pair.FitJointly(views, {frame.params, frame.params}, {good}), fishmocap::Error);
  EXPECT_THROW(FrameFitter(*frame.rig, *frame.extractor, FitOptions{}, 0), fishmocap::Error);
}

// ViewObservation::in_model_median: a view left out does not count in
// ModelToObservedMedian however wrong its points are (the top view's shifted
// 20 px), and it does not change the residuals; counted, it raises the median.
TEST(ContourResidual, ViewLeftOutOfTheModelMedian) {
  const SyntheticFrame& frame = Frame();
  std::vector<std::vector<Eigen::Vector2d>> garbage = frame.observed;
  for (Eigen::Vector2d& q : garbage[1]) q += Eigen::Vector2d(20.0, 0.0);
  ContourOptions contour_options;
  contour_options.find_narrow_gaps = false;  // as BruteForceModelToObservedMedian extracts it
  ContourResidual residual({{frame.rig.get(), frame.extractor.get()}}, ComparatorOptions{}, contour_options,
                           Association::kPointToSegment);
  const double* params[] = {frame.params.data()};
  const auto evaluate = [&](const std::vector<std::vector<Eigen::Vector2d>>& observed, bool top_counted,
                            std::vector<double>* residuals) {
    std::vector<ViewObservation> views = MakeViews(frame.cameras, observed);
    views[1].in_model_median = top_counted;
    residual.SetViews(views);
    residuals->resize(residual.num_residuals());
    EXPECT_TRUE(residual.Evaluate(params, residuals->data(), nullptr));
    return residual.ModelToObservedMedian();
  };
  std::vector<double> clean_r, left_out_r, counted_r;
  const double clean = evaluate(frame.observed, false, &clean_r);
  const double left_out = evaluate(garbage, false, &left_out_r);
  const double counted = evaluate(garbage, true, &counted_r);
  const double front_only = BruteForceModelToObservedMedian(frame, frame.params, frame.observed, 0);
  std::printf(
      "[ figures ] model median: top view left out %.3f px (clean) / %.3f px (shifted), brute force over the "
      "front view %.3f px; shifted top view counted %.3f px\n",
      clean, left_out, front_only, counted);
  EXPECT_EQ(left_out, clean);
  EXPECT_NEAR(left_out, front_only, 1e-9);
  EXPECT_NEAR(counted, BruteForceModelToObservedMedian(frame, frame.params, garbage), 1e-9);
  EXPECT_GT(counted, left_out + 2.0);
  EXPECT_EQ(left_out_r, counted_r);
  // Every view left out: no samples.
  std::vector<ViewObservation> views = FrameViews(frame);
  for (ViewObservation& view : views) view.in_model_median = false;
  residual.SetViews(views);
  ASSERT_TRUE(residual.Evaluate(params, clean_r.data(), nullptr));
  EXPECT_EQ(residual.ModelToObservedMedian(), std::numeric_limits<double>::infinity());
}

TEST(FitOptions, InvalidOptionsThrow) {
  FitOptions options;
  options.refraction = RefractionMethod::kPaper;
  EXPECT_THROW(options.Check(), fishmocap::Error);
  options = FitOptions{};
  options.max_iterations = 0;
  EXPECT_THROW(options.Check(), fishmocap::Error);
  options = FitOptions{};
  options.comparator.loss_scale_px = -1.0;
  EXPECT_THROW(options.Check(), fishmocap::Error);
  options = FitOptions{};
  options.bend_prior_turn = -0.1;
  EXPECT_THROW(options.Check(), fishmocap::Error);
  options = FitOptions{};
  options.optional_groups = {"caudal_fin"};
  EXPECT_NO_THROW(options.Check());
  options.comparator.symmetric_weight = 1.0;
  EXPECT_THROW(options.Check(), fishmocap::Error);
}

// The residual of one observed point with its association (segment, λ, n)
// held fixed, recomputed independently: re-skin the model, re-project the two
// 3-D sample points exactly.
double FixedAssociationResidual(const SyntheticFrame& frame, int view, const Eigen::Vector2d& q,
                                const PointMatch& match, const ModelContour& contour,
                                const std::vector<double>& params) {
  std::vector<Eigen::Vector3d> vertices;
  frame.rig->PoseVertices(frame.rig->layout().Unpack(params), &vertices);
  auto pixel = [&](int s) {
    const ContourSample& sample = contour.samples[s];
    const Eigen::Vector3d point = (1.0 - sample.t) * vertices[sample.vertex_a] + sample.t * vertices[sample.vertex_b];
    Eigen::Vector2d result;
    EXPECT_EQ(frame.cameras[view].Project(point, RefractionMethod::kExact, &result), Visibility::kOk);
    return result;
  };
  const Eigen::Vector2d nearest = (1.0 - match.lambda) * pixel(match.sample_a) + match.lambda * pixel(match.sample_b);
  return match.normal.dot(q - nearest);
}

// Checks every 7th row of the residual's Jacobian against central
// differences of the fixed-association residual; returns the number of
// entries checked and prints the worst relative error.
int CheckJacobian(const SyntheticFrame& frame, const ComparatorOptions& comparator, const char* name,
                  int num_threads = 1) {
  ContourResidual residual({FishModelRef{frame.rig.get(), frame.extractor.get()}}, comparator, ContourOptions{},
                           Association::kPointToSegment, num_threads);
  residual.SetViews(FrameViews(frame));
  // Away from the ground truth, so that residuals are not all near zero.
  std::vector<double> params = frame.params;
  params[PoseLayout::kX] += 0.0004;
  params[PoseLayout::kYaw] += Radians(2.0);
  params[PoseLayout::kBend + 1] += 0.05;
  const int num_params = residual.num_params(0);
  const int num_residuals = residual.num_residuals();
  std::vector<double> residuals(num_residuals), jacobian(size_t(num_residuals) * num_params);
  const double* parameter_blocks[] = {params.data()};
  double* jacobian_blocks[] = {jacobian.data()};
  EXPECT_TRUE(residual.Evaluate(parameter_blocks, residuals.data(), jacobian_blocks));
  const bool symmetric = comparator.symmetric_weight > 0.0;
  const double sqrt_weight = std::sqrt(comparator.symmetric_weight);
  int checked = 0;
  double worst = 0.0;
  int row = 0;
  for (int v = 0; v < residual.num_views(); ++v) {
    const int num_points = int(frame.observed[v].size());
    for (int i = 0; i < num_points * (symmetric ? 2 : 1); ++i, ++row) {
      if (i % 7 != 0) continue;  // a spread subset keeps the test fast
      // Observed to model: n · (q − p); model to observed: n · (p − q).
      const bool model_to_observed = i >= num_points;
      const PointMatch& match = model_to_observed ? residual.symmetric_match(v, i - num_points) : residual.match(v, i);
      const double factor = model_to_observed ? -sqrt_weight : 1.0;
      const Eigen::Vector2d& q = frame.observed[v][model_to_observed ? match.observed : i];
      const ModelContour& contour = residual.contour(v, match.fish);
      EXPECT_NEAR(factor * FixedAssociationResidual(frame, v, q, match, contour, params), residuals[row], 1e-6);
      for (int p = 0; p < num_params; ++p) {
        const double step = 1e-6;  // metres, radians or unitless scale
        std::vector<double> plus = params, minus = params;
        plus[p] += step;
        minus[p] -= step;
        const double numeric = factor *
                               (FixedAssociationResidual(frame, v, q, match, contour, plus) -
                                FixedAssociationResidual(frame, v, q, match, contour, minus)) /
                               (2.0 * step);
        const double analytic = jacobian[size_t(row) * num_params + p];
        const double tolerance = 1e-4 * std::max(1.0, std::abs(numeric)) + (p < 3 ? 1e-2 : 1e-5);
        EXPECT_NEAR(analytic, numeric, tolerance) << name << " view " << v << " row " << i << " param " << p;
        worst = std::max(worst, std::abs(analytic - numeric) / std::max(1.0, std::abs(numeric)));
        ++checked;
      }
    }
  }
  std::printf("[ figures ] %s Jacobian vs central differences: %d entries, worst relative error %.2e\n", name, checked,
              worst);
  return checked;
}

TEST(ContourResidual, JacobianMatchesCentralDifferences) {
  EXPECT_GT(CheckJacobian(Frame(), ComparatorOptions{}, "residual"), 100);
}

// JacobianForRigs: the residuals of a three-bend rig, differentiated by the
// joint bends of the rig that bends every joint on its own (the fixture's),
// against central differences of the same residuals posed by that rig.
TEST(ContourResidual, JacobianForAnotherRigMatchesCentralDifferences) {
  const SyntheticFrame& frame = Frame();
  RigOptions three_bends;
  three_bends.num_bend = 3;
  const FishRig fit_rig(frame.model, three_bends);
  ContourResidual residual({FishModelRef{&fit_rig, frame.extractor.get()}}, ComparatorOptions{}, ContourOptions{},
                           Association::kPointToSegment);
  residual.SetViews(FrameViews(frame));
  FishPose pose = frame.pose;
  pose.bend = {0.2, -0.1, 0.3};
  pose.yaw += Radians(2.0);
  const std::vector<double> params = fit_rig.layout().Pack(pose);
  const int num_residuals = residual.num_residuals();
  std::vector<double> residuals(static_cast<size_t>(num_residuals));
  const double* parameter_blocks[] = {params.data()};
  ASSERT_TRUE(residual.Evaluate(parameter_blocks, residuals.data(), nullptr));

  FishPose joint_pose = pose;
  const Eigen::VectorXd joint_bends = fit_rig.bend_profile() * Eigen::Vector3d(pose.bend.data());
  joint_pose.bend.assign(joint_bends.data(), joint_bends.data() + joint_bends.size());
  const std::vector<double> joint_params = frame.rig->layout().Pack(joint_pose);
  const int num_params = frame.rig->layout().Size();
  std::vector<int> bends;
  for (int k = 0; k < frame.rig->layout().num_bend; ++k) bends.push_back(PoseLayout::kBend + k);
  std::vector<double> jacobian(size_t(num_residuals) * size_t(num_params), -1.0);
  const double* joint_blocks[] = {joint_params.data()};
  double* jacobian_blocks[] = {jacobian.data()};
  ASSERT_TRUE(residual.JacobianForRigs({frame.rig.get()}, joint_blocks, bends, jacobian_blocks));

  int checked = 0, row = 0;
  for (int v = 0; v < residual.num_views(); ++v) {
    for (int i = 0; i < int(frame.observed[v].size()); ++i, ++row) {
      if (i % 11 != 0) continue;
      const PointMatch& match = residual.match(v, i);
      const ModelContour& contour = residual.contour(v, match.fish);
      const Eigen::Vector2d& q = frame.observed[v][i];
      EXPECT_NEAR(FixedAssociationResidual(frame, v, q, match, contour, joint_params), residuals[size_t(row)], 1e-6);
      for (int p = 0; p < num_params; ++p) {
        const double analytic = jacobian[size_t(row) * size_t(num_params) + size_t(p)];
        if (std::find(bends.begin(), bends.end(), p) == bends.end()) {
          EXPECT_EQ(analytic, 0.0) << "param " << p;
          continue;
        }
        std::vector<double> plus = joint_params, minus = joint_params;
        plus[size_t(p)] += 1e-6;
        minus[size_t(p)] -= 1e-6;
        const double numeric = (FixedAssociationResidual(frame, v, q, match, contour, plus) -
                                FixedAssociationResidual(frame, v, q, match, contour, minus)) /
                               2e-6;
        EXPECT_NEAR(analytic, numeric, 1e-4 * std::max(1.0, std::abs(numeric)) + 1e-5)
            << "view " << v << " row " << i << " param " << p;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 100);

  // The views in two threads: the same Jacobian.
  ContourResidual threaded({FishModelRef{&fit_rig, frame.extractor.get()}}, ComparatorOptions{}, ContourOptions{},
                           Association::kPointToSegment, /*num_threads=*/2);
  threaded.SetViews(FrameViews(frame));
  ASSERT_TRUE(threaded.Evaluate(parameter_blocks, residuals.data(), nullptr));
  std::vector<double> threaded_jacobian(jacobian.size(), -1.0);
  double* threaded_blocks[] = {threaded_jacobian.data()};
  ASSERT_TRUE(threaded.JacobianForRigs({frame.rig.get()}, joint_blocks, bends, threaded_blocks));
  EXPECT_EQ(threaded_jacobian, jacobian);
}

TEST(ContourResidual, SymmetricTermJacobianMatchesCentralDifferences) {
  ComparatorOptions comparator;
  comparator.symmetric_weight = 0.5;
  EXPECT_GT(CheckJacobian(Frame(), comparator, "symmetric residual"), 200);
}

// The views evaluated in parallel threads: the same Jacobian check, and the
// same bits as one thread (each view writes only its own rows).
TEST(ContourResidual, ViewsInParallelThreads) {
  ComparatorOptions comparator;
  comparator.symmetric_weight = 0.5;
  EXPECT_GT(CheckJacobian(Frame(), comparator, "symmetric residual, 2 threads", 2), 200);
  const SyntheticFrame& frame = Frame();
  ASSERT_GE(frame.observed.size(), 2u);
  std::vector<double> params = frame.params;
  params[PoseLayout::kZ] -= 0.0005;
  const double* parameter_blocks[] = {params.data()};
  std::vector<std::vector<double>> residuals(2), jacobians(2);
  for (int threads = 1; threads <= 2; ++threads) {
    ContourResidual residual({FishModelRef{frame.rig.get(), frame.extractor.get()}}, comparator, ContourOptions{},
                             Association::kPointToSegment, threads);
    residual.SetViews(FrameViews(frame));
    std::vector<double>& r = residuals[threads - 1];
    std::vector<double>& j = jacobians[threads - 1];
    r.assign(residual.num_residuals(), std::numeric_limits<double>::quiet_NaN());
    j.assign(r.size() * residual.num_params(0), std::numeric_limits<double>::quiet_NaN());
    double* jacobian_blocks[] = {j.data()};
    for (int repeat = 0; repeat < 3; ++repeat)
      ASSERT_TRUE(residual.Evaluate(parameter_blocks, r.data(), jacobian_blocks));
  }
  // Every entry written (no NaN left) and equal.
  for (size_t i = 0; i < residuals[0].size(); ++i) ASSERT_EQ(residuals[0][i], residuals[1][i]) << "row " << i;
  for (size_t i = 0; i < jacobians[0].size(); ++i) ASSERT_EQ(jacobians[0][i], jacobians[1][i]) << "entry " << i;
  const auto no_threads = [&] {
    ContourResidual residual({FishModelRef{frame.rig.get(), frame.extractor.get()}}, comparator, ContourOptions{},
                             Association::kPointToSegment, 0);
  };
  EXPECT_THROW(no_threads(), fishmocap::Error);
}

TEST(ContourResidual, RobustLossAndViewWeights) {
  const SyntheticFrame& frame = Frame();
  std::vector<double> params = frame.params;
  params[PoseLayout::kY] += 0.001;
  const double* parameter_blocks[] = {params.data()};
  ComparatorOptions plain;
  ContourResidual reference({FishModelRef{frame.rig.get(), frame.extractor.get()}}, plain, ContourOptions{},
                            Association::kPointToSegment);
  reference.SetViews(FrameViews(frame));
  std::vector<double> r(reference.num_residuals());
  ASSERT_TRUE(reference.Evaluate(parameter_blocks, r.data(), nullptr));

  ComparatorOptions robust;
  robust.loss = RobustLoss::kCauchy;
  robust.loss_scale_px = 1.5;
  robust.view_weights = {0.25, 4.0};
  ContourResidual weighted({FishModelRef{frame.rig.get(), frame.extractor.get()}}, robust, ContourOptions{},
                           Association::kPointToSegment);
  weighted.SetViews(FrameViews(frame));
  std::vector<double> rw(weighted.num_residuals());
  ASSERT_TRUE(weighted.Evaluate(parameter_blocks, rw.data(), nullptr));
  const double a = robust.loss_scale_px;
  for (size_t i = 0; i < r.size(); ++i) {
    const double weight = i < frame.observed[0].size() ? 0.25 : 4.0;
    EXPECT_NEAR(rw[i] * rw[i], weight * a * a * std::log(1.0 + r[i] * r[i] / (a * a)), 1e-9);
  }
}

// The curvature ratios against the loss's own curvature within its scale,
// f''(r) for f(r) = ½ρ(r²), by central second differences of ρ as
// ComparatorOptions defines it, and 1 beyond it; the loss curvatures
// against f''(r) everywhere; dr̃/dr from the Jacobians with and without the
// loss.
TEST(ContourResidual, CurvatureRatiosAreTheLossOwnCurvature) {
  const SyntheticFrame& frame = Frame();
  std::vector<double> params = frame.params;
  params[PoseLayout::kY] += 0.0015;
  params[PoseLayout::kYaw] += Radians(3.0);
  const double* parameter_blocks[] = {params.data()};
  const int num_params = frame.rig->layout().Size();
  ContourResidual plain({FishModelRef{frame.rig.get(), frame.extractor.get()}}, ComparatorOptions{}, ContourOptions{},
                        Association::kPointToSegment);
  plain.SetViews(FrameViews(frame));
  const int n = plain.num_residuals();
  std::vector<double> r(static_cast<size_t>(n)), jacobian(static_cast<size_t>(n) * num_params);
  double* plain_jacobians[] = {jacobian.data()};
  ASSERT_TRUE(plain.Evaluate(parameter_blocks, r.data(), plain_jacobians));
  for (const RobustLoss loss : {RobustLoss::kCauchy, RobustLoss::kHuber}) {
    ComparatorOptions comparator;
    comparator.loss = loss;
    comparator.loss_scale_px = 0.5;
    const double a = comparator.loss_scale_px;
    auto rho = [&](double s) { return loss == RobustLoss::kCauchy ? a * a * std::log1p(s / (a * a))
                                                                 : (s <= a * a ? s : 2 * a * std::sqrt(s) - a * a); };
    ContourResidual robust({FishModelRef{frame.rig.get(), frame.extractor.get()}}, comparator, ContourOptions{},
                           Association::kPointToSegment);
    robust.SetViews(FrameViews(frame));
    std::vector<double> rr(static_cast<size_t>(n)), robust_jacobian(static_cast<size_t>(n) * num_params);
    double* robust_jacobians[] = {robust_jacobian.data()};
    ASSERT_TRUE(robust.Evaluate(parameter_blocks, rr.data(), robust_jacobians));
    int within = 0, beyond = 0;
    for (int i = 0; i < n; ++i) {
      // The largest entry of the row gives dr̃/dr.
      int k = 0;
      for (int j = 1; j < num_params; ++j) {
        if (std::abs(jacobian[size_t(i) * num_params + j]) > std::abs(jacobian[size_t(i) * num_params + k])) k = j;
      }
      const double plain_entry = jacobian[size_t(i) * num_params + k];
      if (std::abs(plain_entry) < 1e-6 || std::abs(std::abs(r[i]) - a) < 0.02) continue;  // Huber's kink
      const double derivative = robust_jacobian[size_t(i) * num_params + k] / plain_entry;
      const double h = 1e-4, x = r[size_t(i)];
      const double second = (0.5 * rho((x + h) * (x + h)) - rho(x * x) + 0.5 * rho((x - h) * (x - h))) / (h * h);
      const double ratio = robust.curvature_ratios()[size_t(i)];
      EXPECT_NEAR(robust.loss_curvatures()[size_t(i)] * derivative * derivative, second, 1e-5 + 1e-4 * std::abs(second))
          << "row " << i << ", r = " << x;
      if (std::abs(x) < a) {
        EXPECT_NEAR(ratio * ratio * derivative * derivative, second, 1e-5 + 1e-4 * std::abs(second))
            << "row " << i << ", r = " << x;
        ++within;
      } else {
        EXPECT_EQ(ratio, 1.0) << "row " << i << ", r = " << x;
        ++beyond;
      }
    }
    EXPECT_GT(within, n / 4);
    EXPECT_GT(beyond, 0);
  }
}

// With the loss's own curvature in the solver's model the fit reaches the
// same minimum as with the Gauss–Newton model (the cost and its gradient are
// the same), in fewer iterations, on contour points with the noise of a
// video's (0.3 px, correlated along the contour) and the loss that `track`
// takes for video (Cauchy, ¼ px), from starts about as
// far as a track's prediction.
TEST(FitFrame, LossCurvatureModelReachesTheSameMinimumInFewerIterations) {
  const SyntheticFrame& frame = Frame();
  std::mt19937 random(11);
  FitOptions options;
  options.comparator.loss = RobustLoss::kCauchy;
  FitOptions gauss_newton = options;
  gauss_newton.model_loss_curvature = false;
  FrameFitter with_model(*frame.rig, *frame.extractor, options);
  FrameFitter without_model(*frame.rig, *frame.extractor, gauss_newton);
  int iterations_with = 0, iterations_without = 0;
  for (int trial = 0; trial < 10; ++trial) {
    std::vector<std::vector<Eigen::Vector2d>> noisy = frame.observed;
    for (std::vector<Eigen::Vector2d>& points : noisy) {
      const std::vector<double> du = AutoregressiveNoise(int(points.size()), 0.9, 0.3, &random);
      const std::vector<double> dv = AutoregressiveNoise(int(points.size()), 0.9, 0.3, &random);
      for (size_t i = 0; i < points.size(); ++i) points[i] += Eigen::Vector2d(du[i], dv[i]);
    }
    std::vector<double> start = frame.params;
    start[PoseLayout::kX] += 0.0005;
    start[PoseLayout::kZ] -= 0.0004;
    start[PoseLayout::kYaw] += Radians(2.0);
    for (int k = 0; k < frame.rig->layout().num_bend; ++k) start[PoseLayout::kBend + k] *= 0.9;
    const FitResult a = with_model.Fit(MakeViews(frame.cameras, noisy), start);
    const FitResult b = without_model.Fit(MakeViews(frame.cameras, noisy), start);
    ASSERT_EQ(a.status, FitStatus::kConverged);
    ASSERT_EQ(b.status, FitStatus::kConverged);
    EXPECT_LT(1e3 * (Eigen::Vector3d(a.params.data()) - Eigen::Vector3d(b.params.data())).norm(), 0.02) << trial;
    EXPECT_LT(Degrees(std::abs(a.params[PoseLayout::kYaw] - b.params[PoseLayout::kYaw])), 0.05) << trial;
    EXPECT_NEAR(a.rms_px, b.rms_px, 0.01 * b.rms_px) << trial;
    iterations_with += a.iterations;
    iterations_without += b.iterations;
  }
  std::printf("[ figures ] 10 fits of noisy contours: %d iterations with the loss's curvature, %d without\n",
              iterations_with, iterations_without);
  EXPECT_LT(iterations_with, 0.8 * iterations_without);
}

TEST(ContourResidual, GridAgreesWithBruteForceSegments) {
  const SyntheticFrame& frame = Frame();
  ContourResidual residual({FishModelRef{frame.rig.get(), frame.extractor.get()}}, ComparatorOptions{},
                           ContourOptions{}, Association::kPointToSegment);
  std::vector<ViewObservation> views = FrameViews(frame);
  // Points far from the fish too.
  views[0].points.push_back({5.0, 7.0});
  views[0].points.push_back({630.0, 350.0});
  residual.SetViews(views);
  std::vector<double> r(residual.num_residuals());
  const double* parameter_blocks[] = {frame.params.data()};
  ASSERT_TRUE(residual.Evaluate(parameter_blocks, r.data(), nullptr));
  for (int v = 0; v < residual.num_views(); ++v) {
    const ModelContour& contour = residual.contour(v, 0);
    for (int i = 0; i < int(views[v].points.size()); ++i) {
      const Eigen::Vector2d& q = views[v].points[i];
      double best = std::numeric_limits<double>::infinity();
      for (const ContourPolyline& line : contour.polylines) {
        const int n = line.end - line.begin;
        for (int k = 0; k < n; ++k) {
          if (k + 1 == n && !line.closed && n > 1) break;
          const Eigen::Vector2d& a = contour.samples[line.begin + k].pixel;
          const Eigen::Vector2d& b = contour.samples[line.begin + (k + 1) % n].pixel;
          const Eigen::Vector2d d = b - a;
          const double t = d.squaredNorm() > 0 ? std::clamp((q - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
          best = std::min(best, (q - a - t * d).norm());
        }
      }
      EXPECT_NEAR(residual.match(v, i).distance, best, 1e-9) << "view " << v << " point " << i;
    }
  }
}

// FitOptions::keep_joints_in_water: the fish of Frame() in a tank whose water
// reaches only 2 mm above its highest joint, seen by the top camera alone
// (ray-traced through the lowered surface), fitted from a start 4 mm higher
// and pitched 35° nose up: the top view hardly constrains depth and pitch.
// With the constraint every joint ends at least about its margin inside the
// water; without it, a joint ends at the surface (0.000 mm inside).
// One view's depth is only as sure as the fish's size: a fish 5 % larger than
// the model, fitted at the model's size, sits off along the line of sight.
// With size_uncertainty 0.05 that offset is one standard deviation of the
// fitted position along the line of sight (the covariance against the
// ray-traced fit's own displacement); without it the σ is many times
// smaller than the offset.
// A fish that bends at every joint, fitted with three bend values (the
// default): the bends that the profile cannot make turn and move the fitted
// pose instead, and its σ must allow for that. Over 20 poses of a swimming
// fish (ray-traced contours of both views, no noise), the true error of x,
// y, z and yaw lies within 2σ in at least 17 of the fits (all 20 are).
// Without the unmodelled bends' term (UnmodelledBendCovariance in
// fit_frame.cc) yaw was within 2σ in 15 of them, x and y in 18.
// The error σ that params.csv reports (FitResult::error_sigmas) is no wider
// than that σ and not decorative: within 2 of them in at least 17 fits per
// axis too, and the errors' RMS in units of it, over the four axes, between
// 0.5 and 1.5 (a calibrated σ gives 1; it is 1.08, and 0.75 in units of
// `sigmas`, which is raised to the model covariance).
TEST(FitFrame, SigmaAllowsForTheBendsTheProfileCannotMake) {
  const SyntheticFrame& frame = Frame();
  const FishRig& joint_rig = *frame.rig;  // every chain joint bends on its own
  RigOptions three_bends;
  three_bends.num_bend = 3;
  const FishRig fit_rig(frame.model, three_bends);
  ASSERT_LT(fit_rig.layout().num_bend, joint_rig.layout().num_bend);
  // The side-window preset's 1920×1080 views, where the contour fixes the
  // pose well enough for the unmodelled bends to matter.
  const DatasetPreset& preset = FindDatasetPreset("side-window");
  const Scene scene = PresetScene(preset);
  std::vector<RefractiveCamera> cameras;
  for (int c = 0; c < int(scene.cameras.size()); ++c) cameras.push_back(scene.MakeRefractiveCamera(c));
  const std::array<Eigen::Vector3d, 2> bounds = frame.model.Bounds();
  const double scale = preset.fish_length / (bounds[1].x() - bounds[0].x());
  SwimOptions swim;
  swim.seed = 11;
  const FishMotion motion =
      GenerateSwimming(joint_rig, Eigen::Vector3d::Constant(scale), scene.tank, 1, 60, swim).front();
  // The profile's least-squares bends of the true joint bends: the start.
  const Eigen::MatrixXd to_profile =
      fit_rig.bend_profile().completeOrthogonalDecomposition().pseudoInverse();
  FrameFitter fitter(fit_rig, *frame.extractor, FitOptions{});
  constexpr int kNumPoses = 20;
  std::array<int, 4> within = {0, 0, 0, 0};  // x, y, z, yaw
  std::array<int, 4> within_error = {0, 0, 0, 0};
  double sum_squares = 0.0, sum_squares_error = 0.0;  // of error / σ
  for (int i = 0; i < kNumPoses; ++i) {
    const FishPose& truth = motion.poses[size_t(3 * i)];
    FishPose start = truth;
    const Eigen::VectorXd bends =
        to_profile * Eigen::Map<const Eigen::VectorXd>(truth.bend.data(), Eigen::Index(truth.bend.size()));
    start.bend.assign(bends.data(), bends.data() + bends.size());
    const FitResult fit = fitter.Fit(MakeViews(cameras, RayTracedContours(scene, frame.model, joint_rig, truth)),
                                     fit_rig.layout().Pack(start));
    ASSERT_EQ(fit.sigmas.size(), size_t(fit_rig.layout().Size()));
    const std::array<double, 4> error = {fit.params[PoseLayout::kX] - truth.root_position.x(),
                                         fit.params[PoseLayout::kY] - truth.root_position.y(),
                                         fit.params[PoseLayout::kZ] - truth.root_position.z(),
                                         fit.params[PoseLayout::kYaw] - truth.yaw};
    const std::array<int, 4> index = {PoseLayout::kX, PoseLayout::kY, PoseLayout::kZ, PoseLayout::kYaw};
    ASSERT_EQ(fit.error_sigmas.size(), fit.sigmas.size());
    for (size_t a = 0; a < 4; ++a) {
      const double sigma = fit.sigmas[size_t(index[a])], error_sigma = fit.error_sigmas[size_t(index[a])];
      EXPECT_LE(error_sigma, sigma * (1.0 + 1e-9)) << "axis " << a;
      within[a] += std::abs(error[a]) <= 2.0 * sigma;
      within_error[a] += std::abs(error[a]) <= 2.0 * error_sigma;
      sum_squares += std::pow(error[a] / sigma, 2);
      sum_squares_error += std::pow(error[a] / error_sigma, 2);
    }
  }
  const double rms = std::sqrt(sum_squares / (4 * kNumPoses)),
               rms_error = std::sqrt(sum_squares_error / (4 * kNumPoses));
  std::printf("[ figures ] three bend values, a fish bending at every joint, %d poses: within 2 sigma x %d, y %d, "
              "z %d, yaw %d\n",
              kNumPoses, within[0], within[1], within[2], within[3]);
  std::printf(
      "[ figures ] within 2 error sigma x %d, y %d, z %d, yaw %d; RMS of error / sigma %.2f, / error sigma %.2f\n",
      within_error[0], within_error[1], within_error[2], within_error[3], rms, rms_error);
  for (size_t a = 0; a < 4; ++a) EXPECT_GE(within[a], 17) << "axis " << a;
  for (size_t a = 0; a < 4; ++a) EXPECT_GE(within_error[a], 17) << "axis " << a;
  EXPECT_GT(rms_error, 0.5);
  EXPECT_LT(rms_error, 1.5);
}

TEST(FitFrame, SizeUncertaintyCoversTheDepthOfAFishOfAnotherSize) {
  const SyntheticFrame& frame = Frame();
  FishPose larger = frame.pose;
  larger.scale *= 1.05;
  const std::vector<std::vector<Eigen::Vector2d>> observed =
      RayTracedContours(frame.scene, frame.model, *frame.rig, larger);
  for (int camera = 0; camera < 2; ++camera) {
    const std::vector<ViewObservation> one_view = {ViewObservation{&frame.cameras[camera], observed[camera]}};
    Eigen::Vector3d to_camera;
    ASSERT_EQ(frame.cameras[camera].ViewingDirectionInWater(larger.root_position, RefractionMethod::kExact, &to_camera),
              Visibility::kOk);
    const Eigen::Vector3d away = -to_camera.normalized();
    for (const double size_uncertainty : {0.0, 0.05}) {
      FitOptions options;
      options.size_uncertainty = size_uncertainty;
      const FitResult fit = FitFrame(*frame.rig, *frame.extractor, one_view, frame.params, options);
      ASSERT_FALSE(fit.sigmas.empty());
      const double offset_mm = 1e3 * (Eigen::Vector3d(fit.params.data()) - larger.root_position).dot(away);
      const double sigma_mm = std::sqrt(away.dot(fit.position_covariance * away));
      std::printf(
          "[ figures ] camera %d alone, fish 5 %% larger than the model, size uncertainty %.2f: offset "
          "along the line of sight %.2f mm, its sigma %.3f mm\n",
          camera, size_uncertainty, offset_mm, sigma_mm);
      if (size_uncertainty > 0.0) {
        EXPECT_GT(sigma_mm, 0.6 * std::abs(offset_mm)) << "camera " << camera;
        EXPECT_LT(sigma_mm, 1.6 * std::abs(offset_mm)) << "camera " << camera;
      } else {
        EXPECT_LT(3.0 * sigma_mm, std::abs(offset_mm)) << "camera " << camera;
      }
    }
  }
}

TEST(FitFrame, JointsStayInsideTheWater) {
  const SyntheticFrame& frame = Frame();
  Scene scene = frame.scene;
  double highest = 0.0;
  for (const Eigen::Vector3d& joint : frame.rig->JointPositions(frame.pose)) highest = std::max(highest, joint.z());
  scene.tank.water_level = highest + 0.002;
  const int top = scene.CameraIndex("top");
  const std::vector<std::vector<Eigen::Vector2d>> observed =
      RayTracedContours(scene, frame.model, *frame.rig, frame.pose);
  const std::vector<RefractiveCamera> cameras = {scene.MakeRefractiveCamera(top)};
  const std::vector<ViewObservation> views = MakeViews(cameras, {observed[size_t(top)]});
  std::vector<double> start = frame.params;
  start[PoseLayout::kZ] += 0.004;
  start[PoseLayout::kPitch] += Radians(35.0);
  const Eigen::AlignedBox3d water = cameras[0].interface().water_volume;
  auto worst_outside_mm = [&](const FitResult& result) {
    double worst = -std::numeric_limits<double>::infinity();  // > 0: that far outside the water
    for (const Eigen::Vector3d& joint : frame.rig->JointPositions(frame.rig->layout().Unpack(result.params))) {
      for (int i = 0; i < 3; ++i) worst = std::max({worst, water.min()(i) - joint(i), joint(i) - water.max()(i)});
    }
    return 1e3 * worst;
  };
  FitOptions options;
  const FitResult constrained = FitFrame(*frame.rig, *frame.extractor, views, start, options);
  options.keep_joints_in_water = false;
  const FitResult free = FitFrame(*frame.rig, *frame.extractor, views, start, options);
  std::printf(
      "[ figures ] joints in the water: constrained worst joint %.3f mm outside (rms %.3f px, position error "
      "%.3f mm), unconstrained %.3f mm (rms %.3f px, %.3f mm)\n",
      worst_outside_mm(constrained), constrained.rms_px, PositionErrorMm(constrained.params, frame.params),
      worst_outside_mm(free), free.rms_px, PositionErrorMm(free.params, frame.params));
  // The margin: half the smallest side of the model's rest bounding box (scale 1).
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& p : frame.rig->rest_positions()) box.extend(p);
  const double margin_mm = 0.5e3 * box.sizes().minCoeff();
  EXPECT_NE(constrained.status, FitStatus::kNoSilhouette);
  EXPECT_LT(worst_outside_mm(constrained), -0.9 * margin_mm);
  EXPECT_GT(worst_outside_mm(free), -0.9 * margin_mm);  // the constraint is what holds them
  EXPECT_LT(constrained.rms_px, 1.0);
}

// FitOptions::depth_prior_low, _high: the fish of Frame() seen by the top
// camera alone, fitted from a start 12 mm too high. Without the prior the
// root ends near the truth's height (this view fixes it well); held to
// heights 3 to 5 mm above the truth, it ends inside them: the steep cost
// outside the range wins over the contours.
TEST(FitFrame, DepthPriorHoldsTheRootToItsHeights) {
  const SyntheticFrame& frame = Frame();
  const int top = frame.scene.CameraIndex("top");
  const std::vector<RefractiveCamera> cameras = {frame.cameras[size_t(top)]};
  const std::vector<ViewObservation> views = MakeViews(cameras, {frame.observed[size_t(top)]});
  std::vector<double> start = frame.params;
  start[PoseLayout::kZ] += 0.012;
  FitOptions options;
  const FitResult free = FitFrame(*frame.rig, *frame.extractor, views, start, options);
  const double truth = frame.params[PoseLayout::kZ];
  options.depth_prior_low = truth + 0.003;
  options.depth_prior_high = truth + 0.005;
  const FitResult held = FitFrame(*frame.rig, *frame.extractor, views, start, options);
  std::printf(
      "[ figures ] depth prior: root %.2f mm above the truth without it, %.2f mm with heights 3 to 5 mm above "
      "(rms %.3f, %.3f px)\n",
      1e3 * (free.params[PoseLayout::kZ] - truth), 1e3 * (held.params[PoseLayout::kZ] - truth), free.rms_px,
      held.rms_px);
  EXPECT_LT(free.params[PoseLayout::kZ], options.depth_prior_low);  // the prior is what holds it
  EXPECT_LT(held.params[PoseLayout::kZ], options.depth_prior_high + 2e-4);
  EXPECT_GT(held.params[PoseLayout::kZ], options.depth_prior_low - 2e-4);
}

// The loss names are the CLI's and summary.json's (docs/cli.md): each reads
// back as its loss, and nothing else reads.
TEST(ContourResidual, RobustLossNamesAreTheDocumentedOnes) {
  const std::pair<RobustLoss, std::string_view> documented[] = {
      {RobustLoss::kNone, "none"}, {RobustLoss::kHuber, "huber"}, {RobustLoss::kCauchy, "cauchy"}};
  for (const auto& [loss, name] : documented) {
    EXPECT_EQ(RobustLossName(loss), name);
    EXPECT_EQ(FindRobustLoss(name), loss) << name;
  }
  EXPECT_FALSE(FindRobustLoss("Cauchy").has_value());
  EXPECT_FALSE(FindRobustLoss("auto").has_value());
  EXPECT_FALSE(FindRobustLoss("").has_value());
}

}  // namespace
}  // namespace fishmocap
