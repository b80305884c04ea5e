#include "fishmocap/io/box_plot.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "fishmocap/io/html_text.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Linear interpolation between order statistics of sorted values.
double Percentile(const std::vector<double>& sorted, double fraction) {
  const double position = fraction * (sorted.size() - 1);
  const size_t below = static_cast<size_t>(std::floor(position));
  const size_t above = std::min(below + 1, sorted.size() - 1);
  return sorted[below] + (position - below) * (sorted[above] - sorted[below]);
}

}  // namespace

BoxStatistics ComputeBoxStatistics(std::vector<double> values) {
  FISHMOCAP_CHECK(!values.empty()) << "no values";
  std::sort(values.begin(), values.end());
  BoxStatistics box;
  box.first_quartile = Percentile(values, 0.25);
  box.median = Percentile(values, 0.5);
  box.third_quartile = Percentile(values, 0.75);
  const double reach = 1.5 * (box.third_quartile - box.first_quartile);
  box.low = *std::lower_bound(values.begin(), values.end(), box.first_quartile - reach);
  box.high = *(std::upper_bound(values.begin(), values.end(), box.third_quartile + reach) - 1);
  return box;
}

void WriteBoxPlotSvg(const std::filesystem::path& path, const std::string& title, const std::string& y_label,
                     const std::vector<BoxPlotSeries>& series) {
  constexpr double kWidthPerBox = 140, kHeight = 420, kLeft = 70, kTop = 40, kPlotHeight = 300;
  double top = 0.0;
  for (const BoxPlotSeries& s : series) {
    for (double v : s.values) top = std::max(top, v);
  }
  top = top > 0 ? top * 1.05 : 1.0;
  const double width = kLeft + kWidthPerBox * std::max<size_t>(series.size(), 1) + 20;
  auto y = [&](double value) { return kTop + kPlotHeight * (1.0 - value / top); };
  std::ofstream svg(path);
  if (!svg) FISHMOCAP_THROW(path.string() << ": cannot write the plot");
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << kHeight
      << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg << "<text x=\"" << width / 2 << "\" y=\"20\" text-anchor=\"middle\" font-size=\"14\">" << HtmlEscape(title)
      << "</text>\n";
  svg << "<text transform=\"translate(16," << kTop + kPlotHeight / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
      << HtmlEscape(y_label) << "</text>\n";
  for (int tick = 0; tick <= 5; ++tick) {
    const double value = top * tick / 5;
    svg << "<line x1=\"" << kLeft - 4 << "\" x2=\"" << width - 20 << "\" y1=\"" << y(value) << "\" y2=\"" << y(value)
        << "\" stroke=\"#ddd\"/><text x=\"" << kLeft - 8 << "\" y=\"" << y(value) + 4 << "\" text-anchor=\"end\">"
        << std::round(value * 100) / 100 << "</text>\n";
  }
  for (size_t i = 0; i < series.size(); ++i) {
    const double center = kLeft + kWidthPerBox * (i + 0.5);
    svg << "<text x=\"" << center << "\" y=\"" << kTop + kPlotHeight + 20 << "\" text-anchor=\"middle\">"
        << HtmlEscape(series[i].label) << "</text>\n";
    if (series[i].values.empty()) {
      svg << "<text x=\"" << center << "\" y=\"" << y(top / 2) << "\" text-anchor=\"middle\">no data</text>\n";
      continue;
    }
    const BoxStatistics box = ComputeBoxStatistics(series[i].values);
    const double half = 0.3 * kWidthPerBox;
    svg << "<line x1=\"" << center << "\" x2=\"" << center << "\" y1=\"" << y(box.low) << "\" y2=\"" << y(box.high)
        << "\" stroke=\"black\" stroke-dasharray=\"4 3\"/>\n";
    for (double whisker : {box.low, box.high}) {
      svg << "<line x1=\"" << center - half / 2 << "\" x2=\"" << center + half / 2 << "\" y1=\"" << y(whisker)
          << "\" y2=\"" << y(whisker) << "\" stroke=\"black\"/>\n";
    }
    svg << "<rect x=\"" << center - half << "\" y=\"" << y(box.third_quartile) << "\" width=\"" << 2 * half
        << "\" height=\"" << y(box.first_quartile) - y(box.third_quartile)
        << "\" fill=\"#cfe0ff\" stroke=\"#1f4fbf\"/>\n";
    svg << "<line x1=\"" << center - half << "\" x2=\"" << center + half << "\" y1=\"" << y(box.median) << "\" y2=\""
        << y(box.median) << "\" stroke=\"red\" stroke-width=\"2\"/>\n";
    for (double v : series[i].values) {
      if (v < box.low || v > box.high) {
        svg << "<circle cx=\"" << center << "\" cy=\"" << y(v) << "\" r=\"2\" fill=\"none\" stroke=\"red\"/>\n";
      }
    }
  }
  svg << "</svg>\n";
  if (!svg) FISHMOCAP_THROW(path.string() << ": write failed");
}

}  // namespace fishmocap
