// The sub-commands of the fishmocap binary. Each Add…Commands function
// registers its sub-commands on the application; parsing only, the work is
// done by library functions. A command signals failure by throwing
// fishmocap::Error, which main() prints as one line before exiting with 1.
#pragma once

#include <CLI/CLI.hpp>

namespace fishmocap::cli {

void AddDemoCommand(CLI::App& app);
void AddSceneCommands(CLI::App& app);  // scene check, scene pick, project
void AddSynthCommand(CLI::App& app);
void AddEvaluateCommand(CLI::App& app);
void AddRenderCommand(CLI::App& app);
void AddTrackCommand(CLI::App& app);
void AddExportCommands(CLI::App& app);  // export gltf|bvh|kinematics, view
void AddReportCommand(CLI::App& app);
void AddModelCommands(CLI::App& app);  // model info, model export
void AddCalibrateCommands(CLI::App& app);  // calibrate intrinsics|tank|from-points|refine|markers|synth

}  // namespace fishmocap::cli
