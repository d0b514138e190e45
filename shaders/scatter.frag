#version 450 core
// Volumetric light scattering (Mitchell 2007, GPU Gems 3 ch. 13) as a post pass on the
// lit HDR image, over the occlusion buffer (occlusion.frag: sky colour clamped to s_max,
// black elsewhere; black border outside the image). Each pixel sums its own texel and N
// samples on the segment towards the projected sun, delta = (x - sun) / (N rho) with the
// segment at most one image diagonal long, weighted d^i, times the exposure, added to the
// pixel. The caller skips this pass when the sun is
// behind the camera (clip w <= 0).
layout(binding = 0) uniform sampler2D u_hdr;
layout(binding = 1) uniform sampler2D u_occlusion;  // nearest, clamp to a black border
uniform vec2 u_sun;          // projected sun in pixels (may lie outside the image)
uniform int u_samples;
uniform float u_density;
uniform float u_decay;
uniform float u_exposure;
out vec4 o_hdr;

void main() {
  vec2 x = gl_FragCoord.xy;
  vec2 size = vec2(textureSize(u_occlusion, 0));
  vec2 inv = 1.0 / size;
  vec3 base = texelFetch(u_hdr, ivec2(x), 0).rgb;
  // The march covers at most one image diagonal towards the sun: beyond the image the
  // occlusion buffer is black, and a sun far outside it (low or high in the sky, beside
  // the view) would otherwise space the samples tens of pixels apart, which draws ghost
  // copies of every sky gap (bands) instead of shafts.
  vec2 ray = x - u_sun;
  float reach = length(size);
  if (dot(ray, ray) > reach * reach) ray *= reach / length(ray);
  vec2 delta = ray / (float(u_samples) * u_density);
  // sample positions snapped to texel centres (texelFetch-equivalent lookups)
  vec3 sum = texelFetch(u_occlusion, ivec2(x), 0).rgb;
  float weight = 1.0;
  for (int i = 0; i < u_samples; ++i) {
    vec2 p = floor(x - float(i + 1) * delta) + 0.5;
    sum += weight * textureLod(u_occlusion, p * inv, 0.0).rgb;
    weight *= u_decay;
  }
  o_hdr = vec4(base + u_exposure * sum, 1.0);
}
