#pragma once
// A tiny orthographic software rasteriser for looking at tree meshes in tests: side view
// (x right, y up, looking along −z), z-buffered, Lambert-shaded, one colour per material.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "pipeline/formats/mesh_glb.h"

namespace sylva::mesh::test {

struct Image {
  int w = 0, h = 0;
  std::vector<uint8_t> rgb;
  std::vector<float> depth;
  Image(int w_, int h_) : w(w_), h(h_), rgb(static_cast<size_t>(w_ * h_ * 3), 255),
                          depth(static_cast<size_t>(w_ * h_), -std::numeric_limits<float>::infinity()) {}
  void blit(const Image& o, int x0, int y0) {
    for (int y = 0; y < o.h; ++y)
      for (int x = 0; x < o.w; ++x)
        for (int c = 0; c < 3; ++c)
          rgb[static_cast<size_t>(((y0 + y) * w + x0 + x) * 3 + c)] =
              o.rgb[static_cast<size_t>((y * o.w + x) * 3 + c)];
  }
};

struct Bounds {
  glm::vec3 lo{std::numeric_limits<float>::infinity()}, hi{-std::numeric_limits<float>::infinity()};
};

inline Bounds bounds(const Mesh& m) {
  Bounds b;
  for (const auto& p : m.primitives)
    for (const auto& v : p.positions) b.lo = glm::min(b.lo, v), b.hi = glm::max(b.hi, v);
  return b;
}

// Renders `m` into a w×h image: `metres_per_pixel` scale, the model's base centre at the
// bottom centre (5 % margin).
inline Image render_side(const Mesh& m, int w, int h, float metres_per_pixel) {
  Image img(w, h);
  const glm::vec3 light = glm::normalize(glm::vec3(0.4f, 0.7f, 0.6f));
  const float cx = static_cast<float>(w) / 2, base = static_cast<float>(h) * 0.95f;
  for (const auto& p : m.primitives) {
    glm::vec3 col = p.material == "bark" ? glm::vec3(0.45f, 0.32f, 0.22f)
                    : p.material == "needle" ? glm::vec3(0.12f, 0.38f, 0.16f)
                                             : glm::vec3(0.30f, 0.58f, 0.20f);
    for (size_t t = 0; t + 2 < p.indices.size(); t += 3) {
      glm::vec3 v[3];
      glm::vec2 s[3];
      for (int k = 0; k < 3; ++k) {
        v[k] = p.positions[p.indices[t + static_cast<size_t>(k)]];
        s[k] = {cx + v[k].x / metres_per_pixel, base - v[k].y / metres_per_pixel};
      }
      glm::vec3 n = glm::cross(v[1] - v[0], v[2] - v[0]);
      float len = glm::length(n);
      if (!(len > 0)) continue;
      n /= len;
      float shade = 0.35f + 0.65f * std::abs(glm::dot(n, light));
      glm::vec3 c = col * shade;
      int x0 = std::max(0, static_cast<int>(std::floor(std::min({s[0].x, s[1].x, s[2].x}))));
      int x1 = std::min(w - 1, static_cast<int>(std::ceil(std::max({s[0].x, s[1].x, s[2].x}))));
      int y0 = std::max(0, static_cast<int>(std::floor(std::min({s[0].y, s[1].y, s[2].y}))));
      int y1 = std::min(h - 1, static_cast<int>(std::ceil(std::max({s[0].y, s[1].y, s[2].y}))));
      float area = (s[1].x - s[0].x) * (s[2].y - s[0].y) - (s[2].x - s[0].x) * (s[1].y - s[0].y);
      if (std::abs(area) < 1e-12f) {
        // Sub-pixel triangle: plot its first vertex so thin twigs stay visible.
        int px = static_cast<int>(s[0].x), py = static_cast<int>(s[0].y);
        if (px >= 0 && px < w && py >= 0 && py < h) {
          size_t i = static_cast<size_t>(py * w + px);
          if (v[0].z > img.depth[i]) {
            img.depth[i] = v[0].z;
            for (int k = 0; k < 3; ++k) img.rgb[i * 3 + static_cast<size_t>(k)] = static_cast<uint8_t>(255 * c[k]);
          }
        }
        continue;
      }
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          float px = static_cast<float>(x) + 0.5f, py = static_cast<float>(y) + 0.5f;
          float w0 = ((s[1].x - px) * (s[2].y - py) - (s[2].x - px) * (s[1].y - py)) / area;
          float w1 = ((s[2].x - px) * (s[0].y - py) - (s[0].x - px) * (s[2].y - py)) / area;
          float w2 = 1 - w0 - w1;
          if (w0 < 0 || w1 < 0 || w2 < 0) continue;
          float z = w0 * v[0].z + w1 * v[1].z + w2 * v[2].z;
          size_t i = static_cast<size_t>(y * w + x);
          if (z <= img.depth[i]) continue;
          img.depth[i] = z;
          for (int k = 0; k < 3; ++k) img.rgb[i * 3 + static_cast<size_t>(k)] = static_cast<uint8_t>(255 * c[k]);
        }
    }
  }
  return img;
}

// Fraction of non-background pixels in each row band (for shape tests).
inline std::vector<int> row_widths(const Image& img) {
  std::vector<int> out(static_cast<size_t>(img.h), 0);
  for (int y = 0; y < img.h; ++y) {
    int lo = img.w, hi = -1;
    for (int x = 0; x < img.w; ++x)
      if (std::isfinite(img.depth[static_cast<size_t>(y * img.w + x)])) lo = std::min(lo, x), hi = std::max(hi, x);
    out[static_cast<size_t>(y)] = hi >= lo ? hi - lo + 1 : 0;
  }
  return out;
}

}  // namespace sylva::mesh::test
