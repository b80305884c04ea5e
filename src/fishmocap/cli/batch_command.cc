// fishmocap batch MANIFEST.csv [--workers N] [--table FILE]
// fishmocap batch MANIFEST.csv --slurm [--slurm-cpus N] [--slurm-mem M] [--slurm-time T] [--slurm-partition P]
//                              [--slurm-dir DIR] [--table FILE]
// fishmocap batch MANIFEST.csv --row I     (one row: what each Slurm array task runs)
// fishmocap batch MANIFEST.csv --collect [--table FILE]
#include <cstdio>
#include <filesystem>
#include <memory>

#include "fishmocap/cli/commands.h"
#include "fishmocap/pipeline/batch.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap::cli {
namespace {

// Prints the table on stdout, writes it as CSV and throws when a row failed
// (main() then exits 1).
void Report(const std::vector<BatchRowResult>& results, const std::filesystem::path& table) {
  std::fputs(FormatBatchTable(results).c_str(), stdout);
  WriteBatchTable(results, table);
  int counts[4] = {0, 0, 0, 0};
  for (const BatchRowResult& result : results) ++counts[static_cast<int>(result.status)];
  LogInfo("{} rows: {} done, {} skipped, {} failed, {} not run; wrote {}", results.size(),
          counts[static_cast<int>(BatchStatus::kDone)], counts[static_cast<int>(BatchStatus::kSkipped)],
          counts[static_cast<int>(BatchStatus::kFailed)], counts[static_cast<int>(BatchStatus::kNotRun)],
          table.string());
  const int unfinished = counts[static_cast<int>(BatchStatus::kFailed)] + counts[static_cast<int>(BatchStatus::kNotRun)];
  FISHMOCAP_REQUIRE(unfinished == 0) << unfinished << " of " << results.size() << " rows did not finish (table: "
                                     << table.string() << ")";
}

}  // namespace

void AddBatchCommand(CLI::App& app) {
  struct Args {
    std::string manifest;
    BatchOptions options;
    SlurmOptions slurm;
    bool submit = false, collect = false;
    int row = -1;
    std::string table;
  };
  auto args = std::make_shared<Args>();
  CLI::App* batch = app.add_subcommand("batch", "Run track on every recording of a manifest, locally or on Slurm");
  batch->add_option("manifest", args->manifest, "Manifest CSV: scene,model,inputs,options,output")->required();
  CLI::Option* workers =
      batch->add_option("--workers", args->options.workers, "Rows run at once (local runs)")
          ->capture_default_str()
          ->check(AtLeast(1));
  batch->add_option("--table", args->table,
                    "Status table CSV (default: <manifest stem>.status.csv beside the manifest)");
  CLI::Option* slurm = batch->add_flag("--slurm", args->submit,
                                       "Submit a Slurm array job, one task a row, and a collect job after it");
  batch->add_option("--slurm-cpus", args->slurm.cpus, "CPUs of each task (sbatch --cpus-per-task)")
      ->capture_default_str()
      ->check(AtLeast(1));
  batch->add_option("--slurm-mem", args->slurm.memory, "Memory of each task (sbatch --mem)")->capture_default_str();
  batch->add_option("--slurm-time", args->slurm.time, "Time limit of each task (sbatch --time)")
      ->capture_default_str();
  batch->add_option("--slurm-partition", args->slurm.partition, "Partition (sbatch --partition; default: the cluster's)");
  batch->add_option("--slurm-dir", args->slurm.folder,
                    "Folder of the job scripts and task logs (default: <manifest stem>.slurm/ beside the manifest)");
  CLI::Option* row = batch->add_option("--row", args->row, "Run row I alone (0-based; what each Slurm task runs)")
                         ->check(AtLeast(0));
  CLI::Option* collect =
      batch->add_flag("--collect", args->collect, "Write the table from the rows' status files (after a Slurm job)");
  slurm->excludes(row)->excludes(collect)->excludes(workers);
  row->excludes(collect)->excludes(workers);
  batch->callback([args] {
    const BatchManifest manifest = ReadBatchManifest(args->manifest);
    // Each row's track runs as a child process of this very binary.
    const std::filesystem::path executable = std::filesystem::read_symlink("/proc/self/exe");
    const std::filesystem::path table = args->table.empty() ? DefaultBatchTablePath(manifest) : std::filesystem::path(args->table);
    if (args->submit) {
      args->slurm.table = args->table;
      const SlurmSubmission submission = SubmitBatchToSlurm(manifest, executable, args->slurm);
      std::printf("array job %s: %zu tasks, logs %s/%s_<task>.log\ncollect job %s: writes %s\n",
                  submission.array_job.c_str(), manifest.rows.size(), submission.folder.c_str(),
                  submission.array_job.c_str(), submission.collect_job.c_str(), table.c_str());
    } else if (args->row >= 0) {
      const BatchRowResult result = RunBatchRow(manifest, args->row, executable);
      FISHMOCAP_REQUIRE(result.status != BatchStatus::kFailed) << "row " << result.row << ": " << result.reason;
    } else if (args->collect) {
      Report(CollectBatch(manifest), table);
    } else {
      args->options.executable = executable;
      Report(RunBatch(manifest, args->options), table);
    }
  });
}

}  // namespace fishmocap::cli
