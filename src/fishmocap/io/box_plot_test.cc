#include "fishmocap/io/box_plot.h"

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"

namespace fishmocap {
namespace {

TEST(BoxPlot, Nominal) {
  // 1 … 9 and an outlier: quartiles by linear interpolation of order statistics.
  const BoxStatistics box = ComputeBoxStatistics({5, 1, 9, 2, 8, 3, 7, 4, 6, 40});
  EXPECT_DOUBLE_EQ(box.median, 5.5);
  EXPECT_DOUBLE_EQ(box.first_quartile, 3.25);
  EXPECT_DOUBLE_EQ(box.third_quartile, 7.75);
  EXPECT_DOUBLE_EQ(box.low, 1);
  EXPECT_DOUBLE_EQ(box.high, 9) << "40 lies beyond 1.5 box heights";
}

TEST(BoxPlot, WritesOneBoxPerSeries) {
  testing::TempDir dir;
  WriteBoxPlotSvg(dir / "plot.svg", "position error", "mm", {{"exact", {0.1, 0.2, 0.3}}, {"none", {5, 6, 7, 30}}, {"x", {}}});
  std::ifstream stream(dir / "plot.svg");
  std::stringstream text;
  text << stream.rdbuf();
  const std::string svg = text.str();
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  size_t boxes = 0;
  for (size_t at = svg.find("fill=\"#cfe0ff\""); at != std::string::npos; at = svg.find("fill=\"#cfe0ff\"", at + 1)) ++boxes;
  EXPECT_EQ(boxes, 2u);
  EXPECT_NE(svg.find("no data"), std::string::npos);
  EXPECT_NE(svg.find("stroke=\"red\"/>"), std::string::npos) << "the outlier 30 is drawn";
}

}  // namespace
}  // namespace fishmocap
