#include "fishmocap/track/kalman.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <random>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Options of a filter of one parameter.
ConstantVelocityOptions OneParameter(double dt, double q, double r, double rate_variance) {
  ConstantVelocityOptions options;
  options.frame_interval = dt;
  options.process_noise = {q};
  options.measurement_noise = {r};
  options.initial_rate_variance = rate_variance;
  return options;
}

// The discrete process covariance of white acceleration noise q over dt.
Eigen::Matrix2d ProcessCovariance(double q, double dt) {
  Eigen::Matrix2d process;
  process << q * dt * dt * dt / 3, q * dt * dt / 2, q * dt * dt / 2, q * dt;
  return process;
}

// The batch maximum-a-posteriori estimate of the same linear-Gaussian model:
// minimise over all states (value_k, rate_k) the prior at frame 0, the process
// terms and the measurement terms, by one dense linear solve. The RTS
// smoother must equal it (an independent formulation).
std::vector<double> BatchEstimate(const std::vector<double>& measurements, const std::vector<bool>& measured, double dt,
                                  double q, double r, double rate_variance) {
  const int n = static_cast<int>(measurements.size());
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(2 * n);
  // Prior: value_0 ~ N(z_0, r), rate_0 ~ N(0, rate_variance).
  h(0, 0) += 1 / r;
  g(0) += measurements[0] / r;
  h(1, 1) += 1 / rate_variance;
  const Eigen::Matrix2d information = ProcessCovariance(q, dt).inverse();
  Eigen::Matrix<double, 2, 4> difference;  // x_{k+1} − F x_k
  difference << -1, -dt, 1, 0, 0, -1, 0, 1;
  for (int k = 0; k + 1 < n; ++k) {
    h.block<4, 4>(2 * k, 2 * k) += difference.transpose() * information * difference;
    if (measured[k + 1]) {
      h(2 * (k + 1), 2 * (k + 1)) += 1 / r;
      g(2 * (k + 1)) += measurements[k + 1] / r;
    }
  }
  const Eigen::VectorXd x = h.ldlt().solve(g);
  std::vector<double> values(n);
  for (int k = 0; k < n; ++k) values[k] = x(2 * k);
  return values;
}

TEST(ConstantVelocityFilter, Nominal) {
  ConstantVelocityOptions options;
  options.process_noise = {1e-4};
  options.measurement_noise = {1e-6};
  ConstantVelocityFilter filter(options);
  filter.Initialize({0.0});
  // A constant velocity of 0.05 units/s is followed exactly once learnt.
  for (int k = 1; k <= 200; ++k) {
    const std::vector<double> z = {0.05 * k * options.frame_interval};
    filter.Step(&z);
  }
  EXPECT_NEAR(filter.PredictNext()[0], 0.05 * 201 * options.frame_interval, 1e-5);
}

TEST(ConstantVelocityFilter, SmootherEqualsBatchEstimate) {
  const double dt = 1.0 / 57, q = 2e-3, r = 4e-6, rate_variance = 1.0;
  ConstantVelocityFilter filter(OneParameter(dt, q, r, rate_variance));
  std::vector<double> measurements;
  std::vector<bool> measured;
  for (int k = 0; k < 80; ++k) {
    measurements.push_back(0.01 * std::sin(2.0 * k * dt) + testing::Uniform(-0.003, 0.003));
    measured.push_back(k == 0 || k % 7 != 3);  // some lost frames
  }
  filter.Initialize({measurements[0]});
  for (int k = 1; k < 80; ++k) {
    const std::vector<double> z = {measurements[k]};
    filter.Step(measured[k] ? &z : nullptr);
  }
  const std::vector<std::vector<double>> smoothed = filter.Smooth();
  const std::vector<double> batch = BatchEstimate(measurements, measured, dt, q, r, rate_variance);
  for (int k = 0; k < 80; ++k) EXPECT_NEAR(smoothed[k][0], batch[k], 1e-9) << "frame " << k;
  // The last smoothed value is the filtered one.
  EXPECT_NEAR(smoothed.back()[0], filter.Current()[0], 1e-15);
}

// The batch posterior of the same model with a variance per measurement
// (r_k): its mean and the standard deviation of each value (the diagonal of
// the inverse information matrix), by one dense solve.
void BatchPosterior(const std::vector<double>& measurements, const std::vector<double>& variances, double dt, double q,
                    double rate_variance, std::vector<double>* values, std::vector<double>* sigmas) {
  const int n = static_cast<int>(measurements.size());
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(2 * n);
  h(1, 1) += 1 / rate_variance;
  const Eigen::Matrix2d information = ProcessCovariance(q, dt).inverse();
  Eigen::Matrix<double, 2, 4> difference;
  difference << -1, -dt, 1, 0, 0, -1, 0, 1;
  for (int k = 0; k < n; ++k) {
    h(2 * k, 2 * k) += 1 / variances[k];
    g(2 * k) += measurements[k] / variances[k];
    if (k + 1 < n) h.block<4, 4>(2 * k, 2 * k) += difference.transpose() * information * difference;
  }
  const Eigen::MatrixXd covariance = h.inverse();
  const Eigen::VectorXd x = covariance * g;
  values->clear();
  sigmas->clear();
  for (int k = 0; k < n; ++k) {
    values->push_back(x(2 * k));
    sigmas->push_back(std::sqrt(covariance(2 * k, 2 * k)));
  }
}

// Measurements that bring their own variances (a fit's covariance): the
// filter and the smoother weigh each by it, and the smoother's standard
// deviations are the batch posterior's.
TEST(ConstantVelocityFilter, PerMeasurementVariancesGiveTheBatchPosterior) {
  const double dt = 1.0 / 57, q = 2e-3, rate_variance = 0.5;
  ConstantVelocityFilter filter(OneParameter(dt, q, 1e-6, rate_variance));
  std::vector<double> measurements, variances;
  for (int k = 0; k < 60; ++k) {
    measurements.push_back(0.02 * std::cos(3.0 * k * dt) + testing::Uniform(-0.002, 0.002));
    // Weak measurements (one view's depth) between strong ones.
    variances.push_back(k % 10 < 4 ? 1e-4 : 1e-8);
  }
  const std::vector<double> first_variance = {variances[0]};
  filter.Initialize({measurements[0]}, &first_variance);
  for (int k = 1; k < 60; ++k) {
    const std::vector<double> z = {measurements[k]}, r = {variances[k]};
    filter.Step(&z, &r);
  }
  std::vector<std::vector<double>> sigmas;
  const std::vector<std::vector<double>> smoothed = filter.Smooth(&sigmas);
  std::vector<double> batch_values, batch_sigmas;
  BatchPosterior(measurements, variances, dt, q, rate_variance, &batch_values, &batch_sigmas);
  for (int k = 0; k < 60; ++k) {
    EXPECT_NEAR(smoothed[k][0], batch_values[k], 1e-9) << "frame " << k;
    EXPECT_NEAR(sigmas[k][0], batch_sigmas[k], 1e-6 * batch_sigmas[k]) << "frame " << k;
  }
  EXPECT_NEAR(sigmas.back()[0], filter.CurrentSigma()[0], 1e-15);
  // A variance that is not positive and finite falls back to the option's.
  ConstantVelocityFilter fallback(OneParameter(dt, q, 1e-6, rate_variance));
  const std::vector<double> zero_variance = {0.0};
  fallback.Initialize({0.0}, &zero_variance);
  EXPECT_NEAR(fallback.CurrentSigma()[0], 1e-3, 1e-15);
}

// PredictNextSigma against hand-computed propagations of the covariance,
// with dt = 0.5, q = 2, r = 0.25 and a rate variance of 1 (exact in binary
// up to the thirds): Initialize gives P = diag(r, 1) and the prediction
// F P Fᵀ + Q has p00 = r + dt² + q dt³/3 = 0.25 + 0.25 + 1/12 = 7/12, p01 =
// dt + q dt²/2 = 0.75, p11 = 1 + q dt = 2.
//   - A measurement then has the gains k0 = (7/12) / (7/12 + 1/4) = 0.7 and
//     k1 = 0.75 / (5/6) = 0.9, and leaves p00 = 0.3 · 7/12 = 0.175, p01 =
//     0.3 · 0.75 = 0.225, p11 = 2 − 0.9 · 0.75 = 1.325; the next prediction
//     has p00 = 0.175 + 2 · 0.5 · 0.225 + 0.25 · 1.325 + 1/12 = 0.8145833….
//   - A lost frame keeps the predicted covariance; the next prediction has
//     p00 = 7/12 + 2 · 0.5 · 0.75 + 0.25 · 2 + 1/12 = 23/12.
// A second parameter with other noises is filtered independently.
TEST(ConstantVelocityFilter, PredictNextSigmaByHand) {
  ConstantVelocityOptions options;
  options.frame_interval = 0.5;
  options.process_noise = {2.0, 0.5};
  options.measurement_noise = {0.25, 4.0};
  options.initial_rate_variance = 1.0;
  ConstantVelocityFilter filter(options);
  EXPECT_THROW(filter.PredictNextSigma(), Error);
  filter.Initialize({3.0, -1.0});
  const std::vector<double> sigma = filter.PredictNextSigma();
  ASSERT_EQ(sigma.size(), 2u);
  EXPECT_NEAR(sigma[0], std::sqrt(7.0 / 12.0), 1e-14);
  EXPECT_NEAR(sigma[1], std::sqrt(4.0 + 0.25 + 0.5 * 0.125 / 3.0), 1e-14);  // r = 4, q = 0.5
  // The values measured do not enter the covariance.
  const std::vector<double> z = {3.7, 12.0};
  filter.Step(&z);
  EXPECT_NEAR(filter.PredictNextSigma()[0], std::sqrt(0.175 + 0.225 + 0.33125 + 1.0 / 12.0), 1e-14);
  filter.Initialize({3.0, -1.0});
  filter.Step(nullptr);
  EXPECT_NEAR(filter.PredictNextSigma()[0], std::sqrt(23.0 / 12.0), 1e-14);
  // Without measurements the spread grows frame after frame.
  double previous = filter.PredictNextSigma()[0];
  for (int k = 0; k < 5; ++k) {
    filter.Step(nullptr);
    EXPECT_GT(filter.PredictNextSigma()[0], previous);
    previous = filter.PredictNextSigma()[0];
  }
}

// The same over a longer track with lost frames, against the textbook
// Kalman filter in matrix form (predict F P Fᵀ + Q; update K = P Hᵀ S⁻¹,
// P = (I − K H) P (I − K H)ᵀ + K r Kᵀ, Joseph's form); so do the filtered
// rates and their σ (x += K (z − H x)).
TEST(ConstantVelocityFilter, PredictNextSigmaMatchesMatrixKalmanFilter) {
  const double dt = 1.0 / 57, q = 3e-3, r = 2e-6, rate_variance = 0.04;
  ConstantVelocityFilter filter(OneParameter(dt, q, r, rate_variance));
  filter.Initialize({0.1});
  Eigen::Matrix2d f, p;
  f << 1, dt, 0, 1;
  p << r, 0, 0, rate_variance;
  const Eigen::Matrix2d process = ProcessCovariance(q, dt);
  const Eigen::RowVector2d h(1, 0);
  Eigen::Vector2d x(0.1, 0.0);  // value and rate
  for (int k = 1; k <= 40; ++k) {
    const Eigen::Matrix2d predicted = f * p * f.transpose() + process;
    ASSERT_NEAR(filter.PredictNextSigma()[0], std::sqrt(predicted(0, 0)), 1e-12 * std::sqrt(predicted(0, 0)))
        << "frame " << k;
    const bool measured = k % 5 != 2;
    const double z = 0.1 + 0.02 * k * dt;
    x = f * x;
    if (measured) {
      const double innovation_variance = (h * predicted * h.transpose()).value() + r;
      const Eigen::Vector2d gain = predicted * h.transpose() / innovation_variance;
      const Eigen::Matrix2d a = Eigen::Matrix2d::Identity() - gain * h;
      p = a * predicted * a.transpose() + gain * r * gain.transpose();
      x += gain * (z - x(0));
    } else {
      p = predicted;
    }
    const std::vector<double> measurement = {z};
    filter.Step(measured ? &measurement : nullptr);
    // The filtered rate and its σ.
    std::vector<double> rate_sigmas;
    const std::vector<double> rates = filter.CurrentRates(&rate_sigmas);
    ASSERT_NEAR(rates[0], x(1), 1e-9) << "frame " << k;
    ASSERT_NEAR(rate_sigmas[0], std::sqrt(p(1, 1)), 1e-12 * std::sqrt(p(1, 1))) << "frame " << k;
  }
  std::vector<double> rate_sigmas;
  const double rate = filter.CurrentRates(&rate_sigmas)[0];
  EXPECT_NEAR(rate, 0.02, 0.1 * rate_sigmas[0]);  // the measurements' rate
}

// Without a history the filter gives the same estimates, frame by frame, as
// with one (the batch-checked filter above), and Smooth gives the current
// frame alone.
TEST(ConstantVelocityFilter, WithoutHistoryEstimatesAsWithIt) {
  ConstantVelocityOptions options = OneParameter(0.02, 3.0, 1e-4, 0.5);
  ConstantVelocityFilter with_history(options);
  options.keep_history = false;
  ConstantVelocityFilter without(options);
  with_history.Initialize({0.1});
  without.Initialize({0.1});
  for (int k = 1; k < 200; ++k) {
    const std::vector<double> measurement = {0.1 + 0.3 * k * 0.02 + 0.01 * std::sin(k)};
    const bool measured = k % 7 != 0;
    with_history.Step(measured ? &measurement : nullptr);
    without.Step(measured ? &measurement : nullptr);
    ASSERT_EQ(without.Current()[0], with_history.Current()[0]) << "frame " << k;
    ASSERT_EQ(without.CurrentSigma()[0], with_history.CurrentSigma()[0]) << "frame " << k;
    ASSERT_EQ(without.PredictNext()[0], with_history.PredictNext()[0]) << "frame " << k;
  }
  EXPECT_EQ(with_history.Smooth().size(), 200u);
  const std::vector<std::vector<double>> last = without.Smooth();
  ASSERT_EQ(last.size(), 1u);
  EXPECT_EQ(last[0][0], without.Current()[0]);
}

TEST(ConstantVelocityFilter, RejectsBadUse) {
  ConstantVelocityOptions options;
  options.process_noise = {1.0};
  options.measurement_noise = {0.0};
  EXPECT_THROW(ConstantVelocityFilter{options}, Error);
  options.measurement_noise = {1.0};
  ConstantVelocityFilter filter(options);
  EXPECT_THROW(filter.Step(nullptr), Error);
}

// Smoothed tracks of a value moving at constant speed, measured with errors
// of σ = 1 mm that follow an AR(1) process e_t = φ e_{t−1} + √(1 − φ²) σ ε_t
// (correlation time (1 + φ) / (1 − φ) frames), and weighed by the filter at
// twice their σ (as a fit's conservative σ is wider than its error's), over
// 40 tracks of 300 frames. Independent errors (φ = 0): the truth lies within
// 2 CorrelatedSmoothedSigmas of the smoothed value in 88 to 99 % of the
// frames (97.4 %). Errors correlated over 19 frames (φ = 0.9), about as
// many as the smoother averages: the smoother's posterior alone, rescaled
// from the weighed σ to the errors' own, covers 48.3 % of the frames, these
// σ 82.1 %. That is short of 90 %: the part of the errors that the smoother
// takes for motion does not show in the fits' scatter about the smoothed
// track, which τ is measured from, so τ comes out too small when the errors
// stay correlated over the smoother's window. The test holds that share
// above 75 % and 20 points above the posterior's.
TEST(CorrelatedSmoothedSigmas, CoverTheErrorOfCorrelatedMeasurements) {
  const double dt = 1.0 / 57, sigma = 1e-3, q = 1e-4;
  for (const double phi : {0.0, 0.9}) {
    std::mt19937 random(7);
    std::normal_distribution<double> normal;
    int frames = 0, within = 0, within_posterior = 0;
    for (int track = 0; track < 40; ++track) {
      ConstantVelocityFilter filter(OneParameter(dt, q, 4.0 * sigma * sigma, 1.0));
      SmoothedParameter parameter;
      std::vector<double> truth;
      double error = sigma * normal(random);
      for (int t = 0; t < 300; ++t) {
        if (t > 0) error = phi * error + std::sqrt(1.0 - phi * phi) * sigma * normal(random);
        truth.push_back(0.02 * t * dt);
        const std::vector<double> z = {truth.back() + error};
        if (t == 0) {
          filter.Initialize(z);
        } else {
          filter.Step(&z);
        }
        parameter.measured.push_back(z[0]);
        parameter.own_sigma.push_back(sigma);
        parameter.weighed_sigma.push_back(2.0 * sigma);
      }
      std::vector<std::vector<double>> posterior;
      for (const std::vector<double>& value : filter.Smooth(&posterior)) parameter.smoothed.push_back(value[0]);
      for (const std::vector<double>& value : posterior) parameter.posterior_sigma.push_back(value[0]);
      const std::vector<double> sigmas = CorrelatedSmoothedSigmas(parameter);
      for (size_t t = 0; t < truth.size(); ++t) {
        const double off = std::abs(parameter.smoothed[t] - truth[t]);
        within += off <= 2.0 * sigmas[t];
        within_posterior += off <= 2.0 * parameter.posterior_sigma[t] / 2.0;
        ++frames;
      }
    }
    const double share = 100.0 * within / frames, share_posterior = 100.0 * within_posterior / frames;
    std::printf("[ figures ] AR(1) phi %.1f: within 2 sigma %.1f %% of %d frames; posterior alone %.1f %%\n", phi,
                share, frames, share_posterior);
    if (phi == 0.0) {
      EXPECT_GE(share, 88.0);
      EXPECT_LE(share, 99.0);
    } else {
      EXPECT_GE(share, 75.0);
      EXPECT_GE(share, share_posterior + 20.0);
    }
  }
}

TEST(CorrelatedSmoothedSigmas, RejectsSeriesOfDifferentLengths) {
  SmoothedParameter parameter;
  parameter.measured = {0.0, 1.0};
  parameter.smoothed = {0.0};
  parameter.own_sigma = parameter.weighed_sigma = parameter.posterior_sigma = {1.0, 1.0};
  EXPECT_THROW(CorrelatedSmoothedSigmas(parameter), Error);
}

}  // namespace
}  // namespace fishmocap
