// Constant-velocity Kalman filtering of pose parameters, with a
// Rauch–Tung–Striebel smoother for offline output.
//
// Each parameter i has the state (value, rate) and the model
//   value_{n+1} = value_n + dt · rate_n,  rate_{n+1} = rate_n + w,
// with white acceleration noise of spectral density q_i (units² / s³), i.e.
// the discrete process covariance q_i [dt³/3, dt²/2; dt²/2, dt], and
// measurements of the value with variance r_i (units²): the option's, or the
// measurement's own where a step gives it (a fit's covariance diagonal).
// Parameters are filtered independently (the 2×2 algebra is closed form).
#pragma once

#include <vector>

namespace fishmocap {

struct ConstantVelocityOptions {
  double frame_interval = 1.0 / 57.0;     // seconds between frames, > 0
  std::vector<double> process_noise;      // q_i per parameter, > 0
  std::vector<double> measurement_noise;  // r_i per parameter, > 0
  double initial_rate_variance = 1.0;     // variance of every rate at initialisation, (units / s)², > 0
  // Keep every frame since Initialize for Smooth; false keeps the current
  // frame only (memory flat over a long track; Smooth then gives that frame).
  bool keep_history = true;
  void Check() const;
};

class ConstantVelocityFilter {
 public:
  // Throws fishmocap::Error for invalid options.
  explicit ConstantVelocityFilter(const ConstantVelocityOptions& options);

  int num_params() const { return static_cast<int>(options_.process_noise.size()); }
  bool initialized() const { return !history_.empty(); }

  // Starts a track at a measurement (rates 0); clears the history.
  // `variances`: the measurement's own variance per parameter (> 0 and finite
  // entries replace r_i; others keep it); nullptr = the options' r_i.
  void Initialize(const std::vector<double>& measurement, const std::vector<double>* variances = nullptr);
  // The prediction for the next frame (does not change the filter).
  std::vector<double> PredictNext() const;
  // Its standard deviations, per parameter (the square roots of the predicted
  // value variances).
  std::vector<double> PredictNextSigma() const;
  // Advances one frame and fuses a measurement; without one (lost frame, pass
  // nullptr) the prediction stands. `variances` as for Initialize. Throws
  // when not initialised.
  void Step(const std::vector<double>* measurement, const std::vector<double>* variances = nullptr);
  // The filtered values of the current frame, and their standard deviations.
  std::vector<double> Current() const;
  std::vector<double> CurrentSigma() const;
  // The filtered rates of the current frame (units / s), and with `sigmas`
  // their standard deviations.
  std::vector<double> CurrentRates(std::vector<double>* sigmas = nullptr) const;

  // Smoothed values of every frame since Initialize (RTS), oldest first; with
  // `sigmas`, also their posterior standard deviations. Without keep_history,
  // the current frame's filtered values alone.
  std::vector<std::vector<double>> Smooth(std::vector<std::vector<double>>* sigmas = nullptr) const;

 private:
  struct Estimate {
    double value, rate;
    double p00, p01, p11;  // covariance [[p00, p01], [p01, p11]]
  };
  struct Frame {
    std::vector<Estimate> predicted;  // before the measurement (= filtered at the first frame)
    std::vector<Estimate> filtered;
  };
  Estimate PredictOne(const Estimate& estimate, int i) const;
  double MeasurementVariance(const std::vector<double>* variances, int i) const;

  ConstantVelocityOptions options_;
  std::vector<Frame> history_;
};

// One parameter of a smoothed track (ConstantVelocityFilter::Smooth), frame
// by frame: the measurements, their smoothed values, each measurement's own
// error σ (NaN: unknown), the σ the filter weighed it by (its `variances`
// entry's square root), and Smooth's posterior σ. Angles in radians.
struct SmoothedParameter {
  std::vector<double> measured, smoothed, own_sigma, weighed_sigma, posterior_sigma;
  bool angle = false;  // differences wrapped to (−π, π]
};

// The σ of each smoothed value's error when the measurements err much like
// their neighbours (a depth the views leave open, a silhouette the model
// cannot follow stay so from frame to frame). The smoother takes them for
// independent: it averages about N = (σ_weighed / σ_posterior)² of them,
// but with errors correlated over τ frames such an average varies as N / τ
// independent ones would, so the σ is
//   σ_own · min(1, √τ σ_posterior / σ_weighed),
// τ the integrated correlation time (fit/fit_frame.h,
// IntegratedCorrelationTime) of measured − smoothed along the track; the
// posterior where σ_own or σ_weighed is unknown. Throws fishmocap::Error
// for series of different lengths.
std::vector<double> CorrelatedSmoothedSigmas(const SmoothedParameter& parameter);

}  // namespace fishmocap
