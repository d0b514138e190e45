// Khronos glTF-Validator over every file given: prints errors/warnings per file and
// exits 1 if any file has an error (dependencies.md §4). Needs
// `npm install --prefix tests/validators`.
const fs = require('fs');
let validator;
try {
  validator = require('gltf-validator');
} catch (e) {
  console.error('gltf-validator is not installed: run `npm install --prefix tests/validators`');
  process.exit(2);
}
(async () => {
  let bad = 0;
  for (const f of process.argv.slice(2)) {
    const r = await validator.validateBytes(new Uint8Array(fs.readFileSync(f)), { maxIssues: 50 });
    console.log(`${f}: errors=${r.issues.numErrors} warnings=${r.issues.numWarnings}`);
    for (const m of r.issues.messages)
      console.log(`  [${m.severity}] ${m.code} ${m.pointer || ''}: ${m.message}`);
    if (r.issues.numErrors) bad++;
  }
  process.exit(bad ? 1 : 0);
})();
