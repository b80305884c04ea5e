// `fishmocap report`: the run report page (io/report_page.h) of a result
// folder, with the errors against a ground truth when one is given.
#pragma once

#include <filesystem>
#include <string>

namespace fishmocap {

struct ReportRun {
  std::filesystem::path result_dir;  // params.csv, joints.csv and, from track, summary.json
  std::filesystem::path output;      // .html
  std::string model;                 // the kinematics' chain: a glTF file or species; empty = the folder's
  // A ground truth for evaluate (a folder with params.csv and joints.csv, or
  // a dataset with gt/); empty = none.
  std::filesystem::path gt_dir;
  double fps = 57.0;  // frames per second; > 0
};

// Reads the folder (ReadViewerFish; its summary.json when present), computes
// the kinematics at run.fps with the model's chain and no smoothing (as
// `export kinematics` does by default), evaluates against run.gt_dir
// (Evaluate, PrintEvaluation, WriteEvaluationPlots) and writes the page.
// The water level of the depth plot is the scene's (FindResultScene); 0
// without a scene. Throws fishmocap::Error naming a missing or malformed
// file or option.
void RunReport(const ReportRun& run);

}  // namespace fishmocap
