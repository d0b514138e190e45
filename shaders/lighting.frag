#version 450 core
// Lighting pass: Blinn-Phong with the sun as a directional light and a 3×3 PCF shadow
// lookup, positions reconstructed from the 32-bit depth buffer; sky pixels (depth 0,
// reversed Z) take the HDRI radiance along the view ray. Output: linear HDR.
// Effects: the blurred SSAO scales the ambient term; the leaf translucency tau (G-buffer
// shading-normal alpha) times the translucency colour c_t (G-buffer transmittance) adds a
// shadowed back-lighting term; scattering is a later pass.
layout(binding = 0) uniform sampler2D u_depth;
layout(binding = 1) uniform sampler2D u_albedo;
layout(binding = 2) uniform sampler2D u_shading_normal;
layout(binding = 3) uniform sampler2DShadow u_shadow_map;
layout(binding = 4) uniform samplerCube u_sky;
layout(binding = 5) uniform sampler2D u_ao;   // blurred SSAO (read when u_ssao != 0)
layout(binding = 6) uniform sampler2D u_transmittance;  // translucency colour c_t

uniform mat4 u_world_from_clip;
uniform mat4 u_light_from_world;   // shadow map clip space (orthographic, depth 0..1)
uniform vec3 u_eye;
uniform vec3 u_sun_direction;      // unit, towards the sun
uniform vec3 u_sun_colour;
uniform float u_ambient;
uniform float u_specular_power;
uniform float u_shadow_bias;
uniform float u_shadow_texel;      // 1 / shadow map size
uniform float u_sky_strength;
uniform int u_shadows;             // 0 = no shadow map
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

float shadow_factor(vec3 world, vec3 n) {
  if (u_shadows == 0) return 0.0;
  // normal offset against acne on surfaces grazing the light
  vec4 l = u_light_from_world * vec4(world + n * (u_shadow_texel * 40.0), 1.0);
  vec3 c = l.xyz * vec3(0.5, 0.5, 1.0) + vec3(0.5, 0.5, 0.0);
  if (c.x <= 0.0 || c.x >= 1.0 || c.y <= 0.0 || c.y >= 1.0 || c.z >= 1.0) return 0.0;
  float lit = 0.0;
  for (int y = -1; y <= 1; ++y)
    for (int x = -1; x <= 1; ++x)
      lit += texture(u_shadow_map, vec3(c.xy + vec2(x, y) * u_shadow_texel, c.z - u_shadow_bias));
  return 1.0 - lit / 9.0;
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
  float s = shadow_factor(world, n);
  float ao = u_ssao != 0 ? texelFetch(u_ao, px, 0).r : 1.0;
  vec3 c = u_ambient * ao * albedo.rgb;
  // leaf translucency: beta sqrt(3/2pi) tau c_t c_S, attenuated by the shadow map seen from
  // the lit (back) side of the leaf; c_t from the material's translucency map (the albedo
  // for built-in textures)
  float tau = texelFetch(u_shading_normal, px, 0).a;
  if (u_translucency > 0.0 && tau > 0.0) {
    vec3 c_t = texelFetch(u_transmittance, px, 0).rgb;
    c += u_translucency * tau * (1.0 - shadow_factor(world, -n)) * u_sun_colour * c_t;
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
