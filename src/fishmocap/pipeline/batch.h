// `fishmocap batch`: many recordings, one `fishmocap track` run each, listed
// in a manifest CSV (docs/file-formats.md, "Batch manifest"; docs/cli.md).
//
// Each row runs as a child process of the fishmocap binary, so that a row
// that crashes cannot take down the others. A row writes into OUTPUT.partial
// and renames it to OUTPUT once track succeeded, so an existing OUTPUT is a
// finished row and is skipped by the next run. Beside OUTPUT each row keeps
// OUTPUT.log (track's log) and OUTPUT.status (its row of the status table),
// from which `--collect` builds the table after a Slurm array job.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace fishmocap {

// One view of a row: camera name, the kind of input (one of "video",
// "masks", "images": track's --video, --masks, --images) and its path as
// written in the manifest (relative paths are against the manifest's folder).
struct BatchInput {
  std::string camera, kind, path;
};

struct BatchRow {
  int index = 0;  // 0-based among the data rows: the table's row and --row's value
  int line = 0;   // 1-based line of the manifest file
  std::string scene;  // as written; relative to the manifest's folder
  std::string model;  // a glTF file (relative to the manifest's folder) or a built-in species
  std::vector<BatchInput> inputs;
  std::vector<std::string> options;  // track's other flags, one word each
  std::filesystem::path output;      // absolute: the finished output folder
};

struct BatchManifest {
  std::filesystem::path file;    // absolute path of the manifest
  std::filesystem::path folder;  // its folder: track runs there, so relative paths resolve against it
  std::vector<BatchRow> rows;
};

// Parses manifest text (file names the manifest in messages and gives the
// folder). Throws fishmocap::Error on the first bad row, one line naming the
// file, the row, its line and the field: "m.csv: row 2 (line 4): inputs: …".
BatchManifest ParseBatchManifest(const std::string& text, const std::filesystem::path& file);
// Reads and parses a manifest file; throws when it cannot be read or is bad.
BatchManifest ReadBatchManifest(const std::filesystem::path& file);

// The arguments after the binary's name that run one row's track into
// `output`: "track --scene S --model M --video CAM=FILE … OPTIONS -o OUTPUT".
std::vector<std::string> TrackArguments(const BatchRow& row, const std::filesystem::path& output);

// The files beside a row's output folder.
std::filesystem::path BatchPartialPath(const BatchRow& row);  // OUTPUT.partial/: track's output while it runs
std::filesystem::path BatchLogPath(const BatchRow& row);      // OUTPUT.log: track's stdout and stderr
std::filesystem::path BatchStatusPath(const BatchRow& row);   // OUTPUT.status: the row's table entry

enum class BatchStatus {
  kDone,     // track succeeded in this run
  kSkipped,  // OUTPUT existed already
  kFailed,   // track failed (reason says how) or could not be started
  kNotRun,   // no status yet (a Slurm task that has not run)
};
const char* BatchStatusName(BatchStatus status);  // "done", "skipped", "failed", "not_run"

struct BatchRowResult {
  int row = 0;
  std::string output;  // the row's output folder relative to the manifest's folder
  BatchStatus status = BatchStatus::kNotRun;
  double seconds = 0.0;  // wall time of the row's track run; 0 when skipped or not run
  std::string reason;    // kFailed: one line, e.g. "track exited with code 1: cannot open the scene file"
};

struct BatchOptions {
  std::filesystem::path executable;  // the fishmocap binary that runs each row's track
  int workers = 1;                   // rows run at once, >= 1
  void Check() const;
};

// Runs one row: skipped when its output exists; otherwise track into
// OUTPUT.partial (removed first if a previous run left one), renamed to
// OUTPUT on success. Writes OUTPUT.status and logs a progress line
// ("row 2 (fit2): started", "… finished in 3.1 s", "… failed: reason").
// Never throws for the row's own failure; throws for a bad row index.
BatchRowResult RunBatchRow(const BatchManifest& manifest, int row, const std::filesystem::path& executable);

// Runs every row with options.workers rows at once; the results in row order.
std::vector<BatchRowResult> RunBatch(const BatchManifest& manifest, const BatchOptions& options);

// Every row's result as its OUTPUT.status records it (kNotRun without one).
std::vector<BatchRowResult> CollectBatch(const BatchManifest& manifest);

// The table for people: one aligned line a row (row, status, seconds, output,
// reason) after a header.
std::string FormatBatchTable(const std::vector<BatchRowResult>& results);
// The table as CSV, header "row,output,status,seconds,reason"; written
// atomically (a temporary file renamed). Throws when it cannot be written.
void WriteBatchTable(const std::vector<BatchRowResult>& results, const std::filesystem::path& file);
// Reads a table written by WriteBatchTable (tests, OUTPUT.status).
std::vector<BatchRowResult> ReadBatchTable(const std::filesystem::path& file);
// The default table file: MANIFEST_FOLDER/<manifest stem>.status.csv.
std::filesystem::path DefaultBatchTablePath(const BatchManifest& manifest);

// Resources of each Slurm array task (sbatch's options) and where the job's
// scripts and logs go.
struct SlurmOptions {
  int cpus = 2;                  // --cpus-per-task
  std::string memory = "4G";     // --mem, sbatch's syntax
  std::string time = "02:00:00"; // --time, sbatch's syntax
  std::string partition;         // --partition; empty: the cluster's default
  // Scripts and per-task logs (%A_%a.log); empty: MANIFEST_FOLDER/<stem>.slurm/.
  std::filesystem::path folder;
  std::filesystem::path table;   // the collect step's --table; empty: the default
  std::string sbatch = "sbatch"; // the submit command (PATH lookup)
  void Check() const;
};

struct SlurmSubmission {
  std::string array_job, collect_job;  // job ids
  std::filesystem::path array_script, collect_script, folder;
};

// Writes and submits the array job (one task a row, each running
// `EXECUTABLE batch MANIFEST --row $SLURM_ARRAY_TASK_ID`) and the collect job
// (`EXECUTABLE batch MANIFEST --collect`, after the array job whatever its
// tasks' outcome: --dependency=afterany). Removes the rows' OUTPUT.status
// files first, so that the table speaks of this job alone. Throws when
// sbatch fails, with its message.
SlurmSubmission SubmitBatchToSlurm(const BatchManifest& manifest, const std::filesystem::path& executable,
                                   const SlurmOptions& options);

}  // namespace fishmocap
