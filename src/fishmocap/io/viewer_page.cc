#include "fishmocap/io/viewer_page.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "fishmocap/io/gltf_animation.h"
#include "fishmocap/io/html_text.h"
#include "fishmocap/io/motion_plots.h"
#include "fishmocap/util/base64.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

extern const char* const kViewerPageJs;

namespace {

using nlohmann::json;

// Where three.js is found below an install prefix, or a build folder
// (io/CMakeLists.txt installs, or links, it there).
constexpr const char* kThreeShareFolder = "share/fishmocap/three";

// The GLTFLoader files, relative to <three_build_dir>/../examples/jsm.
const std::vector<std::pair<std::string, std::string>>& LoaderFiles() {
  static const std::vector<std::pair<std::string, std::string>> files = {
      {"three-buffer-geometry-utils", "utils/BufferGeometryUtils.js"},
      {"three-skeleton-utils", "utils/SkeletonUtils.js"},
      {"three-gltf-loader", "loaders/GLTFLoader.js"}};
  return files;
}

// The fish of `fish` that have poses, as tracks for WriteGltfAnimation.
std::vector<FishTrack> PosedTracks(const std::vector<ViewerFish>& fish) {
  std::vector<FishTrack> tracks;
  for (const ViewerFish& one : fish) {
    if (!one.params.poses.empty()) tracks.push_back(one.params);
  }
  return tracks;
}

// The own models of `fish` that have a posed track, by fish id.
std::map<int, FishModel> OwnModels(const std::vector<ViewerFish>& fish) {
  std::map<int, FishModel> own;
  for (const ViewerFish& one : fish) {
    if (one.own_model && !one.params.poses.empty()) own.emplace(one.params.fish, *one.own_model);
  }
  return own;
}

// The .glb bytes of the animation of `fish`'s posed tracks on `model` (each
// fish with an own model on that), through a temporary file
// (WriteGltfAnimation writes files). Empty when no fish has a pose.
std::string AnimationGlb(const FishModel& model, const std::vector<ViewerFish>& fish, double fps) {
  const std::vector<FishTrack> tracks = PosedTracks(fish);
  if (tracks.empty()) return {};
  static int counter = 0;
  const std::filesystem::path temporary =
      std::filesystem::temp_directory_path() /
      ("fishmocap-view-" + std::to_string(getpid()) + "-" + std::to_string(counter++) + ".glb");
  GltfAnimationOptions options;
  options.fps = fps;
  try {
    WriteGltfAnimation(model, tracks, options, temporary, OwnModels(fish));
  } catch (...) {
    std::filesystem::remove(temporary);
    throw;
  }
  std::string bytes = ReadPageFile(temporary);
  std::filesystem::remove(temporary);
  return bytes;
}

// Rounds a length to 1e-7 m (0.1 µm) to keep the page small.
double Round(double value) { return std::round(value * 1e7) / 1e7; }

json FishJson(const ViewerFish& fish) {
  const JointTrack& joints = fish.joints;
  std::vector<int> parents = fish.parents;
  if (parents.empty()) {
    for (size_t j = 0; j < joints.joint_names.size(); ++j) parents.push_back(int(j) - 1);
  }
  FISHMOCAP_CHECK(parents.size() == joints.joint_names.size())
      << "viewer: fish " << joints.fish << " has " << parents.size() << " parents for " << joints.joint_names.size()
      << " joints";
  json positions = json::array();
  for (const std::vector<Eigen::Vector3d>& frame : joints.positions) {
    json flat = json::array();
    for (const Eigen::Vector3d& p : frame) {
      flat.push_back(Round(p.x()));
      flat.push_back(Round(p.y()));
      flat.push_back(Round(p.z()));
    }
    positions.push_back(flat);
  }
  json status = json::object();
  for (size_t f = 0; f < fish.params.frames.size(); ++f) {
    status[std::to_string(fish.params.frames[f])] = {TrackStatusName(fish.params.status[f]), fish.params.rms_px[f]};
  }
  return {{"id", joints.fish},       {"joints", joints.joint_names}, {"parents", parents},
          {"frames", joints.frames}, {"positions", positions},       {"status", status}};
}

json SceneJson(const Scene& scene) {
  const Tank& tank = scene.tank;
  const Eigen::Vector3d tank_centre(0.5 * tank.inner_size.x(), 0.5 * tank.inner_size.y(), 0.5 * tank.water_level);
  json cameras = json::array();
  for (const SceneCamera& camera : scene.cameras) {
    const Rigid3d world_from_cam = camera.cam_from_world.Inverse();
    const Eigen::Vector3d centre = world_from_cam.translation;
    const double depth = 0.5 * (tank_centre - centre).norm();
    const PinholeCamera& pinhole = camera.pinhole;
    json corners = json::array();
    for (const auto& [u, v] : {std::pair{-0.5, -0.5},
                               {pinhole.width() - 0.5, -0.5},
                               {pinhole.width() - 0.5, pinhole.height() - 0.5},
                               {-0.5, pinhole.height() - 0.5}}) {
      const Eigen::Vector3d in_cam((u - pinhole.cx()) / pinhole.fx(), (v - pinhole.cy()) / pinhole.fy(), 1.0);
      const Eigen::Vector3d corner = world_from_cam * Eigen::Vector3d(in_cam * depth);
      corners.push_back({corner.x(), corner.y(), corner.z()});
    }
    cameras.push_back({{"name", camera.name}, {"centre", {centre.x(), centre.y(), centre.z()}}, {"corners", corners}});
  }
  return {{"size", {tank.inner_size.x(), tank.inner_size.y(), tank.inner_size.z()}},
          {"water_level", tank.water_level},
          {"glass", tank.glass_thickness},
          {"cameras", cameras}};
}

constexpr const char* kPageStyle = R"CSS(
html, body { margin: 0; height: 100%; overflow: hidden; font: 13px sans-serif; }
body { display: flex; }
#view { position: relative; flex: 1 1 60%; min-width: 0; }
#plots { flex: 0 0 40%; overflow-y: auto; border-left: 1px solid #ccc; }
#panel { position: absolute; left: 8px; right: 8px; bottom: 8px; display: flex; gap: 8px; align-items: center;
         background: rgba(255, 255, 255, 0.85); padding: 6px; border-radius: 4px; }
#scrub { flex: 1; }
#status { position: absolute; left: 8px; top: 8px; white-space: pre; background: rgba(255, 255, 255, 0.85);
          padding: 6px; border-radius: 4px; }
)CSS";

}  // namespace

void ViewerOptions::Check() const {
  FISHMOCAP_CHECK(std::isfinite(fps) && fps > 0.0) << "the frame rate must be > 0, got " << fps;
  FISHMOCAP_CHECK(!three_build_dir.empty())
      << "three.js not found: give --three DIR (the npm package three's build folder), set FISHMOCAP_THREE_DIR, or "
         "install fishmocap with it (docs/exports.md, \"three.js\")";
  for (const char* name : {"three.module.js", "three.core.js"}) {
    FISHMOCAP_CHECK(std::filesystem::is_regular_file(three_build_dir / name))
        << (three_build_dir / name).string()
        << ": not found; give the three.js build directory (npm package three, node_modules/three/build)";
  }
}

void WriteViewerPage(const Scene& scene, const std::vector<ViewerFish>& fish,
                     const std::vector<ViewerFish>& ground_truth, const ViewerOptions& options,
                     const std::filesystem::path& path, const FishModel* model) {
  options.Check();
  FISHMOCAP_CHECK(!fish.empty()) << path.string() << ": no fish to show";
  json data = {
      {"fps", options.fps}, {"scene", SceneJson(scene)}, {"fish", json::array()}, {"ground_truth", json::array()}};
  for (const ViewerFish& one : fish) data["fish"].push_back(FishJson(one));
  for (const ViewerFish& one : ground_truth) data["ground_truth"].push_back(FishJson(one));
  MotionPlotOptions plot_options;
  plot_options.kinematics.fps = options.fps;
  plot_options.chain = KinematicsChain(model);
  plot_options.water_level = scene.tank.water_level;
  const std::string plot_data = MotionPlotJson(fish, MotionKinematics(fish, plot_options), plot_options);

  // The meshes: one animated .glb for the fish and one for the ground truth.
  std::string fish_glb, ground_truth_glb, note;
  const std::filesystem::path examples_dir = options.three_build_dir.parent_path() / "examples" / "jsm";
  if (model == nullptr) {
    note = "no model (model.glb in the folder or its parent, or --model): fish drawn as skeletons";
  } else {
    for (const auto& [id, file] : LoaderFiles()) {
      FISHMOCAP_CHECK(std::filesystem::is_regular_file(examples_dir / file))
          << (examples_dir / file).string()
          << ": not found; drawing meshes needs three.js's examples/jsm next to its build directory";
    }
    try {
      fish_glb = AnimationGlb(*model, fish, options.fps);
      ground_truth_glb = AnimationGlb(*model, ground_truth, options.fps);
      note = fish_glb.empty() ? "no poses in params.csv: fish drawn as skeletons" : "fish drawn as skinned meshes";
    } catch (const Error& error) {
      fish_glb.clear();
      ground_truth_glb.clear();
      note = std::string("the poses do not fit the model, fish drawn as skeletons: ") + error.what();
    }
  }
  for (size_t i = 0; i < fish.size(); ++i) {
    data["fish"][i]["mesh"] = !fish_glb.empty() && !fish[i].params.poses.empty();
  }
  for (size_t i = 0; i < ground_truth.size(); ++i) {
    data["ground_truth"][i]["mesh"] =
        !fish_glb.empty() && !ground_truth_glb.empty() && !ground_truth[i].params.poses.empty();
  }
  data["mesh"] = !fish_glb.empty();
  data["drawing_note"] = note;

  std::ofstream stream(path, std::ios::binary);
  FISHMOCAP_CHECK(bool(stream)) << path.string() << ": cannot open the file for writing";
  stream << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>"
         << HtmlEscape(options.title) << "</title>\n<style>" << kPageStyle << "</style>\n</head>\n<body>\n"
         << "<div id=\"view\"><div id=\"status\"></div>\n<div id=\"panel\"><button id=\"play\">Pause</button>"
         << "<input id=\"scrub\" type=\"range\" step=\"1\"><span id=\"frame\"></span>"
         << "<label><input id=\"skeleton\" type=\"checkbox\"> skeleton</label>"
         << "<label><input id=\"whole-path\" type=\"checkbox\"> whole path</label>"
         << "<label>follow <select id=\"follow\"><option value=\"\">tank</option></select></label></div></div>\n"
         << "<div id=\"plots\"></div>\n"
         << "<script id=\"three-core\" type=\"text/plain\">"
         << ScriptSafe(ReadPageFile(options.three_build_dir / "three.core.js")) << "</script>\n"
         << "<script id=\"three-module\" type=\"text/plain\">"
         << ScriptSafe(ReadPageFile(options.three_build_dir / "three.module.js")) << "</script>\n";
  if (!fish_glb.empty()) {
    for (const auto& [id, file] : LoaderFiles()) {
      stream << "<script id=\"" << id << "\" type=\"text/plain\">" << ScriptSafe(ReadPageFile(examples_dir / file))
             << "</script>\n";
    }
    stream << "<script id=\"fish-glb\" type=\"application/octet-stream\">" << Base64(fish_glb) << "</script>\n";
    if (!ground_truth_glb.empty()) {
      stream << "<script id=\"ground-truth-glb\" type=\"application/octet-stream\">" << Base64(ground_truth_glb)
             << "</script>\n";
    }
  }
  stream << "<script id=\"fishmocap-data\" type=\"application/json\">" << ScriptSafe(data.dump()) << "</script>\n"
         << "<script id=\"fishmocap-plot-data\" type=\"application/json\">" << ScriptSafe(plot_data) << "</script>\n"
         << "<script id=\"fishmocap-plots\" type=\"text/plain\">" << ScriptSafe(MotionPlotsScript()) << "</script>\n"
         << "<script type=\"module\">" << kViewerPageJs << "</script>\n</body>\n</html>\n";
  FISHMOCAP_CHECK(bool(stream.flush())) << path.string() << ": cannot write the file";
}

std::vector<int> ParentsFromModel(const FishModel& model, const std::vector<std::string>& names) {
  std::vector<int> parents;
  for (const std::string& name : names) {
    const int joint = model.FindJoint(name);
    int parent = -1;
    if (joint >= 0 && model.joints[joint].parent >= 0) {
      const auto found = std::find(names.begin(), names.end(), model.joints[model.joints[joint].parent].name);
      if (found != names.end()) parent = int(found - names.begin());
    }
    parents.push_back(parent);
  }
  return parents;
}

std::filesystem::path DefaultThreeBuildDir() {
  if (const char* dir = std::getenv("FISHMOCAP_THREE_DIR")) return dir;
  std::error_code error;
  const std::filesystem::path executable = std::filesystem::read_symlink("/proc/self/exe", error);
  if (error) return {};
  for (std::filesystem::path folder = executable.parent_path(); !folder.empty(); folder = folder.parent_path()) {
    const std::filesystem::path candidate = folder / kThreeShareFolder / "build";
    if (std::filesystem::is_regular_file(candidate / "three.module.js", error)) return candidate;
    if (folder == folder.root_path()) break;
  }
  return {};
}

}  // namespace fishmocap
