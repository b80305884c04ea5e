// three.js for fishmocap's independent playback checks (three_skinning.mjs,
// io/three_animation.mjs, io/three_joints.mjs): finds the npm package
// `three` (set NODE_PATH to the node_modules directory that holds it; exit
// status 77 when it cannot be found) and loads a glTF file with its
// GLTFLoader.
//   import { THREE, loadGltf } from '.../model/three_gltf.mjs';
//   const gltf = await loadGltf('anim.glb');  // GLTFLoader's result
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
export const THREE = await import(pathToFileURL(path.join(threeRoot, 'build', 'three.module.js')).href);
const { GLTFLoader } = await import(
  pathToFileURL(path.join(threeRoot, 'examples', 'jsm', 'loaders', 'GLTFLoader.js')).href);

// The parsed file (a .glb, or a .gltf with its buffers beside it).
export async function loadGltf(file) {
  const bytes = fs.readFileSync(file);
  const arrayBuffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  return new Promise((resolve, reject) =>
    new GLTFLoader().parse(arrayBuffer, path.dirname(file) + '/', resolve, reject));
}
