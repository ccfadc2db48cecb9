// Validate a .glb/.gltf with the Khronos glTF validator installed by scripts/setup.d/50-gltf-validator.sh.
// Usage: node blender_tests/validate_gltf.js FILE
// Prints the report's summary as one JSON line; exit 0 with no errors, 1 with errors, 2 on bad use.
'use strict';
const fs = require('fs');
const path = require('path');
const modDir = path.join(__dirname, '..', 'tools', 'gltf-validator', 'node_modules', 'gltf-validator');
let validator;
try {
  validator = require(modDir);
} catch (e) {
  console.error('gltf-validator is not installed: run scripts/setup (scripts/setup.d/50-gltf-validator.sh).');
  process.exit(2);
}
const file = process.argv[2];
if (!file || !fs.existsSync(file)) {
  console.error('usage: node validate_gltf.js FILE (an existing .glb or .gltf)');
  process.exit(2);
}
const dir = path.dirname(file);
validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
  uri: path.basename(file),
  maxIssues: 100,
  externalResourceFunction: (uri) => new Promise((resolve, reject) => {
    fs.readFile(path.join(dir, decodeURIComponent(uri)), (err, data) => err ? reject(err) : resolve(new Uint8Array(data)));
  }),
}).then((report) => {
  const errors = report.issues.messages.filter((m) => m.severity === 0);
  const warnings = report.issues.messages.filter((m) => m.severity === 1);
  console.log(JSON.stringify({
    numErrors: report.issues.numErrors, numWarnings: report.issues.numWarnings,
    numInfos: report.issues.numInfos, info: report.info, errors: errors.slice(0, 20), warnings: warnings.slice(0, 20),
  }));
  process.exit(report.issues.numErrors > 0 ? 1 : 0);
}, (err) => {
  console.error('the glTF validator failed: ' + err);
  process.exit(1);
});
