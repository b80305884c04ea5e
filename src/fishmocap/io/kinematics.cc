#include "fishmocap/io/kinematics.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "fishmocap/model/fish_rig.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Centred moving average of half-width `half` over [begin, end) of one run;
// near the run's ends the window shrinks symmetrically, so it stays centred.
std::vector<Eigen::Vector3d> Smooth(const std::vector<Eigen::Vector3d>& values, int begin, int end, int half) {
  std::vector<Eigen::Vector3d> smoothed(values.begin() + begin, values.begin() + end);
  if (half == 0) return smoothed;
  for (int i = begin; i < end; ++i) {
    const int reach = std::min({half, i - begin, end - 1 - i});
    const int low = i - reach, high = i + reach;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int k = low; k <= high; ++k) sum += values[k];
    smoothed[i - begin] = sum / double(high - low + 1);
  }
  return smoothed;
}

// Central difference of x at i (one-sided at the ends of [0, n)), per frame;
// nullopt for n == 1.
template <typename V>
std::optional<V> Derivative(const std::vector<V>& x, int i) {
  const int n = int(x.size());
  if (n < 2) return std::nullopt;
  if (i == 0) return V(x[1] - x[0]);
  if (i == n - 1) return V(x[n - 1] - x[n - 2]);
  return V((x[i + 1] - x[i - 1]) / 2.0);
}

// An extreme of a sampled signal: fractional sample index and value, refined
// by the parabola through it and its neighbours.
struct Extreme {
  double index;
  double value;
};

Extreme Refine(const std::vector<double>& x, int i) {
  if (i == 0 || i + 1 == int(x.size())) return {double(i), x[i]};
  const double denominator = x[i - 1] - 2.0 * x[i] + x[i + 1];
  if (denominator == 0.0) return {double(i), x[i]};
  const double shift = std::clamp(0.5 * (x[i - 1] - x[i + 1]) / denominator, -0.5, 0.5);
  return {i + shift, x[i] - 0.25 * (x[i - 1] - x[i + 1]) * shift};
}

// Alternating maxima and minima of x; an extreme is accepted once x has
// moved back from it by more than `threshold`.
std::vector<Extreme> FindExtremes(const std::vector<double>& x, double threshold) {
  std::vector<Extreme> extremes;
  int max_index = 0, min_index = 0;
  int looking = 0;  // +1: for a maximum, −1: for a minimum, 0: either
  for (int i = 0; i < int(x.size()); ++i) {
    if (x[i] > x[max_index]) max_index = i;
    if (x[i] < x[min_index]) min_index = i;
    // The first sample is no extreme: the track starts there, not the turn
    // of the tail (its first half beat would be cut short).
    if (looking >= 0 && x[i] < x[max_index] - threshold) {
      if (max_index > 0) extremes.push_back(Refine(x, max_index));
      min_index = i;
      looking = -1;
    } else if (looking <= 0 && x[i] > x[min_index] + threshold) {
      if (min_index > 0) extremes.push_back(Refine(x, min_index));
      max_index = i;
      looking = 1;
    }
  }
  return extremes;
}

// x minus its centred moving average over `window` samples (a fractional
// length weights the two end samples). Near the ends the window keeps its
// length and moves inside the series: a window shrunk towards the end
// sample would follow the oscillation itself and flatten the first and the
// last beats.
std::vector<double> Detrend(const std::vector<double>& x, double window) {
  const int n = int(x.size());
  std::vector<double> result(n);
  const double half = 0.5 * std::max(window - 1.0, 0.0);
  const int whole = std::min(int(std::floor(half)), (n - 1) / 2);
  const double edge = whole < int(std::floor(half)) ? 0.0 : half - whole;  // weight of the samples at ±(whole + 1)
  for (int i = 0; i < n; ++i) {
    const int centre = std::clamp(i, whole + (edge > 0.0 ? 1 : 0), n - 1 - whole - (edge > 0.0 ? 1 : 0));
    double sum = 0.0, weight = 0.0;
    for (int k = centre - whole; k <= centre + whole; ++k, weight += 1.0) sum += x[size_t(k)];
    if (edge > 0.0 && centre - whole - 1 >= 0 && centre + whole + 1 < n) {
      sum += edge * (x[size_t(centre - whole - 1)] + x[size_t(centre + whole + 1)]);
      weight += 2.0 * edge;
    }
    result[size_t(i)] = x[size_t(i)] - sum / weight;
  }
  return result;
}

std::string Field(const std::optional<double>& value) {
  if (!value) return "";
  std::ostringstream text;
  text << std::setprecision(10) << *value;
  return text.str();
}

}  // namespace

void KinematicsOptions::Check() const {
  FISHMOCAP_CHECK(std::isfinite(fps) && fps > 0.0) << "the frame rate must be > 0, got " << fps;
  FISHMOCAP_CHECK(smooth_frames >= 0) << "the smoothing half-width must be >= 0 frames, got " << smooth_frames;
  FISHMOCAP_CHECK(tail_detrend_window >= 0.0) << "the detrending window must be >= 0 s, got " << tail_detrend_window;
  FISHMOCAP_CHECK(min_tail_excursion > 0.0) << "the tail excursion threshold must be > 0, got " << min_tail_excursion;
}

std::vector<KinematicsRow> ComputeKinematics(const JointTrack& track, const std::vector<std::string>& chain,
                                             const KinematicsOptions& options) {
  options.Check();
  std::vector<int> chain_index;
  for (const std::string& name : chain.empty() ? track.joint_names : chain) {
    const auto found = std::find(track.joint_names.begin(), track.joint_names.end(), name);
    FISHMOCAP_CHECK(found != track.joint_names.end()) << "fish " << track.fish << " has no joint '" << name << "'";
    chain_index.push_back(int(found - track.joint_names.begin()));
  }
  FISHMOCAP_CHECK(chain_index.size() >= 3) << "fish " << track.fish << ": the chain needs at least 3 joints";
  const int num_frames = int(track.frames.size());
  std::vector<Eigen::Vector3d> root(num_frames), axis(num_frames);
  for (int f = 0; f < num_frames; ++f) {
    root[f] = track.positions[f][chain_index[0]];
    axis[f] = root[f] - track.positions[f][chain_index[1]];
  }

  std::vector<KinematicsRow> rows(num_frames);
  for (int begin = 0; begin < num_frames;) {
    int end = begin + 1;
    while (end < num_frames && track.frames[end] == track.frames[end - 1] + 1) ++end;
    const int n = end - begin;
    const std::vector<Eigen::Vector3d> position = Smooth(root, begin, end, options.smooth_frames);
    const std::vector<Eigen::Vector3d> body_axis = Smooth(axis, begin, end, options.smooth_frames);

    std::vector<double> heading(n), lateral(n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d& d = body_axis[i];
      heading[i] = std::atan2(d.y(), d.x());
      if (i > 0) heading[i] = heading[i - 1] + std::remainder(heading[i] - heading[i - 1], 2.0 * kPi);
      const Eigen::Vector3d& raw = axis[begin + i];
      const Eigen::Vector3d left = Eigen::Vector3d(-raw.y(), raw.x(), 0.0).normalized();
      lateral[i] = (track.positions[begin + i][chain_index.back()] - root[begin + i]).dot(left);
    }
    double chain_length = 0.0;
    for (size_t c = 0; c + 1 < chain_index.size(); ++c) {
      chain_length += (track.positions[begin][chain_index[c + 1]] - track.positions[begin][chain_index[c]]).norm();
    }
    // The slow part of the excursion (turning) is removed by subtracting its
    // centred moving average over the detrending window.
    const std::vector<double> oscillation = Detrend(lateral, options.tail_detrend_window * options.fps);
    const std::vector<Extreme> extremes = FindExtremes(oscillation, options.min_tail_excursion * chain_length);

    for (int i = 0; i < n; ++i) {
      KinematicsRow& row = rows[begin + i];
      row.frame = track.frames[begin + i];
      row.fish = track.fish;
      row.time = row.frame / options.fps;
      row.position = position[i];
      if (const std::optional<Eigen::Vector3d> velocity = Derivative(position, i)) {
        const Eigen::Vector3d v = *velocity * options.fps;
        row.speed = v.norm();
        if (i > 0 && i + 1 < n) {
          const Eigen::Vector3d a = (position[i + 1] - 2.0 * position[i] + position[i - 1]) * options.fps * options.fps;
          row.acceleration = a.norm();
          if (*row.speed > 0.0) row.tangential_acceleration = v.dot(a) / *row.speed;
        }
      }
      const Eigen::Vector3d& d = body_axis[i];
      row.heading = Degrees(std::remainder(heading[i], 2.0 * kPi));
      row.pitch = Degrees(std::atan2(d.z(), std::hypot(d.x(), d.y())));
      if (const std::optional<double> turning = Derivative(heading, i)) {
        row.turning_rate = Degrees(*turning * options.fps);
      }
      double turning_sum = 0.0, length = 0.0;
      const std::vector<Eigen::Vector3d>& joints = track.positions[begin + i];
      for (size_t c = 0; c + 1 < chain_index.size(); ++c) {
        const Eigen::Vector3d segment = joints[chain_index[c + 1]] - joints[chain_index[c]];
        length += segment.norm();
        if (c + 2 < chain_index.size()) {
          const Eigen::Vector3d next = joints[chain_index[c + 2]] - joints[chain_index[c + 1]];
          const double turning = std::atan2(segment.cross(next).norm(), segment.dot(next));
          const double mean_length = 0.5 * (segment.norm() + next.norm());
          turning_sum += turning;
          row.spine_curvature.push_back(mean_length > 0.0 ? turning / mean_length : 0.0);
        }
      }
      if (length > 0.0) row.curvature = turning_sum / length;
    }

    // Half beat k runs from extreme k to k + 1. Its frequency is the mean
    // over the full beats that contain it (extreme k−1 to k+1 and k to k+2),
    // which a slow drift of the excursion does not bias; its amplitude is the
    // mean of the half excursions of those beats.
    const int num_extremes = int(extremes.size());
    for (int k = 0; k + 1 < num_extremes; ++k) {
      double periods = 0.0, excursions = 0.0;
      int count = 0;
      for (int first = k - 1; first <= k; ++first) {
        if (first < 0 || first + 2 >= num_extremes) continue;
        periods += (extremes[first + 2].index - extremes[first].index) / options.fps;
        excursions += 0.25 * (std::abs(extremes[first + 1].value - extremes[first].value) +
                              std::abs(extremes[first + 2].value - extremes[first + 1].value));
        ++count;
      }
      if (count == 0 || !(periods > 0.0)) continue;
      for (int i = int(std::ceil(extremes[k].index)); i < extremes[k + 1].index && i < n; ++i) {
        rows[begin + i].tail_beat_frequency = count / periods;
        rows[begin + i].tail_beat_amplitude = excursions / count;
      }
    }
    begin = end;
  }
  return rows;
}

std::vector<std::string> KinematicsChain(const FishModel* model) {
  std::vector<std::string> chain;
  if (model == nullptr) return chain;
  const FishRig rig(*model);
  for (int joint : rig.chain()) chain.push_back(model->joints[joint].name);
  return chain;
}

KinematicsSummary SummariseKinematics(const std::vector<KinematicsRow>& rows) {
  KinematicsSummary summary;
  summary.frames = int(rows.size());
  double speed_sum = 0.0, frequency_sum = 0.0;
  int speeds = 0, frequencies = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (i > 0 && rows[i].frame == rows[i - 1].frame + 1) {
      summary.path_length_m += (rows[i].position - rows[i - 1].position).norm();
    }
    if (rows[i].speed) {
      speed_sum += *rows[i].speed;
      ++speeds;
    }
    if (rows[i].tail_beat_frequency) {
      frequency_sum += *rows[i].tail_beat_frequency;
      ++frequencies;
    }
  }
  if (speeds > 0) summary.mean_speed = speed_sum / speeds;
  if (frequencies > 0) summary.mean_tail_beat_frequency = frequency_sum / frequencies;
  return summary;
}

void WriteKinematicsCsv(const std::filesystem::path& path, const std::vector<KinematicsRow>& rows) {
  std::ofstream stream(path);
  FISHMOCAP_CHECK(bool(stream)) << path.string() << ": cannot open the file for writing";
  stream << "frame,fish,time_s,x,y,z,speed_m_s,acceleration_m_s2,tangential_acceleration_m_s2,heading_deg,"
            "pitch_deg,turning_rate_deg_s,tail_beat_hz,tail_amplitude_m,curvature_1_m\n";
  for (const KinematicsRow& row : rows) {
    stream << row.frame << ',' << row.fish << ',' << Field(row.time) << ',' << Field(row.position.x()) << ','
           << Field(row.position.y()) << ',' << Field(row.position.z()) << ',' << Field(row.speed) << ','
           << Field(row.acceleration) << ',' << Field(row.tangential_acceleration) << ',' << Field(row.heading) << ','
           << Field(row.pitch) << ',' << Field(row.turning_rate) << ',' << Field(row.tail_beat_frequency) << ','
           << Field(row.tail_beat_amplitude) << ',' << Field(row.curvature) << '\n';
  }
  FISHMOCAP_CHECK(bool(stream.flush())) << path.string() << ": cannot write the file";
}

}  // namespace fishmocap
