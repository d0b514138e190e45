#version 450 core
// Scattering occlusion buffer: the lit HDR colour where the pixel is sky (depth 0, reversed
// Z), black elsewhere, each texel clamped to length s_max (scaled down, never up): the
// paper's per-sample brightness clamp, applied once per texel since the scattering samples
// are texel lookups.
layout(binding = 0) uniform sampler2D u_hdr;
layout(binding = 1) uniform sampler2D u_depth;
uniform float u_max_brightness;
out vec4 o_occlusion;
void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  vec3 c = texelFetch(u_depth, px, 0).r == 0.0 ? max(texelFetch(u_hdr, px, 0).rgb, vec3(0.0)) : vec3(0.0);
  float l = length(c);
  o_occlusion = vec4(l > u_max_brightness ? c * (u_max_brightness / l) : c, 1.0);
}
