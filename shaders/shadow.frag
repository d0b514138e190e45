#version 450 core
// Shadow pre-pass: depth only; alpha-tested foliage casts leaf-shaped shadows.
in vec3 v_normal;
in vec4 v_tangent;
in vec2 v_uv;
flat in uint v_instance_id;

layout(binding = 0) uniform sampler2DArray u_albedo_maps;
uniform int u_layer;
uniform int u_flags;  // 1 alpha test, 8 texture

void main() {
  if ((u_flags & 9) == 9 && texture(u_albedo_maps, vec3(v_uv, float(u_layer))).a < 0.5) discard;
}
