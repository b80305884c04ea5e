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

import { THREE, loadGltf } from '../model/three_gltf.mjs';

const request = JSON.parse(fs.readFileSync(process.argv[2], 'utf8'));
const gltf = await loadGltf(request.model);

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
