#version 450 core
// Start-up: one face of the sky cube map from the equirectangular HDRI.
// The image centre (u = 0.5) looks along -z, u grows towards +x; the top row is +y.
layout(binding = 0) uniform sampler2D u_equirect;
uniform int u_face;   // GL order: +x, -x, +y, -y, +z, -z
uniform int u_size;
out vec4 o_colour;

const float kPi = 3.14159265358979;

void main() {
  vec2 st = gl_FragCoord.xy / float(u_size) * 2.0 - 1.0;
  float s = st.x, t = st.y;
  vec3 d;
  if (u_face == 0) d = vec3(1.0, -t, -s);
  else if (u_face == 1) d = vec3(-1.0, -t, s);
  else if (u_face == 2) d = vec3(s, 1.0, t);
  else if (u_face == 3) d = vec3(s, -1.0, -t);
  else if (u_face == 4) d = vec3(s, -t, 1.0);
  else d = vec3(-s, -t, -1.0);
  d = normalize(d);
  float u = 0.5 + atan(d.x, -d.z) / (2.0 * kPi);
  float v = 0.5 - asin(clamp(d.y, -1.0, 1.0)) / kPi;
  o_colour = vec4(textureLod(u_equirect, vec2(u, v), 0.0).rgb, 1.0);
}
