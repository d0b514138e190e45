#include "stages/render/materials.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace sylva::render {

namespace {

constexpr double kPi = 3.14159265358979323846;

uint8_t to_u8(double v) { return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0)); }
// IEC 61966-2-1: the albedo array is sampled as sRGB (the material-set maps are sRGB PNGs)
double srgb(double linear) {
  linear = std::clamp(linear, 0.0, 1.0);
  return linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1 / 2.4) - 0.055;
}

// Deterministic value noise from integer lattice hashes (no random generator involved).
double lattice(int x, int y, uint32_t salt) {
  uint32_t h = static_cast<uint32_t>(x) * 374761393u + static_cast<uint32_t>(y) * 668265263u + salt * 2246822519u;
  h = (h ^ (h >> 13)) * 1274126177u;
  return ((h ^ (h >> 16)) & 0xffffu) / 65535.0;
}
double value_noise(double x, double y, int period, uint32_t salt) {
  int ix = static_cast<int>(std::floor(x)), iy = static_cast<int>(std::floor(y));
  double fx = x - ix, fy = y - iy;
  fx = fx * fx * (3 - 2 * fx), fy = fy * fy * (3 - 2 * fy);
  auto L = [&](int a, int b) { return lattice(((a % period) + period) % period, ((b % period) + period) % period, salt); };
  return (1 - fy) * ((1 - fx) * L(ix, iy) + fx * L(ix + 1, iy)) + fy * ((1 - fx) * L(ix, iy + 1) + fx * L(ix + 1, iy + 1));
}

// Coverage and tint of the masks, u, v in [0, 1].
double leaf_alpha(double u, double v) {
  double half_width = 0.46 * std::pow(std::sin(kPi * std::clamp(v, 0.0, 1.0)), 0.75);
  return std::abs(u - 0.5) < half_width ? 1.0 : 0.0;
}
double grass_alpha(double u, double v) {
  static const double centres[] = {0.12, 0.27, 0.41, 0.55, 0.68, 0.83, 0.93};
  for (int i = 0; i < 7; ++i) {
    double top = 0.65 + 0.35 * lattice(i, 3, 7);
    if (v > top) continue;
    double bend = 0.08 * (lattice(i, 5, 9) - 0.5) * (v / top) * (v / top);
    double w = 0.035 * (1 - v / top);
    if (std::abs(u - centres[i] - bend) < w) return 1.0;
  }
  return 0.0;
}
double fern_alpha(double u, double v) {
  double x = u - 0.5;
  if (std::abs(x) < 0.012 && v < 0.97) return 1.0;                 // stem
  double envelope = 0.46 * std::sin(kPi * std::clamp(v * 0.95, 0.0, 1.0));
  if (std::abs(x) > envelope) return 0.0;
  // leaflets: slanted stripes towards the tip
  double phase = v * 22.0 - std::abs(x) * 1.6;
  return std::fmod(phase - std::floor(phase), 1.0) < 0.62 ? 1.0 : 0.0;
}

TextureImage make(int size, const std::function<glm::dvec4(double, double)>& f) {
  TextureImage img;
  img.size = size;
  img.rgba.resize(static_cast<size_t>(size) * size * 4);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      glm::dvec4 c = f((x + 0.5) / size, (y + 0.5) / size);
      uint8_t* p = &img.rgba[(static_cast<size_t>(y) * size + x) * 4];
      p[0] = to_u8(c.r), p[1] = to_u8(c.g), p[2] = to_u8(c.b), p[3] = to_u8(c.a);
    }
  return img;
}

// Height fields for the normal maps (periodic in u and v so the maps tile).
double bark_height(double u, double v) {
  double n = value_noise(u * 8, v * 2, 8, 11) * 0.6 + value_noise(u * 16, v * 4, 16, 12) * 0.4;
  double grooves = 0.5 + 0.5 * std::sin(2 * kPi * (u * 6 + 0.35 * n));
  return 0.7 * std::pow(grooves, 0.6) + 0.3 * n;
}
double ground_height(double u, double v) {
  return value_noise(u * 8, v * 8, 8, 21) * 0.6 + value_noise(u * 32, v * 32, 32, 22) * 0.4;
}

}  // namespace

double alpha_coverage(const TextureImage& img, double scale) {
  size_t n = 0, pass = 0;
  for (size_t i = 3; i < img.rgba.size(); i += 4, ++n) pass += img.rgba[i] * scale >= 127.5;
  return n ? double(pass) / n : 0;
}

TextureImage next_mip(const TextureImage& img, bool preserve_coverage, double coverage) {
  TextureImage m;
  m.size = std::max(1, img.size / 2);
  m.rgba.resize(static_cast<size_t>(m.size) * m.size * 4);
  for (int y = 0; y < m.size; ++y)
    for (int x = 0; x < m.size; ++x)
      for (int c = 0; c < 4; ++c) {
        int sum = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            int sx = std::min(img.size - 1, 2 * x + dx), sy = std::min(img.size - 1, 2 * y + dy);
            sum += img.rgba[(static_cast<size_t>(sy) * img.size + sx) * 4 + c];
          }
        m.rgba[(static_cast<size_t>(y) * m.size + x) * 4 + c] = static_cast<uint8_t>((sum + 2) / 4);
      }
  if (preserve_coverage && coverage > 0 && coverage < 1) {
    double lo = 0.25, hi = 8;  // alpha scale: coverage grows with it
    for (int it = 0; it < 30; ++it) {
      double mid = 0.5 * (lo + hi);
      (alpha_coverage(m, mid) < coverage ? lo : hi) = mid;
    }
    for (size_t i = 3; i < m.rgba.size(); i += 4) m.rgba[i] = to_u8(m.rgba[i] * hi / 255.0);
  }
  return m;
}

TextureImage constant_texture(int size, uint8_t r, uint8_t g, uint8_t b, uint8_t a) {
  TextureImage img;
  img.size = size;
  img.rgba.resize(static_cast<size_t>(size) * size * 4);
  for (size_t i = 0; i < img.rgba.size(); i += 4)
    img.rgba[i] = r, img.rgba[i + 1] = g, img.rgba[i + 2] = b, img.rgba[i + 3] = a;
  return img;
}

bool has_normal_map(BuiltinTexture t) { return t == BuiltinTexture::kBark || t == BuiltinTexture::kGround; }

static TextureImage builtin_albedo_linear(BuiltinTexture t, int size) {
  switch (t) {
    case BuiltinTexture::kLeaf:
      return make(size, [](double u, double v) {
        double vein = std::abs(u - 0.5) < 0.015 ? 0.75 : 1.0;
        double shade = 0.85 + 0.15 * v;
        return glm::dvec4(vein * shade, vein * shade, vein * shade, leaf_alpha(u, v));
      });
    case BuiltinTexture::kGrass:
      return make(size, [](double u, double v) {
        double s = 0.7 + 0.3 * v;
        return glm::dvec4(s, s, s, grass_alpha(u, v));
      });
    case BuiltinTexture::kFern:
      return make(size, [](double u, double v) {
        double s = 0.8 + 0.2 * v;
        return glm::dvec4(s, s, s, fern_alpha(u, v));
      });
    case BuiltinTexture::kBark:
      return make(size, [](double u, double v) {
        double s = 0.6 + 0.4 * bark_height(u, v);
        return glm::dvec4(s, s, s, 1);
      });
    case BuiltinTexture::kGround:
      return make(size, [](double u, double v) {
        double s = 0.75 + 0.25 * value_noise(u * 16, v * 16, 16, 31);
        return glm::dvec4(s, s * 0.97, s * 0.93, 1);
      });
    case BuiltinTexture::kNone: break;
  }
  return make(size, [](double, double) { return glm::dvec4(1); });
}

TextureImage builtin_albedo(BuiltinTexture t, int size) {
  TextureImage img = builtin_albedo_linear(t, size);
  for (size_t i = 0; i < img.rgba.size(); ++i)
    if (i % 4 != 3) img.rgba[i] = to_u8(srgb(img.rgba[i] / 255.0));
  return img;
}

glm::vec3 mean_covered_albedo(const TextureImage& img) {
  // sRGB decoding (IEC 61966-2-1) of an 8-bit channel
  auto linear = [](uint8_t v) {
    const double c = v / 255.0;
    return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
  };
  glm::dvec3 covered(0), all(0);
  size_t n_covered = 0, n_all = 0;
  for (size_t i = 0; i + 3 < img.rgba.size(); i += 4) {
    const glm::dvec3 c(linear(img.rgba[i]), linear(img.rgba[i + 1]), linear(img.rgba[i + 2]));
    all += c, ++n_all;
    if (img.rgba[i + 3] >= 128) covered += c, ++n_covered;
  }
  if (n_covered > 0) return glm::vec3(covered / static_cast<double>(n_covered));
  return n_all > 0 ? glm::vec3(all / static_cast<double>(n_all)) : glm::vec3(1);
}

glm::vec3 builtin_mean_albedo(BuiltinTexture t) {
  static const std::array<glm::vec3, kBuiltinTextureCount> means = [] {
    std::array<glm::vec3, kBuiltinTextureCount> m{};
    for (int k = 0; k < kBuiltinTextureCount; ++k)
      m[static_cast<size_t>(k)] = mean_covered_albedo(builtin_albedo(static_cast<BuiltinTexture>(k), 64));
    return m;
  }();
  return means.at(static_cast<size_t>(t));
}

TextureImage builtin_normal(BuiltinTexture t, int size) {
  if (!has_normal_map(t)) return make(size, [](double, double) { return glm::dvec4(0.5, 0.5, 1, 1); });
  auto h = t == BuiltinTexture::kBark ? bark_height : ground_height;
  const double strength = t == BuiltinTexture::kBark ? 2.0 : 1.0;
  const double e = 1.0 / size;
  return make(size, [&](double u, double v) {
    double du = (h(u + e, v) - h(u - e, v)) / (2 * e * size);
    double dv = (h(u, v + e) - h(u, v - e)) / (2 * e * size);
    glm::dvec3 n = glm::normalize(glm::dvec3(-du * strength * 8, -dv * strength * 8, 1));
    return glm::dvec4(n * 0.5 + 0.5, 1);
  });
}

}  // namespace sylva::render
