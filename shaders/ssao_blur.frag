#version 450 core
// SSAO blur: a u_size x u_size box (the 4x4 default cancels the 4x4 noise tile), offsets
// -size/2 .. size-1-size/2, clamped to the image. Sky texels (ao 1) are included.
layout(binding = 0) uniform sampler2D u_ao;
uniform int u_size;
out float o_ao;
void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  ivec2 hi = textureSize(u_ao, 0) - 1;
  int n = max(u_size, 1), lo = -n / 2;
  float sum = 0.0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x)
      sum += texelFetch(u_ao, clamp(px + ivec2(lo + x, lo + y), ivec2(0), hi), 0).r;
  o_ao = sum / float(n * n);
}
