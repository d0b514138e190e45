#version 450 core
// Geometry and shadow passes: one vertex of a pooled mesh, placed by its instance.
// Instance transforms are similarity transforms (rotation, uniform scale, translation),
// so mat3(world_from_object) maps normals correctly up to length.
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec4 a_tangent;  // xyz, w = handedness
layout(location = 3) in vec2 a_uv;
layout(location = 4) in mat4 i_world_from_object;  // locations 4..7
layout(location = 8) in uint i_instance_id;

uniform mat4 u_clip_from_world;

out vec3 v_normal;
out vec4 v_tangent;
out vec2 v_uv;
flat out uint v_instance_id;
#if (SYLVA_MATERIAL_FLAGS & 32) != 0
out vec3 v_world;  // ground tint (terrain variants only)
#endif

void main() {
  vec4 world = i_world_from_object * vec4(a_position, 1.0);
  mat3 m = mat3(i_world_from_object);
  v_normal = m * a_normal;
  v_tangent = vec4(m * a_tangent.xyz, a_tangent.w);
  v_uv = a_uv;
  v_instance_id = i_instance_id;
#if (SYLVA_MATERIAL_FLAGS & 32) != 0
  v_world = world.xyz;
#endif
  gl_Position = u_clip_from_world * world;
}
