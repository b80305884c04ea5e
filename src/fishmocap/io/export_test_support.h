// Test support shared by the exporter, viewer and report tests (header only,
// tests only): synthetic swimming tracks on a built-in species, running the
// Node clients of the tests, and checking the pages with motion plots.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "fishmocap/io/kinematics.h"
#include "fishmocap/io/result_folder.h"
#include "fishmocap/io/viewer_page.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/model/gltf_io.h"
#include "fishmocap/model/species.h"
#include "fishmocap/synth/swim_motion.h"
#include "fishmocap/testing/test_utils.h"

namespace fishmocap::testing {

// A species written with WriteGltf and read back, so that the tests and the
// clients see the same float data and the groups' vertices follow each
// other in the model.
inline FishModel ExportedSpecies(const std::filesystem::path& dir, const std::string& species = "sailfin_molly_female") {
  const std::filesystem::path file = dir / (species + "-model.glb");
  WriteGltf(MakeSpeciesModel(species), file);
  return ReadGltf(file);
}

// num_fish tracks of num_frames frames from the synthetic swimming generator
// (one bend value per chain joint), numbered from first_frame on, fish ids
// 0 … num_fish−1, at `scale` (length, width, height).
inline std::vector<FishTrack> SwimTracks(const FishModel& model, int num_fish, int num_frames, int first_frame,
                                         const Eigen::Vector3d& scale, const SwimOptions& options = {}) {
  RigOptions rig_options;
  rig_options.num_bend = int(FishRig(model).chain().size()) - 1;
  const FishRig rig(model, rig_options);
  const std::vector<FishMotion> motions = GenerateSwimming(rig, scale, Tank(), num_fish, num_frames, options);
  std::vector<FishTrack> tracks;
  for (int fish = 0; fish < num_fish; ++fish) {
    FishTrack track;
    track.fish = fish;
    for (int f = 0; f < num_frames; ++f) {
      track.frames.push_back(first_frame + f);
      track.poses.push_back(motions[fish].poses[f]);
      track.rms_px.push_back(0.0);
      track.status.push_back(TrackStatus::kGroundTruth);
    }
    tracks.push_back(track);
  }
  return tracks;
}

// num_fish fish of SwimTracks over num_frames frames from frame 5 on, as
// the viewer and the report take them (joints of every model joint, bones
// from the model), with params.csv rows: every tenth row uncertain with
// σ = (1, 2, 3 (1 + row % 3)) mm, row 17 lost, row 23 reinitialised, the
// others ok.
inline std::vector<ViewerFish> ViewerFishWithRows(const FishModel& model, int num_fish, int num_frames) {
  const FishRig rig(model, RigOptions{int(FishRig(model).chain().size()) - 1, 0, ""});
  std::vector<ViewerFish> fish;
  for (const FishTrack& track : SwimTracks(model, num_fish, num_frames, 5, Eigen::Vector3d::Ones())) {
    ViewerFish one;
    one.params = track;
    one.joints.fish = track.fish;
    for (const Joint& joint : model.joints) one.joints.joint_names.push_back(joint.name);
    one.parents = ParentsFromModel(model, one.joints.joint_names);
    one.joints.frames = track.frames;
    for (size_t f = 0; f < track.frames.size(); ++f) {
      one.joints.positions.push_back(rig.JointPositions(track.poses[f]));
      FishFrameParams row;
      row.frame = track.frames[f];
      row.fish = track.fish;
      row.pose = track.poses[f];
      row.status = f % 10 == 0 ? TrackStatus::kUncertain : f == 17 ? TrackStatus::kLost : f == 23 ? TrackStatus::kReinitialised : TrackStatus::kOk;
      if (f % 10 == 0) row.sigma.position = Eigen::Vector3d(1e-3, 2e-3, 3e-3 * (1 + f % 3));
      one.rows.push_back(row);
    }
    fish.push_back(one);
  }
  return fish;
}

// Runs `node SCRIPT ARGS` with NODE_PATH from FISHMOCAP_NODE_MODULES (default
// <source>/node_modules), output to output_file. Returns the exit status, or
// nullopt when node is not installed or the script exits with 77 (package
// missing): the caller skips.
inline std::optional<int> RunNodeScript(const std::string& script_in_source, const std::string& args,
                                        const std::filesystem::path& output_file) {
  if (std::system("node --version > /dev/null 2>&1") != 0) return std::nullopt;
  const char* modules = std::getenv("FISHMOCAP_NODE_MODULES");
  const std::string node_path = modules ? modules : (SourceDir() / "node_modules").string();
  const std::string script = (SourceDir() / script_in_source).string();
  const int status = std::system(("NODE_PATH='" + node_path + "' node '" + script + "' " + args + " > '" +
                                  output_file.string() + "' 2>&1").c_str());
  if (!WIFEXITED(status) || WEXITSTATUS(status) == 77) return std::nullopt;
  return WEXITSTATUS(status);
}

// Loads a page with motion plots in headless Chromium
// (plots_page_chromium.mjs; its REQUEST and RESULT are described there),
// with a 1280×800 viewport, files in `dir`. nullopt when node,
// playwright-core or chromium is missing (the caller skips); a failing run
// fails the test.
inline std::optional<nlohmann::json> ReadPlotsInChromium(const std::filesystem::path& page, int frame, int click_frame,
                                                         const std::filesystem::path& dir) {
  const nlohmann::json request = {{"page", page.string()},
                                  {"frame", frame},
                                  {"click_frame", click_frame},
                                  {"screenshot", (dir / "page.png").string()},
                                  {"width", 1280},
                                  {"height", 800}};
  WriteFile(dir / "request.json", request.dump());
  const std::optional<int> status = RunNodeScript(
      "src/fishmocap/io/plots_page_chromium.mjs",
      "'" + (dir / "request.json").string() + "' '" + (dir / "result.json").string() + "'", dir / "log.txt");
  if (!status) return std::nullopt;
  EXPECT_EQ(*status, 0) << ReadText(dir / "log.txt");
  if (*status != 0) return nlohmann::json::object();
  if (const char* keep = std::getenv("FISHMOCAP_KEEP_SCREENSHOT")) {
    std::filesystem::copy_file(dir / "page.png", std::string(keep) + "-" + page.stem().string() + ".png",
                               std::filesystem::copy_options::overwrite_existing);
  }
  return nlohmann::json::parse(ReadText(dir / "result.json"));
}

// Expects the plotted rows (plots_page_chromium.mjs's "rows") to hold
// kinematics.csv's values: every row whose key is a column of `csv`, per
// fish and frame, printed as kinematics.csv prints (10 significant digits,
// null for an empty field), and the depth row to be water_level − z within
// 1e-10 m (the print precision of z < 1 m). Returns the number of values compared.
inline int ExpectPlotsEqualKinematicsCsv(const nlohmann::json& rows, const std::filesystem::path& csv,
                                         double water_level) {
  std::istringstream lines(ReadText(csv));
  std::string line;
  std::getline(lines, line);
  std::map<std::string, int> column;
  {
    std::istringstream header(line);
    std::string name;
    for (int i = 0; std::getline(header, name, ','); ++i) column[name] = i;
  }
  std::map<std::pair<int, int>, std::vector<std::string>> fields;  // (fish, frame) -> fields
  while (std::getline(lines, line)) {
    std::vector<std::string> row;
    std::istringstream cells(line + ",");
    for (std::string cell; std::getline(cells, cell, ',');) row.push_back(cell);
    fields[{std::stoi(row[column.at("fish")]), std::stoi(row[column.at("frame")])}] = row;
  }
  int compared = 0;
  for (const nlohmann::json& row : rows) {
    const std::string key = row["key"];
    const bool depth = key == "depth_m";
    if (!depth && !column.count(key)) continue;
    for (const nlohmann::json& series : row["series"]) {
      for (size_t i = 0; i < series["frame"].size(); ++i) {
        const auto found = fields.find({series["fish"].get<int>(), series["frame"][i].get<int>()});
        EXPECT_NE(found, fields.end()) << key << " frame " << series["frame"][i];
        if (found == fields.end()) continue;
        const nlohmann::json& value = series["value"][i];
        if (depth) {
          EXPECT_NEAR(water_level - value.get<double>(), std::stod(found->second[column.at("z")]), 1e-10);
        } else {
          std::ostringstream printed;
          if (!value.is_null()) printed << std::setprecision(10) << value.get<double>();
          EXPECT_EQ(printed.str(), found->second[column.at(key)]) << key << " frame " << series["frame"][i];
        }
        ++compared;
      }
    }
  }
  return compared;
}

// Checks a page with motion plots in headless Chromium (ReadPlotsInChromium)
// against the kinematics of `fish` as `export kinematics` computes them
// (ComputeKinematics on `chain` at 57 frames/s, no smoothing), written by
// WriteKinematicsCsv to dir/kinematics.csv: no console error, no request
// leaving the page, the plots equal to the file (ExpectPlotsEqualKinematicsCsv,
// each of the 5 kinematics rows complete), and the slider, the plots' cursor
// and the page at `frame` once the page's controls show it, and at
// `click_frame` after a click on the first plot. Returns the driver's
// result; nullopt when the caller should skip.
inline std::optional<nlohmann::json> CheckPlotsPage(const std::filesystem::path& page,
                                                    const std::vector<ViewerFish>& fish,
                                                    const std::vector<std::string>& chain, double water_level,
                                                    int frame, int click_frame, const std::filesystem::path& dir) {
  std::vector<KinematicsRow> rows;
  for (const ViewerFish& one : fish) {
    const std::vector<KinematicsRow> some = ComputeKinematics(one.joints, chain, KinematicsOptions{});
    rows.insert(rows.end(), some.begin(), some.end());
  }
  WriteKinematicsCsv(dir / "kinematics.csv", rows);
  const std::optional<nlohmann::json> result = ReadPlotsInChromium(page, frame, click_frame, dir);
  if (!result || result->empty()) return result;
  EXPECT_TRUE((*result)["errors"].empty()) << (*result)["errors"].dump();
  EXPECT_TRUE((*result)["requests"].empty()) << (*result)["requests"].dump();
  EXPECT_GE(ExpectPlotsEqualKinematicsCsv((*result)["rows"], dir / "kinematics.csv", water_level),
            5 * int(rows.size()));
  for (const auto& [when, expected] : {std::pair{"after_set", frame}, std::pair{"after_click", click_frame}}) {
    for (const char* what : {"slider", "plots", "page"}) EXPECT_EQ((*result)[when][what], expected) << when << what;
  }
  return result;
}

}  // namespace fishmocap::testing
