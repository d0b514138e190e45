#version 450 core
// SSAO (LearnOpenGL-style, in world space): a normal-oriented hemisphere kernel of
// u_kernel_size samples (uniform block sized kMaxSsaoKernel = 128, never read past it),
// rotated per pixel by a tiled 4x4 noise angle. A sample counts as occluded when the scene
// seen through it is nearer to the camera than the sample by more than u_bias, weighted by
// the range check smoothstep(0, 1, radius / |depth difference|). Output: 1 - occlusion.
layout(binding = 0) uniform sampler2D u_depth;     // linear filtering (GBuffer)
layout(binding = 1) uniform sampler2D u_normal;   // world-space surface normal
layout(binding = 2) uniform sampler2D u_noise;    // 4x4, rg = (cos, sin) of a rotation
layout(std140, binding = 0) uniform SsaoKernel { vec4 u_kernel[128]; };

uniform int u_kernel_size;
uniform float u_radius;
uniform float u_bias;
uniform mat4 u_world_from_clip;
uniform mat4 u_clip_from_world;
uniform vec2 u_viewport;

out float o_ao;

vec3 world_at(vec2 ndc, float depth) {
  vec4 p = u_world_from_clip * vec4(ndc, depth, 1.0);
  return p.xyz / p.w;
}

void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  float depth = texelFetch(u_depth, px, 0).r;
  if (depth == 0.0) { o_ao = 1.0; return; }
  vec2 ndc = gl_FragCoord.xy / u_viewport * 2.0 - 1.0;
  vec3 p = world_at(ndc, depth);
  float w0 = (u_clip_from_world * vec4(p, 1.0)).w;
  vec3 n = normalize(texelFetch(u_normal, px, 0).xyz);
  vec3 a = abs(n.y) < 0.99 ? vec3(0, 1, 0) : vec3(1, 0, 0);
  vec3 t0 = normalize(cross(a, n));
  vec3 b0 = cross(n, t0);
  vec2 r = texelFetch(u_noise, px & 3, 0).rg;
  vec3 t = r.x * t0 + r.y * b0;
  vec3 b = cross(n, t);
  mat3 tbn = mat3(t, b, n);
  int count = clamp(u_kernel_size, 0, 128);
  float occlusion = 0.0;
  for (int i = 0; i < count; ++i) {
    vec3 s = p + tbn * u_kernel[i].xyz * u_radius;
    vec4 c = u_clip_from_world * vec4(s, 1.0);
    if (c.w <= 0.0) continue;
    vec2 sn = c.xy / c.w;
    // only where bilinear depth is defined (between the outermost pixel centres)
    vec2 sp = (sn * 0.5 + 0.5) * u_viewport;
    if (any(lessThan(sp, vec2(0.5))) || any(greaterThan(sp, u_viewport - 0.5))) continue;
    // bilinear depth: NDC depth is affine in screen space on a plane, so a sample just
    // above a flat surface is not "occluded" by pixel quantisation at grazing angles
    float d = texture(u_depth, sn * 0.5 + 0.5).r;
    if (d == 0.0) continue;  // sky
    float ws = (u_clip_from_world * vec4(world_at(sn, d), 1.0)).w;
    float range = smoothstep(0.0, 1.0, u_radius / max(abs(w0 - ws), 1e-6));
    occlusion += (ws <= c.w - u_bias ? 1.0 : 0.0) * range;
  }
  o_ao = count > 0 ? 1.0 - occlusion / float(count) : 1.0;
}
