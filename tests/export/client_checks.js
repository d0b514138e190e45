// Real-client checks of sylva-export output (run by ctest as `export_clients`):
//   1. Khronos gltf-validator: no error in any file of any mode (draco, meshopt, none,
//      --no-instancing, --tiles);
//   2. `gltf-transform inspect` decodes the Draco/meshopt meshes: its vertex counts equal
//      our accessor counts, its render vertex count equals the instanced total;
//   3. three.js (GLTFLoader + DRACOLoader + meshopt) in headless Chromium, through
//      `sylva-export view`: the number of InstancedMesh objects and their instance counts,
//      every instance drawn at exactly one LOD, a non-empty screenshot.
//   node client_checks.js SYLVA_EXPORT [WORK_DIR] [SYLVA_TEST_SCENE]
// The synthetic demo forest is written as a real dataset (scene file, meshes, materials) by
// the tests' sylva_test_scene tool (default: beside SYLVA_EXPORT) and exported from there.
// With SYLVA_CLIENT_DATASET=DIR the same checks run on DIR/export/forest.glb (a dataset the
// driver made, e.g. from recipes/default.yaml) and on a quantised meshopt export of the same
// scene, instead of the synthetic demo scenes.
// The meshopt file must be quantised (KHR_mesh_quantization required, uint16 positions) and
// show the same forest as the Draco one: the same instance counts and LOD fills in three.js,
// screenshots painted alike.
// Exits 77 (ctest: skipped) when the npm packages are not installed.
'use strict';
const fs = require('fs');
const os = require('os');
const path = require('path');
const { execFileSync } = require('child_process');

const here = __dirname;
const viewerModules = path.join(here, '../../stages/export/viewer/node_modules/three');
for (const m of ['gltf-validator', '@gltf-transform/cli', 'playwright-core'])
  if (!fs.existsSync(path.join(here, 'node_modules', m))) {
    console.log(`SKIP: ${m} missing; run: npm install --prefix tests/export`);
    process.exit(77);
  }
if (!fs.existsSync(viewerModules)) {
  console.log('SKIP: three missing; run: npm install --prefix stages/export/viewer');
  process.exit(77);
}
if (!fs.existsSync(process.env.SYLVA_CHROMIUM || '/usr/bin/chromium')) {
  console.log('SKIP: /usr/bin/chromium missing; run: apt-get install -y chromium');
  process.exit(77);
}

const exe = process.argv[2];
const work = process.argv[3] || fs.mkdtempSync(path.join(os.tmpdir(), 'sylva-export-clients-'));
// A folder made here goes when every check passed; after a failure its exports and
// screenshots stay (SYLVA_KEEP_TEST_DIRS=1 keeps them always). A WORK_DIR given is the caller's.
if (!process.argv[3])
  process.on('exit', (code) => {
    if (code === 0 && ['', '0'].includes(process.env.SYLVA_KEEP_TEST_DIRS || ''))
      fs.rmSync(work, { recursive: true, force: true });
    else
      console.error(`client checks: files kept in ${work}`);
  });
const sceneTool = process.argv[4] || path.join(path.dirname(exe), 'sylva_test_scene');
let failures = 0, passes = 0;
function check(cond, what) {
  if (cond) { passes++; console.log(`ok   ${what}`); } else { failures++; console.log(`FAIL ${what}`); }
}

function readGlbJson(file) {
  const b = fs.readFileSync(file);
  return JSON.parse(b.subarray(20, 20 + b.readUInt32LE(12)).toString('utf8'));
}
function sceneNodes(doc) {
  const out = [], stack = [...doc.scenes[0].nodes];
  while (stack.length) { const n = stack.pop(); out.push(n); stack.push(...(doc.nodes[n].children || [])); }
  return out;
}
function instancesOf(doc, node) {
  const ext = node.extensions && node.extensions.EXT_mesh_gpu_instancing;
  return ext ? doc.accessors[ext.attributes.TRANSLATION].count : 1;
}
// Expected figures from our own JSON.
function expected(doc) {
  let render = 0, instancedMeshes = 0, instancedTotal = 0, chains = [];
  for (const n of sceneNodes(doc)) {
    const node = doc.nodes[n];
    if (node.mesh === undefined) continue;
    const prims = doc.meshes[node.mesh].primitives;
    const k = instancesOf(doc, node);
    for (const p of prims) render += k * doc.accessors[p.indices].count;
    if (node.extensions && node.extensions.EXT_mesh_gpu_instancing) {
      instancedMeshes += prims.length;
      instancedTotal += k * prims.length;
      if (node.extensions.MSFT_lod) chains.push(k);
    }
  }
  return { render, instancedMeshes, instancedTotal, chains };
}

const dataset = process.env.SYLVA_CLIENT_DATASET;
const modes = dataset ? {} : {
  draco: ['--compression', 'draco'], meshopt: ['--compression', 'meshopt'],
  none: ['--compression', 'none'], noinst: ['--no-instancing'], tiles: ['--tiles', '1'],
};
// the folder holding export/forest.glb of a mode
const dirOf = (mode) => (mode === 'dataset' ? path.resolve(dataset) : path.join(work, mode));
const files = dataset ? [path.join(dirOf('dataset'), 'export/forest.glb')] : [];
if (dataset) {
  // the dataset's own scene, exported again with compression meshopt
  const dir = path.join(work, 'meshopt');
  fs.rmSync(dir, { recursive: true, force: true });
  const lock = path.join(dirOf('dataset'), 'recipe.lock.yaml');
  execFileSync(exe, ['--scene', path.join(dirOf('dataset'), 'quadtree/scene.sylvascene'), '-o',
                     path.join(dir, 'export/forest.glb'), '-q', '--compression', 'meshopt',
                     ...(fs.existsSync(lock) ? ['--recipe', lock] : [])], { stdio: 'inherit' });
  files.push(path.join(dir, 'export/forest.glb'));
}
for (const [mode, args] of Object.entries(modes)) {
  const dir = path.join(work, mode);
  fs.rmSync(dir, { recursive: true, force: true });
  execFileSync(sceneTool, ['demo-tiny', dir], { stdio: 'ignore' });
  execFileSync(exe, ['--scene', path.join(dir, 'quadtree/scene.sylvascene'), '-o',
                     path.join(dir, 'export/forest.glb'), '-q', ...args], { stdio: 'inherit' });
  files.push(path.join(dir, 'export/forest.glb'));
  if (mode === 'tiles')
    for (const x of fs.readdirSync(path.join(dir, 'export/tiles/1')))
      for (const y of fs.readdirSync(path.join(dir, 'export/tiles/1', x)))
        files.push(path.join(dir, 'export/tiles/1', x, y));
}

(async () => {
  // ---- 1. gltf-validator
  const validator = require('gltf-validator');
  for (const f of files) {
    const r = await validator.validateBytes(new Uint8Array(fs.readFileSync(f)), { maxIssues: 500 });
    const errs = r.issues.messages.filter((m) => m.severity === 0).map((m) => `${m.code} ${m.pointer}`);
    check(r.issues.numErrors === 0, `gltf-validator ${dataset ? f : path.relative(work, f)}: ${r.issues.numErrors} errors ${errs.slice(0, 3).join('; ')}`);
  }

  // ---- 2. gltf-transform inspect
  const cli = path.join(here, 'node_modules/.bin/gltf-transform');
  for (const mode of dataset ? ['dataset', 'meshopt'] : ['draco', 'meshopt', 'noinst']) {
    const f = path.join(dirOf(mode), 'export/forest.glb');
    const doc = readGlbJson(f);
    const out = execFileSync(cli, ['inspect', f, '--format', 'md'],
                             { env: { ...process.env, NO_COLOR: '1', FORCE_COLOR: '0' }, encoding: 'utf8' });
    const rows = out.split('\n').filter((l) => l.startsWith('|')).map((l) => l.split('|').map((c) => c.trim()));
    const header = rows.find((r) => r.includes('renderVertexCount¹') || r.includes('renderVertexCount'));
    const sceneRow = rows[rows.indexOf(header) + 2];
    const render = Number(sceneRow[header.findIndex((c) => c.startsWith('renderVertexCount'))].replace(/,/g, ''));
    const e = expected(doc);
    check(render === e.render, `gltf-transform inspect ${mode}: render vertex count ${render} = ${e.render} (instances expanded)`);
    const mh = rows.find((r) => r.includes('vertices') && r.includes('glPrimitives'));
    const vi = mh.indexOf('vertices'), ni = mh.indexOf('name');
    let okMeshes = 0;
    for (const r of rows) {
      const m = doc.meshes && doc.meshes.find((x) => x.name === r[ni]);
      if (!m || r === mh) continue;
      const want = m.primitives.reduce((a, p) => a + doc.accessors[p.attributes.POSITION].count, 0);
      if (Number(r[vi].replace(/,/g, '')) === want) okMeshes++;
    }
    check(okMeshes === doc.meshes.length, `gltf-transform inspect ${mode}: decoded vertex counts of ${okMeshes}/${doc.meshes.length} meshes match`);
  }

  // ---- 3. three.js in headless Chromium (one browser, one server per dataset)
  // ---- quantised meshopt (KHR_mesh_quantization, as gltfpack writes it)
  {
    const doc = readGlbJson(path.join(dirOf('meshopt'), 'export/forest.glb'));
    const positions = doc.meshes.flatMap((m) => m.primitives.map((p) => doc.accessors[p.attributes.POSITION]));
    check((doc.extensionsRequired || []).includes('KHR_mesh_quantization') &&
          positions.every((a) => a.componentType === 5123),
          `meshopt: KHR_mesh_quantization required, ${positions.length} POSITION accessors uint16`);
  }

  const browserModes = dataset ? ['dataset', 'meshopt'] : ['draco', 'meshopt'];
  const args = [path.join(here, 'browser_check.js'), exe];
  for (const mode of browserModes) args.push(dirOf(mode), path.join(work, `three_${mode}.png`));
  const lines = execFileSync('node', args, { encoding: 'utf8' }).trim().split('\n').filter((l) => l.startsWith('{'));
  check(lines.length === browserModes.length, `three.js: ${lines.length} page reports`);
  browserModes.forEach((mode, i) => {
    const r = JSON.parse(lines[i] || '{}');
    const doc = readGlbJson(path.join(dirOf(mode), 'export/forest.glb'));
    const e = expected(doc);
    const shot = path.join(work, `three_${mode}.png`);
    check(!r.error && (r.logs || []).length === 0, `three.js ${mode}: loaded without errors (${r.error || (r.logs || []).join('; ') || 'none'})`);
    check(r.instancedMeshes === e.instancedMeshes, `three.js ${mode}: ${r.instancedMeshes} InstancedMesh objects = ${e.instancedMeshes}`);
    const total = (r.instanceCounts || []).reduce((a, b) => a + b, 0);
    check(total === e.instancedTotal, `three.js ${mode}: instance counts sum ${total} = ${e.instancedTotal}`);
    const sorted = (a) => JSON.stringify([...(a || [])].sort((x, y) => x - y));
    const got = sorted(r.lodTotals), want = sorted(e.chains);
    const shown = want.length > 200 ? `(${(r.lodTotals || []).length} LOD chains)` : `${got} = ${want}`;
    check(got === want, `three.js ${mode}: every tree drawn at exactly one LOD ${shown}`);
    check(r.painted > 0.2 && r.colors > 20, `three.js ${mode}: screenshot not empty (painted ${r.painted}, ${r.colors} colours)`);
    check((r.outsideRequests || []).length === 0, `three.js ${mode}: nothing fetched from outside`);
    check(fs.existsSync(shot) && fs.statSync(shot).size > 5000, `three.js ${mode}: screenshot ${shot}`);
  });
  // The same forest from both codecs: the first mode is Draco, the second meshopt.
  const [a, b] = lines.map((l) => JSON.parse(l));
  if (a && b) {
    check(JSON.stringify(a.lodTotals) === JSON.stringify(b.lodTotals) && a.totalInstances === b.totalInstances,
          `three.js draco and meshopt: the same instances at the same LODs (${a.totalInstances} = ${b.totalInstances})`);
    check(Math.abs(a.painted - b.painted) < 0.01,
          `three.js draco and meshopt: screenshots painted alike (${a.painted} vs ${b.painted})`);
  }
  console.log(`${passes} passed, ${failures} failed`);
  process.exit(failures ? 1 : 0);
})().catch((err) => { console.error(err); process.exit(1); });
