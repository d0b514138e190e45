#include "pipeline/materials/noise.h"

#include <cmath>
#include <limits>

#include "pipeline/core/rng.h"

namespace sylva::materials {

namespace {

int wrap(int i, int n) {
  int r = i % n;
  return r < 0 ? r + n : r;
}

uint64_t lattice_hash(uint64_t key, int i, int j) {
  uint64_t index = (static_cast<uint64_t>(static_cast<uint32_t>(i)) << 32) |
                   static_cast<uint64_t>(static_cast<uint32_t>(j));
  return RandomStream(key).at(index);
}

// Eight unit gradients (axes and diagonals).
constexpr double kG = 0.70710678118654752;
constexpr double kGrad[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1},
                                {kG, kG}, {-kG, kG}, {kG, -kG}, {-kG, -kG}};

double fade(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }

double corner(uint64_t key, int i, int j, int px, int py, double fx, double fy) {
  const double* g = kGrad[lattice_hash(key, wrap(i, px), wrap(j, py)) >> 61];
  return g[0] * fx + g[1] * fy;
}

}  // namespace

uint64_t subkey(uint64_t key, uint64_t id) { return RandomStream(key).at(id); }

double hash01(uint64_t key, uint64_t a, uint64_t b) {
  const uint64_t k = RandomStream(subkey(key, a) ^ 0x5851f42d4c957f2dULL).at(b);
  return static_cast<double>(k >> 11) * 0x1.0p-53;
}

double gradient_noise(uint64_t key, double x, double y, int period_x, int period_y) {
  const double fx0 = std::floor(x), fy0 = std::floor(y);
  const int i = static_cast<int>(fx0), j = static_cast<int>(fy0);
  const double fx = x - fx0, fy = y - fy0;
  const double n00 = corner(key, i, j, period_x, period_y, fx, fy);
  const double n10 = corner(key, i + 1, j, period_x, period_y, fx - 1, fy);
  const double n01 = corner(key, i, j + 1, period_x, period_y, fx, fy - 1);
  const double n11 = corner(key, i + 1, j + 1, period_x, period_y, fx - 1, fy - 1);
  const double sx = fade(fx), sy = fade(fy);
  const double a = n00 + sx * (n10 - n00), b = n01 + sx * (n11 - n01);
  return 1.41421356 * (a + sy * (b - a));
}

double fbm(uint64_t key, double u, double v, int cells_x, int cells_y, int octaves,
           double gain) {
  double sum = 0, amp = 1, norm = 0;
  int px = cells_x, py = cells_y;
  for (int k = 0; k < octaves; ++k) {
    sum += amp * gradient_noise(subkey(key, static_cast<uint64_t>(k)), u * px, v * py,
                                px, py);
    norm += amp;
    amp *= gain;
    px *= 2, py *= 2;
  }
  return sum / norm;
}

double ridged_fbm(uint64_t key, double u, double v, int cells_x, int cells_y, int octaves,
                  double gain) {
  double sum = 0, amp = 1, norm = 0;
  int px = cells_x, py = cells_y;
  for (int k = 0; k < octaves; ++k) {
    double n = gradient_noise(subkey(key, static_cast<uint64_t>(k)), u * px, v * py,
                              px, py);
    sum += amp * (1.0 - std::fabs(n));
    norm += amp;
    amp *= gain;
    px *= 2, py *= 2;
  }
  return sum / norm;
}

CellSample cellular(uint64_t key, double u, double v, int cells_x, int cells_y,
                    double jitter) {
  const double x = u * cells_x, y = v * cells_y;
  const int ci = static_cast<int>(std::floor(x)), cj = static_cast<int>(std::floor(y));
  CellSample s;
  s.f1 = s.f2 = std::numeric_limits<double>::max();
  for (int dj = -1; dj <= 1; ++dj)
    for (int di = -1; di <= 1; ++di) {
      const int i = ci + di, j = cj + dj;
      const int wi = wrap(i, cells_x), wj = wrap(j, cells_y);
      const uint64_t h = lattice_hash(key, wi, wj);
      const double ox = 0.5 + jitter * ((static_cast<double>(h >> 40) * 0x1.0p-24) - 0.5);
      const double oy =
          0.5 + jitter * ((static_cast<double>((h >> 16) & 0xFFFFFF) * 0x1.0p-24) - 0.5);
      const double ddx = x - (i + ox), ddy = y - (j + oy);
      const double d = std::sqrt(ddx * ddx + ddy * ddy);
      if (d < s.f1) {
        s.f2 = s.f1;
        s.f1 = d;
        s.id = (static_cast<uint64_t>(wi) << 32) | static_cast<uint64_t>(wj);
        s.dx = ddx, s.dy = ddy;
      } else if (d < s.f2) {
        s.f2 = d;
      }
    }
  return s;
}

}  // namespace sylva::materials
