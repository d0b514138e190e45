// Starts `sylva-export view DATASET --port 0` and resolves the URL it prints; shared by the
// single-file (browser_check.js) and tileset (tileset_check.js) browser checks.
'use strict';
const { spawn } = require('child_process');

function startServer(exe, dataset) {
  const server = spawn(exe, ['view', dataset, '--port', '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
  const url = new Promise((resolve, reject) => {
    let out = '';
    server.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/serving (http:\/\/127\.0\.0\.1:\d+\/)/);
      if (m) resolve(m[1]);
    });
    server.on('exit', (code) => reject(new Error(`sylva-export view exited with ${code}`)));
    setTimeout(() => reject(new Error('server did not start')), 20000);
  });
  return { server, url };
}

module.exports = { startServer };
