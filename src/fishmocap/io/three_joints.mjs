// Independent playback check of an exported animation's joints: loads a
// `fishmocap export gltf` file with three.js (npm package `three`:
// GLTFLoader, AnimationMixer), plays every fish's clip and compares each
// joint's world position with joints.csv.
//   node three_joints.mjs ANIM.glb JOINTS_CSV FPS TOLERANCE_M
// Frames and axes (docs/exports.md): fishmocap frame f is clip time f / FPS;
// the file's root node "tank" maps the tank frame (z up) to glTF's Y up,
// (X, Y, Z) = (x, z, −y), so a joint's tank position is (X, −Z, Y) of its
// three.js world position. Joints are found under node "fish_<id>" by their
// glTF node names (the loader's associations; three.js renames repeated
// names). Prints the largest error; exit status 0 when it is within
// TOLERANCE_M metres, 1 when not or on a malformed input, 77 when three.js
// cannot be found (set NODE_PATH to the node_modules that holds it).
import fs from 'fs';

import { THREE, loadGltf } from '../model/three_gltf.mjs';

const [animPath, jointsPath, fpsText, toleranceText] = process.argv.slice(2);
const fps = Number(fpsText), tolerance = Number(toleranceText);
if (!animPath || !jointsPath || !(fps > 0) || !(tolerance > 0)) {
  console.error('usage: node three_joints.mjs ANIM.glb JOINTS_CSV FPS TOLERANCE_M');
  process.exit(1);
}

// joints.csv: frame,fish,joint,x,y,z (metres, tank frame).
const lines = fs.readFileSync(jointsPath, 'utf8').trim().split('\n');
if (lines[0] !== 'frame,fish,joint,x,y,z') {
  console.error(`${jointsPath}: unexpected header ${lines[0]}`);
  process.exit(1);
}
const expected = lines.slice(1).map((line) => {
  const [frame, fish, joint, x, y, z] = line.split(',');
  return { frame: Number(frame), fish, joint, position: [Number(x), Number(y), Number(z)] };
});

const gltf = await loadGltf(animPath);
const mixer = new THREE.AnimationMixer(gltf.scene);
for (const clip of gltf.animations) mixer.clipAction(clip).play();

// fish id -> joint name -> three.js object, by the glTF node names.
const nodeNames = gltf.parser.json.nodes.map((node) => node.name);
const nodeName = (object) => {
  const association = gltf.parser.associations.get(object);
  return association && association.nodes !== undefined ? nodeNames[association.nodes] : undefined;
};
const joints = new Map();
gltf.scene.traverse((object) => {
  const name = nodeName(object);
  if (!name || !name.startsWith('fish_') || object.isMesh) return;
  const byName = new Map();
  object.traverse((child) => {
    const childName = nodeName(child);
    if (child !== object && childName && !child.isMesh && !byName.has(childName)) byName.set(childName, child);
  });
  joints.set(name.slice('fish_'.length), byName);
});

const world = new THREE.Vector3();
let worst = { error: 0, where: '' };
let compared = 0;
const frames = [...new Set(expected.map((row) => row.frame))].sort((a, b) => a - b);
for (const frame of frames) {
  mixer.setTime(frame / fps);
  gltf.scene.updateMatrixWorld(true);
  for (const row of expected.filter((r) => r.frame === frame)) {
    const fishJoints = joints.get(row.fish);
    const object = fishJoints && fishJoints.get(row.joint);
    if (!object) {
      console.error(`${animPath}: no joint ${row.joint} of fish ${row.fish}`);
      process.exit(1);
    }
    object.getWorldPosition(world);
    const tank = [world.x, -world.z, world.y];
    const error = Math.hypot(...tank.map((value, k) => value - row.position[k]));
    compared += 1;
    if (error >= worst.error) worst = { error, where: `fish ${row.fish}, frame ${frame}, joint ${row.joint}` };
  }
}
console.log(`three_joints: three.js ${THREE.REVISION}, ${joints.size} fish, ${frames.length} frames, ` +
            `${compared} joint positions: max error ${worst.error.toExponential(3)} m (${worst.where}), ` +
            `tolerance ${tolerance.toExponential(1)} m`);
process.exit(compared > 0 && worst.error <= tolerance ? 0 : 1);
