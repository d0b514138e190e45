// Walk through forest.glb: WASD + mouse look (pointer lock), terrain following, per-instance
// LOD choice from the file's MSFT_lod chains and MSFT_screencoverage hints.
// ?test=1 renders one frame from a fixed viewpoint and publishes window.__sylva for tests.
import * as THREE from 'three';
import { paintedFraction } from './paint_check.js';
import { makeStage } from './stage.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';
import { PointerLockControls } from 'three/addons/controls/PointerLockControls.js';

const params = new URLSearchParams(location.search);
const testMode = params.has('test');
const EYE_HEIGHT = 1.7, WALK_SPEED = 4.0, RUN_FACTOR = 3.0;

const { renderer, scene, camera } = makeStage(testMode, 1000);
scene.fog = new THREE.Fog(0x9fc3e6, 60, 260);

const hud = document.getElementById('hud');
const start = document.getElementById('start');

const draco = new DRACOLoader().setDecoderPath('/three/examples/jsm/libs/draco/gltf/');
const loader = new GLTFLoader().setDRACOLoader(draco).setMeshoptDecoder(MeshoptDecoder);

// ---- LOD chains ------------------------------------------------------------------------

// One chain per instanced group node with MSFT_lod: its LOD objects (each a Group of
// InstancedMesh, or one InstancedMesh), the instance matrices as loaded, the coverage hints.
const chains = [];

function instancedMeshesOf(obj) {
  const out = [];
  obj.traverse((o) => { if (o.isInstancedMesh) out.push(o); });
  return out;
}

async function setupLods(gltf) {
  const json = gltf.parser.json;
  const byNode = new Map();
  gltf.scene.traverse((o) => {
    const a = gltf.parser.associations.get(o);
    if (a && a.nodes !== undefined && !byNode.has(a.nodes)) byNode.set(a.nodes, o);
  });
  for (const [index, node] of (json.nodes || []).entries()) {
    const lod = node.extensions && node.extensions.MSFT_lod;
    const base = byNode.get(index);
    if (!lod || !base || !node.extensions.EXT_mesh_gpu_instancing) continue;
    const levels = [base];
    for (const id of lod.ids) {
      const obj = await gltf.parser.getDependency('node', id);
      base.parent.add(obj);
      levels.push(obj);
    }
    const meshes0 = instancedMeshesOf(base);
    if (!meshes0.length) continue;
    const count = meshes0[0].count;
    const matrices = meshes0[0].instanceMatrix.array.slice();
    meshes0[0].geometry.computeBoundingSphere();
    const coverage = (node.extras && node.extras.MSFT_screencoverage) || levels.map((_, i) => 0.25 / 2 ** i);
    chains.push({ levels: levels.map(instancedMeshesOf), count, matrices,
                  radius: meshes0[0].geometry.boundingSphere.radius, coverage });
  }
}

// Screen coverage of instance k ≈ projected bounding-sphere diameter / viewport height.
const tmpM = new THREE.Matrix4(), tmpP = new THREE.Vector3(), tmpS = new THREE.Vector3(), tmpQ = new THREE.Quaternion();
function updateLods() {
  const k = 1 / (2 * Math.tan(THREE.MathUtils.degToRad(camera.fov) / 2));
  const drawn = [];
  for (const c of chains) {
    const fill = c.levels.map(() => 0);
    for (let i = 0; i < c.count; ++i) {
      tmpM.fromArray(c.matrices, 16 * i);
      tmpM.decompose(tmpP, tmpQ, tmpS);
      const d = Math.max(tmpP.distanceTo(camera.position), 1e-3);
      const cov = (2 * c.radius * Math.max(tmpS.x, tmpS.y, tmpS.z) * k) / d;
      let level = c.levels.length - 1;
      for (let l = 0; l < c.levels.length; ++l) if (cov >= c.coverage[l]) { level = l; break; }
      for (const m of c.levels[level]) m.setMatrixAt(fill[level], tmpM);
      fill[level]++;
    }
    c.levels.forEach((meshes, l) => meshes.forEach((m) => { m.count = fill[l]; m.instanceMatrix.needsUpdate = true; }));
    drawn.push(fill);
  }
  return drawn;
}

// ---- terrain following -----------------------------------------------------------------

let terrain = [];
const ray = new THREE.Raycaster();
function groundHeight(x, z) {
  ray.set(new THREE.Vector3(x, 1e4, z), new THREE.Vector3(0, -1, 0));
  const hit = ray.intersectObjects(terrain, false)[0];
  return hit ? hit.point.y : 0;
}

// ---- controls --------------------------------------------------------------------------

const controls = new PointerLockControls(camera, renderer.domElement);
const keys = new Set();
addEventListener('keydown', (e) => keys.add(e.code));
addEventListener('keyup', (e) => keys.delete(e.code));
start.addEventListener('click', () => controls.lock());
controls.addEventListener('lock', () => { start.style.display = 'none'; });
controls.addEventListener('unlock', () => { start.style.display = 'flex'; start.textContent = 'click to walk (WASD, mouse, Shift to run)'; });
addEventListener('resize', () => {
  camera.aspect = innerWidth / innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(innerWidth, innerHeight);
});

function stats(gltf) {
  const inst = [];
  gltf.scene.traverse((o) => { if (o.isInstancedMesh) inst.push({ name: o.name, count: o.count }); });
  return { instancedMeshes: inst.length, instanceCounts: inst.map((m) => m.count),
           instancedNames: inst.map((m) => m.name),
           totalInstances: inst.reduce((a, m) => a + m.count, 0) };
}

loader.load('/forest.glb', async (gltf) => {
  scene.add(gltf.scene);
  const loaded = stats(gltf);
  const t = gltf.scene.getObjectByName('terrain');
  terrain = t ? [t] : [];
  if (terrain.length) terrain[0].traverse((o) => { if (o.isMesh) o.geometry.computeBoundingSphere(); });
  await setupLods(gltf);
  const box = new THREE.Box3().setFromObject(t || gltf.scene);
  const centre = box.getCenter(new THREE.Vector3());
  if (testMode) {
    // A raised view from the south-west edge, looking across the forest.
    const size = box.getSize(new THREE.Vector3());
    camera.position.set(box.min.x + 0.05 * size.x, 0, box.max.z - 0.05 * size.z);
    camera.position.y = groundHeight(camera.position.x, camera.position.z) + 0.12 * Math.max(size.x, size.z);
    camera.lookAt(centre.x, centre.y + 2, centre.z);
    const drawn = updateLods();
    renderer.render(scene, camera);
    const lodTotals = drawn.map((f) => f.reduce((a, b) => a + b, 0));
    window.__sylva = { ready: true, ...loaded, lodChains: chains.length, lodFill: drawn, lodTotals,
                       ...paintedFraction(renderer) };
    start.style.display = 'none';
    return;
  }
  camera.position.set(centre.x, groundHeight(centre.x, centre.z) + EYE_HEIGHT, centre.z);
  start.textContent = 'click to walk (WASD, mouse, Shift to run)';
  let last = performance.now(), lodClock = 0;
  renderer.setAnimationLoop((now) => {
    const dt = Math.min((now - last) / 1000, 0.1); last = now;
    const speed = WALK_SPEED * (keys.has('ShiftLeft') || keys.has('ShiftRight') ? RUN_FACTOR : 1) * dt;
    if (controls.isLocked) {
      controls.moveForward(((keys.has('KeyW') || keys.has('ArrowUp')) - (keys.has('KeyS') || keys.has('ArrowDown'))) * speed);
      controls.moveRight(((keys.has('KeyD') || keys.has('ArrowRight')) - (keys.has('KeyA') || keys.has('ArrowLeft'))) * speed);
    }
    camera.position.y = groundHeight(camera.position.x, camera.position.z) + EYE_HEIGHT;
    if ((lodClock -= dt) <= 0) {
      lodClock = 0.2;
      const drawn = updateLods();
      hud.textContent = `${loaded.totalInstances} instances in ${loaded.instancedMeshes} instanced meshes\n` +
        `LOD use per chain: ${drawn.map((f) => f.join('/')).join('  ')}\n` +
        `x ${camera.position.x.toFixed(1)}  z ${camera.position.z.toFixed(1)}`;
    }
    renderer.render(scene, camera);
  });
}, undefined, (err) => {
  start.textContent = 'could not load forest.glb: ' + err;
  window.__sylva = { ready: true, error: String(err) };
});
