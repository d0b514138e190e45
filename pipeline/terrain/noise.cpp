#include "pipeline/terrain/noise.h"

#include <cmath>

#include "pipeline/core/rng.h"

namespace sylva::terrain {

namespace {

// Skew and unskew factors (√3 − 1)/2 and (3 − √3)/6, as literals: no libm at run time.
constexpr double kF2 = 0.36602540378443864676;
constexpr double kG2 = 0.21132486540518711775;

constexpr double kGrad[12][2] = {{1, 1}, {-1, 1}, {1, -1}, {-1, -1}, {1, 0}, {-1, 0},
                                 {1, 0}, {-1, 0}, {0, 1},  {0, -1}, {0, 1},  {0, -1}};

inline int fast_floor(double v) {
  int i = static_cast<int>(v);
  return v < static_cast<double>(i) ? i - 1 : i;
}

}  // namespace

SimplexNoise2::SimplexNoise2(uint64_t key) {
  std::array<uint8_t, 256> p{};
  for (int i = 0; i < 256; ++i) p[static_cast<size_t>(i)] = static_cast<uint8_t>(i);
  RandomStream rng(key);
  for (int i = 255; i > 0; --i) {  // Fisher–Yates
    auto j = static_cast<size_t>(rng.uniform_int(0, i));
    std::swap(p[static_cast<size_t>(i)], p[j]);
  }
  for (size_t i = 0; i < 512; ++i) {
    perm_[i] = p[i & 255];
    perm12_[i] = static_cast<uint8_t>(perm_[i] % 12);
  }
}

double SimplexNoise2::value(double x, double y) const {
  // The same arithmetic as value_and_gradient() without the derivatives: identical bits.
  const double s = (x + y) * kF2;
  const int i = fast_floor(x + s);
  const int j = fast_floor(y + s);
  const double t = static_cast<double>(i + j) * kG2;
  const double x0 = x - (static_cast<double>(i) - t);
  const double y0 = y - (static_cast<double>(j) - t);
  const int i1 = x0 > y0 ? 1 : 0;
  const int j1 = 1 - i1;
  const int ii = i & 255;
  const int jj = j & 255;
  const uint8_t* perm = perm_.data();
  const uint8_t* p12 = perm12_.data();
  double n = 0;
  auto corner = [&n](int g, double cx, double cy) {
    const double tc = 0.5 - cx * cx - cy * cy;
    if (tc <= 0) return;
    const double t2 = tc * tc;
    n += t2 * t2 * (kGrad[g][0] * cx + kGrad[g][1] * cy);
  };
  corner(p12[ii + perm[jj]], x0, y0);
  corner(p12[ii + i1 + perm[jj + j1]], x0 - i1 + kG2, y0 - j1 + kG2);
  corner(p12[ii + 1 + perm[jj + 1]], x0 - 1.0 + 2.0 * kG2, y0 - 1.0 + 2.0 * kG2);
  return 70.0 * n;
}

double SimplexNoise2::value_and_gradient(double x, double y, double& gx, double& gy) const {
  // Skew to find the simplex cell.
  const double s = (x + y) * kF2;
  const int i = fast_floor(x + s);
  const int j = fast_floor(y + s);
  const double t = static_cast<double>(i + j) * kG2;
  const double x0 = x - (static_cast<double>(i) - t);
  const double y0 = y - (static_cast<double>(j) - t);
  const int i1 = x0 > y0 ? 1 : 0;
  const int j1 = 1 - i1;
  const double x1 = x0 - i1 + kG2;
  const double y1 = y0 - j1 + kG2;
  const double x2 = x0 - 1.0 + 2.0 * kG2;
  const double y2 = y0 - 1.0 + 2.0 * kG2;
  const int ii = i & 255;
  const int jj = j & 255;
  const int g0 = perm12_[static_cast<size_t>(ii + perm_[static_cast<size_t>(jj)])];
  const int g1 = perm12_[static_cast<size_t>(ii + i1 + perm_[static_cast<size_t>(jj + j1)])];
  const int g2 = perm12_[static_cast<size_t>(ii + 1 + perm_[static_cast<size_t>(jj + 1)])];

  double n = 0, dnx = 0, dny = 0;
  auto corner = [&](int g, double cx, double cy) {
    double tc = 0.5 - cx * cx - cy * cy;
    if (tc <= 0) return;
    const double ax = kGrad[g][0], ay = kGrad[g][1];
    const double dot = ax * cx + ay * cy;
    const double t2 = tc * tc;
    const double t4 = t2 * t2;
    n += t4 * dot;
    // d/dc [t^4 · dot] = −8 t^3 c · dot + t^4 · a
    const double k = -8.0 * t2 * tc * dot;
    dnx += k * cx + t4 * ax;
    dny += k * cy + t4 * ay;
  };
  corner(g0, x0, y0);
  corner(g1, x1, y1);
  corner(g2, x2, y2);
  gx = 70.0 * dnx;
  gy = 70.0 * dny;
  return 70.0 * n;
}

FractalNoise::FractalNoise(const NoiseSettings& s) : s_(s) {
  double amp = 1.0, sum = 0.0;
  for (int k = 0; k < s.octaves; ++k) {
    octaves_.emplace_back(derive_key(s.seed, {0x7e88a1u, static_cast<uint64_t>(k)}));
    sum += amp;
    amp *= s.gain;
  }
  bounding_ = 1.0 / sum;
}

double FractalNoise::height(double x, double z) const {
  double u = x / s_.x_scale * s_.frequency;
  double v = z / s_.z_scale * s_.frequency;
  double amp = bounding_, sum = 0.0;
  for (const auto& o : octaves_) {
    sum += o.value(u, v) * amp;
    u *= s_.lacunarity;
    v *= s_.lacunarity;
    amp *= s_.gain;
  }
  return sum * s_.vertical_scale;
}

double FractalNoise::height_and_gradient(double x, double z, double& dhdx, double& dhdz) const {
  double u = x / s_.x_scale * s_.frequency;
  double v = z / s_.z_scale * s_.frequency;
  double amp = bounding_, sum = 0.0, f = s_.frequency, gu = 0.0, gv = 0.0;
  for (const auto& o : octaves_) {
    double du, dv;
    sum += o.value_and_gradient(u, v, du, dv) * amp;
    gu += du * amp * f;
    gv += dv * amp * f;
    u *= s_.lacunarity;
    v *= s_.lacunarity;
    amp *= s_.gain;
    f *= s_.lacunarity;
  }
  dhdx = gu * s_.vertical_scale / s_.x_scale;
  dhdz = gv * s_.vertical_scale / s_.z_scale;
  return sum * s_.vertical_scale;
}

glm::dvec3 FractalNoise::normal(double x, double z) const {
  double dx, dz;
  height_and_gradient(x, z, dx, dz);
  glm::dvec3 n(-dx, 1.0, -dz);
  return n / std::sqrt(n.x * n.x + n.y * n.y + n.z * n.z);
}

}  // namespace sylva::terrain
