#version 450 core
// Shadow pre-pass: depth only; alpha-tested foliage casts leaf-shaped shadows.
in vec3 v_normal;
in vec4 v_tangent;
in vec2 v_uv;
flat in uint v_instance_id;

layout(binding = 0) uniform sampler2DArray u_albedo_maps;
uniform int u_layer;
// Material flags, a compile-time constant per program variant (passes.h MaterialPrograms):
// 1 alpha test, 8 texture. Opaque variants contain no discard, so their depth is written early.

void main() {
#if (SYLVA_MATERIAL_FLAGS & 9) == 9
  // The nearest mip level only (one bilinear lookup where trilinear filtering reads two
  // levels): the cascades are re-rendered every frame the view moves, and llvmpipe's cost
  // there is these lookups, one per layer of leaves over each texel.
  vec3 uvl = vec3(v_uv, float(u_layer));
  float level = floor(textureQueryLod(u_albedo_maps, v_uv).x + 0.5);
  if (textureLod(u_albedo_maps, uvl, level).a < 0.5) discard;
#endif
}
