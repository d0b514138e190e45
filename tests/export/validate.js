// Khronos glTF-Validator on every file given: exits 1 if any file has an error.
// Prints one JSON line per file: {file, errors, warnings, infos, codes}.
'use strict';
const fs = require('fs');
const validator = require('gltf-validator');
(async () => {
  let bad = 0;
  for (const f of process.argv.slice(2)) {
    const r = await validator.validateBytes(new Uint8Array(fs.readFileSync(f)), { maxIssues: 200 });
    const codes = {};
    for (const m of r.issues.messages) codes[`${m.severity}:${m.code}`] = (codes[`${m.severity}:${m.code}`] || 0) + 1;
    console.log(JSON.stringify({ file: f, errors: r.issues.numErrors, warnings: r.issues.numWarnings,
                                 infos: r.issues.numInfos, codes }));
    for (const m of r.issues.messages)
      if (m.severity <= 1) console.error(`  [${m.severity}] ${m.code} ${m.pointer || ''}: ${m.message}`);
    if (r.issues.numErrors) bad++;
  }
  process.exit(bad ? 1 : 0);
})().catch((e) => { console.error(e); process.exit(2); });
