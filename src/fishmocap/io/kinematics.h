// Swimming kinematics from joint trajectories (joints.csv). Definitions,
// units and the algorithms are in docs/kinematics.md; in short, for one fish
// with chain joints p_0 (root, the head) … p_{n−1} (tail end), world frame:
//   - speed |v| and acceleration |a| of the root, v and a by central
//     differences of the (optionally smoothed) root trajectory, m/s and m/s²;
//     tangential acceleration v·a/|v| (m/s²);
//   - heading and pitch of the body axis p_0 − p_1 (degrees; heading from +x
//     towards +y in (−180, 180], pitch nose up positive) and the turning rate,
//     the central difference of the unwrapped heading (deg/s);
//   - tail-beat frequency (Hz) and amplitude (m) from the extremes of the
//     lateral tail excursion (p_{n−1} − p_0) · left, left = the horizontal
//     unit vector 90° to the left of the body axis, minus its moving average:
//     a frame between two extremes of this oscillation gets 1 / the duration
//     of the full beats (extreme to the next-but-one) around it, and half
//     their excursion (the mean of their half-beat excursions, halved);
//   - body curvature: the sum of the absolute turning angles between
//     consecutive chain segments over the chain's length (1/m).
// Derivatives use only neighbours one frame away; a value that cannot be
// formed (a track end for acceleration, a frame outside any half beat) is
// empty.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "fishmocap/io/result_folder.h"
#include "fishmocap/model/fish_model.h"

namespace fishmocap {

struct KinematicsOptions {
  double fps = 57.0;  // frames per second: consecutive frames are 1 / fps s apart; > 0
  // Half-width, in frames, of the centred moving average applied to the root
  // trajectory and the body axis before differentiating (0 = none; the
  // window is truncated at gaps and track ends). The tail and the curvature
  // are never smoothed. >= 0.
  int smooth_frames = 0;
  // An extreme of the tail oscillation counts only once the oscillation has
  // come back from it by more than this fraction of the chain's length (its
  // first frame in each run of consecutive frames): hysteresis against
  // noise; > 0. 0.005 is 0.25 mm on a 5 cm fish.
  double min_tail_excursion = 0.005;
  // Length of the centred moving average subtracted from the lateral tail
  // excursion before its extremes are sought (removes turning), seconds;
  // >= 0 (0 = none). 0.35 s spans one beat at 3 Hz and two at 6 Hz.
  double tail_detrend_window = 0.35;
  // Throws fishmocap::Error for values out of range.
  void Check() const;
};

// The kinematics of one fish in one frame (see the top of this file).
struct KinematicsRow {
  int frame = 0;
  int fish = 0;
  double time = 0.0;                                          // frame / fps, seconds
  Eigen::Vector3d position = Eigen::Vector3d::Zero();         // root, world frame, metres (smoothed)
  std::optional<double> speed;                                // m/s
  std::optional<double> acceleration;                         // |a|, m/s²
  std::optional<double> tangential_acceleration;              // m/s², positive when speeding up
  std::optional<double> heading;                              // degrees
  std::optional<double> pitch;                                // degrees
  std::optional<double> turning_rate;                         // deg/s, positive turning from +x towards +y
  std::optional<double> tail_beat_frequency;                  // Hz
  std::optional<double> tail_beat_amplitude;                  // m
  std::optional<double> curvature;                            // 1/m
  // Curvature along the spine, not in kinematics.csv: per interior chain
  // joint c (1 … n−2), the absolute turning angle between its two segments
  // over their mean length (1/m; 0 where both have zero length).
  std::vector<double> spine_curvature;
};

// Kinematics of one fish. `chain` names the chain joints, root first and
// tail end last (at least 3); empty = the track's joints in their order.
// Throws fishmocap::Error when a chain joint is not in the track or the
// options are invalid.
std::vector<KinematicsRow> ComputeKinematics(const JointTrack& track, const std::vector<std::string>& chain,
                                             const KinematicsOptions& options);

// The chain names of `model`'s rig (root to tail end), as ComputeKinematics
// takes them; empty (the joints in their joints.csv order) for nullptr.
std::vector<std::string> KinematicsChain(const FishModel* model);

// One fish's figures over its rows (consecutive frames are those whose frame
// numbers differ by 1).
struct KinematicsSummary {
  int frames = 0;                                  // rows
  double path_length_m = 0.0;                      // Σ |position_{f+1} − position_f| over consecutive frames, metres
  std::optional<double> mean_speed;                // mean of the known speeds, m/s
  std::optional<double> mean_tail_beat_frequency;  // mean of the known tail-beat frequencies, Hz
};
KinematicsSummary SummariseKinematics(const std::vector<KinematicsRow>& rows);

// kinematics.csv: frame,fish,time_s,x,y,z,speed_m_s,acceleration_m_s2,
// tangential_acceleration_m_s2,heading_deg,pitch_deg,turning_rate_deg_s,
// tail_beat_hz,tail_amplitude_m,curvature_1_m; empty fields for empty values.
// Throws fishmocap::Error when the file cannot be written.
void WriteKinematicsCsv(const std::filesystem::path& path, const std::vector<KinematicsRow>& rows);

}  // namespace fishmocap
