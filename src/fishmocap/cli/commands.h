// The sub-commands of the fishmocap binary. Each Add…Commands function
// registers its sub-commands on the application; parsing only, the work is
// done by library functions. A command signals failure by throwing
// fishmocap::Error, which main() prints as one line before exiting with 1.
#pragma once

#include <CLI/CLI.hpp>

#include <sstream>
#include <string>
#include <utility>

#include "fishmocap/util/check.h"

namespace fishmocap::cli {

// The value of a CAM=VALUE flag split at its first '=' into (CAM, VALUE), both
// non-empty. Otherwise throws fishmocap::Error naming the flag and the form it
// expects: "--masks 'front': expected CAM=VALUE" for flag "--masks" and form
// "CAM=VALUE".
inline std::pair<std::string, std::string> SplitCameraValue(const std::string& text, const std::string& flag,
                                                            const std::string& form) {
  const size_t equals = text.find('=');
  if (equals == std::string::npos || equals == 0 || equals + 1 == text.size()) {
    FISHMOCAP_THROW(flag << " '" << text << "': expected " << form);
  }
  return {text.substr(0, equals), text.substr(equals + 1)};
}

// Validators of a numeric flag's value whose message CLI11 prints after the
// flag's name on one line: "--fish: must be >= 1, got 0".
inline CLI::Validator NumberWhere(const std::string& rule, bool (*holds)(double, double, double), double low,
                                  double high = 0.0) {
  return CLI::Validator(
      [rule, holds, low, high](std::string& text) -> std::string {
        double value = 0.0;
        std::istringstream stream(text);
        if (!(stream >> value) || !stream.eof()) return "expected a number, got '" + text + "'";
        return holds(value, low, high) ? std::string() : "must be " + rule + ", got " + text;
      },
      rule);
}
inline CLI::Validator AtLeast(double low) {
  std::ostringstream rule;
  rule << ">= " << low;
  return NumberWhere(rule.str(), [](double v, double a, double) { return v >= a; }, low);
}
inline CLI::Validator Above(double low) {
  std::ostringstream rule;
  rule << "> " << low;
  return NumberWhere(rule.str(), [](double v, double a, double) { return v > a; }, low);
}
inline CLI::Validator Within(double low, double high) {
  std::ostringstream rule;
  rule << "in [" << low << ", " << high << "]";
  return NumberWhere(rule.str(), [](double v, double a, double b) { return v >= a && v <= b; }, low, high);
}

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
void AddBatchCommand(CLI::App& app);  // batch: local rows, --slurm, --row, --collect

}  // namespace fishmocap::cli
