// The page set-up shared by viewer.js (one file) and tiles.js (a tileset): the WebGL
// renderer (test mode: no antialiasing, a readable drawing buffer, pixel ratio 1), the sky
// colour, a 60° camera reaching `far` metres, and the same sky-and-sun lighting, so that the
// two pages show a forest alike.
import * as THREE from 'three';

export function makeStage(testMode, far) {
  const renderer = new THREE.WebGLRenderer({ antialias: !testMode, preserveDrawingBuffer: testMode });
  renderer.setPixelRatio(testMode ? 1 : window.devicePixelRatio);
  renderer.setSize(window.innerWidth, window.innerHeight);
  renderer.outputColorSpace = THREE.SRGBColorSpace;
  document.body.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x9fc3e6);
  const camera = new THREE.PerspectiveCamera(60, window.innerWidth / window.innerHeight, 0.1, far);
  scene.add(new THREE.HemisphereLight(0xdfefff, 0x4a5a30, 1.4));
  const sun = new THREE.DirectionalLight(0xfff2dd, 2.2);
  sun.position.set(40, 80, 30);
  scene.add(sun);
  return { renderer, scene, camera };
}
