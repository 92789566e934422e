// Runs the Khronos glTF validator (npm gltf-validator) on a .glb and prints every message.
// Usage: node gltf_validate.js <gltf-validator package folder> <file.glb>; exit 1 on any issue.
const fs = require('fs');
const path = require('path');
const validator = require(path.join(process.argv[2], 'index.js'));
validator.validateBytes(new Uint8Array(fs.readFileSync(process.argv[3]))).then(report => {
  const i = report.issues;
  for (const m of i.messages) console.log(`${m.severity === 0 ? 'error' : m.severity === 1 ? 'warning' : m.severity === 2 ? 'info' : 'hint'} ${m.code} ${m.pointer || ''}: ${m.message}`);
  console.log(`errors ${i.numErrors}, warnings ${i.numWarnings}, infos ${i.numInfos}, hints ${i.numHints}`);
  process.exit(i.numErrors + i.numWarnings + i.numInfos + i.numHints > 0 ? 1 : 0);
}, error => {
  console.log(`validator failed: ${error}`);
  process.exit(2);
});
