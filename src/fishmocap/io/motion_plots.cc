#include "fishmocap/io/motion_plots.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>

#include "fishmocap/util/angles.h"

namespace fishmocap {

extern const char* const kMotionPlotsJs;

namespace {

using nlohmann::json;

json Value(const std::optional<double>& value) { return value ? json(*value) : json(nullptr); }
json Value(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

}  // namespace

std::vector<std::vector<KinematicsRow>> MotionKinematics(const std::vector<ViewerFish>& fish,
                                                         const MotionPlotOptions& options) {
  std::vector<std::vector<KinematicsRow>> kinematics;
  for (const ViewerFish& one : fish)
    kinematics.push_back(ComputeKinematics(one.joints, options.chain, options.kinematics));
  return kinematics;
}

std::string MotionPlotJson(const std::vector<ViewerFish>& fish,
                           const std::vector<std::vector<KinematicsRow>>& kinematics,
                           const MotionPlotOptions& options) {
  json plotted = json::array();
  for (size_t i = 0; i < fish.size(); ++i) {
    json k = {{"frame", json::array()},         {"speed_m_s", json::array()},
              {"tail_beat_hz", json::array()},  {"tail_amplitude_m", json::array()},
              {"curvature_1_m", json::array()}, {"z", json::array()},
              {"depth_m", json::array()},       {"spine_curvature_1_m", json::array()}};
    for (const KinematicsRow& row : kinematics[i]) {
      k["frame"].push_back(row.frame);
      k["speed_m_s"].push_back(Value(row.speed));
      k["tail_beat_hz"].push_back(Value(row.tail_beat_frequency));
      k["tail_amplitude_m"].push_back(Value(row.tail_beat_amplitude));
      k["curvature_1_m"].push_back(Value(row.curvature));
      k["z"].push_back(row.position.z());
      k["depth_m"].push_back(options.water_level - row.position.z());
      k["spine_curvature_1_m"].push_back(row.spine_curvature);
    }
    json p = {{"frame", json::array()},          {"status", json::array()},     {"sigma_x_mm", json::array()},
              {"sigma_y_mm", json::array()},     {"sigma_z_mm", json::array()}, {"sigma_yaw_deg", json::array()},
              {"sigma_pitch_deg", json::array()}};
    for (const FishFrameParams& row : fish[i].rows) {
      p["frame"].push_back(row.frame);
      p["status"].push_back(TrackStatusName(row.status));
      p["sigma_x_mm"].push_back(Value(1e3 * row.sigma.position.x()));
      p["sigma_y_mm"].push_back(Value(1e3 * row.sigma.position.y()));
      p["sigma_z_mm"].push_back(Value(1e3 * row.sigma.position.z()));
      p["sigma_yaw_deg"].push_back(Value(Degrees(row.sigma.yaw)));
      p["sigma_pitch_deg"].push_back(Value(Degrees(row.sigma.pitch)));
    }
    plotted.push_back({{"id", fish[i].joints.fish}, {"kinematics", k}, {"params", p}});
  }
  return json({{"fps", options.kinematics.fps}, {"fish", plotted}}).dump();
}

const char* MotionPlotsScript() { return kMotionPlotsJs; }

}  // namespace fishmocap
