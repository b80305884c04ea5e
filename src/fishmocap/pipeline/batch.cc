#include "fishmocap/pipeline/batch.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"
#include "fishmocap/util/timer.h"

extern char** environ;

namespace fishmocap {
namespace {

namespace fs = std::filesystem;

// The text without leading and trailing white space (line breaks included).
std::string Trim(const std::string& text) {
  const size_t first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return "";
  return text.substr(first, text.find_last_not_of(" \t\r\n") - first + 1);
}

// One CSV record: its fields (quotes removed) and the 1-based line it starts on.
struct CsvRecord {
  std::vector<std::string> fields;
  int line = 0;
};

// Splits CSV text into records: fields separated by commas, a field in
// double quotes may hold commas, newlines and doubled quotes (""). Blank
// lines and lines whose first character is '#' are not records. `file`
// names the text in messages.
std::vector<CsvRecord> ParseCsv(const std::string& text, const std::string& file) {
  std::vector<CsvRecord> records;
  size_t at = 0;
  int line = 1;
  while (at < text.size()) {
    if (text[at] == '\n' || text[at] == '\r' || text[at] == '#') {
      if (text[at] == '#') at = std::min(text.find('\n', at), text.size());
      if (at < text.size() && text[at] == '\n') ++line;
      ++at;
      continue;
    }
    CsvRecord record;
    record.line = line;
    std::string field;
    bool quoted = false;
    for (; at < text.size(); ++at) {
      const char c = text[at];
      if (quoted) {
        if (c == '"' && at + 1 < text.size() && text[at + 1] == '"') {
          field += '"';
          ++at;
        } else if (c == '"') {
          quoted = false;
        } else {
          if (c == '\n') ++line;
          field += c;
        }
      } else if (c == '"') {
        quoted = true;
      } else if (c == ',') {
        record.fields.push_back(field);
        field.clear();
      } else if (c == '\n') {
        break;
      } else if (c != '\r') {
        field += c;
      }
    }
    FISHMOCAP_REQUIRE(!quoted) << file << ": line " << record.line << ": a quoted field is not closed";
    record.fields.push_back(field);
    const bool blank = std::all_of(record.fields.begin(), record.fields.end(),
                                   [](const std::string& text) { return Trim(text).empty(); });
    if (!blank) records.push_back(std::move(record));
  }
  return records;
}

// A CSV field, quoted when it holds a comma, a quote or a line break.
std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (const char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

// The text in single quotes for /bin/sh.
std::string ShellQuote(const std::string& text) {
  std::string quoted = "'";
  for (const char c : text) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

std::string ReadWholeFile(const fs::path& file) {
  std::ifstream stream(file, std::ios::binary);
  std::ostringstream text;
  text << stream.rdbuf();
  return text.str();
}

// Writes text to a temporary file beside `file` and renames it over `file`.
void WriteFileAtomically(const fs::path& file, const std::string& text) {
  const fs::path temporary = file.string() + ".tmp";
  {
    std::ofstream stream(temporary, std::ios::binary | std::ios::trunc);
    stream << text;
    FISHMOCAP_REQUIRE(stream.flush()) << file.string() << ": cannot write the file";
  }
  std::error_code error;
  fs::rename(temporary, file, error);
  FISHMOCAP_REQUIRE(!error) << file.string() << ": cannot write the file: " << error.message();
}

// Runs a program (PATH lookup when it has no slash) in folder `cwd` with
// stdin from /dev/null and stdout and stderr into `log` (truncated). Returns
// the wait status, or -1 with *error set when it could not be started.
int RunProcess(const std::vector<std::string>& argv, const fs::path& cwd, const fs::path& log, std::string* error) {
  std::vector<char*> pointers;
  for (const std::string& argument : argv) pointers.push_back(const_cast<char*>(argument.c_str()));
  pointers.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, pointers[0], &actions, nullptr, pointers.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) {
    *error = "cannot start " + argv[0] + ": " + std::strerror(spawned);
    return -1;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      *error = std::string("cannot wait for ") + argv[0] + ": " + std::strerror(errno);
      return -1;
    }
  }
  return status;
}

// Why a child that ended with wait status `status` failed, in one line,
// with the last error line of its log ("fishmocap: error: …") or, without
// one, its last line.
std::string FailureReason(const std::string& program, int status, const fs::path& log) {
  std::ostringstream reason;
  if (WIFSIGNALED(status)) {
    reason << program << " was killed by signal " << WTERMSIG(status) << " (" << strsignal(WTERMSIG(status)) << ")";
  } else {
    reason << program << " exited with code " << WEXITSTATUS(status);
  }
  std::istringstream lines(ReadWholeFile(log));
  std::string line, last, last_error;
  static const std::string kErrorPrefix = "fishmocap: error: ";
  while (std::getline(lines, line)) {
    // Of a progress line redrawn with carriage returns, its last state.
    const size_t redraw = line.find_last_of('\r');
    line = Trim(redraw == std::string::npos ? line : line.substr(redraw + 1));
    if (line.empty()) continue;
    last = line;
    if (line.rfind(kErrorPrefix, 0) == 0) last_error = line.substr(kErrorPrefix.size());
  }
  const std::string& detail = last_error.empty() ? last : last_error;
  if (!detail.empty()) reason << ": " << detail;
  return reason.str();
}

std::string RowName(const BatchManifest& manifest, const BatchRow& row) {
  return row.output.lexically_relative(manifest.folder).string();
}

const BatchRow& RowAt(const BatchManifest& manifest, int row) {
  FISHMOCAP_REQUIRE(row >= 0 && row < static_cast<int>(manifest.rows.size()))
      << manifest.file.string() << ": no row " << row << " (the manifest has rows 0 to "
      << manifest.rows.size() - 1 << ")";
  return manifest.rows[row];
}

// Flags of track that the manifest's other columns give.
bool IsColumnFlag(const std::string& word) {
  static const std::set<std::string> kFlags = {"--scene", "--model", "--masks", "--video",
                                               "--images", "-o", "--output"};
  return kFlags.count(word.substr(0, word.find('='))) > 0;
}

}  // namespace

BatchManifest ParseBatchManifest(const std::string& text, const fs::path& file) {
  BatchManifest manifest;
  manifest.file = fs::absolute(file).lexically_normal();
  manifest.folder = manifest.file.parent_path();
  const std::string name = file.string();
  const std::vector<CsvRecord> records = ParseCsv(text, name);
  FISHMOCAP_REQUIRE(!records.empty()) << name << ": empty manifest, expected a header row "
                                      << "(scene,model,inputs,options,output)";

  // Columns by name from the header, in any order; options may be absent.
  static const std::vector<std::string> kColumns = {"scene", "model", "inputs", "options", "output"};
  std::map<std::string, size_t> column;
  for (size_t i = 0; i < records[0].fields.size(); ++i) {
    const std::string heading = Trim(records[0].fields[i]);
    FISHMOCAP_REQUIRE(std::find(kColumns.begin(), kColumns.end(), heading) != kColumns.end())
        << name << ": line " << records[0].line << ": unknown column '" << heading
        << "' (the columns are scene, model, inputs, options, output)";
    FISHMOCAP_REQUIRE(column.emplace(heading, i).second)
        << name << ": line " << records[0].line << ": column '" << heading << "' appears twice";
  }
  for (const char* required : {"scene", "model", "inputs", "output"}) {
    FISHMOCAP_REQUIRE(column.count(required)) << name << ": line " << records[0].line << ": no column '"
                                              << required << "' in the header";
  }

  std::map<fs::path, int> row_of_output;
  for (size_t r = 1; r < records.size(); ++r) {
    BatchRow row;
    row.index = static_cast<int>(r) - 1;
    row.line = records[r].line;
    std::ostringstream where_stream;
    where_stream << name << ": row " << row.index << " (line " << row.line << "): ";
    const std::string where = where_stream.str();
    const std::vector<std::string>& fields = records[r].fields;
    FISHMOCAP_REQUIRE(fields.size() == records[0].fields.size())
        << where << "expected " << records[0].fields.size() << " fields as in the header, got " << fields.size();
    const auto field = [&](const std::string& heading) {
      const auto found = column.find(heading);
      return found == column.end() ? std::string() : Trim(fields[found->second]);
    };

    row.scene = field("scene");
    FISHMOCAP_REQUIRE(!row.scene.empty()) << where << "scene: empty, expected a scene file";
    row.model = field("model");
    FISHMOCAP_REQUIRE(!row.model.empty()) << where << "model: empty, expected a glTF file or a species";

    // inputs: CAMERA=KIND:PATH;CAMERA=KIND:PATH…
    std::istringstream inputs(field("inputs"));
    std::string item;
    while (std::getline(inputs, item, ';')) {
      item = Trim(item);
      if (item.empty()) continue;
      const size_t equals = item.find('='), colon = item.find(':', equals == std::string::npos ? 0 : equals);
      FISHMOCAP_REQUIRE(equals != std::string::npos && equals > 0 && colon != std::string::npos &&
                        colon + 1 < item.size())
          << where << "inputs: '" << item << "': expected CAMERA=KIND:PATH, KIND one of video, masks, images";
      BatchInput input{Trim(item.substr(0, equals)), Trim(item.substr(equals + 1, colon - equals - 1)),
                       Trim(item.substr(colon + 1))};
      FISHMOCAP_REQUIRE(input.kind == "video" || input.kind == "masks" || input.kind == "images")
          << where << "inputs: '" << item << "': unknown kind '" << input.kind
          << "', expected video, masks or images";
      for (const BatchInput& other : row.inputs) {
        FISHMOCAP_REQUIRE(other.camera != input.camera)
            << where << "inputs: camera '" << input.camera << "' has two inputs";
      }
      row.inputs.push_back(std::move(input));
    }
    FISHMOCAP_REQUIRE(!row.inputs.empty()) << where << "inputs: empty, expected CAMERA=KIND:PATH;…";

    std::istringstream options(field("options"));
    std::string word;
    while (options >> word) {
      FISHMOCAP_REQUIRE(!IsColumnFlag(word))
          << where << "options: '" << word << "' is given by the scene, model, inputs and output columns";
      row.options.push_back(word);
    }

    const std::string output = field("output");
    FISHMOCAP_REQUIRE(!output.empty()) << where << "output: empty, expected an output folder";
    row.output = (manifest.folder / output).lexically_normal();
    if (!row.output.has_filename()) row.output = row.output.parent_path();  // "fit/" names the folder fit
    FISHMOCAP_REQUIRE(row.output != manifest.folder) << where << "output: '" << output
                                                     << "' is the manifest's own folder";
    const auto [earlier, inserted] = row_of_output.emplace(row.output, row.index);
    FISHMOCAP_REQUIRE(inserted) << where << "output: '" << output << "' is also row " << earlier->second
                                << "'s output";
    manifest.rows.push_back(std::move(row));
  }
  FISHMOCAP_REQUIRE(!manifest.rows.empty()) << name << ": no rows after the header";
  return manifest;
}

BatchManifest ReadBatchManifest(const fs::path& file) {
  std::ifstream stream(file, std::ios::binary);
  FISHMOCAP_REQUIRE(stream) << file.string() << ": cannot open the manifest";
  std::ostringstream text;
  text << stream.rdbuf();
  return ParseBatchManifest(text.str(), file);
}

std::vector<std::string> TrackArguments(const BatchRow& row, const fs::path& output) {
  std::vector<std::string> arguments = {"track", "--scene", row.scene, "--model", row.model};
  for (const BatchInput& input : row.inputs) {
    arguments.push_back(input.kind == "video" ? "--video" : "--" + input.kind);
    arguments.push_back(input.camera + "=" + input.path);
  }
  arguments.insert(arguments.end(), row.options.begin(), row.options.end());
  arguments.push_back("-o");
  arguments.push_back(output.string());
  return arguments;
}

fs::path BatchPartialPath(const BatchRow& row) { return row.output.string() + ".partial"; }
fs::path BatchLogPath(const BatchRow& row) { return row.output.string() + ".log"; }
fs::path BatchStatusPath(const BatchRow& row) { return row.output.string() + ".status"; }

const char* BatchStatusName(BatchStatus status) {
  switch (status) {
    case BatchStatus::kDone:
      return "done";
    case BatchStatus::kSkipped:
      return "skipped";
    case BatchStatus::kFailed:
      return "failed";
    case BatchStatus::kNotRun:
      return "not_run";
  }
  return "not_run";
}

void BatchOptions::Check() const {
  FISHMOCAP_CHECK(!executable.empty()) << "BatchOptions::executable is empty";
  FISHMOCAP_REQUIRE(workers >= 1) << "--workers: must be >= 1, got " << workers;
}

BatchRowResult RunBatchRow(const BatchManifest& manifest, int index, const fs::path& executable) {
  const BatchRow& row = RowAt(manifest, index);
  BatchRowResult result;
  result.row = row.index;
  result.output = RowName(manifest, row);
  const std::string label = "row " + std::to_string(row.index) + " (" + result.output + ")";
  std::error_code error;
  if (fs::exists(row.output, error)) {
    result.status = BatchStatus::kSkipped;
    result.reason = result.output + " exists";
    LogInfo("{}: skipped, {} exists", label, result.output);
  } else {
    LogInfo("{}: started", label);
    const Timer timer;
    const fs::path partial = BatchPartialPath(row);
    fs::remove_all(partial, error);
    fs::create_directories(row.output.parent_path(), error);
    std::vector<std::string> argv = {executable.string()};
    const std::vector<std::string> track = TrackArguments(row, partial);
    argv.insert(argv.end(), track.begin(), track.end());
    std::string start_error;
    const int status = RunProcess(argv, manifest.folder, BatchLogPath(row), &start_error);
    result.seconds = timer.ElapsedSeconds();
    if (status < 0) {
      result.status = BatchStatus::kFailed;
      result.reason = start_error;
    } else if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      result.status = BatchStatus::kFailed;
      result.reason = FailureReason("track", status, BatchLogPath(row));
    } else {
      fs::rename(partial, row.output, error);
      result.status = error ? BatchStatus::kFailed : BatchStatus::kDone;
      if (error) result.reason = "cannot rename " + partial.string() + ": " + error.message();
    }
    if (result.status == BatchStatus::kDone) {
      LogInfo("{}: finished in {:.1f} s", label, result.seconds);
    } else {
      LogWarning("{}: failed: {} (log: {})", label, result.reason, BatchLogPath(row).string());
    }
  }
  try {
    WriteBatchTable({result}, BatchStatusPath(row));
  } catch (const Error& write_error) {
    // The row's outcome stands for this run; only --collect loses it.
    LogWarning("{}: {}", label, write_error.what());
  }
  return result;
}

std::vector<BatchRowResult> RunBatch(const BatchManifest& manifest, const BatchOptions& options) {
  options.Check();
  std::vector<BatchRowResult> results(manifest.rows.size());
  std::atomic<int> next{0};
  const auto work = [&] {
    for (int row = next++; row < static_cast<int>(manifest.rows.size()); row = next++) {
      results[row] = RunBatchRow(manifest, row, options.executable);
    }
  };
  std::vector<std::thread> workers;
  for (int i = 1; i < std::min<int>(options.workers, manifest.rows.size()); ++i) workers.emplace_back(work);
  work();
  for (std::thread& worker : workers) worker.join();
  return results;
}

std::vector<BatchRowResult> CollectBatch(const BatchManifest& manifest) {
  std::vector<BatchRowResult> results;
  for (const BatchRow& row : manifest.rows) {
    BatchRowResult result;
    result.row = row.index;
    result.output = RowName(manifest, row);
    std::error_code error;
    if (!fs::exists(BatchStatusPath(row), error)) {
      result.reason = "no status file: the row has not run";
    } else {
      try {
        const std::vector<BatchRowResult> recorded = ReadBatchTable(BatchStatusPath(row));
        FISHMOCAP_REQUIRE(recorded.size() == 1) << "expected one row";
        result = recorded[0];
        result.row = row.index;
        result.output = RowName(manifest, row);
      } catch (const Error& read_error) {
        result.status = BatchStatus::kFailed;
        result.reason = std::string("unreadable status file: ") + read_error.what();
      }
      if (result.status != BatchStatus::kFailed && !fs::exists(row.output, error)) {
        result.status = BatchStatus::kNotRun;
        result.reason = result.output + " is missing";
      }
    }
    results.push_back(std::move(result));
  }
  return results;
}

std::string FormatBatchTable(const std::vector<BatchRowResult>& results) {
  size_t output_width = std::string("output").size();
  for (const BatchRowResult& result : results) output_width = std::max(output_width, result.output.size());
  std::ostringstream table;
  table << std::left << std::setw(5) << "row" << std::setw(9) << "status" << std::right << std::setw(9) << "time s"
        << "  " << std::left << std::setw(static_cast<int>(output_width)) << "output"
        << "  reason\n";
  for (const BatchRowResult& result : results) {
    std::ostringstream seconds, line;
    seconds << std::fixed << std::setprecision(1) << result.seconds;
    line << std::left << std::setw(5) << result.row << std::setw(9) << BatchStatusName(result.status) << std::right
         << std::setw(9) << seconds.str() << "  " << std::left << std::setw(static_cast<int>(output_width))
         << result.output << "  " << (result.status == BatchStatus::kFailed ? result.reason : "");
    table << line.str().substr(0, line.str().find_last_not_of(' ') + 1) << "\n";
  }
  return table.str();
}

void WriteBatchTable(const std::vector<BatchRowResult>& results, const fs::path& file) {
  std::ostringstream text;
  text << "row,output,status,seconds,reason\n";
  for (const BatchRowResult& result : results) {
    text << result.row << "," << CsvField(result.output) << "," << BatchStatusName(result.status) << ","
         << std::fixed << std::setprecision(3) << result.seconds << "," << CsvField(result.reason) << "\n";
  }
  WriteFileAtomically(file, text.str());
}

std::vector<BatchRowResult> ReadBatchTable(const fs::path& file) {
  std::ifstream stream(file, std::ios::binary);
  FISHMOCAP_REQUIRE(stream) << file.string() << ": cannot open the table";
  const std::vector<CsvRecord> records = ParseCsv(ReadWholeFile(file), file.string());
  FISHMOCAP_REQUIRE(!records.empty()) << file.string() << ": empty table";
  std::map<std::string, size_t> column;
  for (size_t i = 0; i < records[0].fields.size(); ++i) column[records[0].fields[i]] = i;
  for (const char* heading : {"row", "output", "status", "seconds", "reason"}) {
    FISHMOCAP_REQUIRE(column.count(heading)) << file.string() << ": no column '" << heading << "'";
  }
  std::vector<BatchRowResult> results;
  for (size_t r = 1; r < records.size(); ++r) {
    const std::vector<std::string>& fields = records[r].fields;
    FISHMOCAP_REQUIRE(fields.size() == records[0].fields.size())
        << file.string() << ": line " << records[r].line << ": expected " << records[0].fields.size() << " fields";
    BatchRowResult result;
    try {
      result.row = std::stoi(fields[column["row"]]);
      result.seconds = std::stod(fields[column["seconds"]]);
    } catch (const std::exception&) {
      FISHMOCAP_THROW(file.string() << ": line " << records[r].line << ": row and seconds must be numbers");
    }
    result.output = fields[column["output"]];
    result.reason = fields[column["reason"]];
    const std::string status = fields[column["status"]];
    bool known = false;
    for (BatchStatus candidate :
         {BatchStatus::kDone, BatchStatus::kSkipped, BatchStatus::kFailed, BatchStatus::kNotRun}) {
      if (status == BatchStatusName(candidate)) {
        result.status = candidate;
        known = true;
      }
    }
    FISHMOCAP_REQUIRE(known) << file.string() << ": line " << records[r].line << ": unknown status '" << status
                             << "'";
    results.push_back(std::move(result));
  }
  return results;
}

fs::path DefaultBatchTablePath(const BatchManifest& manifest) {
  return manifest.folder / (manifest.file.stem().string() + ".status.csv");
}

void SlurmOptions::Check() const {
  FISHMOCAP_REQUIRE(cpus >= 1) << "--slurm-cpus: must be >= 1, got " << cpus;
  FISHMOCAP_REQUIRE(!memory.empty()) << "--slurm-mem: empty";
  FISHMOCAP_REQUIRE(!time.empty()) << "--slurm-time: empty";
}

namespace {

// Runs `sbatch --parsable ARGUMENTS… SCRIPT` and returns the job id it prints.
std::string Submit(const SlurmOptions& options, const std::vector<std::string>& arguments, const fs::path& script) {
  std::vector<std::string> argv = {options.sbatch, "--parsable"};
  argv.insert(argv.end(), arguments.begin(), arguments.end());
  argv.push_back(script.string());
  const fs::path output = script.string() + ".submit.txt";
  std::string error;
  const int status = RunProcess(argv, script.parent_path(), output, &error);
  FISHMOCAP_REQUIRE(status >= 0) << error;
  std::string printed = Trim(ReadWholeFile(output));
  FISHMOCAP_REQUIRE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << FailureReason(options.sbatch, status, output) << " (submitting " << script.string() << ")";
  // --parsable prints "JOBID" or "JOBID;CLUSTER", perhaps after warnings.
  const size_t last_line = printed.find_last_of('\n');
  if (last_line != std::string::npos) printed = printed.substr(last_line + 1);
  const std::string job = printed.substr(0, printed.find(';'));
  FISHMOCAP_REQUIRE(!job.empty() && job.find_first_not_of("0123456789") == std::string::npos)
      << options.sbatch << " printed no job id for " << script.string() << ": '" << printed << "'";
  return job;
}

}  // namespace

SlurmSubmission SubmitBatchToSlurm(const BatchManifest& manifest, const fs::path& executable,
                                   const SlurmOptions& options) {
  options.Check();
  SlurmSubmission submission;
  submission.folder = options.folder.empty() ? manifest.folder / (manifest.file.stem().string() + ".slurm")
                                             : fs::absolute(options.folder);
  std::error_code error;
  fs::create_directories(submission.folder, error);
  FISHMOCAP_REQUIRE(!error) << submission.folder.string() << ": cannot create the folder: " << error.message();

  const auto header = [&](const std::string& job_name, const std::string& log, int cpus, const std::string& time) {
    std::ostringstream text;
    text << "#!/bin/sh\n"
         << "#SBATCH --job-name=" << job_name << "\n"
         << "#SBATCH --output=" << (submission.folder / log).string() << "\n"
         << "#SBATCH --cpus-per-task=" << cpus << "\n"
         << "#SBATCH --mem=" << options.memory << "\n"
         << "#SBATCH --time=" << time << "\n";
    if (!options.partition.empty()) text << "#SBATCH --partition=" << options.partition << "\n";
    return text.str();
  };
  const std::string command = ShellQuote(executable.string()) + " batch " + ShellQuote(manifest.file.string());

  submission.array_script = submission.folder / "array.sh";
  WriteFileAtomically(submission.array_script,
                      header("fishmocap-batch", "%A_%a.log", options.cpus, options.time) + "#SBATCH --array=0-" +
                          std::to_string(manifest.rows.size() - 1) + "\n" + "exec " + command +
                          " --row \"$SLURM_ARRAY_TASK_ID\"\n");
  submission.collect_script = submission.folder / "collect.sh";
  WriteFileAtomically(submission.collect_script,
                      header("fishmocap-batch-collect", "%j_collect.log", /*cpus=*/1, /*time=*/"00:10:00") + "exec " +
                          command + " --collect" +
                          (options.table.empty() ? "" : " --table " + ShellQuote(fs::absolute(options.table).string())) +
                          "\n");

  // The collect step reads this job's outcome only: a task that never runs
  // leaves its row without a status (not_run), not with an earlier run's.
  for (const BatchRow& row : manifest.rows) fs::remove(BatchStatusPath(row), error);
  submission.array_job = Submit(options, {}, submission.array_script);
  submission.collect_job =
      Submit(options, {"--dependency=afterany:" + submission.array_job}, submission.collect_script);
  return submission;
}

}  // namespace fishmocap
