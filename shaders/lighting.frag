#version 450 core
// Lighting pass: Blinn-Phong with the sun as a directional light and 3×3 PCF shadows from
// the cascade that the view depth falls in (renderer.h fit_cascades), positions
// reconstructed from the 32-bit depth buffer; sky pixels (depth 0, reversed Z) take the HDRI
// radiance along the view ray. Output: linear HDR.
// Effects: the blurred SSAO scales the ambient term; the leaf translucency tau (G-buffer
// shading-normal alpha) times the translucency colour c_t (G-buffer ids, bits 8-31) adds a
// shadowed back-lighting term; scattering is a later pass.
layout(binding = 0) uniform sampler2D u_depth;
layout(binding = 1) uniform sampler2D u_albedo;
// the shading normal (the surface normal without normal maps); a = tau
layout(binding = 2) uniform sampler2D u_shading_normal;
layout(binding = 3) uniform sampler2DArrayShadow u_shadow_map;  // a layer per cascade
layout(binding = 4) uniform samplerCube u_sky;
layout(binding = 5) uniform sampler2D u_ao;   // blurred SSAO (read when u_ssao != 0)
layout(binding = 6) uniform usampler2D u_ids;  // x bits 8-31: translucency colour c_t

uniform mat4 u_world_from_clip;
// Shadow cascades (renderer.h ShadowCascade), kMaxShadowCascades = 4 slots, u_cascades used
// (0 = no shadows): light box (orthographic, depth 0 towards the sun .. 1) and (far view
// depth m, world texel m, depth bias in the cascade's depth units, 0).
const int kMaxCascades = 4;
const float kCascadeBlend = 0.1;  // renderer.h: the last tenth of a cascade blends into the next
const float kShadowFade = 0.1;    // the last tenth of shadow_distance fades to unshadowed
uniform int u_cascades;
uniform mat4 u_light_from_world[kMaxCascades];
uniform vec4 u_cascade[kMaxCascades];
uniform vec3 u_view_forward;       // unit optical axis: planar view depth = dot(p - eye, it)
uniform float u_near;              // view depth where cascade 0 starts
uniform float u_shadow_distance;   // view depth where the last ends
uniform vec3 u_eye;
uniform vec3 u_sun_direction;      // unit, towards the sun
uniform vec3 u_sun_colour;
uniform float u_ambient;
uniform float u_specular_power;
uniform float u_shadow_texel;      // 1 / shadow map size
uniform float u_sky_strength;
uniform vec2 u_viewport;
uniform int u_ssao;                // 1: ambient term alpha * L_ao * c_d
uniform float u_translucency;      // beta * sqrt(3 / (2 pi)); 0 = off
uniform vec4 u_terrain_edge;       // terrain square: min x, min z, max x, max z
uniform float u_terrain_haze;      // metres past its edge to fade into the sky; 0 = off

out vec4 o_hdr;

vec3 world_at(vec2 ndc, float depth) {
  vec4 p = u_world_from_clip * vec4(ndc, depth, 1.0);
  return p.xyz / p.w;
}

// The cascade a surface point's view depth falls in, once per pixel for both sides of a leaf
// (3×3 PCF of each side in shadow_at). Over the last kCascadeBlend of a cascade's range a
// growing share of the pixels (a fixed interleaved gradient noise, Jimenez 2014) takes the
// next cascade instead, so the border is no line, with one PCF per side where mixing two
// cascades would double the lookups (llvmpipe runs both sides of a branch). Shadows fade out
// over the last kShadowFade of shadow_distance (strength 0 beyond it).
struct ShadowLookup {
  vec3 centre;    // light-box position of the point (xy -1..1, depth 0..1)
  vec3 offset;    // light-box shift of the normal offset (1.5 texels along n)
  float layer;    // cascade
  float bias;     // depth bias (the cascade's depth units)
  float strength; // 1 inside the cascades, fading to 0 at shadow_distance
};

ShadowLookup shadow_lookup(vec3 world, vec3 n) {
  ShadowLookup q;
  q.strength = 0.0;
  q.centre = vec3(2.0);
  q.offset = vec3(0.0);
  q.layer = 0.0;
  q.bias = 0.0;
  if (u_cascades == 0) return q;
  float z = dot(world - u_eye, u_view_forward);
  int k = 0;
  for (int i = 0; i < u_cascades - 1; ++i) k += z > u_cascade[i].x ? 1 : 0;
  float start = k == 0 ? u_near : u_cascade[k - 1].x;
  float band = kCascadeBlend * (u_cascade[k].x - start);
  float t = (z - (u_cascade[k].x - band)) / band;
  float noise = fract(52.9829189 * fract(dot(gl_FragCoord.xy, vec2(0.06711056, 0.00583715))));
  if (k + 1 < u_cascades && t > noise) k += 1;
  mat4 m = u_light_from_world[k];
  q.centre = (m * vec4(world, 1.0)).xyz;
  q.offset = mat3(m) * n * (1.5 * u_cascade[k].y);
  q.layer = float(k);
  q.bias = u_cascade[k].z;
  q.strength = 1.0 - smoothstep((1.0 - kShadowFade) * u_shadow_distance, u_shadow_distance, z);
  return q;
}

// Shadow (0 lit .. 1 shadowed) of the side the normal offset `side` (+1 front, -1 back) faces.
float shadow_at(ShadowLookup q, float side) {
  vec3 l = q.centre + side * q.offset;
  vec3 c = l * vec3(0.5, 0.5, 1.0) + vec3(0.5, 0.5, 0.0);
  if (q.strength <= 0.0 || c.x <= 0.0 || c.x >= 1.0 || c.y <= 0.0 || c.y >= 1.0 || c.z >= 1.0)
    return 0.0;
  float ref = c.z - q.bias;
  float lit = 0.0;
  for (int y = -1; y <= 1; ++y)
    for (int x = -1; x <= 1; ++x)
      lit += texture(u_shadow_map, vec4(c.xy + vec2(x, y) * u_shadow_texel, q.layer, ref));
  return q.strength * (1.0 - lit / 9.0);
}

void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  vec2 ndc = gl_FragCoord.xy / u_viewport * 2.0 - 1.0;
  float depth = texelFetch(u_depth, px, 0).r;
  if (depth == 0.0) {
    vec3 dir = normalize(world_at(ndc, 0.5) - u_eye);
    o_hdr = vec4(texture(u_sky, dir).rgb * u_sky_strength, 1.0);
    return;
  }
  vec3 world = world_at(ndc, depth);
  vec4 albedo = texelFetch(u_albedo, px, 0);
  vec3 n = normalize(texelFetch(u_shading_normal, px, 0).xyz);
  vec3 v = normalize(u_eye - world);
  vec3 l = u_sun_direction;
  vec3 h = normalize(l + v);
  ShadowLookup shadow = shadow_lookup(world, n);
  float s = shadow_at(shadow, 1.0);
  float ao = u_ssao != 0 ? texelFetch(u_ao, px, 0).r : 1.0;
  vec3 c = u_ambient * ao * albedo.rgb;
  // leaf translucency: beta sqrt(3/2pi) tau c_t c_S, attenuated by the shadow map seen from
  // the lit (back) side of the leaf; c_t from the material's translucency map (the albedo
  // for built-in textures)
  float tau = texelFetch(u_shading_normal, px, 0).a;
  if (u_translucency > 0.0 && tau > 0.0) {
    vec3 c_t = unpackUnorm4x8(texelFetch(u_ids, px, 0).x >> 8u).rgb;
    c += u_translucency * tau * (1.0 - shadow_at(shadow, -1.0)) * u_sun_colour * c_t;
  }
  c += (1.0 - s) * max(dot(n, l), 0.0) * u_sun_colour * albedo.rgb;
  c += (1.0 - s) * pow(max(dot(n, h), 0.0), u_specular_power) * u_sun_colour * albedo.a;
  // Past the terrain's edge (the apron) the ground fades into the sky map along the view
  // ray, so that the horizon is the HDRI's own distant landscape, not a flat band of ground.
  vec2 beyond = max(max(u_terrain_edge.xy - world.xz, world.xz - u_terrain_edge.zw), vec2(0.0));
  if (u_terrain_haze > 0.0 && (beyond.x > 0.0 || beyond.y > 0.0)) {
    vec3 sky = texture(u_sky, normalize(world - u_eye)).rgb * u_sky_strength;
    c = mix(c, sky, smoothstep(0.0, u_terrain_haze, length(beyond)));
  }
  o_hdr = vec4(c, 1.0);
}
