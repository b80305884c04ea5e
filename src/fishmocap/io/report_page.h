// The run report (`fishmocap report`): one self-contained HTML page that
// works offline (its scripts are inline, nothing is fetched) with
//   - the settings, model and timings of the run's summary.json;
//   - the frames per status: counted per fish from params.csv, and the
//     summary's frames_per_status (which also counts the frames without a
//     row);
//   - per fish, the frames with kinematics, the path length, the mean speed
//     and the mean tail-beat frequency (SummariseKinematics);
//   - the motion plots of motion_plots.h with a frame slider: the slider
//     moves the plots' cursor and a click on a plot moves the slider;
//   - for a run with a ground truth, the evaluation's table and box plots
//     (given as text and SVG by the caller; io does not evaluate).
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "fishmocap/io/motion_plots.h"
#include "fishmocap/io/viewer_page.h"

namespace fishmocap {

struct ReportPage {
  std::string title = "fishmocap report";
  std::filesystem::path summary;  // the run's summary.json (fishmocap-summary/1); empty = none
  std::vector<ViewerFish> fish;
  MotionPlotOptions plots;
  std::string evaluation_table;  // the evaluation as printed text; empty = no ground truth
  std::vector<std::pair<std::string, std::string>> evaluation_plots;  // (name, SVG text)
};

// Writes the page. Throws fishmocap::Error for no fish, a summary that
// cannot be read or is not a JSON object, the errors of ComputeKinematics, or a file that cannot
// be written.
void WriteReportPage(const ReportPage& report, const std::filesystem::path& path);

}  // namespace fishmocap
