// fishmocap report RESULT_DIR -o report.html [--gt DIR] [--model M] [--fps F]
#include <memory>

#include "fishmocap/cli/commands.h"
#include "fishmocap/pipeline/report.h"

namespace fishmocap::cli {

void AddReportCommand(CLI::App& app) {
  auto run = std::make_shared<ReportRun>();
  CLI::App* report = app.add_subcommand("report", "Write a self-contained run report page (HTML)");
  report->add_option("RESULT_DIR", run->result_dir, "Folder with joints.csv, params.csv (and summary.json)")
      ->required();
  report->add_option("-o,--output", run->output, "Output file (.html)")->required();
  report->add_option("--gt", run->gt_dir, "Ground truth (a folder with params.csv and joints.csv, or a dataset)");
  report->add_option("--model", run->model, "Model whose chain the kinematics use (default: model.glb found)");
  report->add_option("--fps", run->fps, "Frame rate of the video, frames per second")->capture_default_str();
  report->callback([run] { RunReport(*run); });
}

}  // namespace fishmocap::cli
