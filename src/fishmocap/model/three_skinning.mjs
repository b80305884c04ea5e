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
