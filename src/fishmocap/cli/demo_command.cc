// fishmocap demo
#include <iostream>

#include "fishmocap/cli/commands.h"
#include "fishmocap/pipeline/demo.h"

namespace fishmocap::cli {

void AddDemoCommand(CLI::App& app) {
  CLI::App* demo = app.add_subcommand("demo", "Run the embedded default: synthesise, capture, evaluate, report");
  demo->callback([] { RunDemo(std::cout); });
}

}  // namespace fishmocap::cli
