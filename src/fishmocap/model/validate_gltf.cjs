// Runs the Khronos glTF validator (npm package gltf-validator) on glTF files.
//   node validate_gltf.cjs FILE...
// Prints one line per file with the numbers of errors, warnings and infos
// (and every error message). Exit status: 0 when no file has an error, 1
// otherwise, 77 when the gltf-validator package cannot be found (set
// NODE_PATH to the node_modules directory that holds it).
'use strict';
const fs = require('fs');
const path = require('path');

let validator;
try {
  validator = require('gltf-validator');
} catch (error) {
  console.error('gltf-validator is not installed: ' + error.message);
  process.exit(77);
}

async function validate(file) {
  const data = new Uint8Array(fs.readFileSync(file));
  const report = await validator.validateBytes(data, {
    uri: path.basename(file),
    externalResourceFunction: (uri) =>
      Promise.resolve(new Uint8Array(fs.readFileSync(path.join(path.dirname(file), decodeURIComponent(uri))))),
  });
  const issues = report.issues;
  console.log(`${file}: ${issues.numErrors} errors, ${issues.numWarnings} warnings, ${issues.numInfos} infos`);
  for (const message of issues.messages) {
    if (message.severity <= 1) {
      console.log(`  ${message.severity === 0 ? 'error' : 'warning'} ${message.code} ${message.pointer || ''}: ${message.message}`);
    }
  }
  return issues.numErrors;
}

(async () => {
  let errors = 0;
  for (const file of process.argv.slice(2)) errors += await validate(file);
  process.exit(errors === 0 ? 0 : 1);
})().catch((error) => {
  console.error(error);
  process.exit(1);
});
