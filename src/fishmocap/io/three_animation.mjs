// Independent playback check: loads an animated glTF with three.js (npm
// package `three`: GLTFLoader, AnimationMixer, SkinnedMesh), plays every
// animation at once and prints the skinned vertex positions at given times.
//   node three_animation.mjs REQUEST.json RESULT.json
// REQUEST: {"model": "anim.glb", "times": [t0, t1, ...]}  (seconds)
// RESULT:  {"clips": ["fish_0", ...],
//           "samples": [{"<skinned mesh node name>": [x0, y0, z0, x1, ...]}, ...]}
//          one sample per time, positions in the glTF scene frame (metres) as
//          three.js computes them (SkinnedMesh.getVertexPosition).
// Exit status 77 when three.js cannot be found (set NODE_PATH to the
// node_modules directory that holds it).
import fs from 'fs';
import path from 'path';
import { createRequire } from 'module';
import { pathToFileURL } from 'url';

const require = createRequire(import.meta.url);
let threeRoot;
try {
  threeRoot = path.dirname(path.dirname(require.resolve('three')));
} catch (error) {
  console.error('three is not installed: ' + error.message);
  process.exit(77);
}
const THREE = await import(pathToFileURL(path.join(threeRoot, 'build', 'three.module.js')).href);
const { GLTFLoader } = await import(
  pathToFileURL(path.join(threeRoot, 'examples', 'jsm', 'loaders', 'GLTFLoader.js')).href);

const request = JSON.parse(fs.readFileSync(process.argv[2], 'utf8'));
const bytes = fs.readFileSync(request.model);
const arrayBuffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
const gltf = await new Promise((resolve, reject) =>
  new GLTFLoader().parse(arrayBuffer, path.dirname(request.model) + '/', resolve, reject));

const mixer = new THREE.AnimationMixer(gltf.scene);
for (const clip of gltf.animations) mixer.clipAction(clip).play();
const meshes = [];
gltf.scene.traverse((object) => {
  if (object.isSkinnedMesh) meshes.push(object);
});

const result = { clips: gltf.animations.map((clip) => clip.name), samples: [] };
const vertex = new THREE.Vector3();
for (const time of request.times) {
  mixer.setTime(time);
  gltf.scene.updateMatrixWorld(true);
  const sample = {};
  for (const mesh of meshes) {
    const count = mesh.geometry.attributes.position.count;
    const positions = new Array(3 * count);
    for (let i = 0; i < count; ++i) {
      mesh.getVertexPosition(i, vertex);
      positions[3 * i] = vertex.x;
      positions[3 * i + 1] = vertex.y;
      positions[3 * i + 2] = vertex.z;
    }
    sample[mesh.name] = positions;
  }
  result.samples.push(sample);
}
fs.writeFileSync(process.argv[3], JSON.stringify(result));
