#include "fishmocap/pipeline/report.h"

#include <unistd.h>

#include <cmath>
#include <optional>
#include <sstream>

#include "fishmocap/io/export_runs.h"
#include "fishmocap/io/html_text.h"
#include "fishmocap/io/report_page.h"
#include "fishmocap/pipeline/evaluate.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {
namespace {

// The evaluation's table and box plots (WriteEvaluationPlots writes files:
// through a temporary folder).
void AddEvaluation(const ReportRun& run, ReportPage& page) {
  const std::vector<EvaluationResult> results = {Evaluate(run.gt_dir, run.result_dir)};
  std::ostringstream table;
  PrintEvaluation(results, table);
  page.evaluation_table = table.str();
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("fishmocap-report-" + std::to_string(getpid()));
  try {
    WriteEvaluationPlots(results, dir);
    for (const char* name : {"position.svg", "rotation.svg", "bending.svg", "joints.svg"}) {
      page.evaluation_plots.emplace_back(name, ReadPageFile(dir / name));
    }
  } catch (...) {
    std::filesystem::remove_all(dir);
    throw;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace

void RunReport(const ReportRun& run) {
  FISHMOCAP_CHECK(std::isfinite(run.fps) && run.fps > 0.0) << "report: --fps must be > 0, got " << run.fps;
  const std::optional<FishModel> model = OptionalModel(run.result_dir, run.model);
  ReportPage page;
  page.title = "fishmocap report: " + run.result_dir.lexically_normal().string();
  if (std::filesystem::exists(run.result_dir / "summary.json")) page.summary = run.result_dir / "summary.json";
  page.fish = ReadViewerFish(run.result_dir, model);
  page.plots.kinematics.fps = run.fps;
  page.plots.chain = KinematicsChain(model ? &*model : nullptr);
  if (const std::optional<std::filesystem::path> scene = FindResultScene(run.result_dir)) {
    page.plots.water_level = ReadScene(*scene).tank.water_level;
  }
  if (!run.gt_dir.empty()) AddEvaluation(run, page);
  WriteReportPage(page, run.output);
  LogInfo("wrote the report of {} fish{} to {}", page.fish.size(), run.gt_dir.empty() ? "" : " with errors",
          run.output.string());
}

}  // namespace fishmocap
