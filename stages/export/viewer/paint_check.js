// The test-mode report's coverage figure, shared by viewer.js (one file) and tiles.js (a
// tileset): the fraction of the drawing buffer that is not the background colour, and a
// count of distinct colours (a frame of one flat colour is not a forest).
import * as THREE from 'three';

export function paintedFraction(renderer) {
  const gl = renderer.getContext();
  const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  const px = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
  const bg = new THREE.Color(0x9fc3e6).convertLinearToSRGB();
  const br = Math.round(bg.r * 255), bgG = Math.round(bg.g * 255), bb = Math.round(bg.b * 255);
  let painted = 0; const colors = new Set();
  for (let i = 0; i < px.length; i += 4) {
    if (Math.abs(px[i] - br) + Math.abs(px[i + 1] - bgG) + Math.abs(px[i + 2] - bb) > 12) painted++;
    if (i % 64 === 0) colors.add((px[i] >> 3) << 10 | (px[i + 1] >> 3) << 5 | (px[i + 2] >> 3));
  }
  return { painted: painted / (w * h), colors: colors.size };
}
