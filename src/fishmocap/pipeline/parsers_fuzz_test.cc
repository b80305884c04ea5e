// The file parsers against damaged input: seeded random mutations of valid
// files (bytes flipped, ranges cut, repeated or truncated, digits and signs
// put in) must each parse or fail with fishmocap::Error, never crash, hang or
// throw anything else. Under AddressSanitizer (the CI's second build) a read
// out of bounds fails the test too.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <random>
#include <string>

#include "fishmocap/io/calibration_files.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/model/gltf_io.h"
#include "fishmocap/model/species.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {
namespace {

// 1 to 8 random edits of `bytes`.
std::string Mutate(std::string bytes, std::mt19937* random) {
  std::uniform_int_distribution<int> edits(1, 8), kind(0, 5), byte(0, 255);
  const std::string inserts[] = {"-", "0", "9", "1e308", "nan", "-1", ",", "\n", "\"", "{", "]", "999999999999"};
  const int count = edits(*random);
  for (int e = 0; e < count && !bytes.empty(); ++e) {
    std::uniform_int_distribution<size_t> at(0, bytes.size() - 1);
    const size_t i = at(*random);
    const size_t length = std::min<size_t>(bytes.size() - i, 1 + at(*random) % 16);
    switch (kind(*random)) {
      case 0:
        bytes[i] = char(byte(*random));
        break;
      case 1:
        bytes.erase(i, length);
        break;
      case 2:
        bytes.insert(i, bytes.substr(i, length));
        break;
      case 3:
        bytes.resize(i);
        break;
      case 4:
        bytes.insert(i, inserts[size_t(byte(*random)) % std::size(inserts)]);
        break;
      default:
        std::swap(bytes[i], bytes[(i + length) % bytes.size()]);
        break;
    }
  }
  return bytes;
}

// `cases` mutations of the file `seed`, each written to `damaged` and parsed;
// returns how many parsed without an error.
int Fuzz(const std::filesystem::path& seed, const std::filesystem::path& damaged, int cases,
         const std::function<void(const std::filesystem::path&)>& parse) {
  const std::string original = testing::ReadText(seed);
  std::mt19937 random(42);
  int parsed = 0;
  for (int c = 0; c < cases; ++c) {
    testing::WriteFile(damaged, Mutate(original, &random));
    try {
      parse(damaged);
      ++parsed;
    } catch (const Error&) {
      // Expected: a one-line error naming the file.
    } catch (const std::exception& other) {
      ADD_FAILURE() << seed.filename() << " case " << c << ": not a fishmocap::Error: " << other.what();
    }
  }
  return parsed;
}

TEST(Parsers, DamagedFilesParseOrFailWithAnError) {
  SetLogLevel(LogLevel::kOff);  // the readers warn about what they repair
  testing::TempDir dir;
  WriteScene(PresetScene(FindDatasetPreset("paper-dataset-1-small")), dir / "scene.json");
  WriteGltf(MakeSpeciesModel("guppy"), dir / "fish.glb");
  WriteGltf(MakeSpeciesModel("guppy"), dir / "fish.gltf");
  std::vector<FishFrameParams> rows;
  std::vector<JointPosition> joints;
  for (int frame = 0; frame < 5; ++frame) {
    FishFrameParams row;
    row.frame = frame;
    row.pose.root_position = Eigen::Vector3d(0.1, 0.05, 0.02 * frame);
    row.pose.bend = {0.1, -0.2, 0.05};
    row.status = TrackStatus::kOk;
    row.sigma.position = Eigen::Vector3d::Constant(1e-4);
    rows.push_back(row);
    joints.push_back({frame, 0, "head", row.pose.root_position});
    joints.push_back({frame, 0, "caudal_3", row.pose.root_position + Eigen::Vector3d(-0.03, 0, 0)});
  }
  WriteParamsCsv(dir / "params.csv", rows);
  WriteJointsCsv(dir / "joints.csv", joints);
  const int kCases = 1000;
  const int scenes = Fuzz(dir / "scene.json", dir / "damaged.json", kCases, [](const auto& p) { ReadScene(p); });
  const int params = Fuzz(dir / "params.csv", dir / "damaged.csv", kCases, [](const auto& p) { ReadParamsCsv(p); });
  const int joint_files =
      Fuzz(dir / "joints.csv", dir / "damaged_joints.csv", kCases, [](const auto& p) { ReadJointsCsv(p); });
  const int binary = Fuzz(dir / "fish.glb", dir / "damaged.glb", kCases, [](const auto& p) { ReadGltf(p); });
  const int text = Fuzz(dir / "fish.gltf", dir / "damaged.gltf", kCases, [](const auto& p) { ReadGltf(p); });
  SetLogLevel(LogLevel::kInfo);
  std::printf(
      "[ figures ] of %d damaged files each, parsed without an error: scene %d, params.csv %d, joints.csv %d, "
      ".glb %d, .gltf %d (the rest: fishmocap::Error)\n",
      kCases, scenes, params, joint_files, binary, text);
}

// Inputs that the libFuzzer targets (fuzz/) found: each threw a
// nlohmann::json exception or converted a number out of int's range
// (UndefinedBehaviorSanitizer) before; now a fishmocap::Error names the file
// and the field.
TEST(Parsers, FuzzerFindingsFailWithAnErrorNamingTheField) {
  testing::TempDir dir;
  const Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1-small"));
  const std::map<std::string, std::function<void(const std::filesystem::path&)>> parsers = {
      {"intrinsics", [](const auto& p) { ReadIntrinsics(p); }},
      {"markers", [](const auto& p) { ReadMarkerLayout(p); }},
      {"report", [&scene](const auto& p) { ReadMarkerObservations(p, scene); }},
  };
  const std::string intrinsics = R"({"format": "fishmocap-intrinsics/1", "K": [1000, 0, 320, 0, 1000, 240, 0, 0, 1], )"
                                 R"("distortion": [0, 0, 0, 0, 0], )";
  const std::string markers = R"({"format": "fishmocap-markers/1", "marker_size": 0.02, )";
  const std::string corners = R"("corners": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])";
  const std::string observation = R"({"marker_observations": [{"camera": "front", "world": [0, 0, 0], )";
  struct Case {
    std::string parser, text, message;
  };
  const std::vector<Case> cases = {
      {"intrinsics", "1", "the intrinsics file must be a JSON object"},
      {"intrinsics", R"({"format": 7})", "format: expected a string"},
      {"intrinsics", intrinsics + R"("width": 1e20, "height": 480})", "width: expected a positive integer"},
      {"intrinsics", intrinsics + R"("width": 640, "height": 4294967296})", "height: expected a positive integer"},
      {"markers", "[0]", "the marker layout must be a JSON object"},
      {"markers", R"({"format": "fishmocap-markers/1", "dictionary": 5})", "dictionary: expected a string"},
      {"markers", R"({"format": "fishmocap-markers/1", "marker_size": "2 cm"})", "marker_size: must be a positive"},
      {"markers", markers + R"("markers": [7]})", "markers[0]: expected {\"id\", \"corners\"}"},
      {"markers", markers + R"("markers": [{"id": 4294967296, )" + corners + "}]}",
       "markers[0].id: expected an integer"},
      {"report", "null", "the calibration report must be a JSON object"},
      {"report", R"({"marker_observations": [1]})", "marker_observations[0]: expected {"},
      {"report", observation + R"("pixel": ["a", 1]}]})", "marker_observations[0].pixel: expected [u, v]"},
      {"report", R"({"marker_observations": [{"camera": 5}]})", "marker_observations[0].camera: expected a string"},
      {"report", R"({"marker_observations": [{"camera": "side"}]})", "marker_observations[0].camera: no camera named"},
  };
  const std::filesystem::path path = dir / "finding.json";
  for (const Case& c : cases) {
    testing::WriteFile(path, c.text);
    try {
      parsers.at(c.parser)(path);
      ADD_FAILURE() << c.parser << ": no error for " << c.text;
    } catch (const Error& error) {
      EXPECT_THAT(error.what(), ::testing::HasSubstr(path.string() + ": " + c.message)) << c.text;
    }
  }
}

// An integer column (frame, fish, iterations) holding a whole number beyond
// int's range converted it, undefined (UndefinedBehaviorSanitizer; found by
// fuzz/). Now an error naming the file, line and column.
TEST(Parsers, CsvIntegerOutOfRangeFailsWithAnError) {
  testing::TempDir dir;
  const std::filesystem::path path = dir / "finding.csv";
  testing::WriteFile(path, "frame,fish,joint,x,y,z\n0,0,head,0.1,0.05,0\n1111111111111111111111,1,head,0.08,0.05,0\n");
  try {
    ReadJointsCsv(path);
    ADD_FAILURE() << "no error";
  } catch (const Error& error) {
    EXPECT_THAT(error.what(),
                ::testing::HasSubstr(path.string() + ":3: column frame: '1111111111111111111111' is out of range"));
  }
  testing::WriteFile(path,
                     "frame,fish,x,y,z,yaw_deg,pitch_deg,roll_deg,scale_x,scale_y,scale_z,rms_px,iterations,status\n"
                     "0,1e308,0.1,0.05,0.02,0,0,0,1,1,1,0.4,12,ok\n");
  try {
    ReadParamsCsv(path);
    ADD_FAILURE() << "no error";
  } catch (const Error& error) {
    EXPECT_THAT(error.what(), ::testing::HasSubstr(path.string() + ":2: column fish: '1e308' is out of range"));
  }
}

// A .glb whose triangle indices are a float accessor holding NaN: the range
// check let NaN through to an undefined conversion and a read out of bounds
// (found by fuzz/). Now an error naming the file and the index.
TEST(Parsers, GlbWithNanTriangleIndexFailsWithAnError) {
  const std::filesystem::path path = testing::SourceDir() / "tests/data/fuzz-nan-index.glb";
  try {
    ReadGltf(path);
    ADD_FAILURE() << "no error";
  } catch (const Error& error) {
    EXPECT_THAT(error.what(), ::testing::HasSubstr(path.string() + ": "));
    EXPECT_THAT(error.what(), ::testing::HasSubstr("body index -nan is out of range (4 vertices)"));
  }
}

}  // namespace
}  // namespace fishmocap
