#version 450 core
// Post pass: exposure tone mapping c = 1 - exp(-E·c_HDR), then gamma, for the preview.
layout(binding = 0) uniform sampler2D u_hdr;
uniform float u_exposure;
uniform float u_gamma;
out vec4 o_colour;
void main() {
  vec3 hdr = max(texelFetch(u_hdr, ivec2(gl_FragCoord.xy), 0).rgb, vec3(0.0));
  vec3 mapped = vec3(1.0) - exp(-u_exposure * hdr);
  o_colour = vec4(pow(mapped, vec3(1.0 / u_gamma)), 1.0);
}
