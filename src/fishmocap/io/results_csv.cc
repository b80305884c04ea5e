#include "fishmocap/io/results_csv.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

std::vector<std::string> SplitComma(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream stream(line);
  std::string field;
  while (std::getline(stream, field, ',')) fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

std::string Format(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.9g", value);
  return buffer;
}

// Reads the lines of a CSV file after checking its header with `check_header`.
template <typename RowParser>
void ReadCsv(const std::filesystem::path& path,
             const std::function<void(const std::vector<std::string>&)>& check_header, RowParser parse_row) {
  std::ifstream stream(path);
  if (!stream) FISHMOCAP_THROW(path.string() << ": cannot open");
  std::string line;
  if (!std::getline(stream, line)) FISHMOCAP_THROW(path.string() << ":1: empty file, expected a header");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  check_header(SplitComma(line));
  for (int number = 2; std::getline(stream, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    try {
      parse_row(SplitComma(line));
    } catch (const Error& error) {
      FISHMOCAP_THROW(path.string() << ":" << number << ": " << error.what());
    }
  }
}

double ParseNumber(const std::string& field, const char* column) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(field.data(), field.data() + field.size(), value);
  if (error != std::errc() || end != field.data() + field.size()) {
    FISHMOCAP_THROW("column " << column << ": '" << field << "' is not a number");
  }
  return value;
}

int ParseInt(const std::string& field, const char* column) {
  const double value = ParseNumber(field, column);
  if (value != std::floor(value)) FISHMOCAP_THROW("column " << column << ": '" << field << "' is not a whole number");
  if (!(value >= std::numeric_limits<int>::min() && value <= std::numeric_limits<int>::max())) {
    FISHMOCAP_THROW("column " << column << ": '" << field << "' is out of range");
  }
  return static_cast<int>(value);
}

// A σ in the file's unit, or an empty field when unknown.
std::string FormatSigma(double value, double unit) { return std::isfinite(value) ? Format(value * unit) : ""; }

}  // namespace

void WriteParamsCsv(const std::filesystem::path& path, const std::vector<FishFrameParams>& rows) {
  bool scale_sigma = false, identity = false;
  for (const FishFrameParams& row : rows) {
    scale_sigma = scale_sigma || std::isfinite(row.sigma.scale);
    identity = identity || std::isfinite(row.identity_confidence);
  }
  ParamsCsvWriter writer(path, rows.empty() ? 0 : int(rows.front().pose.bend.size()), scale_sigma, identity);
  for (const FishFrameParams& row : rows) writer.Write(row);
  writer.Close();
}

ParamsCsvWriter::ParamsCsvWriter(const std::filesystem::path& path, int num_bend, bool scale_sigma,
                                 bool identity_confidence)
    : path_(path),
      stream_(path),
      num_bend_(size_t(num_bend)),
      scale_sigma_(scale_sigma),
      identity_confidence_(identity_confidence) {
  if (!stream_) FISHMOCAP_THROW(path.string() << ": cannot write");
  stream_ << "frame,fish,x,y,z,yaw_deg,pitch_deg,roll_deg";
  for (size_t k = 0; k < num_bend_; ++k) stream_ << ",bend_" << k;
  stream_ << ",scale_x,scale_y,scale_z,rms_px,iterations,status";
  stream_ << ",sigma_x_mm,sigma_y_mm,sigma_z_mm,sigma_yaw_deg,sigma_pitch_deg" << (scale_sigma_ ? ",sigma_scale" : "")
          << (identity_confidence_ ? ",identity_confidence" : "") << '\n';
}

void ParamsCsvWriter::Write(const FishFrameParams& row) {
  FISHMOCAP_CHECK_EQ(row.pose.bend.size(), num_bend_) << "every row needs the same number of bend values";
  const FishPose& pose = row.pose;
  stream_ << row.frame << ',' << row.fish << ',' << Format(pose.root_position.x()) << ','
          << Format(pose.root_position.y()) << ',' << Format(pose.root_position.z()) << ','
          << Format(Degrees(std::remainder(pose.yaw, 2 * kPi))) << ',' << Format(Degrees(pose.pitch)) << ','
          << Format(Degrees(pose.roll));
  for (double bend : pose.bend) stream_ << ',' << Format(Degrees(bend));
  stream_ << ',' << Format(pose.scale.x()) << ',' << Format(pose.scale.y()) << ',' << Format(pose.scale.z()) << ','
          << Format(row.rms_px) << ',' << row.iterations << ',' << TrackStatusName(row.status);
  const PoseSigma& sigma = row.sigma;
  for (int i = 0; i < 3; ++i) stream_ << ',' << FormatSigma(sigma.position(i), 1e3);
  stream_ << ',' << FormatSigma(sigma.yaw, Degrees(1.0)) << ',' << FormatSigma(sigma.pitch, Degrees(1.0));
  if (scale_sigma_) stream_ << ',' << FormatSigma(sigma.scale, 1.0);
  if (identity_confidence_) stream_ << ',' << FormatSigma(row.identity_confidence, 1.0);
  stream_ << '\n';
}

void ParamsCsvWriter::Close() {
  stream_.flush();
  if (!stream_) FISHMOCAP_THROW(path_.string() << ": write failed");
  stream_.close();
}

std::vector<FishFrameParams> ReadParamsCsv(const std::filesystem::path& path) {
  std::vector<FishFrameParams> rows;
  std::map<std::string, size_t> column;  // name → index
  size_t num_columns = 0;
  int num_bend = 0;
  ReadCsv(
      path,
      [&](const std::vector<std::string>& header) {
        num_columns = header.size();
        for (size_t i = 0; i < header.size(); ++i) {
          if (!column.emplace(header[i], i).second) {
            FISHMOCAP_THROW(path.string() << ":1: not a params.csv header (column '" << header[i] << "' twice)");
          }
        }
        for (const char* name : {"frame", "fish", "x", "y", "z", "yaw_deg", "pitch_deg", "roll_deg", "scale_x",
                                 "scale_y", "scale_z", "rms_px", "iterations", "status"}) {
          if (column.count(name) == 0) {
            FISHMOCAP_THROW(path.string() << ":1: not a params.csv header (no column '" << name << "')");
          }
        }
        while (column.count("bend_" + std::to_string(num_bend))) ++num_bend;
      },
      [&](const std::vector<std::string>& fields) {
        if (fields.size() != num_columns) {
          FISHMOCAP_THROW("expected " << num_columns << " values, found " << fields.size());
        }
        auto number = [&](const std::string& name) { return ParseNumber(fields[column.at(name)], name.c_str()); };
        // An optional σ column: NaN when absent or empty.
        auto sigma = [&](const char* name, double unit) {
          const auto found = column.find(name);
          if (found == column.end() || fields[found->second].empty()) return PoseSigma::kUnknown;
          return ParseNumber(fields[found->second], name) / unit;
        };
        FishFrameParams row;
        row.frame = ParseInt(fields[column.at("frame")], "frame");
        row.fish = ParseInt(fields[column.at("fish")], "fish");
        FishPose& pose = row.pose;
        pose.root_position = Eigen::Vector3d(number("x"), number("y"), number("z"));
        pose.yaw = Radians(number("yaw_deg"));
        pose.pitch = Radians(number("pitch_deg"));
        pose.roll = Radians(number("roll_deg"));
        for (int k = 0; k < num_bend; ++k) pose.bend.push_back(Radians(number("bend_" + std::to_string(k))));
        pose.scale = Eigen::Vector3d(number("scale_x"), number("scale_y"), number("scale_z"));
        row.rms_px = number("rms_px");
        row.iterations = ParseInt(fields[column.at("iterations")], "iterations");
        const std::string& status = fields[column.at("status")];
        const std::optional<TrackStatus> known = TrackStatusFromName(status);
        if (!known) {
          std::string words;
          for (TrackStatus word : kTrackStatuses)
            words += std::string(words.empty() ? "" : ", ") + std::string(TrackStatusName(word));
          FISHMOCAP_THROW("status: '" << status << "' is not a status (" << words << ")");
        }
        row.status = *known;
        row.sigma.position =
            Eigen::Vector3d(sigma("sigma_x_mm", 1e3), sigma("sigma_y_mm", 1e3), sigma("sigma_z_mm", 1e3));
        row.sigma.yaw = sigma("sigma_yaw_deg", Degrees(1.0));
        row.sigma.pitch = sigma("sigma_pitch_deg", Degrees(1.0));
        row.sigma.scale = sigma("sigma_scale", 1.0);
        row.identity_confidence = sigma("identity_confidence", 1.0);
        rows.push_back(std::move(row));
      });
  return rows;
}

void WriteJointsCsv(const std::filesystem::path& path, const std::vector<JointPosition>& rows) {
  JointsCsvWriter writer(path);
  for (const JointPosition& row : rows) writer.Write(row);
  writer.Close();
}

JointsCsvWriter::JointsCsvWriter(const std::filesystem::path& path) : path_(path), stream_(path) {
  if (!stream_) FISHMOCAP_THROW(path.string() << ": cannot write");
  stream_ << "frame,fish,joint,x,y,z\n";
}

void JointsCsvWriter::Write(const JointPosition& row) {
  stream_ << row.frame << ',' << row.fish << ',' << row.joint << ',' << Format(row.position.x()) << ','
          << Format(row.position.y()) << ',' << Format(row.position.z()) << '\n';
}

void JointsCsvWriter::Close() {
  stream_.flush();
  if (!stream_) FISHMOCAP_THROW(path_.string() << ": write failed");
  stream_.close();
}

std::vector<JointPosition> ReadJointsCsv(const std::filesystem::path& path) {
  std::vector<JointPosition> rows;
  ReadCsv(
      path,
      [&](const std::vector<std::string>& header) {
        if (header != std::vector<std::string>{"frame", "fish", "joint", "x", "y", "z"}) {
          FISHMOCAP_THROW(path.string() << ":1: expected the header frame,fish,joint,x,y,z");
        }
      },
      [&](const std::vector<std::string>& fields) {
        if (fields.size() != 6) FISHMOCAP_THROW("expected 6 values, found " << fields.size());
        rows.push_back(
            {ParseInt(fields[0], "frame"), ParseInt(fields[1], "fish"), fields[2],
             Eigen::Vector3d(ParseNumber(fields[3], "x"), ParseNumber(fields[4], "y"), ParseNumber(fields[5], "z"))});
      });
  return rows;
}

}  // namespace fishmocap
