// The `export` and `view` sub-commands of the fishmocap binary.
//
// Declaration for commands.h (registered by main.cc):
//   void AddExportCommands(CLI::App& app);  // export gltf, export bvh, export kinematics, view
//
//   fishmocap export gltf RESULT_DIR -o anim.glb|anim.gltf [--model M] [--retarget MODEL2] [--fps F]
//   fishmocap export bvh RESULT_DIR -o anim.bvh [--model M] [--fish ID] [--fps F]
//   fishmocap export kinematics RESULT_DIR -o kinematics.csv [--model M] [--fps F] [--smooth FRAMES]
//   fishmocap view RESULT_DIR -o view.html [--scene S] [--model M] [--gt DIR] [--three DIR] [--fps F]
// Each --model takes [--model-forward AXIS] [--model-up AXIS].
//
// RESULT_DIR holds params.csv and joints.csv (a track output or a dataset's
// gt/ folder). MODEL is a glTF file or a built-in species name; by default
// RESULT_DIR/model.glb or RESULT_DIR/../model.glb, and the scene likewise
// scene.json. Needs fishmocap_io linked into the binary.
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "fishmocap/io/export_runs.h"

namespace fishmocap::cli {
namespace {

void AddFps(CLI::App* command, double* fps) {
  command->add_option("--fps", *fps, "Frame rate of the video, frames per second")->capture_default_str();
}

// The axes of a --model file (docs/model.md, "Body frame").
void AddModelAxes(CLI::App* command, AxisConvention* axes) {
  command->add_option("--model-forward", axes->forward, "File axis of --model pointing to the snout")
      ->capture_default_str();
  command->add_option("--model-up", axes->up, "File axis of --model pointing up")->capture_default_str();
}

}  // namespace

void AddExportCommands(CLI::App& app) {
  CLI::App* export_command = app.add_subcommand("export", "Export a result as animation or kinematics");
  export_command->require_subcommand(1);

  auto gltf_run = std::make_shared<ExportGltfRun>();
  CLI::App* gltf = export_command->add_subcommand("gltf", "glTF 2.0 with the skinned model and one animation per fish");
  gltf->add_option("RESULT_DIR", gltf_run->result_dir, "Folder with params.csv and joints.csv")->required();
  gltf->add_option("-o,--output", gltf_run->output, "Output file (.glb or .gltf)")->required();
  gltf->add_option("--model", gltf_run->model,
                   "Fitted model: glTF file or species (default: the model.glb track wrote, or found above)");
  gltf->add_option("--retarget", gltf_run->retarget, "Model with the same joint names that carries the motion");
  AddModelAxes(gltf, &gltf_run->model_axes);
  AddFps(gltf, &gltf_run->fps);
  gltf->callback([gltf_run] { RunExportGltf(*gltf_run); });

  auto bvh_run = std::make_shared<ExportBvhRun>();
  CLI::App* bvh = export_command->add_subcommand("bvh", "BVH motion capture file of one fish");
  bvh->add_option("RESULT_DIR", bvh_run->result_dir, "Folder with params.csv and joints.csv")->required();
  bvh->add_option("-o,--output", bvh_run->output, "Output file (.bvh)")->required();
  bvh->add_option("--model", bvh_run->model,
                  "Fitted model: glTF file or species (default: the model.glb track wrote, or found above)");
  bvh->add_option("--fish", bvh_run->fish, "Fish id (default: the lowest)");
  AddModelAxes(bvh, &bvh_run->model_axes);
  AddFps(bvh, &bvh_run->fps);
  bvh->callback([bvh_run] { RunExportBvh(*bvh_run); });

  auto kinematics_run = std::make_shared<ExportKinematicsRun>();
  CLI::App* kinematics = export_command->add_subcommand(
      "kinematics",
      "Speed, acceleration, turning, heading, pitch, tail beat and curvature per frame (docs/kinematics.md)");
  kinematics->add_option("RESULT_DIR", kinematics_run->result_dir, "Folder with joints.csv")->required();
  kinematics->add_option("-o,--output", kinematics_run->output, "Output file (.csv)")->required();
  kinematics->add_option("--model", kinematics_run->model,
                         "Model whose chain to use (default: the model.glb track wrote, or found above)");
  AddModelAxes(kinematics, &kinematics_run->model_axes);
  AddFps(kinematics, &kinematics_run->kinematics.fps);
  kinematics
      ->add_option("--smooth", kinematics_run->kinematics.smooth_frames,
                   "Half-width in frames of the moving average on the root trajectory")
      ->capture_default_str();
  kinematics->callback([kinematics_run] { RunExportKinematics(*kinematics_run); });

  auto view_run = std::make_shared<ViewRun>();
  CLI::App* view = app.add_subcommand("view", "Write a self-contained 3-D viewer page (HTML, three.js inline)");
  view->add_option("RESULT_DIR", view_run->result_dir, "Folder with joints.csv (and params.csv)")->required();
  view->add_option("-o,--output", view_run->output, "Output file (.html)")->required();
  view->add_option("--scene", view_run->scene, "Scene JSON (default: scene.json found)");
  view->add_option("--model", view_run->model,
                   "Model for the skeleton's bones (default: the model.glb track wrote, or found above)");
  view->add_option("--gt", view_run->gt_dir, "Ground-truth folder (params.csv, joints.csv) drawn as a ghost");
  view->add_option(
      "--three", view_run->three_build_dir,
      "three.js build folder (default: $FISHMOCAP_THREE_DIR, else share/fishmocap/three/build above the binary)");
  AddModelAxes(view, &view_run->model_axes);
  AddFps(view, &view_run->fps);
  view->callback([view_run] { RunView(*view_run); });
}

}  // namespace fishmocap::cli
