#include "fishmocap/track/kalman.h"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// The batch maximum-a-posteriori estimate of the same linear-Gaussian model:
// minimise over all states (value_k, rate_k) the prior at frame 0, the process
// terms and the measurement terms, by one dense linear solve. The RTS
// smoother must equal it (an independent formulation).
std::vector<double> BatchEstimate(const std::vector<double>& measurements, const std::vector<bool>& measured,
                                  double dt, double q, double r, double rate_variance) {
  const int n = static_cast<int>(measurements.size());
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(2 * n);
  // Prior: value_0 ~ N(z_0, r), rate_0 ~ N(0, rate_variance).
  h(0, 0) += 1 / r;
  g(0) += measurements[0] / r;
  h(1, 1) += 1 / rate_variance;
  Eigen::Matrix2d process;
  process << q * dt * dt * dt / 3, q * dt * dt / 2, q * dt * dt / 2, q * dt;
  const Eigen::Matrix2d information = process.inverse();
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
  ConstantVelocityOptions options;
  options.frame_interval = dt;
  options.process_noise = {q};
  options.measurement_noise = {r};
  options.initial_rate_variance = rate_variance;
  ConstantVelocityFilter filter(options);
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

TEST(ConstantVelocityFilter, RejectsBadUse) {
  ConstantVelocityOptions options;
  options.process_noise = {1.0};
  options.measurement_noise = {0.0};
  EXPECT_THROW(ConstantVelocityFilter{options}, Error);
  options.measurement_noise = {1.0};
  ConstantVelocityFilter filter(options);
  EXPECT_THROW(filter.Step(nullptr), Error);
}

}  // namespace
}  // namespace fishmocap
