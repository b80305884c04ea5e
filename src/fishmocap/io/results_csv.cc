#include "fishmocap/io/results_csv.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

constexpr double kDegrees = 180.0 / M_PI;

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
void ReadCsv(const std::filesystem::path& path, const std::function<void(const std::vector<std::string>&)>& check_header,
             RowParser parse_row) {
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
  return static_cast<int>(value);
}

}  // namespace

void WriteParamsCsv(const std::filesystem::path& path, const std::vector<FishFrameParams>& rows) {
  std::ofstream stream(path);
  if (!stream) FISHMOCAP_THROW(path.string() << ": cannot write");
  const size_t num_bend = rows.empty() ? 0 : rows.front().pose.bend.size();
  stream << "frame,fish,x,y,z,yaw_deg,pitch_deg,roll_deg";
  for (size_t k = 0; k < num_bend; ++k) stream << ",bend_" << k;
  stream << ",scale_x,scale_y,scale_z,rms_px,iterations,status\n";
  for (const FishFrameParams& row : rows) {
    FISHMOCAP_CHECK_EQ(row.pose.bend.size(), num_bend) << "every row needs the same number of bend values";
    const FishPose& pose = row.pose;
    stream << row.frame << ',' << row.fish << ',' << Format(pose.root_position.x()) << ','
           << Format(pose.root_position.y()) << ',' << Format(pose.root_position.z()) << ','
           << Format(std::remainder(pose.yaw, 2 * M_PI) * kDegrees) << ',' << Format(pose.pitch * kDegrees) << ',' << Format(pose.roll * kDegrees);
    for (double bend : pose.bend) stream << ',' << Format(bend * kDegrees);
    stream << ',' << Format(pose.scale.x()) << ',' << Format(pose.scale.y()) << ',' << Format(pose.scale.z()) << ','
           << Format(row.rms_px) << ',' << row.iterations << ',' << row.status << '\n';
  }
  if (!stream) FISHMOCAP_THROW(path.string() << ": write failed");
}

std::vector<FishFrameParams> ReadParamsCsv(const std::filesystem::path& path) {
  std::vector<FishFrameParams> rows;
  int num_bend = 0;
  ReadCsv(
      path,
      [&](const std::vector<std::string>& header) {
        const std::vector<std::string> head = {"frame", "fish", "x", "y", "z", "yaw_deg", "pitch_deg", "roll_deg"};
        const std::vector<std::string> tail = {"scale_x", "scale_y", "scale_z", "rms_px", "iterations", "status"};
        bool ok = header.size() >= head.size() + tail.size() && std::equal(head.begin(), head.end(), header.begin()) &&
                  std::equal(tail.rbegin(), tail.rend(), header.rbegin());
        num_bend = static_cast<int>(header.size() - head.size() - tail.size());
        for (int k = 0; ok && k < num_bend; ++k) ok = header[head.size() + k] == "bend_" + std::to_string(k);
        if (!ok) FISHMOCAP_THROW(path.string() << ":1: not a params.csv header");
      },
      [&](const std::vector<std::string>& fields) {
        if (static_cast<int>(fields.size()) != 14 + num_bend) {
          FISHMOCAP_THROW("expected " << 14 + num_bend << " values, found " << fields.size());
        }
        FishFrameParams row;
        row.frame = ParseInt(fields[0], "frame");
        row.fish = ParseInt(fields[1], "fish");
        FishPose& pose = row.pose;
        pose.root_position = Eigen::Vector3d(ParseNumber(fields[2], "x"), ParseNumber(fields[3], "y"),
                                             ParseNumber(fields[4], "z"));
        pose.yaw = ParseNumber(fields[5], "yaw_deg") / kDegrees;
        pose.pitch = ParseNumber(fields[6], "pitch_deg") / kDegrees;
        pose.roll = ParseNumber(fields[7], "roll_deg") / kDegrees;
        for (int k = 0; k < num_bend; ++k) pose.bend.push_back(ParseNumber(fields[8 + k], "bend") / kDegrees);
        const int s = 8 + num_bend;
        pose.scale = Eigen::Vector3d(ParseNumber(fields[s], "scale_x"), ParseNumber(fields[s + 1], "scale_y"),
                                     ParseNumber(fields[s + 2], "scale_z"));
        row.rms_px = ParseNumber(fields[s + 3], "rms_px");
        row.iterations = ParseInt(fields[s + 4], "iterations");
        row.status = fields[s + 5];
        rows.push_back(std::move(row));
      });
  return rows;
}

void WriteJointsCsv(const std::filesystem::path& path, const std::vector<JointPosition>& rows) {
  std::ofstream stream(path);
  if (!stream) FISHMOCAP_THROW(path.string() << ": cannot write");
  stream << "frame,fish,joint,x,y,z\n";
  for (const JointPosition& row : rows) {
    stream << row.frame << ',' << row.fish << ',' << row.joint << ',' << Format(row.position.x()) << ','
           << Format(row.position.y()) << ',' << Format(row.position.z()) << '\n';
  }
  if (!stream) FISHMOCAP_THROW(path.string() << ": write failed");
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
        rows.push_back({ParseInt(fields[0], "frame"), ParseInt(fields[1], "fish"), fields[2],
                        Eigen::Vector3d(ParseNumber(fields[3], "x"), ParseNumber(fields[4], "y"),
                                        ParseNumber(fields[5], "z"))});
      });
  return rows;
}

}  // namespace fishmocap
