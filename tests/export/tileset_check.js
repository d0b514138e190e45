// Real-client checks of a 3D Tiles export (sylva-export --format 3dtiles), run by ctest as
// `export_tiles_clients`:
//   1. Khronos gltf-validator on every tile's .glb, its external buffer (meshes.bin) loaded:
//      0 errors;
//   2. 3d-tiles-renderer over three.js in headless Chromium, through `sylva-export view`:
//      the tileset loads without errors, refines as the camera approaches (more visible
//      tiles and more triangles near than far), and the near screenshot shows the forest
//      (non-sky pixel fraction).
//   node tileset_check.js SYLVA_EXPORT TILESET_DIR WORK_DIR [--no-validate | --sample N]
// --sample N validates the tiles of levels 0-3 and N more spread evenly over the rest (for a
// quick look at a region's tileset; all 21,845 of the 100 km² one take about 3 minutes).
// Exits 77 (ctest: skipped) when the npm packages or Chromium are missing.
'use strict';
const fs = require('fs');
const path = require('path');
const { startServer } = require('./view_server');

const here = __dirname;
const viewer = path.join(here, '../../stages/export/viewer/node_modules');
for (const m of ['gltf-validator', 'playwright-core'])
  if (!fs.existsSync(path.join(here, 'node_modules', m))) {
    console.log(`SKIP: ${m} missing; run: npm install --prefix tests/export`);
    process.exit(77);
  }
for (const m of ['three', '3d-tiles-renderer'])
  if (!fs.existsSync(path.join(viewer, m))) {
    console.log(`SKIP: ${m} missing; run: npm install --prefix stages/export/viewer`);
    process.exit(77);
  }
const chromiumPath = process.env.SYLVA_CHROMIUM || '/usr/bin/chromium';
if (!fs.existsSync(chromiumPath)) {
  console.log(`SKIP: ${chromiumPath} missing; run: apt-get install -y chromium`);
  process.exit(77);
}
const [exe, dir, work] = process.argv.slice(2);
const validate = !process.argv.includes('--no-validate');
const sampleAt = process.argv.indexOf('--sample');
const sample = sampleAt > 0 ? Number(process.argv[sampleAt + 1]) : 0;
fs.mkdirSync(work, { recursive: true });
let failures = 0, passes = 0;
function check(cond, what) {
  if (cond) { passes++; console.log(`ok   ${what}`); } else { failures++; console.log(`FAIL ${what}`); }
}

function tilesOf(tile, out) {
  if (tile.content) out.push(tile.content.uri);
  for (const c of tile.children || []) tilesOf(c, out);
  return out;
}

(async () => {
  const tileset = JSON.parse(fs.readFileSync(path.join(dir, 'tileset.json'), 'utf8'));
  const uris = tilesOf(tileset.root, []);
  check(uris.length > 0, `tileset.json names ${uris.length} tiles`);

  // ---- 1. gltf-validator on every tile, external buffers loaded
  if (validate) {
    const validator = require('gltf-validator');
    let bad = 0, worst = '';
    let chosen = uris;
    if (sample > 0) {
      const level = (u) => Number(u.split('/')[1]);  // tiles/<l>/<i>/<j>.glb
      const top = uris.filter((u) => level(u) <= 3), rest = uris.filter((u) => level(u) > 3);
      const step = Math.max(1, Math.ceil(rest.length / sample));
      chosen = top.concat(rest.filter((_, k) => k % step === 0));
    }
    for (const uri of chosen) {
      const f = path.join(dir, uri);
      const r = await validator.validateBytes(new Uint8Array(fs.readFileSync(f)), {
        maxIssues: 100,
        externalResourceFunction: (u) => new Promise((resolve, reject) => {
          fs.readFile(path.resolve(path.dirname(f), decodeURIComponent(u)), (e, b) => (e ? reject(e) : resolve(new Uint8Array(b))));
        }),
      });
      if (r.issues.numErrors) {
        bad++;
        worst = `${uri}: ${r.issues.messages.filter((m) => m.severity === 0).slice(0, 3).map((m) => `${m.code} ${m.pointer}`).join('; ')}`;
      }
    }
    check(bad === 0, `gltf-validator: ${chosen.length - bad}/${chosen.length} tiles with 0 errors` +
          `${chosen.length < uris.length ? ` (a sample of the ${uris.length})` : ''} ${worst}`);
  }

  // ---- 2. 3d-tiles-renderer in headless Chromium: far, then near
  const { chromium } = require('playwright-core');
  const profile = fs.mkdtempSync(path.join(work, 'chromium-'));
  const s = startServer(exe, dir);
  let context;
  const reports = {};
  try {
    const url = await s.url;
    context = await chromium.launchPersistentContext(profile, {
      viewport: { width: 800, height: 500 }, executablePath: chromiumPath, headless: true,
      args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
             '--disable-background-networking', '--disable-component-update', '--disable-sync',
             '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
    });
    for (const view of ['far', 'near']) {
      const page = await context.newPage();
      const logs = [], outside = [];
      page.on('console', (m) => logs.push(`${m.type()}: ${m.text()}`));
      page.on('pageerror', (e) => logs.push(`pageerror: ${e.message}`));
      page.on('request', (r) => {
        const u = r.url();
        if (!u.startsWith(url) && !u.startsWith('blob:') && !u.startsWith('data:')) outside.push(u);
      });
      await page.goto(`${url}?test=1&view=${view}`);
      try {
        await page.waitForFunction(() => window.__sylva && window.__sylva.ready, null, { timeout: 300000 });
      } catch (e) {
        console.log(logs.slice(0, 20).join('\n'));
        throw e;
      }
      const r = await page.evaluate(() => window.__sylva);
      const shot = path.join(work, `tiles_${view}.png`);
      await page.screenshot({ path: shot });
      r.logs = logs.slice(-6);
      r.errors = logs.filter((l) => l.startsWith('error') || l.startsWith('pageerror'));
      r.outside = outside;
      reports[view] = r;
      console.log(JSON.stringify(r));
      await page.close();
    }
  } finally {
    if (context) await context.close();
    s.server.kill('SIGTERM');
    fs.rmSync(profile, { recursive: true, force: true });
  }
  const far = reports.far, near = reports.near;
  for (const [v, r] of Object.entries(reports)) {
    check(r.settled && r.failedTiles === 0 && r.errors.length === 0,
          `3d-tiles-renderer ${v}: every needed tile loaded, no errors (${r.errors.slice(0, 2).join('; ') || 'none'})`);
    check(r.outside.length === 0, `3d-tiles-renderer ${v}: nothing fetched from outside`);
  }
  check(near.visibleTiles > far.visibleTiles,
        `refines as the camera approaches: ${near.visibleTiles} visible tiles near > ${far.visibleTiles} far`);
  check(near.triangles > far.triangles,
        `more triangles near than far: ${near.triangles} > ${far.triangles}`);
  // (the demo dataset has terrain tiles only at its leaves, so from far the root shows trees
  // only: 0.6%; a real dataset's root has the coarse terrain: 3.6% at 1 ha)
  check(far.painted > 0.003, `far screenshot shows the forest: ${(100 * far.painted).toFixed(1)}% not sky`);
  check(near.painted > 0.3 && near.colors > 20,
        `near screenshot shows the forest: ${(100 * near.painted).toFixed(1)}% not sky, ${near.colors} colours`);
  console.log(`${passes} passed, ${failures} failed`);
  process.exit(failures ? 1 : 0);
})().catch((err) => { console.error(err); process.exit(1); });
