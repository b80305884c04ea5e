// fishmocap: one binary with sub-commands (docs/cli.md).
#include <cstdio>
#include <exception>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <CLI/CLI.hpp>

#include "fishmocap/cli/commands.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

int main(int argc, char** argv) {
#if defined(__GLIBC__)
  // Tracking frees and allocates buffers of megabytes every frame (OpenCV's
  // connected-component scratch, frame copies). By default glibc returns them
  // to the system and the next frame faults them in again: page faults took
  // about a fifth of the CPU time of `track` from video (perf), and segmenting
  // took 8.1-8.9 ms per frame instead of 4.9-5.8. Keep up to 128 MiB of freed
  // memory per arena for reuse; chunks up to 32 MiB come from the heap.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 128 << 20);
#endif
  CLI::App app{"fishmocap: fish motion capture from aquarium video, with refraction synthesis"};
  app.require_subcommand(1);
  bool verbose = false;
  bool quiet = false;
  app.add_flag("-v,--verbose", verbose, "Log debug messages");
  app.add_flag("-q,--quiet", quiet, "Log errors only, show no progress");
  app.parse_complete_callback([&] {
    fishmocap::SetLogLevel(verbose ? fishmocap::LogLevel::kDebug
                                   : quiet ? fishmocap::LogLevel::kError : fishmocap::LogLevel::kInfo);
  });
  fishmocap::cli::AddDemoCommand(app);
  fishmocap::cli::AddSceneCommands(app);
  fishmocap::cli::AddModelCommands(app);
  fishmocap::cli::AddSynthCommand(app);
  fishmocap::cli::AddEvaluateCommand(app);
  fishmocap::cli::AddRenderCommand(app);
  fishmocap::cli::AddTrackCommand(app);
  fishmocap::cli::AddExportCommands(app);
  fishmocap::cli::AddReportCommand(app);
  fishmocap::cli::AddCalibrateCommands(app);
  fishmocap::cli::AddBatchCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    // --help and --version print and succeed; a bad flag or value is one line.
    if (error.get_exit_code() == 0) return app.exit(error);
    std::fprintf(stderr, "fishmocap: error: %s (--help lists the options)\n", error.what());
    return error.get_exit_code();
  } catch (const std::exception& error) {
    std::fprintf(stderr, "fishmocap: error: %s\n", error.what());
    return 1;
  }
  return 0;
}
