// The plotted motion of the viewer page and the run report: per fish and
// frame, the kinematics of ComputeKinematics (kinematics.h, as
// `export kinematics` writes them to kinematics.csv), the depth, the pose σ
// and the status words of params.csv, as one JSON object that
// motion_plots.js draws as rows of plots synchronised with a frame.
#pragma once

#include <string>
#include <vector>

#include "fishmocap/io/kinematics.h"
#include "fishmocap/io/viewer_page.h"

namespace fishmocap {

struct MotionPlotOptions {
  // The kinematics' options; fps also places the frames in time.
  KinematicsOptions kinematics;
  // The chain for ComputeKinematics (KinematicsChain); empty = the joints in
  // their joints.csv order.
  std::vector<std::string> chain;
  double water_level = 0.0;  // metres above the tank floor; depth = water_level − z
};

// The kinematics of every fish, in the order of `fish`. Throws
// fishmocap::Error as ComputeKinematics does.
std::vector<std::vector<KinematicsRow>> MotionKinematics(const std::vector<ViewerFish>& fish,
                                                         const MotionPlotOptions& options);

// The JSON text of the plots (docs/exports.md, "Plots"): {"fps", "fish": [per
// fish {"id", "kinematics": {"frame", "speed_m_s", "tail_beat_hz",
// "tail_amplitude_m", "curvature_1_m", "z", "depth_m": arrays over the
// kinematics' rows, named as kinematics.csv's columns, null for an empty
// value; "spine_curvature_1_m": per row, KinematicsRow::spine_curvature},
// "params": {"frame", "status", "sigma_x_mm", "sigma_y_mm", "sigma_z_mm",
// "sigma_yaw_deg", "sigma_pitch_deg": arrays over every params.csv row of the
// fish, null for an unknown σ}}]}. `kinematics` is MotionKinematics's.
std::string MotionPlotJson(const std::vector<ViewerFish>& fish,
                           const std::vector<std::vector<KinematicsRow>>& kinematics, const MotionPlotOptions& options);

// The script motion_plots.js (an ES module, embedded at build time), which
// pages load through a blob: URL.
const char* MotionPlotsScript();

}  // namespace fishmocap
