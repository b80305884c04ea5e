// fishmocap evaluate --gt DIR --result DIR [--result DIR …] [--plots DIR] [--silhouettes [--model M]]
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>

#include "fishmocap/cli/commands.h"
#include "fishmocap/io/result_folder.h"
#include "fishmocap/model/model_info.h"
#include "fishmocap/pipeline/evaluate.h"
#include "fishmocap/pipeline/silhouette_agreement.h"
#include "fishmocap/util/check.h"

namespace fishmocap::cli {

void AddEvaluateCommand(CLI::App& app) {
  struct Args {
    std::string gt, plots, model;
    std::vector<std::string> results;
    bool silhouettes = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* evaluate = app.add_subcommand("evaluate", "Compare result folders with ground truth");
  evaluate->add_option("--gt", args->gt, "Ground-truth folder (params.csv and joints.csv, or a dataset with gt/)")
      ->required();
  evaluate->add_option("--result", args->results, "Result folder; repeat to compare several side by side")->required();
  evaluate->add_option("--plots", args->plots, "Folder for box plots (SVG)");
  evaluate->add_flag("--silhouettes", args->silhouettes,
                     "Also the IoU of the fitted model's ray-traced masks with the dataset's masks (--model, else "
                     "the result's model.glb; each fish's own fish_<id>.glb where the result has one)");
  evaluate->add_option("--model", args->model, "The model of the results for --silhouettes (file or species)");
  evaluate->callback([args] {
    std::vector<EvaluationResult> results;
    for (const std::string& result : args->results) results.push_back(Evaluate(args->gt, result));
    PrintEvaluation(results, std::cout);
    if (!args->plots.empty()) WriteEvaluationPlots(results, args->plots);
    if (!args->silhouettes) return;
    for (const std::string& result : args->results) {
      const std::optional<std::filesystem::path> found = FindResultModel(result);
      if (!found && args->model.empty()) {
        FISHMOCAP_THROW("evaluate --silhouettes: " << result << " has no model.glb; give the model with --model");
      }
      const FishModel model = LoadModel(args->model.empty() ? found->string() : args->model);
      SilhouetteAgreement agreement = MeasureSilhouetteAgreement(args->gt, result, model);
      std::vector<double>& iou = agreement.iou;
      if (iou.empty()) {
        std::cout << result << ": no trusted row to compare silhouettes\n";
        continue;
      }
      std::sort(iou.begin(), iou.end());
      double mean = 0.0;
      for (double value : iou) mean += value / double(iou.size());
      std::cout << std::filesystem::path(result).filename().string() << ": silhouette IoU over " << iou.size()
                << " (frame, camera) pairs of " << agreement.frames << " frames: mean " << mean << ", median "
                << iou[iou.size() / 2] << ", min " << iou.front() << "\n";
    }
  });
}

}  // namespace fishmocap::cli
