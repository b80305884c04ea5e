#include "fishmocap/io/report_page.h"

#include <fstream>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "fishmocap/io/html_text.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

extern const char* const kReportPageJs;

namespace {

using nlohmann::json;

std::string Fixed(double value, int digits) {
  std::ostringstream text;
  text << std::fixed << std::setprecision(digits) << value;
  return text.str();
}

std::string Optional(const std::optional<double>& value, double scale, int digits) {
  return value ? Fixed(*value * scale, digits) : "–";
}

// A JSON value as table text: strings bare, other numbers than integers to 6
// significant digits, arrays and objects compact.
std::string Text(const json& value) {
  if (value.is_string()) return value.get<std::string>();
  if (!value.is_number_float()) return value.dump();
  std::ostringstream text;
  text << std::setprecision(6) << value.get<double>();
  return text.str();
}

// The rows (key, value) of `object` as a two-column table, nested objects
// flattened with dotted keys under `prefix`.
void KeyValueRows(const json& object, const std::string& prefix, std::ostream& html) {
  for (const auto& [key, value] : object.items()) {
    if (value.is_object()) {
      KeyValueRows(value, prefix + key + ".", html);
    } else {
      html << "<tr><th>" << HtmlEscape(prefix + key) << "</th><td>" << HtmlEscape(Text(value)) << "</td></tr>\n";
    }
  }
}

void SummarySection(const std::filesystem::path& path, std::ostream& html) {
  html << "<h2>Run</h2>\n";
  if (path.empty()) {
    html << "<p>No summary.json in the result folder (a ground-truth folder has none).</p>\n";
    return;
  }
  std::ifstream stream(path);
  FISHMOCAP_CHECK(bool(stream)) << path.string() << ": cannot read the file";
  json summary;
  try {
    summary = json::parse(stream);
  } catch (const json::exception& error) {
    FISHMOCAP_THROW(path.string() << ": not JSON: " << error.what());
  }
  FISHMOCAP_CHECK(summary.is_object()) << path.string() << ": not a JSON object";
  html << "<div class=\"columns\">\n";
  for (const char* section : {"settings", "model", "timings_s"}) {
    if (!summary.contains(section)) continue;
    html << "<table><caption>" << section << "</caption>\n";
    KeyValueRows(summary[section], "", html);
    html << "</table>\n";
  }
  html << "<table><caption>counts</caption>\n";
  for (const auto& [key, value] : summary.items()) {
    if (!value.is_object() && key != "format") {
      html << "<tr><th>" << HtmlEscape(key) << "</th><td>" << HtmlEscape(Text(value)) << "</td></tr>\n";
    }
  }
  html << "</table>\n</div>\n";
  if (summary.contains("frames_per_status")) {
    html << "<p>summary.json, frames per status (frames before a fish's first fit count as no_silhouette): ";
    for (const auto& [key, value] : summary["frames_per_status"].items()) {
      html << HtmlEscape(key) << " " << HtmlEscape(Text(value)) << "; ";
    }
    html << "</p>\n";
  }
}

void StatusSection(const std::vector<ViewerFish>& fish, std::ostream& html) {
  html << "<h2>Frames per status (params.csv rows)</h2>\n<table class=\"numbers\"><tr><th>fish</th>";
  for (TrackStatus status : kTrackStatuses) html << "<th>" << TrackStatusName(status) << "</th>";
  html << "<th>rows</th></tr>\n";
  std::map<TrackStatus, int> total;
  size_t total_rows = 0;
  for (const ViewerFish& one : fish) {
    std::map<TrackStatus, int> counts;
    for (const FishFrameParams& row : one.rows) ++counts[row.status];
    html << "<tr><td>" << one.joints.fish << "</td>";
    for (TrackStatus status : kTrackStatuses) {
      html << "<td>" << counts[status] << "</td>";
      total[status] += counts[status];
    }
    html << "<td>" << one.rows.size() << "</td></tr>\n";
    total_rows += one.rows.size();
  }
  html << "<tr><th>all</th>";
  for (TrackStatus status : kTrackStatuses) html << "<th>" << total[status] << "</th>";
  html << "<th>" << total_rows << "</th></tr>\n</table>\n";
}

void FishSection(const std::vector<ViewerFish>& fish, const std::vector<std::vector<KinematicsRow>>& kinematics,
                 std::ostream& html) {
  html << "<h2>Fish</h2>\n<table class=\"numbers\"><tr><th>fish</th><th>frames with joints</th>"
       << "<th>path length (m)</th><th>mean speed (mm/s)</th><th>mean tail-beat frequency (Hz)</th></tr>\n";
  for (size_t i = 0; i < fish.size(); ++i) {
    const KinematicsSummary summary = SummariseKinematics(kinematics[i]);
    html << "<tr><td>" << fish[i].joints.fish << "</td><td>" << summary.frames << "</td><td>"
         << Fixed(summary.path_length_m, 4) << "</td><td>" << Optional(summary.mean_speed, 1e3, 1) << "</td><td>"
         << Optional(summary.mean_tail_beat_frequency, 1.0, 2) << "</td></tr>\n";
  }
  html << "</table>\n";
}

constexpr const char* kStyle = R"CSS(
body { font: 13px sans-serif; margin: 16px; max-width: 1200px; }
table { border-collapse: collapse; margin: 0 16px 12px 0; }
caption { font-weight: bold; text-align: left; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: left; vertical-align: top; }
table.numbers td { text-align: right; }
.columns { display: flex; flex-wrap: wrap; align-items: flex-start; }
#timeline { position: sticky; top: 0; background: #fff; padding: 6px 0; display: flex; gap: 8px; z-index: 1; }
#scrub { flex: 1; }
pre { background: #f6f6f6; padding: 8px; overflow-x: auto; }
)CSS";

}  // namespace

void WriteReportPage(const ReportPage& report, const std::filesystem::path& path) {
  FISHMOCAP_CHECK(!report.fish.empty()) << path.string() << ": no fish to report";
  const std::vector<std::vector<KinematicsRow>> kinematics = MotionKinematics(report.fish, report.plots);
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" << HtmlEscape(report.title)
       << "</title>\n<style>" << kStyle << "</style>\n</head>\n<body>\n<h1>" << HtmlEscape(report.title) << "</h1>\n";
  SummarySection(report.summary, html);
  StatusSection(report.fish, html);
  FishSection(report.fish, kinematics, html);
  html << "<h2>Motion</h2>\n<div id=\"timeline\"><input id=\"scrub\" type=\"range\" step=\"1\">"
       << "<span id=\"frame\"></span></div>\n<div id=\"plots\"></div>\n";
  if (!report.evaluation_table.empty()) {
    html << "<h2>Errors against the ground truth</h2>\n<pre>" << HtmlEscape(report.evaluation_table) << "</pre>\n"
         << "<div class=\"columns\">\n";
    for (const auto& [name, svg] : report.evaluation_plots) {
      html << "<figure><figcaption>" << HtmlEscape(name) << "</figcaption>" << svg << "</figure>\n";
    }
    html << "</div>\n";
  }
  html << "<script id=\"fishmocap-plot-data\" type=\"application/json\">"
       << ScriptSafe(MotionPlotJson(report.fish, kinematics, report.plots)) << "</script>\n"
       << "<script id=\"fishmocap-plots\" type=\"text/plain\">" << ScriptSafe(MotionPlotsScript()) << "</script>\n"
       << "<script type=\"module\">" << kReportPageJs << "</script>\n</body>\n</html>\n";
  std::ofstream stream(path, std::ios::binary);
  FISHMOCAP_CHECK(bool(stream)) << path.string() << ": cannot open the file for writing";
  stream << html.str();
  FISHMOCAP_CHECK(bool(stream.flush())) << path.string() << ": cannot write the file";
}

}  // namespace fishmocap
