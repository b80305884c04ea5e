#include "fishmocap/track/kalman.h"

#include <algorithm>
#include <cmath>

#include "fishmocap/fit/fit_frame.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

void ConstantVelocityOptions::Check() const {
  FISHMOCAP_CHECK(frame_interval > 0) << "frame interval must be positive";
  FISHMOCAP_CHECK(!process_noise.empty() && process_noise.size() == measurement_noise.size())
      << "one process and one measurement noise per parameter";
  for (size_t i = 0; i < process_noise.size(); ++i) {
    FISHMOCAP_CHECK(process_noise[i] > 0 && measurement_noise[i] > 0) << "noise of parameter " << i << " must be > 0";
  }
  FISHMOCAP_CHECK(initial_rate_variance > 0);
}

ConstantVelocityFilter::ConstantVelocityFilter(const ConstantVelocityOptions& options) : options_(options) {
  options_.Check();
}

ConstantVelocityFilter::Estimate ConstantVelocityFilter::PredictOne(const Estimate& e, int i) const {
  const double dt = options_.frame_interval, q = options_.process_noise[i];
  Estimate next;
  next.value = e.value + dt * e.rate;
  next.rate = e.rate;
  // F P F^T + Q with F = [1 dt; 0 1].
  next.p00 = e.p00 + 2 * dt * e.p01 + dt * dt * e.p11 + q * dt * dt * dt / 3;
  next.p01 = e.p01 + dt * e.p11 + q * dt * dt / 2;
  next.p11 = e.p11 + q * dt;
  return next;
}

double ConstantVelocityFilter::MeasurementVariance(const std::vector<double>* variances, int i) const {
  if (variances == nullptr) return options_.measurement_noise[i];
  const double variance = (*variances)[i];
  return variance > 0.0 && std::isfinite(variance) ? variance : options_.measurement_noise[i];
}

void ConstantVelocityFilter::Initialize(const std::vector<double>& measurement, const std::vector<double>* variances) {
  FISHMOCAP_CHECK_EQ(static_cast<int>(measurement.size()), num_params());
  if (variances) {
    FISHMOCAP_CHECK_EQ(static_cast<int>(variances->size()), num_params());
  }
  Frame frame;
  for (int i = 0; i < num_params(); ++i) {
    frame.filtered.push_back(
        {measurement[i], 0.0, MeasurementVariance(variances, i), 0.0, options_.initial_rate_variance});
  }
  frame.predicted = frame.filtered;
  history_ = {frame};
}

std::vector<double> ConstantVelocityFilter::PredictNext() const {
  FISHMOCAP_CHECK(initialized()) << "the filter has no track";
  std::vector<double> values;
  for (int i = 0; i < num_params(); ++i) values.push_back(PredictOne(history_.back().filtered[i], i).value);
  return values;
}

std::vector<double> ConstantVelocityFilter::PredictNextSigma() const {
  FISHMOCAP_CHECK(initialized()) << "the filter has no track";
  std::vector<double> sigmas;
  for (int i = 0; i < num_params(); ++i) sigmas.push_back(std::sqrt(PredictOne(history_.back().filtered[i], i).p00));
  return sigmas;
}

void ConstantVelocityFilter::Step(const std::vector<double>* measurement, const std::vector<double>* variances) {
  FISHMOCAP_CHECK(initialized()) << "the filter has no track";
  if (measurement) {
    FISHMOCAP_CHECK_EQ(static_cast<int>(measurement->size()), num_params());
  }
  if (variances) {
    FISHMOCAP_CHECK_EQ(static_cast<int>(variances->size()), num_params());
  }
  Frame frame;
  for (int i = 0; i < num_params(); ++i) {
    const Estimate predicted = PredictOne(history_.back().filtered[i], i);
    frame.predicted.push_back(predicted);
    Estimate filtered = predicted;
    if (measurement) {
      const double innovation = (*measurement)[i] - predicted.value;
      const double s = predicted.p00 + MeasurementVariance(variances, i);
      const double k0 = predicted.p00 / s, k1 = predicted.p01 / s;
      filtered.value += k0 * innovation;
      filtered.rate += k1 * innovation;
      filtered.p00 = (1 - k0) * predicted.p00;
      filtered.p01 = (1 - k0) * predicted.p01;
      filtered.p11 = predicted.p11 - k1 * predicted.p01;
    }
    frame.filtered.push_back(filtered);
  }
  if (options_.keep_history) {
    history_.push_back(std::move(frame));
  } else {
    history_.back() = std::move(frame);
  }
}

std::vector<double> ConstantVelocityFilter::Current() const {
  FISHMOCAP_CHECK(initialized()) << "the filter has no track";
  std::vector<double> values;
  for (const Estimate& e : history_.back().filtered) values.push_back(e.value);
  return values;
}

std::vector<double> ConstantVelocityFilter::CurrentSigma() const {
  FISHMOCAP_CHECK(initialized()) << "the filter has no track";
  std::vector<double> sigmas;
  for (const Estimate& e : history_.back().filtered) sigmas.push_back(std::sqrt(e.p00));
  return sigmas;
}

std::vector<double> ConstantVelocityFilter::CurrentRates(std::vector<double>* sigmas) const {
  FISHMOCAP_CHECK(initialized()) << "the filter has no track";
  std::vector<double> rates;
  if (sigmas) sigmas->clear();
  for (const Estimate& e : history_.back().filtered) {
    rates.push_back(e.rate);
    if (sigmas) sigmas->push_back(std::sqrt(e.p11));
  }
  return rates;
}

std::vector<std::vector<double>> ConstantVelocityFilter::Smooth(std::vector<std::vector<double>>* sigmas) const {
  const int n = static_cast<int>(history_.size());
  std::vector<std::vector<double>> smoothed(n, std::vector<double>(num_params()));
  if (sigmas) sigmas->assign(n, std::vector<double>(num_params()));
  const double dt = options_.frame_interval;
  for (int i = 0; i < num_params(); ++i) {
    Estimate next = history_.back().filtered[i];
    smoothed[n - 1][i] = next.value;
    if (sigmas) (*sigmas)[n - 1][i] = std::sqrt(next.p00);
    for (int k = n - 2; k >= 0; --k) {
      const Estimate& f = history_[k].filtered[i];
      const Estimate& p = history_[k + 1].predicted[i];
      // Gain C = P_f F^T P_p^{-1} (2×2).
      const double a00 = f.p00 + dt * f.p01, a01 = f.p01, a10 = f.p01 + dt * f.p11, a11 = f.p11;
      const double det = p.p00 * p.p11 - p.p01 * p.p01;
      const double i00 = p.p11 / det, i01 = -p.p01 / det, i11 = p.p00 / det;
      const double c00 = a00 * i00 + a01 * i01, c01 = a00 * i01 + a01 * i11;
      const double c10 = a10 * i00 + a11 * i01, c11 = a10 * i01 + a11 * i11;
      const double dv = next.value - p.value, dr = next.rate - p.rate;
      Estimate s = f;
      s.value = f.value + c00 * dv + c01 * dr;
      s.rate = f.rate + c10 * dv + c11 * dr;
      // Covariance: P_f + C (P_s,next − P_p) C^T.
      const double d00 = next.p00 - p.p00, d01 = next.p01 - p.p01, d11 = next.p11 - p.p11;
      const double e00 = c00 * d00 + c01 * d01, e01 = c00 * d01 + c01 * d11;
      const double e10 = c10 * d00 + c11 * d01, e11 = c10 * d01 + c11 * d11;
      s.p00 = f.p00 + e00 * c00 + e01 * c01;
      s.p01 = f.p01 + e00 * c10 + e01 * c11;
      s.p11 = f.p11 + e10 * c10 + e11 * c11;
      smoothed[k][i] = s.value;
      if (sigmas) (*sigmas)[k][i] = std::sqrt(std::max(0.0, s.p00));
      next = s;
    }
  }
  return smoothed;
}

std::vector<double> CorrelatedSmoothedSigmas(const SmoothedParameter& p) {
  const size_t n = p.measured.size();
  FISHMOCAP_REQUIRE(p.smoothed.size() == n && p.own_sigma.size() == n && p.weighed_sigma.size() == n &&
                    p.posterior_sigma.size() == n)
      << "CorrelatedSmoothedSigmas: the series differ in length";
  std::vector<double> differences(n);
  for (size_t i = 0; i < n; ++i) {
    differences[i] = p.measured[i] - p.smoothed[i];
    if (p.angle) differences[i] = std::remainder(differences[i], 2.0 * kPi);
  }
  const double root_tau = std::sqrt(IntegratedCorrelationTime(differences.data(), {int(n)}));
  std::vector<double> sigmas = p.posterior_sigma;
  for (size_t i = 0; i < n; ++i) {
    const double own = p.own_sigma[i], weighed = p.weighed_sigma[i];
    if (std::isfinite(own) && std::isfinite(weighed) && weighed > 0.0) {
      sigmas[i] = own * std::min(1.0, root_tau * p.posterior_sigma[i] / weighed);
    }
  }
  return sigmas;
}

}  // namespace fishmocap
