#include "fishmocap/pipeline/batch.h"

#include <sys/stat.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// The message of the Error that parsing `text` as /data/m.csv throws ("" when none).
std::string ParseError(const std::string& text) {
  try {
    ParseBatchManifest(text, "/data/m.csv");
  } catch (const Error& error) {
    return error.what();
  }
  return "";
}

// Writes DIR/m.csv with one row per (scene, output) pair, each of one mask
// view, and reads it.
BatchManifest WriteManifest(const fs::path& dir, const std::vector<std::pair<std::string, std::string>>& rows) {
  std::string text = "scene,model,inputs,output\n";
  for (const auto& [scene, output] : rows) text += scene + ",m.glb,top=masks:m," + output + "\n";
  testing::WriteFile(dir / "m.csv", text);
  return ReadBatchManifest(dir / "m.csv");
}

// Writes an executable shell script.
void WriteScript(const fs::path& file, const std::string& text) {
  testing::WriteFile(file, "#!/bin/sh\n" + text);
  ASSERT_EQ(chmod(file.c_str(), 0755), 0);
}

TEST(ParseBatchManifest, Nominal) {
  const BatchManifest manifest = ParseBatchManifest(
      "scene,model,inputs,options,output\n"
      "# a comment line, then a blank line\n"
      "\n"
      "a/scene.json,a/model.glb,front=video:a/front.mp4;top=masks:a/masks/top/,--bend-params 7  --fish 2,fits/a\n"
      "b/scene.json,zebrafish,\"top=images:b/img, top\",\"--groups body,fins\",fits/b/\n",
      "/data/m.csv");
  EXPECT_EQ(manifest.file, fs::path("/data/m.csv"));
  EXPECT_EQ(manifest.folder, fs::path("/data"));
  ASSERT_EQ(manifest.rows.size(), 2u);
  const BatchRow& a = manifest.rows[0];
  EXPECT_EQ(a.index, 0);
  EXPECT_EQ(a.line, 4);
  EXPECT_EQ(a.scene, "a/scene.json");
  EXPECT_EQ(a.model, "a/model.glb");
  ASSERT_EQ(a.inputs.size(), 2u);
  EXPECT_EQ(a.inputs[0].camera, "front");
  EXPECT_EQ(a.inputs[0].kind, "video");
  EXPECT_EQ(a.inputs[0].path, "a/front.mp4");
  EXPECT_EQ(a.inputs[1].camera, "top");
  EXPECT_EQ(a.inputs[1].kind, "masks");
  EXPECT_EQ(a.inputs[1].path, "a/masks/top/");
  EXPECT_THAT(a.options, ElementsAre("--bend-params", "7", "--fish", "2"));
  EXPECT_EQ(a.output, fs::path("/data/fits/a"));
  const BatchRow& b = manifest.rows[1];
  EXPECT_EQ(b.line, 5);
  EXPECT_EQ(b.model, "zebrafish");
  ASSERT_EQ(b.inputs.size(), 1u);
  EXPECT_EQ(b.inputs[0].path, "b/img, top");
  EXPECT_THAT(b.options, ElementsAre("--groups", "body,fins"));
  EXPECT_EQ(b.output, fs::path("/data/fits/b"));  // the trailing slash names the same folder

  EXPECT_THAT(TrackArguments(a, "/data/fits/a.partial"),
              ElementsAre("track", "--scene", "a/scene.json", "--model", "a/model.glb", "--video",
                          "front=a/front.mp4", "--masks", "top=a/masks/top/", "--bend-params", "7", "--fish", "2",
                          "-o", "/data/fits/a.partial"));
  EXPECT_EQ(BatchPartialPath(a), fs::path("/data/fits/a.partial"));
  EXPECT_EQ(BatchLogPath(a), fs::path("/data/fits/a.log"));
  EXPECT_EQ(BatchStatusPath(a), fs::path("/data/fits/a.status"));
}

TEST(ParseBatchManifest, ColumnsInAnyOrderOptionsOptional) {
  const BatchManifest manifest =
      ParseBatchManifest("output, inputs ,scene,model\r\nout,top=masks:m,s.json,m.glb\r\n", "rel/m.csv");
  ASSERT_EQ(manifest.rows.size(), 1u);
  EXPECT_EQ(manifest.rows[0].scene, "s.json");
  EXPECT_EQ(manifest.rows[0].model, "m.glb");
  EXPECT_TRUE(manifest.rows[0].options.empty());
  EXPECT_EQ(manifest.folder, fs::absolute("rel").lexically_normal());
  EXPECT_EQ(manifest.rows[0].output, fs::absolute("rel/out").lexically_normal());
}

// Every bad manifest gives one line naming the file, the row (and line) and the field.
TEST(ParseBatchManifest, BadRowsNameFileRowAndField) {
  const std::string header = "scene,model,inputs,options,output\n";
  const std::string good = "s.json,m.glb,top=masks:m,,out0\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "/data/m.csv: empty manifest"},
      {header, "/data/m.csv: no rows after the header"},
      {"scene,model,inputs,output,camera\n" + good, "/data/m.csv: line 1: unknown column 'camera'"},
      {"scene,model,output\n", "/data/m.csv: line 1: no column 'inputs' in the header"},
      {"scene,model,inputs,inputs,output\n", "/data/m.csv: line 1: column 'inputs' appears twice"},
      {header + good + "s.json,m.glb,top=masks:m,out1\n",
       "/data/m.csv: row 1 (line 3): expected 5 fields as in the header, got 4"},
      {header + " ,m.glb,top=masks:m,,out\n", "/data/m.csv: row 0 (line 2): scene: empty"},
      {header + "s.json,,top=masks:m,,out\n", "/data/m.csv: row 0 (line 2): model: empty"},
      {header + "s.json,m.glb,;,,out\n", "/data/m.csv: row 0 (line 2): inputs: empty"},
      {header + "s.json,m.glb,top:masks=m,,out\n",
       "/data/m.csv: row 0 (line 2): inputs: 'top:masks=m': expected CAMERA=KIND:PATH"},
      {header + "s.json,m.glb,top=mask:m,,out\n",
       "/data/m.csv: row 0 (line 2): inputs: 'top=mask:m': unknown kind 'mask', expected video, masks or images"},
      {header + "s.json,m.glb,top=masks:m;top=video:v.mp4,,out\n",
       "/data/m.csv: row 0 (line 2): inputs: camera 'top' has two inputs"},
      {header + "s.json,m.glb,top=masks:m,--fish 2 -o x,out\n",
       "/data/m.csv: row 0 (line 2): options: '-o' is given by the scene, model, inputs and output columns"},
      {header + "s.json,m.glb,top=masks:m,--masks=front=x,out\n", "/data/m.csv: row 0 (line 2): options: '--masks=front=x'"},
      {header + "s.json,m.glb,top=masks:m,,\n", "/data/m.csv: row 0 (line 2): output: empty"},
      {header + "s.json,m.glb,top=masks:m,,.\n", "/data/m.csv: row 0 (line 2): output: '.' is the manifest's own folder"},
      {header + good + "s.json,m.glb,top=masks:m,,./out0\n",
       "/data/m.csv: row 1 (line 3): output: './out0' is also row 0's output"},
      {header + "s.json,m.glb,top=masks:m,\"--fish 2,out\n", "/data/m.csv: line 2: a quoted field is not closed"},
  };
  for (const auto& [text, message] : cases) {
    const std::string error = ParseError(text);
    EXPECT_THAT(error, HasSubstr(message)) << text;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  }
}

TEST(BatchTable, RoundTrip) {
  testing::TempDir dir;
  const std::vector<BatchRowResult> results = {
      {0, "fits/a", BatchStatus::kDone, 12.25, ""},
      {1, "fits/b, odd", BatchStatus::kFailed, 0.5, "track exited with code 1: \"x\", a reason"},
      {2, "fits/c", BatchStatus::kSkipped, 0.0, "fits/c exists"},
      {3, "fits/d", BatchStatus::kNotRun, 0.0, ""},
  };
  WriteBatchTable(results, dir / "table.csv");
  const std::vector<BatchRowResult> read = ReadBatchTable(dir / "table.csv");
  ASSERT_EQ(read.size(), results.size());
  for (size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(read[i].row, results[i].row);
    EXPECT_EQ(read[i].output, results[i].output);
    EXPECT_EQ(read[i].status, results[i].status);
    EXPECT_DOUBLE_EQ(read[i].seconds, results[i].seconds);
    EXPECT_EQ(read[i].reason, results[i].reason);
  }
  const std::string text = FormatBatchTable(results);
  EXPECT_THAT(text, HasSubstr("row  status      time s  output"));
  EXPECT_THAT(text, HasSubstr("1    failed         0.5  fits/b, odd  track exited with code 1"));
}

// The row runner against a stand-in for the fishmocap binary: a shell
// script that writes params.csv into its -o folder, or fails for scenes
// named fail.json, or dies of a signal for crash.json.
TEST(RunBatch, FinishesSkipsAndReportsFailures) {
  testing::TempDir dir;
  const fs::path fake = dir / "fake-fishmocap";
  WriteScript(fake,
              "for argument; do output=\"$argument\"; done\n"
              "case \"$3\" in\n"
              "  fail.json) echo 'fishmocap: error: fail.json: cannot open the scene file' >&2; exit 1;;\n"
              "  crash.json) kill -SEGV $$;;\n"
              "esac\n"
              "mkdir -p \"$output\" && pwd > \"$output/params.csv\"\n");
  const BatchManifest manifest = WriteManifest(
      dir.path(), {{"s.json", "fits/a"}, {"fail.json", "fits/b"}, {"s.json", "fits/c"}, {"crash.json", "fits/d"}});
  BatchOptions options;
  options.executable = fake;
  options.workers = 2;

  std::vector<BatchRowResult> results = RunBatch(manifest, options);
  ASSERT_EQ(results.size(), 4u);
  EXPECT_EQ(results[0].status, BatchStatus::kDone);
  EXPECT_EQ(results[1].status, BatchStatus::kFailed);
  EXPECT_EQ(results[1].reason, "track exited with code 1: fail.json: cannot open the scene file");
  EXPECT_EQ(results[2].status, BatchStatus::kDone);
  EXPECT_EQ(results[3].status, BatchStatus::kFailed);
  EXPECT_THAT(results[3].reason, HasSubstr("track was killed by signal 11"));
  // track ran in the manifest's folder, into OUTPUT.partial, renamed to OUTPUT.
  EXPECT_EQ(testing::ReadText(dir / "fits/a/params.csv"), dir.path().string() + "\n");
  EXPECT_FALSE(fs::exists(dir / "fits/a.partial"));
  EXPECT_FALSE(fs::exists(dir / "fits/b"));
  EXPECT_THAT(testing::ReadText(dir / "fits/b.log"), HasSubstr("cannot open the scene file"));

  // The rows' status files give the same table.
  std::vector<BatchRowResult> collected = CollectBatch(manifest);
  ASSERT_EQ(collected.size(), 4u);
  for (size_t i = 0; i < collected.size(); ++i) {
    EXPECT_EQ(collected[i].status, results[i].status) << i;
    EXPECT_EQ(collected[i].reason, results[i].reason) << i;
  }

  // A second run skips the finished rows and redoes the failed and the deleted ones.
  fs::remove_all(dir / "fits/c");
  results = RunBatch(manifest, options);
  EXPECT_EQ(results[0].status, BatchStatus::kSkipped);
  EXPECT_EQ(results[1].status, BatchStatus::kFailed);
  EXPECT_EQ(results[2].status, BatchStatus::kDone);
  EXPECT_EQ(results[3].status, BatchStatus::kFailed);

  // A row whose output went missing after it finished is not counted as done.
  fs::remove_all(dir / "fits/a");
  EXPECT_EQ(CollectBatch(manifest)[0].status, BatchStatus::kNotRun);
  // An index outside the manifest is misuse.
  EXPECT_THROW(RunBatchRow(manifest, 4, fake), Error);
}


// The job scripts and sbatch calls, against a stand-in for sbatch that logs
// its arguments and prints a job id as `sbatch --parsable` does.
TEST(SubmitBatchToSlurm, ArrayThenCollectAfterIt) {
  testing::TempDir dir;
  const fs::path fake = dir / "fake-sbatch";
  const std::string calls = (dir / "calls.txt").string();
  WriteScript(fake, "echo \"$*\" >> " + calls + "\nn=$(wc -l < " + calls +
                        ")\necho 'sbatch: warning: a warning line'\necho \"$((4710 + n));cluster\"\n");
  const BatchManifest manifest =
      WriteManifest(dir.path(), {{"s.json", "fits/a"}, {"s.json", "fits/b"}, {"s.json", "fits/c"}});
  SlurmOptions options;
  options.sbatch = fake.string();
  options.cpus = 3;
  options.memory = "1G";
  options.time = "00:20:00";
  options.partition = "short";
  fs::create_directories(dir / "fits");
  WriteBatchTable({{0, "fits/a", BatchStatus::kDone, 1.0, ""}}, BatchStatusPath(manifest.rows[0]));
  const SlurmSubmission submission = SubmitBatchToSlurm(manifest, "/opt/fishmocap", options);
  EXPECT_FALSE(fs::exists(BatchStatusPath(manifest.rows[0])));  // an earlier run's status is gone
  EXPECT_EQ(submission.array_job, "4711");
  EXPECT_EQ(submission.collect_job, "4712");
  EXPECT_EQ(submission.folder, dir.path() / "m.slurm");
  EXPECT_EQ(testing::ReadText(dir / "calls.txt"),
            "--parsable " + submission.array_script.string() + "\n--parsable --dependency=afterany:4711 " +
                submission.collect_script.string() + "\n");
  const std::string array = testing::ReadText(submission.array_script);
  EXPECT_THAT(array, HasSubstr("#SBATCH --array=0-2\n"));
  EXPECT_THAT(array, HasSubstr("#SBATCH --output=" + (dir.path() / "m.slurm/%A_%a.log").string() + "\n"));
  EXPECT_THAT(array, HasSubstr("#SBATCH --cpus-per-task=3\n#SBATCH --mem=1G\n#SBATCH --time=00:20:00\n"
                               "#SBATCH --partition=short\n"));
  EXPECT_THAT(array, HasSubstr("exec '/opt/fishmocap' batch '" + (dir.path() / "m.csv").string() +
                               "' --row \"$SLURM_ARRAY_TASK_ID\"\n"));
  const std::string collect = testing::ReadText(submission.collect_script);
  EXPECT_THAT(collect, HasSubstr("#SBATCH --cpus-per-task=1\n"));
  EXPECT_THAT(collect, HasSubstr("exec '/opt/fishmocap' batch '" + (dir.path() / "m.csv").string() +
                                 "' --collect\n"));

  // sbatch's refusal is the error's message.
  WriteScript(fake, "echo 'sbatch: error: Invalid partition name specified' >&2\nexit 1\n");
  try {
    SubmitBatchToSlurm(manifest, "/opt/fishmocap", options);
    ADD_FAILURE() << "no error";
  } catch (const Error& error) {
    EXPECT_THAT(error.what(), HasSubstr("exited with code 1: sbatch: error: Invalid partition name specified"));
  }
}

}  // namespace
}  // namespace fishmocap
