// Real glTF clients on mesh .glb version 2 files (run by formats_mesh_clients in
// mesh_precision_test.cpp):
//   1. Khronos gltf-validator: no error;
//   2. three.js GLTFLoader + MeshoptDecoder (in Node, geometry only): positions after the
//      node transform bitwise equal to what Sylva's reader returns, normals within 1e-4,
//      the same triangles (each possibly rotated);
//   3. `gltf-transform inspect` decodes the file: its vertex count is ours.
//   node mesh_clients.mjs NODE_MODULES EXPECTED.json
// EXPECTED.json: [{file, name, primitives: [{positions: [x, y, z, …], normals: […],
// indices: […], uvs: N}]}] from decode_mesh_glb. Exits 77 (skipped) without the packages.
import fs from 'fs';
import path from 'path';
import { execFileSync } from 'child_process';
import { createRequire } from 'module';
import { pathToFileURL } from 'url';

const [nm, expectedFile] = process.argv.slice(2);
for (const m of ['three', 'gltf-validator', '@gltf-transform/cli'])
  if (!fs.existsSync(path.join(nm, m))) {
    console.log(`SKIP: ${m} missing in ${nm}`);
    process.exit(77);
  }
const require = createRequire(path.join(nm, 'x.js'));
const validator = require('gltf-validator');
const { GLTFLoader } = await import(pathToFileURL(path.join(nm, 'three/examples/jsm/loaders/GLTFLoader.js')));
const { MeshoptDecoder } = await import(pathToFileURL(path.join(nm, 'three/examples/jsm/libs/meshopt_decoder.module.js')));
const THREE = await import(pathToFileURL(path.join(nm, 'three/build/three.module.js')));
await MeshoptDecoder.ready;

let failures = 0, passes = 0;
function check(cond, what) {
  if (cond) { passes++; console.log(`ok   ${what}`); } else { failures++; console.log(`FAIL ${what}`); }
}

const expected = JSON.parse(fs.readFileSync(expectedFile, 'utf8'));
for (const e of expected) {
  const bytes = fs.readFileSync(e.file);
  const tag = path.basename(e.file);

  // ---- 1. gltf-validator
  const r = await validator.validateBytes(new Uint8Array(bytes), { maxIssues: 100 });
  const msgs = r.issues.messages.map((m) => `[${m.severity}] ${m.code} ${m.pointer || ''}`);
  check(r.issues.numErrors === 0, `gltf-validator ${tag}: ${r.issues.numErrors} errors, ${r.issues.numWarnings} warnings ${msgs.slice(0, 4).join('; ')}`);

  // ---- 2. three.js
  const loader = new GLTFLoader();
  loader.setMeshoptDecoder(MeshoptDecoder);
  const ab = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  const gltf = await new Promise((resolve, reject) => loader.parse(ab, '', resolve, reject));
  gltf.scene.updateMatrixWorld(true);
  const meshes = [];
  gltf.scene.traverse((o) => { if (o.isMesh) meshes.push(o); });
  check(meshes.length === e.primitives.length, `three.js ${tag}: ${meshes.length} meshes = ${e.primitives.length} primitives`);
  meshes.forEach((mesh, k) => {
    const want = e.primitives[k];
    if (!want) return;
    const pos = mesh.geometry.attributes.position, nor = mesh.geometry.attributes.normal;
    const n = want.positions.length / 3;
    let exact = 0, normalsOk = 0;
    const v = new THREE.Vector3();
    for (let i = 0; i < n; i++) {
      v.fromBufferAttribute(pos, i).applyMatrix4(mesh.matrixWorld);
      if (v.x === want.positions[3 * i] && v.y === want.positions[3 * i + 1] && v.z === want.positions[3 * i + 2]) exact++;
      if (nor) {
        v.fromBufferAttribute(nor, i).normalize();
        const d = Math.abs(v.x - want.normals[3 * i]) + Math.abs(v.y - want.normals[3 * i + 1]) + Math.abs(v.z - want.normals[3 * i + 2]);
        if (d < 1e-4) normalsOk++;
      }
    }
    check(pos.count === n && exact === n, `three.js ${tag} primitive ${k}: ${exact}/${n} positions bitwise equal to Sylva's reader`);
    if (want.normals.length) check(normalsOk === n, `three.js ${tag} primitive ${k}: ${normalsOk}/${n} normals within 1e-4`);
    // Sylva's reader returns each triangle in its smallest rotation (FORMATS.md "Mesh files").
    const idx = mesh.geometry.index.array;
    let same = idx.length === want.indices.length;
    for (let i = 0; same && i + 2 < idx.length; i += 3) {
      const w = want.indices.slice(i, i + 3);
      same = [0, 1, 2].some((r) => idx[i + r] === w[0] && idx[i + (r + 1) % 3] === w[1] && idx[i + (r + 2) % 3] === w[2]);
    }
    check(same, `three.js ${tag} primitive ${k}: the same ${want.indices.length / 3} triangles (up to rotation)`);
    const uv = mesh.geometry.attributes.uv;
    check((uv ? uv.count : 0) === want.uvs, `three.js ${tag} primitive ${k}: ${uv ? uv.count : 0} texture coordinates`);
  });

  // ---- 3. gltf-transform inspect
  const cli = path.join(nm, '.bin/gltf-transform');
  const out = execFileSync(cli, ['inspect', e.file, '--format', 'md'],
                           { env: { ...process.env, NO_COLOR: '1', FORCE_COLOR: '0' }, encoding: 'utf8' });
  const rows = out.split('\n').filter((l) => l.startsWith('|')).map((l) => l.split('|').map((c) => c.trim()));
  const head = rows.find((row) => row.includes('vertices') && row.includes('glPrimitives'));
  const row = head && rows.find((row) => row[head.indexOf('name')] === e.name && row !== head);
  const vertices = row ? Number(row[head.indexOf('vertices')].replace(/,/g, '')) : -1;
  const total = e.primitives.reduce((a, p) => a + p.positions.length / 3, 0);
  check(vertices === total, `gltf-transform inspect ${tag}: ${vertices} vertices = ${total}`);
}
console.log(`${passes} passed, ${failures} failed`);
process.exit(failures ? 1 : 0);
