#include "fishmocap/io/report_page.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "fishmocap/io/export_test_support.h"
#include "fishmocap/io/kinematics.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

ReportPage Report(const FishModel& model, const testing::TempDir& dir) {
  ReportPage report;
  report.fish = testing::ViewerFishWithRows(model, 2, 200);
  report.plots.chain = KinematicsChain(&model);
  report.plots.water_level = 0.12;
  report.summary = dir / "summary.json";
  testing::WriteFile(report.summary,
                     R"({"format": "fishmocap-summary/1", "frames": 205, "frames_per_status": {"ok": 400},
                         "settings": {"method": "fast", "cameras": ["front", "top"]}, "timings_s": {"fit": 4.5}})");
  report.evaluation_table = "position error <mm>";
  report.evaluation_plots = {{"position.svg", "<svg xmlns=\"http://www.w3.org/2000/svg\"></svg>"}};
  return report;
}

// The tables: the summary's settings and timings, the statuses counted per
// fish, the per-fish figures of SummariseKinematics and the evaluation.
TEST(WriteReportPage, Tables) {
  testing::TempDir dir;
  const FishModel model = MakeSpeciesModel("guppy");
  const ReportPage report = Report(model, dir);
  WriteReportPage(report, dir / "report.html");
  const std::string page = testing::ReadText(dir / "report.html");
  EXPECT_NE(page.find("<tr><th>cameras</th><td>[&quot;front&quot;,&quot;top&quot;]</td></tr>"), std::string::npos);
  EXPECT_NE(page.find("<tr><th>fit</th><td>4.5</td></tr>"), std::string::npos);
  // 200 rows per fish: 20 uncertain, 1 lost, 1 reinitialised, 178 ok (no depth_uncertain, no ambiguous).
  EXPECT_NE(page.find("<tr><td>0</td><td>178</td><td>1</td><td>0</td><td>20</td><td>0</td><td>1</td><td>0</td><td>0</td>"
                      "<td>0</td><td>200</td></tr>"),
            std::string::npos);
  EXPECT_NE(page.find("<tr><th>all</th><th>356</th>"), std::string::npos);
  KinematicsOptions kinematics;
  const KinematicsSummary summary =
      SummariseKinematics(ComputeKinematics(report.fish[1].joints, report.plots.chain, kinematics));
  std::ostringstream row;
  row << "<tr><td>1</td><td>200</td><td>" << std::fixed << std::setprecision(4) << summary.path_length_m << "</td>";
  EXPECT_NE(page.find(row.str()), std::string::npos) << row.str();
  EXPECT_GT(summary.path_length_m, 0.0);
  EXPECT_NE(page.find("<pre>position error &lt;mm&gt;</pre>"), std::string::npos);
  EXPECT_NE(page.find("<figcaption>position.svg</figcaption><svg"), std::string::npos);
  EXPECT_EQ(page.find(" src="), std::string::npos);
  EXPECT_EQ(page.find(" href="), std::string::npos);
}

// In headless Chromium: no request leaves the page, the plots hold
// kinematics.csv's values to its print precision, and the slider, the
// plots' cursor and the page agree on a frame set by the page and on the
// frame of a click on a plot. Skipped without node, playwright-core or
// chromium.
TEST(WriteReportPage, PlotsInHeadlessChromium) {
  testing::TempDir dir;
  const FishModel model = MakeSpeciesModel("sailfin_molly_female");
  const ReportPage report = Report(model, dir);
  WriteReportPage(report, dir / "report.html");
  const std::optional<nlohmann::json> result =
      testing::CheckPlotsPage(dir / "report.html", report.fish, report.plots.chain, 0.12, 100, 60, dir.path());
  if (!result) GTEST_SKIP() << "node, playwright-core or chromium is not installed";
}

TEST(WriteReportPage, RejectsBadInput) {
  testing::TempDir dir;
  const FishModel model = MakeSpeciesModel("guppy");
  ReportPage report = Report(model, dir);
  testing::WriteFile(report.summary, "[1, 2]");
  EXPECT_THROW(WriteReportPage(report, dir / "report.html"), Error);
  testing::WriteFile(report.summary, "{");
  EXPECT_THROW(WriteReportPage(report, dir / "report.html"), Error);
  report.summary = dir / "missing.json";
  EXPECT_THROW(WriteReportPage(report, dir / "report.html"), Error);
  report.summary.clear();
  report.fish.clear();
  EXPECT_THROW(WriteReportPage(report, dir / "report.html"), Error);
}

}  // namespace
}  // namespace fishmocap
