// fishmocap demo
#include <iostream>
#include <memory>

#include "fishmocap/cli/commands.h"
#include "fishmocap/pipeline/demo.h"

namespace fishmocap::cli {

void AddDemoCommand(CLI::App& app) {
  CLI::App* demo = app.add_subcommand("demo", "Run the embedded default: synthesise, capture, evaluate, report");
  auto output = std::make_shared<std::string>();
  demo->add_option("-o,--output", *output, "Keep the dataset and results in this folder");
  demo->callback([output] { RunDemo(std::cout, *output); });
}

}  // namespace fishmocap::cli
