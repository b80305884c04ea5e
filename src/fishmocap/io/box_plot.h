// Box plots as SVG files, like the reference method's Figures 5-7: median
// line, box from the 25th to the 75th percentile, whiskers to the furthest
// value within 1.5 box heights, and the other values as outlier dots.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace fishmocap {

struct BoxPlotSeries {
  std::string label;
  std::vector<double> values;
};

// The five numbers a box shows: whisker low, 25th, median, 75th, whisker high.
struct BoxStatistics {
  double low = 0, first_quartile = 0, median = 0, third_quartile = 0, high = 0;
};
// Throws fishmocap::Error for an empty list.
BoxStatistics ComputeBoxStatistics(std::vector<double> values);

// Writes one box per series side by side. Empty series are drawn as "no data".
// Throws fishmocap::Error naming the file when it cannot be written.
void WriteBoxPlotSvg(const std::filesystem::path& path, const std::string& title, const std::string& y_label,
                     const std::vector<BoxPlotSeries>& series);

}  // namespace fishmocap
