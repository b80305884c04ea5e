// The per-frame result files (docs/file-formats.md): params.csv and joints.csv.
// track writes them, evaluate reads them, and synthetic ground truth uses the
// same files.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "fishmocap/model/fish_rig.h"
#include "fishmocap/track/track_status.h"

namespace fishmocap {

// The 1σ uncertainties of a row's pose (params.csv's sigma_* columns); NaN =
// unknown, an empty field (ground truth; a pose without a fit or filter).
struct PoseSigma {
  static constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();
  Eigen::Vector3d position = Eigen::Vector3d::Constant(kUnknown);  // root position, world axes, metres
  double yaw = kUnknown, pitch = kUnknown;                         // radians
  double scale = kUnknown;                                         // of the scale factors, when size is estimated
};

// One row of params.csv: the pose of one fish in one frame.
struct FishFrameParams {
  int frame = 0;
  int fish = 0;
  FishPose pose;        // radians inside; degrees in the file
  double rms_px = 0.0;  // contour rms error, pixels (0 for ground truth)
  int iterations = 0;   // solver iterations (0 for ground truth)
  TrackStatus status = TrackStatus::kOk;
  PoseSigma sigma = {};
  // How surely the row's fish is the track's (track/blob_assignment.h), [0, 1];
  // NaN unknown (a single fish, ground truth, a row that followed no blob).
  double identity_confidence = std::numeric_limits<double>::quiet_NaN();
};

// One row of joints.csv: the world position of one joint.
struct JointPosition {
  int frame = 0;
  int fish = 0;
  std::string joint;         // glTF node name
  Eigen::Vector3d position;  // world frame, metres
};

// params.csv: frame,fish,x,y,z,yaw_deg,pitch_deg,roll_deg,bend_0…bend_{K-1},
// scale_x,scale_y,scale_z,rms_px,iterations,status,sigma_x_mm,sigma_y_mm,
// sigma_z_mm,sigma_yaw_deg,sigma_pitch_deg, and sigma_scale when a row has a
// known scale σ. Bends are in degrees; yaw is written in [−180, 180]; an
// unknown σ is an empty field. Every row must have K bend values. Throws
// fishmocap::Error naming the file.
void WriteParamsCsv(const std::filesystem::path& path, const std::vector<FishFrameParams>& rows);
// params.csv written row by row, as a long run produces them: the columns are
// fixed when it is opened (K bend values; sigma_scale and identity_confidence
// when asked for). Throws fishmocap::Error naming the file when it cannot be
// written, or for a row of another K.
class ParamsCsvWriter {
 public:
  ParamsCsvWriter(const std::filesystem::path& path, int num_bend, bool scale_sigma, bool identity_confidence);
  void Write(const FishFrameParams& row);
  // Flushes and checks the file (also done, without throwing, when destroyed).
  void Close();

 private:
  std::filesystem::path path_;
  std::ofstream stream_;
  size_t num_bend_;
  bool scale_sigma_, identity_confidence_;
};
// Reads params.csv, finding the columns by name (other columns are ignored;
// the sigma_* columns are optional); K is the number of bend_k columns.
// Errors name the file, the line and the column.
std::vector<FishFrameParams> ReadParamsCsv(const std::filesystem::path& path);

// joints.csv: frame,fish,joint,x,y,z.
void WriteJointsCsv(const std::filesystem::path& path, const std::vector<JointPosition>& rows);
// joints.csv written row by row (as ParamsCsvWriter).
class JointsCsvWriter {
 public:
  explicit JointsCsvWriter(const std::filesystem::path& path);
  void Write(const JointPosition& row);
  void Close();

 private:
  std::filesystem::path path_;
  std::ofstream stream_;
};
std::vector<JointPosition> ReadJointsCsv(const std::filesystem::path& path);

}  // namespace fishmocap
