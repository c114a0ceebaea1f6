// Runs the Khronos glTF validator (npm package gltf-validator) on one .glb/.gltf file.
// usage: node validate_gltf.js NODE_MODULES_DIR FILE  -> prints the report's issue counts and messages as JSON;
// exit status 0 when the file has no errors, 1 when it has, 2 when the validator cannot run.
const fs = require('fs');
const path = require('path');
let validator;
try {
  validator = require(path.join(process.argv[2], 'gltf-validator'));
} catch (e) {
  console.error('gltf-validator is not installed in ' + process.argv[2] + ': ' + e.message);
  process.exit(2);
}
const file = process.argv[3];
validator
    .validateBytes(new Uint8Array(fs.readFileSync(file)), {
      uri: path.basename(file),
      externalResourceFunction: (uri) => new Promise((resolve, reject) => {
        fs.readFile(path.join(path.dirname(file), decodeURIComponent(uri)),
                    (err, data) => err ? reject(err.toString()) : resolve(new Uint8Array(data)));
      }),
    })
    .then((report) => {
      const issues = report.issues;
      console.log(JSON.stringify({
        numErrors: issues.numErrors,
        numWarnings: issues.numWarnings,
        messages: issues.messages.map((m) => `${m.severity} ${m.code} ${m.pointer || ''} ${m.message}`),
      }));
      process.exit(issues.numErrors > 0 ? 1 : 0);
    })
    .catch((error) => {
      console.error('validation failed: ' + error);
      process.exit(2);
    });
