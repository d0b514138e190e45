// Fly over a 3D Tiles export (tileset.json + meshes.bin + tiles/) with 3d-tiles-renderer:
// the renderer loads and refines tiles by screen-space error as the camera moves.
// Mouse: drag to orbit, wheel to zoom (OrbitControls). ?test=1&view=far|near renders from a
// fixed viewpoint once every needed tile is loaded and publishes window.__sylva for tests.
import * as THREE from 'three';
import { paintedFraction } from './paint_check.js';
import { makeStage } from './stage.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { TilesRenderer } from '3d-tiles-renderer';

const params = new URLSearchParams(location.search);
const testMode = params.has('test');
const view = params.get('view') || 'far';

// Every tile references the shared mesh library (meshes.bin): fetch it once.
THREE.Cache.enabled = true;

const { renderer, scene, camera } = makeStage(testMode, 20000);
const hud = document.getElementById('hud');

const tiles = new TilesRenderer('/tileset/tileset.json');
const loader = new GLTFLoader(tiles.manager);
loader.setDRACOLoader(new DRACOLoader().setDecoderPath('/three/examples/jsm/libs/draco/gltf/'));
loader.setMeshoptDecoder(MeshoptDecoder);
tiles.manager.addHandler(/\.(gltf|glb)$/g, loader);
// the tileset is z-up (3D Tiles); three.js is y-up
tiles.group.rotation.x = -Math.PI / 2;
scene.add(tiles.group);
// Tiles of a forest are large (each decodes the LOD meshes it places); the default cache
// (0.4 GB) would refuse the leaves near the camera.
tiles.lruCache.maxBytesSize = 3e9;
tiles.lruCache.minBytesSize = 2e9;
tiles.setCamera(camera);
tiles.setResolutionFromRenderer(camera, renderer);

const controls = new OrbitControls(camera, renderer.domElement);
addEventListener('resize', () => {
  camera.aspect = innerWidth / innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(innerWidth, innerHeight);
  tiles.setResolutionFromRenderer(camera, renderer);
});

// The root box in three.js coordinates (y-up): centre and half sizes.
function rootFrame(json) {
  const b = json.root.boundingVolume.box;
  return { centre: new THREE.Vector3(b[0], b[2], -b[1]), half: new THREE.Vector3(b[3], b[11], b[7]) };
}

// The near view stands at the south-west quarter, a few metres above the ground there, looking
// north-east across the forest. The ground's height is not in the tileset: the camera first
// looks straight down from 150 m above the box at that spot (phase 'probe'), and once those
// tiles are in, a ray down through their terrain (the lowest surface it meets; trees are
// instanced meshes and skipped) gives it.
let phase = view === 'near' ? 'probe' : 'shot';
let ground = null;  // found by the probe (null: none, the box's floor is used)
function nearSpot(frame) {
  const { centre, half } = frame;
  return { x: centre.x - 0.5 * half.x, z: centre.z + 0.5 * half.z,
           tx: centre.x + 0.2 * half.x, tz: centre.z - 0.2 * half.z };
}
function groundBelow(x, z, top) {
  scene.updateMatrixWorld(true);  // tests have not rendered yet: the tiles' matrices are stale
  const meshes = [];
  tiles.group.traverse((o) => { if (o.isMesh && !o.isInstancedMesh) meshes.push(o); });
  const ray = new THREE.Raycaster(new THREE.Vector3(x, top, z), new THREE.Vector3(0, -1, 0));
  const hits = ray.intersectObjects(meshes, false);
  return hits.length ? hits[hits.length - 1].point.y : null;
}
function placeNear(frame, ground) {
  const s = nearSpot(frame);
  camera.position.set(s.x, ground + 6, s.z);
  camera.lookAt(s.tx, ground + 3, s.tz);
}

function place(frame) {
  const { centre, half } = frame;
  const w = Math.max(half.x, half.z);
  if (view === 'near') {
    const s = nearSpot(frame);
    camera.position.set(s.x, centre.y + half.y + 150, s.z);
    camera.lookAt(s.x, centre.y - half.y, s.z - 1e-3);
  } else {
    // above the south edge, about 1.4 widths from the root box (the root is not refined)
    camera.position.set(centre.x, centre.y + half.y + 2 * w, centre.z + half.z + 2 * w);
    camera.lookAt(centre);
  }
  controls.target.copy(camera.position).add(camera.getWorldDirection(new THREE.Vector3()).multiplyScalar(10));
}

function counts() {
  let meshes = 0, triangles = 0, instances = 0;
  for (const tile of tiles.visibleTiles) {
    const obj = tile.engineData && tile.engineData.scene;
    if (!obj) continue;
    obj.traverse((o) => {
      if (!o.isMesh || !o.geometry) return;
      const n = o.geometry.index ? o.geometry.index.count / 3 : o.geometry.attributes.position.count / 3;
      const k = o.isInstancedMesh ? o.count : 1;
      meshes++; triangles += n * k; instances += o.isInstancedMesh ? k : 0;
    });
  }
  return { visibleTiles: tiles.visibleTiles.size, meshes, triangles, instances };
}

let frame = null, settled = 0, frames = 0, failedTiles = 0;
tiles.addEventListener('load-error', () => { failedTiles++; });
tiles.addEventListener('load-root-tileset', (e) => {
  if (frame || !e.tileset || !e.tileset.root) return;
  frame = rootFrame(e.tileset);
  place(frame);
});
renderer.setAnimationLoop(() => {
  if (!testMode) controls.update();
  camera.updateMatrixWorld();
  tiles.update();
  // tests render once, when every tile is in (software GL draws millions of triangles slowly)
  if (!testMode) renderer.render(scene, camera);
  const s = tiles.stats;
  const busy = s.queued + s.downloading + s.parsing;
  hud.textContent = `tiles: ${tiles.visibleTiles.size} visible, ${busy} loading`;
  if (!frame || window.__sylva) return;
  frames++;
  settled = busy === 0 && tiles.visibleTiles.size > 0 ? settled + 1 : 0;
  if (phase === 'probe' && (settled >= 60 || frames > 3000)) {
    const g = groundBelow(camera.position.x, camera.position.z, camera.position.y);
    ground = g;
    placeNear(frame, g === null ? frame.centre.y - frame.half.y : g);
    controls.target.copy(camera.position).add(camera.getWorldDirection(new THREE.Vector3()).multiplyScalar(10));
    phase = 'shot', settled = 0, frames = 0;
    return;
  }
  if (!testMode) return;
  if (settled >= 60 || frames > 3000) {
    renderer.render(scene, camera);
    window.__sylva = { ready: true, view, settled: settled >= 60, failedTiles, frames, ground,
                       ...counts(), loadedTiles: s.loaded, ...paintedFraction(renderer) };
    renderer.setAnimationLoop(null);
  }
});
