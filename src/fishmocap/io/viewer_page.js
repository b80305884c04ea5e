// The viewer page's script (viewer_page.h; embedded at build time). It reads
// the page's elements: the JSON of WriteViewerPage (#fishmocap-data), three.js
// and its loaders as text (#three-*), the motion plots' module
// (#fishmocap-plots, motion_plots.js) with their data (#fishmocap-plot-data),
// and draws the scene into #view and the plots into #plots.
const coreSource = document.getElementById('three-core').textContent;
const coreUrl = URL.createObjectURL(new Blob([coreSource], { type: 'text/javascript' }));
const moduleSource = document.getElementById('three-module').textContent
  .split("'./three.core.js'").join(JSON.stringify(coreUrl));
const threeUrl = URL.createObjectURL(new Blob([moduleSource], { type: 'text/javascript' }));
const THREE = await import(threeUrl);
const DATA = JSON.parse(document.getElementById('fishmocap-data').textContent);
const PLOT_DATA = JSON.parse(document.getElementById('fishmocap-plot-data').textContent);
// An inlined module with its imports replaced by blob: URLs.
function moduleUrl(id, imports) {
  let source = document.getElementById(id).textContent;
  for (const [from, to] of imports) source = source.split(from).join(JSON.stringify(to));
  return URL.createObjectURL(new Blob([source], { type: 'text/javascript' }));
}
const { createMotionPlots, colourById } = await import(moduleUrl('fishmocap-plots', []));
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
const viewBox = document.getElementById('view');
viewBox.appendChild(renderer.domElement);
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
const fishColour = colourById(DATA.fish.map((fish) => fish.id));
const fishMeshes = await loadMeshes('fish-glb', fishColour, false);
const ghostMeshes = await loadMeshes('ground-truth-glb', () => 0x777777, true);
const skeletonBox = document.getElementById('skeleton');
const wholePathBox = document.getElementById('whole-path');
// The trails reach this far into the past and the future of the shown frame, seconds.
const TRAIL_SECONDS = 2;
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
  // The root's trail: the past (opaque) and the future (faint) within
  // TRAIL_SECONDS of the shown frame, or the whole path (faint).
  const trail = [];
  for (const frame of fish.positions) trail.push(frame[0], frame[1], frame[2]);
  const trailPoints = new THREE.Float32BufferAttribute(trail, 3);
  // One line per part, each with its own draw range over the shared points.
  const trailLine = (opacity) => {
    const geometry = new THREE.BufferGeometry().setAttribute('position', trailPoints);
    const line = new THREE.Line(geometry, new THREE.LineBasicMaterial({ color: colour, transparent: true, opacity }));
    line.frustumCulled = false;
    scene.add(line);
    return line;
  };
  const past = trailLine(ghost ? 0.3 : 1.0), future = trailLine(ghost ? 0.15 : 0.3), whole = trailLine(ghost ? 0.15 : 0.3);
  const index = new Map(fish.frames.map((frame, i) => [frame, i]));
  // The index of the last joints.csv frame <= frame (-1 for none).
  const before = (frame) => {
    let low = 0, high = fish.frames.length;
    while (low < high) {
      const middle = (low + high) >> 1;
      if (fish.frames[middle] <= frame) low = middle + 1;
      else high = middle;
    }
    return low - 1;
  };
  const meshes = (fish.mesh && animated.meshes.get(fish.id)) || [];
  const posed = new Set(Object.keys(fish.status).map(Number));
  return {
    fish,
    meshes,
    // [first, count] of the trail's past and future lines at `frame`, in joints.csv frames.
    trailRange(frame) {
      const reach = Math.round(TRAIL_SECONDS * DATA.fps);
      const now = before(frame);
      const start = before(frame - reach - 1) + 1, end = before(frame + reach);
      return { past: [start, Math.max(0, now - start + 1)], future: [Math.max(now, 0), Math.max(0, end - Math.max(now, 0) + 1)] };
    },
    // The root at `frame`, or null when joints.csv has none there.
    root(frame) {
      const i = index.get(frame);
      return i === undefined ? null : new THREE.Vector3(...fish.positions[i].slice(0, 3));
    },
    show(frame) {
      const range = this.trailRange(frame);
      past.geometry.setDrawRange(...range.past);
      future.geometry.setDrawRange(...range.future);
      whole.visible = wholePathBox.checked;
      past.visible = future.visible = !wholePathBox.checked;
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
const shown = DATA.fish.map((fish) => makeFish(fish, fishColour(fish.id), false, fishMeshes));
const ghosts = DATA.ground_truth.map((fish) => makeFish(fish, 0x777777, true, ghostMeshes));

// Camera: orbit around the tank centre by dragging, zoom with the wheel.
const view = new THREE.PerspectiveCamera(40, 1, 0.005, 10);
view.up.set(0, 0, 1);
const orbit = { azimuth: -Math.PI / 2 + 0.5, elevation: 0.45, distance: 2.2 * Math.hypot(W, D, H) };
// The orbit's centre: the tank's centre, or the followed fish's root at the shown frame (held where it has none).
const target = tankCentre.clone();
function placeView() {
  const e = orbit.elevation, a = orbit.azimuth;
  view.position.set(target.x + orbit.distance * Math.cos(e) * Math.cos(a),
                    target.y + orbit.distance * Math.cos(e) * Math.sin(a),
                    target.z + orbit.distance * Math.sin(e));
  view.lookAt(target);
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
  renderer.setSize(viewBox.clientWidth, viewBox.clientHeight);
  view.aspect = viewBox.clientWidth / viewBox.clientHeight;
  view.updateProjectionMatrix();
}
new ResizeObserver(resize).observe(viewBox);
resize();
placeView();

// Plots and timeline: the frames of joints.csv and params.csv.
const followBox = document.getElementById('follow');
for (const s of shown) followBox.add(new Option(`fish ${s.fish.id}`, String(s.fish.id)));
const plots = createMotionPlots(document.getElementById('plots'), PLOT_DATA, {
  colourOf: fishColour,
  onPick: (f) => {
    window.fishmocapView.setPlaying(false);
    showFrame(f);
  },
});
const allFrames = DATA.fish.flatMap((fish) => fish.frames);
const first = Math.min(plots.first, ...allFrames), last = Math.max(plots.last, ...allFrames);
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
  const followed = shown.find((s) => String(s.fish.id) === followBox.value);
  const root = followed ? followed.root(f) : tankCentre;
  if (root) target.copy(root);
  placeView();
  plots.setFrame(f);
  statusBox.textContent = lines.join('\n') + (ghosts.length ? '\nground truth: grey' : '') +
    '\n' + DATA.drawing_note;
  window.fishmocapView.frame = f;
}
playButton.addEventListener('click', () => {
  playing = !playing;
  playButton.textContent = playing ? 'Pause' : 'Play';
});
skeletonBox.addEventListener('change', () => showFrame(frame));
wholePathBox.addEventListener('change', () => showFrame(frame));
followBox.addEventListener('change', () => showFrame(frame));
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
  // The camera follows fish `id` (null: orbits the tank's centre).
  follow: (id) => { followBox.value = id === null ? '' : String(id); showFrame(frame); },
  // Per fish, the trail's past and future [first, count] in joints.csv frames at the shown frame.
  trails: () => shown.map((s) => ({ fish: s.fish.id, ...s.trailRange(frame) })),
  setWholePath: (on) => { wholePathBox.checked = on; showFrame(frame); },
  viewParameters: () => ({ position: view.position.toArray(), target: target.toArray(), up: view.up.toArray(),
                           fov_deg: view.fov, width: renderer.domElement.width, height: renderer.domElement.height }),
};
window.fishmocapPlots = plots;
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
