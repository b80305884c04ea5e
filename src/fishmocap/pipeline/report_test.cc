#include "fishmocap/pipeline/report.h"

#include <gtest/gtest.h>

#include "fishmocap/io/export_test_support.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/model/gltf_io.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// A dataset as `synth` writes it (scene.json, model.glb, gt/) with a result
// folder fit/ that holds the ground truth's files and a summary.json.
TEST(RunReport, ResultAgainstGroundTruth) {
  testing::TempDir dir;
  std::filesystem::copy_file(testing::SourceDir() / "tests/data/valid-two-cameras.json", dir / "scene.json");
  WriteGltf(MakeSpeciesModel("sailfin_molly_female"), dir / "model.glb");
  const FishModel model = ReadGltf(dir / "model.glb");
  std::vector<FishFrameParams> params;
  std::vector<JointPosition> joints;
  for (const ViewerFish& fish : testing::ViewerFishWithRows(model, 2, 40)) {
    params.insert(params.end(), fish.rows.begin(), fish.rows.end());
    for (size_t f = 0; f < fish.joints.frames.size(); ++f) {
      for (size_t j = 0; j < fish.joints.joint_names.size(); ++j) {
        joints.push_back(
            {fish.joints.frames[f], fish.joints.fish, fish.joints.joint_names[j], fish.joints.positions[f][j]});
      }
    }
  }
  for (const char* folder : {"gt", "fit"}) {
    std::filesystem::create_directory(dir / folder);
    WriteParamsCsv(dir / folder / "params.csv", params);
    WriteJointsCsv(dir / folder / "joints.csv", joints);
  }
  testing::WriteFile(dir / "fit" / "summary.json", R"({"format": "fishmocap-summary/1", "timings_s": {"fit": 1.25}})");

  RunReport({dir / "fit", dir / "report.html", "", dir.path(), 57.0});
  const std::string page = testing::ReadText(dir / "report.html");
  EXPECT_NE(page.find("<tr><th>fit</th><td>1.25</td></tr>"), std::string::npos);
  EXPECT_NE(page.find("<h2>Errors against the ground truth</h2>"), std::string::npos);
  EXPECT_NE(page.find("0 missing"), std::string::npos);
  for (const char* plot : {"position.svg", "rotation.svg", "bending.svg", "joints.svg"}) {
    EXPECT_NE(page.find(std::string("<figcaption>") + plot + "</figcaption><svg"), std::string::npos) << plot;
  }
  // Without a ground truth, no errors; a frame rate of 0 or no joints.csv, an error.
  RunReport({dir / "fit", dir / "report.html", "", "", 57.0});
  EXPECT_EQ(testing::ReadText(dir / "report.html").find("Errors against"), std::string::npos);
  EXPECT_THROW(RunReport({dir / "fit", dir / "report.html", "", "", 0.0}), Error);
  std::filesystem::remove(dir / "fit" / "joints.csv");
  EXPECT_THROW(RunReport({dir / "fit", dir / "report.html", "", "", 57.0}), Error);
}

}  // namespace
}  // namespace fishmocap
