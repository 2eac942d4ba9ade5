// The Khronos glTF-Validator (npm gltf-validator, installed by scripts/test into
// .tools/gltf-validator) on one glTF file, its external resources read from beside it.
// Prints the report's issue counts and messages as JSON; exits 0 whatever the report says (the
// test reads the counts).
const fs = require('fs');
const path = require('path');
const validator = require(process.argv[2]);
const file = process.argv[3];
const folder = path.dirname(file);
validator
  .validateBytes(new Uint8Array(fs.readFileSync(file)), {
    uri: path.basename(file),
    maxIssues: 100,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.join(folder, decodeURIComponent(uri)), (err, data) =>
          err ? reject(err.toString()) : resolve(new Uint8Array(data)));
      }),
  })
  .then((report) => {
    const messages = report.issues.messages.map((m) => `${m.severity} ${m.code} ${m.pointer || ''}: ${m.message}`);
    console.log(JSON.stringify({
      errors: report.issues.numErrors,
      warnings: report.issues.numWarnings,
      messages,
    }));
  })
  .catch((e) => {
    console.error(`validator failed: ${e}`);
    process.exit(2);
  });
