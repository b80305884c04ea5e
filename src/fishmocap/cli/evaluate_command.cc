// fishmocap evaluate --gt DIR --result DIR [--result DIR …] [--plots DIR]
#include <iostream>
#include <memory>

#include "fishmocap/cli/commands.h"
#include "fishmocap/pipeline/evaluate.h"

namespace fishmocap::cli {

void AddEvaluateCommand(CLI::App& app) {
  struct Args {
    std::string gt, plots;
    std::vector<std::string> results;
  };
  auto args = std::make_shared<Args>();
  CLI::App* evaluate = app.add_subcommand("evaluate", "Compare result folders with ground truth");
  evaluate->add_option("--gt", args->gt, "Ground-truth folder (params.csv and joints.csv, or a dataset with gt/)")
      ->required();
  evaluate->add_option("--result", args->results, "Result folder; repeat to compare several side by side")->required();
  evaluate->add_option("--plots", args->plots, "Folder for box plots (SVG)");
  evaluate->callback([args] {
    std::vector<EvaluationResult> results;
    for (const std::string& result : args->results) results.push_back(Evaluate(args->gt, result));
    PrintEvaluation(results, std::cout);
    if (!args->plots.empty()) WriteEvaluationPlots(results, args->plots);
  });
}

}  // namespace fishmocap::cli
