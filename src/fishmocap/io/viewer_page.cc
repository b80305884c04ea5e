#include "fishmocap/io/viewer_page.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "fishmocap/io/gltf_animation.h"
#include "fishmocap/io/html_text.h"
#include "fishmocap/util/base64.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using nlohmann::json;

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream stream(path, std::ios::binary);
  FISHMOCAP_CHECK(bool(stream)) << path.string() << ": cannot read the file";
  std::ostringstream text;
  text << stream.rdbuf();
  return text.str();
}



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

// The .glb bytes of the animation of `tracks` on `model`, through a
// temporary file (WriteGltfAnimation writes files).
std::string AnimationGlb(const FishModel& model, const std::vector<FishTrack>& tracks, double fps) {
  static int counter = 0;
  const std::filesystem::path temporary =
      std::filesystem::temp_directory_path() /
      ("fishmocap-view-" + std::to_string(getpid()) + "-" + std::to_string(counter++) + ".glb");
  GltfAnimationOptions options;
  options.fps = fps;
  try {
    WriteGltfAnimation(model, tracks, options, temporary);
  } catch (...) {
    std::filesystem::remove(temporary);
    throw;
  }
  std::string bytes = ReadText(temporary);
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
      << "viewer: fish " << joints.fish << " has " << parents.size() << " parents for "
      << joints.joint_names.size() << " joints";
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
    status[std::to_string(fish.params.frames[f])] = {fish.params.status[f], fish.params.rms_px[f]};
  }
  return {{"id", joints.fish}, {"joints", joints.joint_names}, {"parents", parents},
          {"frames", joints.frames}, {"positions", positions}, {"status", status}};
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
    for (const auto& [u, v] : {std::pair{-0.5, -0.5}, {pinhole.width() - 0.5, -0.5},
                               {pinhole.width() - 0.5, pinhole.height() - 0.5}, {-0.5, pinhole.height() - 0.5}}) {
      const Eigen::Vector3d in_cam((u - pinhole.cx()) / pinhole.fx(), (v - pinhole.cy()) / pinhole.fy(), 1.0);
      const Eigen::Vector3d corner = world_from_cam * Eigen::Vector3d(in_cam * depth);
      corners.push_back({corner.x(), corner.y(), corner.z()});
    }
    cameras.push_back({{"name", camera.name}, {"centre", {centre.x(), centre.y(), centre.z()}}, {"corners", corners}});
  }
  return {{"size", {tank.inner_size.x(), tank.inner_size.y(), tank.inner_size.z()}},
          {"water_level", tank.water_level}, {"glass", tank.glass_thickness}, {"cameras", cameras}};
}

// The page's script: builds the scene from DATA and runs the timeline.
constexpr const char* kPageScript = R"JS(
const coreSource = document.getElementById('three-core').textContent;
const coreUrl = URL.createObjectURL(new Blob([coreSource], { type: 'text/javascript' }));
const moduleSource = document.getElementById('three-module').textContent
  .split("'./three.core.js'").join(JSON.stringify(coreUrl));
const threeUrl = URL.createObjectURL(new Blob([moduleSource], { type: 'text/javascript' }));
const THREE = await import(threeUrl);
const DATA = JSON.parse(document.getElementById('fishmocap-data').textContent);
// An inlined module with its imports replaced by blob: URLs.
function moduleUrl(id, imports) {
  let source = document.getElementById(id).textContent;
  for (const [from, to] of imports) source = source.split(from).join(JSON.stringify(to));
  return URL.createObjectURL(new Blob([source], { type: 'text/javascript' }));
}
let GLTFLoader = null;
if (DATA.mesh) {
  const bare = [["'three'", threeUrl]];
  const bufferUtils = moduleUrl('three-buffer-geometry-utils', bare);
  const skeletonUtils = moduleUrl('three-skeleton-utils', bare);
  ({ GLTFLoader } = await import(moduleUrl('three-gltf-loader', [...bare,
    ["'../utils/BufferGeometryUtils.js'", bufferUtils], ["'../utils/SkeletonUtils.js'", skeletonUtils]])));
}

const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
document.body.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xf4f4f0);
scene.add(new THREE.AmbientLight(0xffffff, 1.5));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(0.3, -0.5, 1.0);
scene.add(sun);

// Tank (world frame: z up, metres), water, cameras.
const [W, D, H] = DATA.scene.size;
const tankCentre = new THREE.Vector3(W / 2, D / 2, DATA.scene.water_level / 2);
const tankBox = new THREE.LineSegments(new THREE.EdgesGeometry(new THREE.BoxGeometry(W, D, H)),
                                       new THREE.LineBasicMaterial({ color: 0x444444 }));
tankBox.position.set(W / 2, D / 2, H / 2);
scene.add(tankBox);
const water = new THREE.Mesh(new THREE.BoxGeometry(W, D, DATA.scene.water_level),
  new THREE.MeshBasicMaterial({ color: 0x3b8bd0, transparent: true, opacity: 0.12, depthWrite: false }));
water.position.set(W / 2, D / 2, DATA.scene.water_level / 2);
scene.add(water);
for (const camera of DATA.scene.cameras) {
  const c = camera.centre;
  const points = [];
  for (let i = 0; i < 4; ++i) {
    const a = camera.corners[i], b = camera.corners[(i + 1) % 4];
    points.push(...c, ...a, ...a, ...b);
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(points, 3));
  scene.add(new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: 0xaa5500 })));
}

// Fish: the animated mesh, or joints as spheres and bones as lines; root trajectory.
const jointGeometry = new THREE.SphereGeometry(0.0025, 12, 8);
// The animated meshes of one embedded .glb (glTF frame: y up; its root node
// "tank" maps the tank frame into it, so the holder maps it back), one
// entry per fish id with its meshes and the animation's AnimationAction.
async function loadMeshes(id, colourOf, ghost) {
  const element = document.getElementById(id);
  const meshes = new Map();
  if (!element || !GLTFLoader) return { meshes, setTime() {} };
  const bytes = Uint8Array.from(atob(element.textContent.trim()), (c) => c.charCodeAt(0));
  const gltf = await new Promise((resolve, reject) => new GLTFLoader().parse(bytes.buffer, '', resolve, reject));
  const holder = new THREE.Group();
  holder.rotation.x = Math.PI / 2;  // (X, Y, Z)_glTF -> (X, -Z, Y) = (x, y, z)_tank
  holder.add(gltf.scene);
  scene.add(holder);
  gltf.scene.traverse((object) => {
    if (!object.isSkinnedMesh) return;
    let node = object.skeleton.bones[0];
    while (node && !/^fish_\d+$/.test(node.name)) node = node.parent;
    const match = node ? null : /_fish_(\d+)$/.exec(object.name);
    const fishId = node ? Number(node.name.slice(5)) : (match ? Number(match[1]) : -1);
    object.material = new THREE.MeshLambertMaterial({ color: colourOf(fishId), transparent: ghost,
                                                      opacity: ghost ? 0.35 : 1, depthWrite: !ghost });
    object.frustumCulled = false;
    if (!meshes.has(fishId)) meshes.set(fishId, []);
    meshes.get(fishId).push(object);
  });
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const actions = gltf.animations.map((clip) => {
    const action = mixer.clipAction(clip);
    action.setLoop(THREE.LoopOnce, 1);
    action.clampWhenFinished = true;
    action.play();
    return action;
  });
  return {
    meshes,
    // Poses every animation at `time` seconds (clamped to its keys).
    setTime(time) {
      for (const action of actions) {
        action.enabled = true;
        action.paused = false;
        action.time = Math.max(0, Math.min(time, action.getClip().duration));
      }
      mixer.update(0);
    },
  };
}
const palette = [0xd0402b, 0x2b8f3c, 0x7b3fb8, 0xd08a00, 0x008a9a, 0x9a2060];
const fishColour = (fishId) => {
  const i = DATA.fish.findIndex((fish) => fish.id === fishId);
  return palette[(i < 0 ? 0 : i) % palette.length];
};
const fishMeshes = await loadMeshes('fish-glb', fishColour, false);
const ghostMeshes = await loadMeshes('ground-truth-glb', () => 0x777777, true);
const skeletonBox = document.getElementById('skeleton');
skeletonBox.checked = !DATA.mesh;
skeletonBox.disabled = !DATA.mesh;  // without meshes the skeletons are always drawn

function makeFish(fish, colour, ghost, animated) {
  const material = new THREE.MeshLambertMaterial({ color: colour, transparent: ghost, opacity: ghost ? 0.35 : 1 });
  const spheres = fish.joints.map(() => {
    const sphere = new THREE.Mesh(jointGeometry, material);
    scene.add(sphere);
    return sphere;
  });
  const bones = fish.parents.filter((p) => p >= 0).length;
  const boneGeometry = new THREE.BufferGeometry();
  boneGeometry.setAttribute('position', new THREE.Float32BufferAttribute(new Float32Array(6 * bones), 3));
  const lines = new THREE.LineSegments(boneGeometry,
    new THREE.LineBasicMaterial({ color: colour, transparent: ghost, opacity: ghost ? 0.35 : 1 }));
  scene.add(lines);
  const trail = [];
  for (const frame of fish.positions) trail.push(frame[0], frame[1], frame[2]);
  const trailGeometry = new THREE.BufferGeometry();
  trailGeometry.setAttribute('position', new THREE.Float32BufferAttribute(trail, 3));
  scene.add(new THREE.Line(trailGeometry,
    new THREE.LineBasicMaterial({ color: colour, transparent: true, opacity: ghost ? 0.2 : 0.5 })));
  const index = new Map(fish.frames.map((frame, i) => [frame, i]));
  const meshes = (fish.mesh && animated.meshes.get(fish.id)) || [];
  const posed = new Set(Object.keys(fish.status).map(Number));
  return {
    fish,
    meshes,
    show(frame) {
      const i = index.get(frame);
      const visible = i !== undefined;
      const hasPose = meshes.length > 0 && posed.has(frame);
      meshes.forEach((mesh) => { mesh.visible = hasPose; });
      const skeleton = visible && (meshes.length === 0 || skeletonBox.checked);
      lines.visible = skeleton;
      spheres.forEach((sphere) => { sphere.visible = skeleton; });
      if (!visible) return hasPose;
      const p = fish.positions[i];
      spheres.forEach((sphere, j) => sphere.position.set(p[3 * j], p[3 * j + 1], p[3 * j + 2]));
      const attribute = boneGeometry.attributes.position;
      let b = 0;
      fish.parents.forEach((parent, j) => {
        if (parent < 0) return;
        attribute.setXYZ(2 * b, p[3 * parent], p[3 * parent + 1], p[3 * parent + 2]);
        attribute.setXYZ(2 * b + 1, p[3 * j], p[3 * j + 1], p[3 * j + 2]);
        ++b;
      });
      attribute.needsUpdate = true;
      return true;
    },
  };
}
const shown = DATA.fish.map((fish, i) => makeFish(fish, palette[i % palette.length], false, fishMeshes));
const ghosts = DATA.ground_truth.map((fish) => makeFish(fish, 0x777777, true, ghostMeshes));

// Camera: orbit around the tank centre by dragging, zoom with the wheel.
const view = new THREE.PerspectiveCamera(40, 1, 0.005, 10);
view.up.set(0, 0, 1);
const orbit = { azimuth: -Math.PI / 2 + 0.5, elevation: 0.45, distance: 2.2 * Math.hypot(W, D, H) };
function placeView() {
  const e = orbit.elevation, a = orbit.azimuth;
  view.position.set(tankCentre.x + orbit.distance * Math.cos(e) * Math.cos(a),
                    tankCentre.y + orbit.distance * Math.cos(e) * Math.sin(a),
                    tankCentre.z + orbit.distance * Math.sin(e));
  view.lookAt(tankCentre);
}
let drag = null;
renderer.domElement.addEventListener('pointerdown', (event) => { drag = [event.clientX, event.clientY]; });
window.addEventListener('pointerup', () => { drag = null; });
window.addEventListener('pointermove', (event) => {
  if (!drag) return;
  orbit.azimuth -= 0.01 * (event.clientX - drag[0]);
  orbit.elevation = Math.max(-1.5, Math.min(1.5, orbit.elevation + 0.01 * (event.clientY - drag[1])));
  drag = [event.clientX, event.clientY];
  placeView();
});
renderer.domElement.addEventListener('wheel', (event) => {
  orbit.distance *= Math.exp(0.001 * event.deltaY);
  placeView();
  event.preventDefault();
}, { passive: false });
function resize() {
  renderer.setSize(window.innerWidth, window.innerHeight);
  view.aspect = window.innerWidth / window.innerHeight;
  view.updateProjectionMatrix();
}
window.addEventListener('resize', resize);
resize();
placeView();

// Timeline.
const allFrames = DATA.fish.flatMap((fish) => fish.frames);
const first = Math.min(...allFrames), last = Math.max(...allFrames);
const scrub = document.getElementById('scrub');
const playButton = document.getElementById('play');
const label = document.getElementById('frame');
const statusBox = document.getElementById('status');
scrub.min = first;
scrub.max = last;
let frame = first, playing = true, clock = 0;
function showFrame(f) {
  frame = f;
  scrub.value = f;
  label.textContent = `frame ${f}  t = ${(f / DATA.fps).toFixed(3)} s`;
  fishMeshes.setTime(f / DATA.fps);
  ghostMeshes.setTime(f / DATA.fps);
  const lines = shown.map((s) => {
    const visible = s.show(f);
    const entry = s.fish.status[String(f)];
    const text = entry ? `${entry[0]}, rms ${Number(entry[1]).toFixed(2)} px` : (visible ? 'no params' : 'absent');
    return `fish ${s.fish.id}: ${text}`;
  });
  ghosts.forEach((g) => g.show(f));
  statusBox.textContent = lines.join('\n') + (ghosts.length ? '\nground truth: grey' : '') +
    '\n' + DATA.drawing_note;
  window.fishmocapView.frame = f;
}
playButton.addEventListener('click', () => {
  playing = !playing;
  playButton.textContent = playing ? 'Pause' : 'Play';
});
skeletonBox.addEventListener('change', () => showFrame(frame));
scrub.addEventListener('input', () => {
  playing = false;
  playButton.textContent = 'Play';
  showFrame(Number(scrub.value));
});
// For scripted checks: the view camera (world frame) and controls.
window.fishmocapView = {
  frame: first, showFrame, render: () => renderer.render(scene, view),
  setPlaying: (p) => { playing = p; playButton.textContent = p ? 'Pause' : 'Play'; },
  // Skeletons over the meshes on or off (no effect without meshes).
  setSkeleton: (on) => { if (DATA.mesh) skeletonBox.checked = on; showFrame(frame); },
  // 'mesh' when the fish are drawn as animated meshes, else 'skeleton'.
  drawing: DATA.mesh ? 'mesh' : 'skeleton',
  meshCount: shown.reduce((n, s) => n + s.meshes.length, 0),
  viewParameters: () => ({ position: view.position.toArray(), target: tankCentre.toArray(), up: view.up.toArray(),
                           fov_deg: view.fov, width: renderer.domElement.width, height: renderer.domElement.height }),
};
showFrame(first);
let previous = performance.now();
function tick(now) {
  if (playing) {
    clock += (now - previous) / 1000;
    const step = Math.floor(clock * DATA.fps);
    if (step > 0) {
      clock -= step / DATA.fps;
      showFrame(frame + step > last ? first : frame + step);
    }
  }
  previous = now;
  renderer.render(scene, view);
  requestAnimationFrame(tick);
}
requestAnimationFrame(tick);
window.fishmocapView.ready = true;
)JS";

constexpr const char* kPageStyle = R"CSS(
html, body { margin: 0; height: 100%; overflow: hidden; font: 13px sans-serif; }
#panel { position: absolute; left: 8px; right: 8px; bottom: 8px; display: flex; gap: 8px; align-items: center;
         background: rgba(255, 255, 255, 0.85); padding: 6px; border-radius: 4px; }
#scrub { flex: 1; }
#status { position: absolute; left: 8px; top: 8px; white-space: pre; background: rgba(255, 255, 255, 0.85);
          padding: 6px; border-radius: 4px; }
)CSS";

std::string HtmlEscape(const std::string& text) {
  std::string escaped;
  for (char c : text) {
    switch (c) {
      case '<': escaped += "&lt;"; break;
      case '>': escaped += "&gt;"; break;
      case '&': escaped += "&amp;"; break;
      case '"': escaped += "&quot;"; break;
      default: escaped += c;
    }
  }
  return escaped;
}

}  // namespace

void ViewerOptions::Check() const {
  FISHMOCAP_CHECK(std::isfinite(fps) && fps > 0.0) << "the frame rate must be > 0, got " << fps;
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
  json data = {{"fps", options.fps}, {"scene", SceneJson(scene)}, {"fish", json::array()},
               {"ground_truth", json::array()}};
  for (const ViewerFish& one : fish) data["fish"].push_back(FishJson(one));
  for (const ViewerFish& one : ground_truth) data["ground_truth"].push_back(FishJson(one));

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
      const std::vector<FishTrack> tracks = PosedTracks(fish);
      if (!tracks.empty()) fish_glb = AnimationGlb(*model, tracks, options.fps);
      const std::vector<FishTrack> gt_tracks = PosedTracks(ground_truth);
      if (!gt_tracks.empty()) ground_truth_glb = AnimationGlb(*model, gt_tracks, options.fps);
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
         << "<div id=\"status\"></div>\n<div id=\"panel\"><button id=\"play\">Pause</button>"
         << "<input id=\"scrub\" type=\"range\" step=\"1\"><span id=\"frame\"></span>"
         << "<label><input id=\"skeleton\" type=\"checkbox\"> skeleton</label></div>\n"
         << "<script id=\"three-core\" type=\"text/plain\">"
         << ScriptSafe(ReadText(options.three_build_dir / "three.core.js")) << "</script>\n"
         << "<script id=\"three-module\" type=\"text/plain\">"
         << ScriptSafe(ReadText(options.three_build_dir / "three.module.js")) << "</script>\n";
  if (!fish_glb.empty()) {
    for (const auto& [id, file] : LoaderFiles()) {
      stream << "<script id=\"" << id << "\" type=\"text/plain\">" << ScriptSafe(ReadText(examples_dir / file))
             << "</script>\n";
    }
    stream << "<script id=\"fish-glb\" type=\"application/octet-stream\">" << Base64(fish_glb) << "</script>\n";
    if (!ground_truth_glb.empty()) {
      stream << "<script id=\"ground-truth-glb\" type=\"application/octet-stream\">" << Base64(ground_truth_glb)
             << "</script>\n";
    }
  }
  stream << "<script id=\"fishmocap-data\" type=\"application/json\">" << ScriptSafe(data.dump()) << "</script>\n"
         << "<script type=\"module\">" << kPageScript << "</script>\n</body>\n</html>\n";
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
  return std::filesystem::path(FISHMOCAP_SOURCE_TREE) / "node_modules" / "three" / "build";
}

}  // namespace fishmocap
