// Independent skinning check: poses a glTF skinned model with three.js
// (GLTFLoader + SkinnedMesh, npm package `three`) and prints the skinned
// vertex positions.
//   node three_skinning.mjs REQUEST.json RESULT.json
// REQUEST: {"model": "fish.glb",
//           "poses": [{"local": {"<joint node name>": [16 numbers, column-major
//                                  parent_from_joint; the root's is world_from_joint]}}]}
// RESULT:  {"poses": [{"<mesh node name>": [x0, y0, z0, x1, ...]}]}, positions in
//           the glTF scene frame as three.js computes them (getVertexPosition).
// Exit status 77 when three.js cannot be found (set NODE_PATH to the
// node_modules directory that holds it).
import fs from 'fs';

import { THREE, loadGltf } from './three_gltf.mjs';

const request = JSON.parse(fs.readFileSync(process.argv[2], 'utf8'));
const gltf = await loadGltf(request.model);

const bones = {};
const meshes = [];
gltf.scene.traverse((object) => {
  if (object.isBone) bones[object.name] = object;
  if (object.isSkinnedMesh) meshes.push(object);
});

const result = { poses: [] };
for (const pose of request.poses) {
  for (const [name, matrix] of Object.entries(pose.local)) {
    const bone = bones[name];
    if (!bone) throw new Error('no bone named ' + name);
    bone.matrixAutoUpdate = false;
    bone.matrix.fromArray(matrix);
  }
  gltf.scene.updateMatrixWorld(true);
  const posed = {};
  const vertex = new THREE.Vector3();
  for (const mesh of meshes) {
    const count = mesh.geometry.attributes.position.count;
    const positions = new Array(3 * count);
    for (let i = 0; i < count; ++i) {
      mesh.getVertexPosition(i, vertex);
      positions[3 * i] = vertex.x;
      positions[3 * i + 1] = vertex.y;
      positions[3 * i + 2] = vertex.z;
    }
    posed[mesh.name] = positions;
  }
  result.poses.push(posed);
}
fs.writeFileSync(process.argv[3], JSON.stringify(result));
