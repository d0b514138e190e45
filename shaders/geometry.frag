#version 450 core
// Geometry pass: fills the G-buffer.
//   0 albedo (RGBA8): rgb albedo, a specular strength
//   1 shading normal (RGBA16F): world space, normal-mapped; a = leaf translucency tau.
//     Without normal maps it equals the surface normal, and the pass leaves it out
//     (GeometryPass::run): the lighting reads the surface normal in its place
//   2 surface normal (RGBA16F): world space, interpolated mesh normal (ground truth);
//     a = tau as well (read back as RGB only)
//   3 ids (RG32UI): x = semantic class (bits 0-7) | translucency colour c_t of a
//     translucent surface as 8-bit unorm r, g, b (bits 8-31, 0 elsewhere); y = instance id
// Each render target costs llvmpipe about 6 % of the geometry pass (1 ha low frame), so
// nothing has a target of its own that fits in the free bits of another: c_t shares the
// class word (with the 8-bit quantisation of the RGBA8 target it replaced).
// Two-sided surfaces (leaves, billboards) negate the normal on back faces; alpha-tested
// foliage discards texels with coverage < 0.5. Depth is the 32-bit float depth buffer
// (reversed Z), from which positions are reconstructed later.
in vec3 v_normal;
in vec4 v_tangent;
in vec2 v_uv;
flat in uint v_instance_id;

layout(binding = 0) uniform sampler2DArray u_albedo_maps;
layout(binding = 1) uniform sampler2DArray u_normal_maps;
layout(binding = 2) uniform sampler2DArray u_translucency_maps;  // sRGB colour c_t
layout(binding = 3) uniform sampler2DArray u_hl2_maps;           // HL2 basis coefficients

uniform vec3 u_albedo;
uniform float u_specular;
uniform uint u_class;
uniform int u_layer;
// Material flags: 1 alpha test, 2 two-sided, 4 normal map, 8 texture, 16 translucent,
// 32 ground tint (terrain). A
// compile-time constant per program variant (passes.h MaterialPrograms), so the branches
// below fold away; with the translucency effect off, translucent materials use the variant
// without flag 16 (tau = 0).
const int kFlags = SYLVA_MATERIAL_FLAGS;
uniform vec3 u_sun_direction;  // unit, towards the sun
#if (SYLVA_MATERIAL_FLAGS & 32) != 0
// Ground tint (passes.h GroundTint): terrain beyond the drawn ground cover takes its colour.
in vec3 v_world;
uniform vec3 u_eye;
uniform vec3 u_tint_colour;  // linear
uniform vec3 u_tint_ramp;    // start, end (m from the eye), strength
uniform vec4 u_tint_edge;    // terrain square: min x, min z, max x, max z
#endif

layout(location = 0) out vec4 o_albedo;
layout(location = 1) out vec4 o_shading_normal;
layout(location = 2) out vec4 o_surface_normal;
layout(location = 3) out uvec2 o_ids;

void main() {
  const vec3 uvl = vec3(v_uv, float(u_layer));
  vec4 tex = vec4(1.0);
  if ((kFlags & 8) != 0) tex = texture(u_albedo_maps, uvl);
#if (SYLVA_MATERIAL_FLAGS & 1) != 0
  if (tex.a < 0.5) discard;  // only alpha-tested variants contain a discard (early depth)
#endif
  vec3 n = normalize(v_normal);
  if ((kFlags & 2) != 0 && !gl_FrontFacing) n = -n;
  vec3 shading = n;
  vec3 t = v_tangent.xyz - n * dot(n, v_tangent.xyz);
  bool has_tangent = dot(t, t) > 1e-12;
  t = has_tangent ? normalize(t) : normalize(cross(abs(n.y) < 0.99 ? vec3(0, 1, 0) : vec3(1, 0, 0), n));
  vec3 b = cross(n, t) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
  // Leaf translucency (Habel et al. 2007): tau = sum_i hl_i (l_TS . H_i), with the HL2
  // basis pointing into the back hemisphere of the viewed side (n faces the viewer here),
  // so tau > 0 only when the sun is behind the visible side.
  float tau = 0.0;
  vec3 c_t = vec3(0.0);
  if ((kFlags & 16) != 0) {
    vec3 l = vec3(dot(u_sun_direction, t), dot(u_sun_direction, b), dot(u_sun_direction, n));
    const vec3 h1 = vec3(-0.40824829, -0.70710678, -0.57735027);
    const vec3 h2 = vec3(-0.40824829, 0.70710678, -0.57735027);
    const vec3 h3 = vec3(0.81649658, 0.0, -0.57735027);
    vec3 hl = (kFlags & 8) != 0 ? texture(u_hl2_maps, uvl).rgb : vec3(0.5);
    tau = max(hl.x * dot(l, h1) + hl.y * dot(l, h2) + hl.z * dot(l, h3), 0.0);
    c_t = u_albedo * ((kFlags & 8) != 0 ? texture(u_translucency_maps, uvl).rgb : vec3(1.0));
  }
  if ((kFlags & 4) != 0) {
    if (has_tangent) {
      vec3 tn = texture(u_normal_maps, uvl).xyz * 2.0 - 1.0;
      shading = normalize(mat3(t, b, n) * tn);
    }
  }
  vec3 albedo = u_albedo * tex.rgb;
#if (SYLVA_MATERIAL_FLAGS & 32) != 0
  float w = u_tint_ramp.z * smoothstep(u_tint_ramp.x, u_tint_ramp.y, distance(v_world, u_eye));
  // beyond the terrain's edge (the apron): no cover drawn anywhere, the full tint after 4 m
  vec2 beyond = max(max(u_tint_edge.xy - v_world.xz, v_world.xz - u_tint_edge.zw), vec2(0.0));
  w = max(w, u_tint_ramp.z * smoothstep(0.0, 4.0, length(beyond)));
  albedo = mix(albedo, u_tint_colour, w);
#endif
  o_albedo = vec4(albedo, u_specular);
  o_shading_normal = vec4(shading, tau);
  o_surface_normal = vec4(n, tau);
  o_ids = uvec2(u_class | (packUnorm4x8(vec4(c_t, 0.0)) << 8u), v_instance_id);
}
