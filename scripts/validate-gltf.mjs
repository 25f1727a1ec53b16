// Validates glTF files with the Khronos glTF-Validator; prints one JSON report per file.
// Used by the tests to check that REVI's saver writes files other tools accept.
import fs from 'fs';
import path from 'path';
import { createRequire } from 'module';

const require = createRequire(path.resolve(process.env.GLTF_VALIDATOR_DIR, 'package.json'));
const validator = require('gltf-validator');
const reports = [];
for (const file of process.argv.slice(2)) {
  const data = new Uint8Array(fs.readFileSync(file));
  const r = await validator.validateBytes(data, { maxIssues: 100 });
  reports.push({
    file,
    errors: r.issues.numErrors,
    warnings: r.issues.numWarnings,
    messages: r.issues.messages.map((m) => `${m.code} ${m.pointer}: ${m.message}`),
  });
}
console.log(JSON.stringify(reports));
