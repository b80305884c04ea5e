#include "fishmocap/pipeline/project_points.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <istream>
#include <ostream>
#include <vector>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

std::string Trim(const std::string& text) {
  const size_t begin = text.find_first_not_of(" \t\r");
  if (begin == std::string::npos) return "";
  return text.substr(begin, text.find_last_not_of(" \t\r") - begin + 1);
}

std::vector<std::string> SplitComma(const std::string& line) {
  std::vector<std::string> fields;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    fields.push_back(Trim(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) return fields;
    start = comma + 1;
  }
}

}  // namespace

ProjectPointsSummary ProjectPointsCsv(const RefractiveCamera& camera, RefractionMethod method,
                                      std::istream& input, const std::string& source,
                                      std::ostream& output) {
  std::string line;
  if (!std::getline(input, line) || SplitComma(line) != std::vector<std::string>{"x", "y", "z"}) {
    FISHMOCAP_THROW(source << ":1: expected the header 'x,y,z'");
  }
  std::vector<Eigen::Vector3d> points;
  for (int line_number = 2; std::getline(input, line); ++line_number) {
    if (Trim(line).empty()) continue;
    const std::vector<std::string> fields = SplitComma(line);
    if (fields.size() != 3) {
      FISHMOCAP_THROW(source << ":" << line_number << ": expected 3 values x,y,z, found " << fields.size());
    }
    Eigen::Vector3d point;
    for (int i = 0; i < 3; ++i) {
      const std::string& field = fields[i];
      const auto [end, error] = std::from_chars(field.data(), field.data() + field.size(), point(i));
      if (error != std::errc() || end != field.data() + field.size() || !std::isfinite(point(i))) {
        FISHMOCAP_THROW(source << ":" << line_number << ": column " << "xyz"[i] << ": '" << field
                               << "' is not a finite number");
      }
    }
    points.push_back(point);
  }
  ProjectPointsSummary summary;
  output << "u,v,status\n";
  char buffer[64];
  for (const Eigen::Vector3d& point : points) {
    Eigen::Vector2d pixel;
    const Visibility visibility = camera.Project(point, method, &pixel);
    ++summary.num_points;
    if (visibility == Visibility::kOk) {
      ++summary.num_visible;
      std::snprintf(buffer, sizeof(buffer), "%.9f,%.9f,", pixel.x(), pixel.y());
      output << buffer << "ok\n";
    } else {
      output << ",," << VisibilityName(visibility) << "\n";
    }
  }
  return summary;
}

}  // namespace fishmocap
