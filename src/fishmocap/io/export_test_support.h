// Test support shared by the exporter tests (header only, tests only):
// synthetic swimming tracks on a built-in species, and running the Node
// clients of the tests.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "fishmocap/io/result_folder.h"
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
      track.status.push_back("gt");
    }
    tracks.push_back(track);
  }
  return tracks;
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

}  // namespace fishmocap::testing
