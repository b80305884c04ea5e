#include "fishmocap/pipeline/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>

#include "fishmocap/io/box_plot.h"
#include "fishmocap/io/result_folder.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

constexpr double kDegrees = 180.0 / M_PI;

// A folder's params.csv and joints.csv: directly in it, or in its gt/.
std::filesystem::path ResultFile(const std::filesystem::path& dir, const char* name) {
  if (std::filesystem::exists(dir / name)) return dir / name;
  if (std::filesystem::exists(dir / "gt" / name)) return dir / "gt" / name;
  FISHMOCAP_THROW((dir / name).string() << ": no such file");
}

double WrappedDegrees(double a, double b) { return std::abs(std::remainder(a - b, 2 * M_PI)) * kDegrees; }

struct Summary {
  double mean = 0, median = 0, deviation = 0, max = 0;
};
Summary Summarise(std::vector<double> values) {
  Summary s;
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  s.mean = std::accumulate(values.begin(), values.end(), 0.0) / values.size();
  s.median = values.size() % 2 ? values[values.size() / 2]
                               : 0.5 * (values[values.size() / 2 - 1] + values[values.size() / 2]);
  double sum = 0;
  for (double v : values) sum += (v - s.mean) * (v - s.mean);
  s.deviation = std::sqrt(sum / values.size());
  s.max = values.back();
  return s;
}

}  // namespace

EvaluationResult Evaluate(const std::filesystem::path& gt_dir, const std::filesystem::path& result_dir) {
  EvaluationResult result;
  result.label = std::filesystem::absolute(result_dir).lexically_normal().filename().string();
  if (result.label.empty()) result.label = std::filesystem::absolute(result_dir).parent_path().filename().string();
  const std::vector<FishFrameParams> gt = ReadParamsCsv(ResultFile(gt_dir, "params.csv"));
  const std::vector<FishFrameParams> fitted = ReadParamsCsv(ResultFile(result_dir, "params.csv"));
  const std::vector<JointPosition> gt_joints = ReadJointsCsv(ResultFile(gt_dir, "joints.csv"));
  const std::vector<JointPosition> fitted_joints = ReadJointsCsv(ResultFile(result_dir, "joints.csv"));
  using Key = std::pair<int, int>;  // frame, fish
  std::map<Key, const FishFrameParams*> by_key;
  for (const FishFrameParams& row : fitted) by_key[{row.frame, row.fish}] = &row;
  std::map<Key, std::map<std::string, Eigen::Vector3d>> fitted_joint_map;
  for (const JointPosition& joint : fitted_joints) fitted_joint_map[{joint.frame, joint.fish}][joint.joint] = joint.position;
  std::map<Key, std::vector<const JointPosition*>> gt_joint_map;
  for (const JointPosition& joint : gt_joints) gt_joint_map[{joint.frame, joint.fish}].push_back(&joint);
  for (const FishFrameParams& row : fitted) result.num_lost += !StatusHasPose(row.status);
  for (const FishFrameParams& truth : gt) {
    ++result.num_gt;
    const auto found = by_key.find({truth.frame, truth.fish});
    if (found == by_key.end()) {
      ++result.num_missing;
      continue;
    }
    const FishFrameParams& row = *found->second;
    if (!StatusHasPose(row.status)) continue;
    const Eigen::Vector3d offset_mm = 1000.0 * (row.pose.root_position - truth.pose.root_position);
    result.position_offset_mm.push_back(offset_mm);
    result.position_mm.push_back(offset_mm.norm());
    result.yaw_deg.push_back(WrappedDegrees(row.pose.yaw, truth.pose.yaw));
    result.pitch_deg.push_back(WrappedDegrees(row.pose.pitch, truth.pose.pitch));
    const double bend = std::accumulate(row.pose.bend.begin(), row.pose.bend.end(), 0.0);
    const double true_bend = std::accumulate(truth.pose.bend.begin(), truth.pose.bend.end(), 0.0);
    result.bending_deg.push_back(std::abs(bend - true_bend) * kDegrees);
    const auto& truth_joints = gt_joint_map[{truth.frame, truth.fish}];
    const auto& fitted_frame = fitted_joint_map[{truth.frame, truth.fish}];
    double sum = 0.0;
    int count = 0;
    for (const JointPosition* joint : truth_joints) {
      const auto other = fitted_frame.find(joint->joint);
      if (other == fitted_frame.end()) continue;
      sum += 1000.0 * (other->second - joint->position).norm();
      ++count;
    }
    if (count > 0) result.joint_mm.push_back(sum / count);
    if (!truth_joints.empty()) {
      const auto tail = fitted_frame.find(truth_joints.back()->joint);
      if (tail != fitted_frame.end()) result.tail_mm.push_back(1000.0 * (tail->second - truth_joints.back()->position).norm());
    }
  }
  return result;
}

PositionBias ComputePositionBias(const EvaluationResult& result) {
  PositionBias bias;
  const std::vector<Eigen::Vector3d>& offsets = result.position_offset_mm;
  if (offsets.empty()) return bias;
  for (const Eigen::Vector3d& offset : offsets) bias.mean_offset_mm += offset;
  bias.mean_offset_mm /= static_cast<double>(offsets.size());
  for (const Eigen::Vector3d& offset : offsets) bias.mean_error_about_it_mm += (offset - bias.mean_offset_mm).norm();
  bias.mean_error_about_it_mm /= static_cast<double>(offsets.size());
  return bias;
}

void PrintEvaluation(const std::vector<EvaluationResult>& results, std::ostream& out) {
  char line[256];
  for (const EvaluationResult& result : results) {
    out << result.label << ": " << result.position_mm.size() << " of " << result.num_gt << " ground-truth rows compared, "
        << result.num_missing << " missing, " << result.num_lost << " lost\n";
    std::snprintf(line, sizeof(line), "  %-16s %10s %10s %10s %10s\n", "error", "mean", "median", "std", "max");
    out << line;
    const std::pair<const char*, const std::vector<double>*> rows[] = {
        {"position (mm)", &result.position_mm}, {"yaw (deg)", &result.yaw_deg},
        {"pitch (deg)", &result.pitch_deg},     {"bending (deg)", &result.bending_deg},
        {"joints (mm)", &result.joint_mm},      {"tail (mm)", &result.tail_mm}};
    for (const auto& [name, values] : rows) {
      const Summary s = Summarise(*values);
      std::snprintf(line, sizeof(line), "  %-16s %10.3f %10.3f %10.3f %10.3f\n", name, s.mean, s.median, s.deviation,
                    s.max);
      out << line;
    }
    const PositionBias bias = ComputePositionBias(result);
    const Eigen::Vector3d& offset = bias.mean_offset_mm;
    std::snprintf(line, sizeof(line),
                  "  mean offset (mm) x %+.3f, y %+.3f, z %+.3f (length %.3f); about it, mean position error %.3f\n",
                  offset.x(), offset.y(), offset.z(), offset.norm(), bias.mean_error_about_it_mm);
    out << line;
  }
}

void WriteEvaluationPlots(const std::vector<EvaluationResult>& results, const std::filesystem::path& dir) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) FISHMOCAP_THROW(dir.string() << ": cannot create the plot folder (" << error.message() << ")");
  auto series = [&](std::vector<double> EvaluationResult::*member, const std::string& suffix) {
    std::vector<BoxPlotSeries> all;
    for (const EvaluationResult& result : results) all.push_back({result.label + suffix, result.*member});
    return all;
  };
  WriteBoxPlotSvg(dir / "position.svg", "Position error", "mm", series(&EvaluationResult::position_mm, ""));
  std::vector<BoxPlotSeries> rotation = series(&EvaluationResult::pitch_deg, " pitch");
  const std::vector<BoxPlotSeries> yaw = series(&EvaluationResult::yaw_deg, " yaw");
  rotation.insert(rotation.end(), yaw.begin(), yaw.end());
  WriteBoxPlotSvg(dir / "rotation.svg", "Pitch and yaw error", "degrees", rotation);
  WriteBoxPlotSvg(dir / "bending.svg", "Bending error (total lateral turning)", "degrees",
                  series(&EvaluationResult::bending_deg, ""));
  WriteBoxPlotSvg(dir / "joints.svg", "Mean joint error", "mm", series(&EvaluationResult::joint_mm, ""));
}

}  // namespace fishmocap
