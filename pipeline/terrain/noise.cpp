#include "pipeline/terrain/noise.h"

#if defined(__x86_64__)
#include <immintrin.h>
#define SYLVA_NOISE_X86 1
#endif

#include <algorithm>
#include <cmath>
#include <limits>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"

namespace sylva::terrain {

namespace {

// Skew and unskew factors (√3 − 1)/2 and (3 − √3)/6, as literals: no libm at run time.
constexpr double kF2 = 0.36602540378443864676;
constexpr double kG2 = 0.21132486540518711775;

constexpr double kGrad[12][2] = {{1, 1}, {-1, 1}, {1, -1}, {-1, -1}, {1, 0}, {-1, 0},
                                 {1, 0}, {-1, 0}, {0, 1},  {0, -1}, {0, 1},  {0, -1}};

// The eight distinct gradients of kGrad and the index of kGrad[g] among them: the lattice
// tables store these indices (3 bits, what an 8-lane permute selects by).
constexpr double kGradients8[8][2] = {{1, 1}, {-1, 1}, {1, -1}, {-1, -1},
                                      {1, 0}, {-1, 0}, {0, 1},  {0, -1}};
constexpr uint8_t kGradTo8[12] = {0, 1, 2, 3, 4, 5, 4, 5, 6, 7, 6, 7};

constexpr int kLatticeEntries = SimplexNoise2::kLatticeSide * SimplexNoise2::kLatticeSide;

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
  constexpr int side = kLatticeSide;
  lattice_.assign(kLatticeEntries + 3, 0);
  for (int b = 0; b < side; ++b)
    for (int a = 0; a < side; ++a)
      lattice_[static_cast<size_t>(a + side * b)] =
          kGradTo8[perm12_[static_cast<size_t>(a + perm_[static_cast<size_t>(b)])]];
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
  amp = bounding_;
  for (int k = 0; k < s.octaves; ++k) {
    amplitudes_.push_back(amp);
    amp *= s.gain;
  }
  // Largest factor from world coordinates to an octave's lattice coordinates; with
  // |x|, |z| ≤ 2^28 / scale every |u + skew| stays below 1.74·2^28 < 2^30.
  const bool finite = std::isfinite(s.frequency) && std::isfinite(s.x_scale) &&
                      std::isfinite(s.z_scale) && std::isfinite(s.lacunarity) &&
                      s.x_scale != 0 && s.z_scale != 0;
  if (finite) {
    double scale = std::max(std::abs(s.frequency / s.x_scale), std::abs(s.frequency / s.z_scale));
    for (int k = 1; k < s.octaves; ++k) scale *= std::max(1.0, std::abs(s.lacunarity));
    simd_limit_ = !std::isfinite(scale) ? -1.0
                  : scale > 0           ? 0x1p28 / scale
                                        : std::numeric_limits<double>::max();
  }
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

namespace {

// One octave of SimplexNoise2::value() with the lattice table: the same operations.
inline double lattice_value(const uint8_t* lat, double x, double y) {
  const double s = (x + y) * kF2;
  const int i = fast_floor(x + s);
  const int j = fast_floor(y + s);
  const double t = static_cast<double>(i + j) * kG2;
  const double x0 = x - (static_cast<double>(i) - t);
  const double y0 = y - (static_cast<double>(j) - t);
  const int i1 = x0 > y0 ? 1 : 0;
  const int j1 = 1 - i1;
  const int c = (i & 255) + SimplexNoise2::kLatticeSide * (j & 255);
  double n = 0;
  auto corner = [&n](int g, double cx, double cy) {
    const double tc = 0.5 - cx * cx - cy * cy;
    if (tc <= 0) return;
    const double t2 = tc * tc;
    n += t2 * t2 * (kGradients8[g][0] * cx + kGradients8[g][1] * cy);
  };
  corner(lat[c], x0, y0);
  corner(lat[c + i1 + SimplexNoise2::kLatticeSide * j1], x0 - i1 + kG2, y0 - j1 + kG2);
  corner(lat[c + SimplexNoise2::kLatticeSide + 1], x0 - 1.0 + 2.0 * kG2, y0 - 1.0 + 2.0 * kG2);
  return 70.0 * n;
}

// Runs `block` (W points from x, z into out) over n points; the tail is padded with its
// last point. Shared by the SIMD kernels; `block` carries the target-specific code.
template <size_t W, class Block>
void for_each_block(const double* x, const double* z, size_t n, double* out, const Block& block) {
  size_t k = 0;
  for (; k + W <= n; k += W) block(x + k, z + k, out + k);
  if (k < n) {
    double xb[W], zb[W], ob[W];
    for (size_t m = 0; m < W; ++m) {
      xb[m] = x[std::min(k + m, n - 1)];
      zb[m] = z[std::min(k + m, n - 1)];
    }
    block(xb, zb, ob);
    for (size_t m = 0; k + m < n; ++m) out[k + m] = ob[m];
  }
}

}  // namespace

void FractalNoise::heights_portable(const double* x, const double* z, size_t n,
                                    double* out) const {
  for (size_t k = 0; k < n; ++k) {
    double u = x[k] / s_.x_scale * s_.frequency;
    double v = z[k] / s_.z_scale * s_.frequency;
    double sum = 0.0;
    for (size_t o = 0; o < octaves_.size(); ++o) {
      sum += lattice_value(octaves_[o].lattice(), u, v) * amplitudes_[o];
      u *= s_.lacunarity;
      v *= s_.lacunarity;
    }
    out[k] = sum * s_.vertical_scale;
  }
}

#if SYLVA_NOISE_X86
// Each octave's lattice table, gathered per call of a batched kernel and not stored: a copied
// FractalNoise must not point into its source. On the stack for the usual octave counts.
namespace {
class LatticeTables {
 public:
  explicit LatticeTables(const std::vector<SimplexNoise2>& octaves) {
    if (octaves.size() > 16) large_.resize(octaves.size());
    const uint8_t** t = large_.empty() ? small_ : large_.data();
    for (size_t o = 0; o < octaves.size(); ++o) t[o] = octaves[o].lattice();
  }
  const uint8_t* const* get() const { return large_.empty() ? small_ : large_.data(); }

 private:
  const uint8_t* small_[16] = {};
  std::vector<const uint8_t*> large_;
};
}  // namespace
#endif

#if SYLVA_NOISE_X86
// The AVX2 kernel: compiled for AVX2 (the lambdas too), called only where the CPU has it.
#pragma GCC push_options
#pragma GCC target("avx2")
void FractalNoise::heights_avx2(const double* x, const double* z, size_t n, double* out) const {
  const size_t octaves = octaves_.size();
  const LatticeTables tables(octaves_);
  const uint8_t* const* lat = tables.get();

  const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0), half = _mm256_set1_pd(0.5);
  const __m256d f2 = _mm256_set1_pd(kF2), g2 = _mm256_set1_pd(kG2), g2x2 = _mm256_set1_pd(2.0 * kG2);
  const __m256d seventy = _mm256_set1_pd(70.0);
  const __m256d xs = _mm256_set1_pd(s_.x_scale), zs = _mm256_set1_pd(s_.z_scale);
  const __m256d freq = _mm256_set1_pd(s_.frequency), lac = _mm256_set1_pd(s_.lacunarity);
  const __m256d vscale = _mm256_set1_pd(s_.vertical_scale);
  const __m256d limit = _mm256_set1_pd(simd_limit_);
  const __m256d abs_mask = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fffffffffffffff));
  const __m256 grad_x = _mm256_setr_ps(1, -1, 1, -1, 1, -1, 0, 0);
  const __m256 grad_y = _mm256_setr_ps(1, 1, -1, -1, 0, 0, 1, -1);
  const __m128i m255 = _mm_set1_epi32(255), side = _mm_set1_epi32(SimplexNoise2::kLatticeSide);
  const __m128i diag = _mm_set1_epi32(SimplexNoise2::kLatticeSide + 1);

  // Gradient (gx, gy) of lattice entries idx, as doubles (exact: ±1, 0).
  auto gradient = [&](const uint8_t* table, __m128i idx, __m256d& gx, __m256d& gy) {
    const __m256i code = _mm256_castsi128_si256(
        _mm_i32gather_epi32(reinterpret_cast<const int*>(table), idx, 1));
    gx = _mm256_cvtps_pd(_mm256_castps256_ps128(_mm256_permutevar8x32_ps(grad_x, code)));
    gy = _mm256_cvtps_pd(_mm256_castps256_ps128(_mm256_permutevar8x32_ps(grad_y, code)));
  };
  // t^4 · (g · c) where t = 0.5 − |c|² > 0, else +0.0.
  auto corner = [&](__m256d gx, __m256d gy, __m256d cx, __m256d cy) {
    const __m256d tc = _mm256_sub_pd(_mm256_sub_pd(half, _mm256_mul_pd(cx, cx)), _mm256_mul_pd(cy, cy));
    const __m256d inside = _mm256_cmp_pd(tc, zero, _CMP_NLE_UQ);
    const __m256d t2 = _mm256_mul_pd(tc, tc);
    const __m256d dot = _mm256_add_pd(_mm256_mul_pd(gx, cx), _mm256_mul_pd(gy, cy));
    return _mm256_and_pd(inside, _mm256_mul_pd(_mm256_mul_pd(t2, t2), dot));
  };

  auto block = [&](const double* xb, const double* zb, double* ob) {
    const __m256d X = _mm256_loadu_pd(xb), Z = _mm256_loadu_pd(zb);
    const __m256d in_range = _mm256_and_pd(_mm256_cmp_pd(_mm256_and_pd(X, abs_mask), limit, _CMP_LE_OQ),
                                           _mm256_cmp_pd(_mm256_and_pd(Z, abs_mask), limit, _CMP_LE_OQ));
    if (_mm256_movemask_pd(in_range) != 0xf) {
      for (int k = 0; k < 4; ++k) ob[k] = height(xb[k], zb[k]);
      return;
    }
    __m256d u = _mm256_mul_pd(_mm256_div_pd(X, xs), freq);
    __m256d v = _mm256_mul_pd(_mm256_div_pd(Z, zs), freq);
    __m256d sum = zero;
    for (size_t o = 0; o < octaves; ++o) {
      const __m256d s = _mm256_mul_pd(_mm256_add_pd(u, v), f2);
      // floor(), then +0.0 so that floor(−0.0) reads +0.0 like the int of fast_floor().
      const __m256d fi = _mm256_add_pd(_mm256_floor_pd(_mm256_add_pd(u, s)), zero);
      const __m256d fj = _mm256_add_pd(_mm256_floor_pd(_mm256_add_pd(v, s)), zero);
      const __m256d t = _mm256_mul_pd(_mm256_add_pd(fi, fj), g2);
      const __m256d x0 = _mm256_sub_pd(u, _mm256_sub_pd(fi, t));
      const __m256d y0 = _mm256_sub_pd(v, _mm256_sub_pd(fj, t));
      const __m256d lower = _mm256_cmp_pd(x0, y0, _CMP_GT_OQ);  // i1 = 1, j1 = 0
      const __m256d i1 = _mm256_and_pd(lower, one), j1 = _mm256_andnot_pd(lower, one);
      const __m256d x1 = _mm256_add_pd(_mm256_sub_pd(x0, i1), g2);
      const __m256d y1 = _mm256_add_pd(_mm256_sub_pd(y0, j1), g2);
      const __m256d x2 = _mm256_add_pd(_mm256_sub_pd(x0, one), g2x2);
      const __m256d y2 = _mm256_add_pd(_mm256_sub_pd(y0, one), g2x2);

      const __m128i ii = _mm_and_si128(_mm256_cvttpd_epi32(fi), m255);
      const __m128i jj = _mm_and_si128(_mm256_cvttpd_epi32(fj), m255);
      const __m128i c0 = _mm_add_epi32(_mm_add_epi32(_mm_slli_epi32(jj, 8), jj), ii);
      // Second corner: +1 along a (i1 = 1) or +257 along b (j1 = 1).
      const __m128i c1 = _mm_sub_epi32(_mm_add_epi32(c0, side), _mm_slli_epi32(_mm256_cvttpd_epi32(i1), 8));
      const __m128i c2 = _mm_add_epi32(c0, diag);
      __m256d gx, gy;
      gradient(lat[o], c0, gx, gy);
      __m256d nsum = _mm256_add_pd(zero, corner(gx, gy, x0, y0));
      gradient(lat[o], c1, gx, gy);
      nsum = _mm256_add_pd(nsum, corner(gx, gy, x1, y1));
      gradient(lat[o], c2, gx, gy);
      nsum = _mm256_add_pd(nsum, corner(gx, gy, x2, y2));
      const __m256d value = _mm256_mul_pd(seventy, nsum);
      sum = _mm256_add_pd(sum, _mm256_mul_pd(value, _mm256_set1_pd(amplitudes_[o])));
      u = _mm256_mul_pd(u, lac);
      v = _mm256_mul_pd(v, lac);
    }
    _mm256_storeu_pd(ob, _mm256_mul_pd(sum, vscale));
  };

  for_each_block<4>(x, z, n, out, block);
}
#pragma GCC pop_options

// The same kernel eight points at a time with AVX-512 (256-bit integer parts with AVX2).
#pragma GCC push_options
#pragma GCC target("avx2,avx512f")
// GCC 12's AVX-512 headers trip -Wmaybe-uninitialized on their own _mm512_undefined_*()
// pass-through operands (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
void FractalNoise::heights_avx512(const double* x, const double* z, size_t n, double* out) const {
  const size_t octaves = octaves_.size();
  const LatticeTables tables(octaves_);
  const uint8_t* const* lat = tables.get();

  const __m512d zero = _mm512_setzero_pd(), one = _mm512_set1_pd(1.0), half = _mm512_set1_pd(0.5);
  const __m512d f2 = _mm512_set1_pd(kF2), g2 = _mm512_set1_pd(kG2), g2x2 = _mm512_set1_pd(2.0 * kG2);
  const __m512d seventy = _mm512_set1_pd(70.0);
  const __m512d xs = _mm512_set1_pd(s_.x_scale), zs = _mm512_set1_pd(s_.z_scale);
  const __m512d freq = _mm512_set1_pd(s_.frequency), lac = _mm512_set1_pd(s_.lacunarity);
  const __m512d vscale = _mm512_set1_pd(s_.vertical_scale);
  const __m512d limit = _mm512_set1_pd(simd_limit_);
  const __m256 grad_x = _mm256_setr_ps(1, -1, 1, -1, 1, -1, 0, 0);
  const __m256 grad_y = _mm256_setr_ps(1, 1, -1, -1, 0, 0, 1, -1);
  const __m256i m255 = _mm256_set1_epi32(255), side = _mm256_set1_epi32(SimplexNoise2::kLatticeSide);
  const __m256i diag = _mm256_set1_epi32(SimplexNoise2::kLatticeSide + 1);

  auto gradient = [&](const uint8_t* table, __m256i idx, __m512d& gx, __m512d& gy) {
    const __m256i code = _mm256_i32gather_epi32(reinterpret_cast<const int*>(table), idx, 1);
    gx = _mm512_cvtps_pd(_mm256_permutevar8x32_ps(grad_x, code));
    gy = _mm512_cvtps_pd(_mm256_permutevar8x32_ps(grad_y, code));
  };
  auto corner = [&](__m512d gx, __m512d gy, __m512d cx, __m512d cy) {
    const __m512d tc = _mm512_sub_pd(_mm512_sub_pd(half, _mm512_mul_pd(cx, cx)), _mm512_mul_pd(cy, cy));
    const __mmask8 inside = _mm512_cmp_pd_mask(tc, zero, _CMP_NLE_UQ);
    const __m512d t2 = _mm512_mul_pd(tc, tc);
    const __m512d dot = _mm512_add_pd(_mm512_mul_pd(gx, cx), _mm512_mul_pd(gy, cy));
    return _mm512_maskz_mov_pd(inside, _mm512_mul_pd(_mm512_mul_pd(t2, t2), dot));
  };

  auto block = [&](const double* xb, const double* zb, double* ob) {
    const __m512d X = _mm512_loadu_pd(xb), Z = _mm512_loadu_pd(zb);
    const __mmask8 in_range = _mm512_cmp_pd_mask(_mm512_abs_pd(X), limit, _CMP_LE_OQ) &
                              _mm512_cmp_pd_mask(_mm512_abs_pd(Z), limit, _CMP_LE_OQ);
    if (in_range != 0xff) {
      for (int k = 0; k < 8; ++k) ob[k] = height(xb[k], zb[k]);
      return;
    }
    __m512d u = _mm512_mul_pd(_mm512_div_pd(X, xs), freq);
    __m512d v = _mm512_mul_pd(_mm512_div_pd(Z, zs), freq);
    __m512d sum = zero;
    for (size_t o = 0; o < octaves; ++o) {
      const __m512d s = _mm512_mul_pd(_mm512_add_pd(u, v), f2);
      const __m512d fi = _mm512_add_pd(
          _mm512_roundscale_pd(_mm512_add_pd(u, s), _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC), zero);
      const __m512d fj = _mm512_add_pd(
          _mm512_roundscale_pd(_mm512_add_pd(v, s), _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC), zero);
      const __m512d t = _mm512_mul_pd(_mm512_add_pd(fi, fj), g2);
      const __m512d x0 = _mm512_sub_pd(u, _mm512_sub_pd(fi, t));
      const __m512d y0 = _mm512_sub_pd(v, _mm512_sub_pd(fj, t));
      const __mmask8 lower = _mm512_cmp_pd_mask(x0, y0, _CMP_GT_OQ);
      const __m512d i1 = _mm512_maskz_mov_pd(lower, one);
      const __m512d j1 = _mm512_maskz_mov_pd(static_cast<__mmask8>(~lower), one);
      const __m512d x1 = _mm512_add_pd(_mm512_sub_pd(x0, i1), g2);
      const __m512d y1 = _mm512_add_pd(_mm512_sub_pd(y0, j1), g2);
      const __m512d x2 = _mm512_add_pd(_mm512_sub_pd(x0, one), g2x2);
      const __m512d y2 = _mm512_add_pd(_mm512_sub_pd(y0, one), g2x2);

      const __m256i ii = _mm256_and_si256(_mm512_cvttpd_epi32(fi), m255);
      const __m256i jj = _mm256_and_si256(_mm512_cvttpd_epi32(fj), m255);
      const __m256i c0 = _mm256_add_epi32(_mm256_add_epi32(_mm256_slli_epi32(jj, 8), jj), ii);
      const __m256i c1 =
          _mm256_sub_epi32(_mm256_add_epi32(c0, side), _mm256_slli_epi32(_mm512_cvttpd_epi32(i1), 8));
      const __m256i c2 = _mm256_add_epi32(c0, diag);
      __m512d gx, gy;
      gradient(lat[o], c0, gx, gy);
      __m512d nsum = _mm512_add_pd(zero, corner(gx, gy, x0, y0));
      gradient(lat[o], c1, gx, gy);
      nsum = _mm512_add_pd(nsum, corner(gx, gy, x1, y1));
      gradient(lat[o], c2, gx, gy);
      nsum = _mm512_add_pd(nsum, corner(gx, gy, x2, y2));
      const __m512d value = _mm512_mul_pd(seventy, nsum);
      sum = _mm512_add_pd(sum, _mm512_mul_pd(value, _mm512_set1_pd(amplitudes_[o])));
      u = _mm512_mul_pd(u, lac);
      v = _mm512_mul_pd(v, lac);
    }
    _mm512_storeu_pd(ob, _mm512_mul_pd(sum, vscale));
  };

  for_each_block<8>(x, z, n, out, block);
}
#pragma GCC diagnostic pop
#pragma GCC pop_options
#else
void FractalNoise::heights_avx2(const double*, const double*, size_t, double*) const {}
void FractalNoise::heights_avx512(const double*, const double*, size_t, double*) const {}
#endif

bool FractalNoise::kernel_available(Kernel k) {
  switch (k) {
    case Kernel::best:
    case Kernel::portable:
      return true;
#if SYLVA_NOISE_X86
    case Kernel::avx2:
      return __builtin_cpu_supports("avx2");
    case Kernel::avx512:
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("avx512f");
#else
    case Kernel::avx2:
    case Kernel::avx512:
      return false;
#endif
  }
  return false;
}

void FractalNoise::heights(const double* x, const double* z, size_t n, double* out, Kernel k) const {
  if (k == Kernel::best) k = best_kernel();
  SYLVA_CHECK(kernel_available(k));
  if (k == Kernel::avx512)
    heights_avx512(x, z, n, out);
  else if (k == Kernel::avx2)
    heights_avx2(x, z, n, out);
  else
    heights_portable(x, z, n, out);
}

FractalNoise::Kernel FractalNoise::best_kernel() {
  static const Kernel best = kernel_available(Kernel::avx512) ? Kernel::avx512
                             : kernel_available(Kernel::avx2) ? Kernel::avx2
                                                              : Kernel::portable;
  return best;
}

void FractalNoise::heights(const double* x, const double* z, size_t n, double* out) const {
  heights(x, z, n, out, best_kernel());
}

void FractalNoise::heights_row(const double* x, double z, size_t n, float* out) const {
  constexpr size_t kChunk = 256;
  double zc[kChunk], hc[kChunk];
  std::fill(zc, zc + kChunk, z);
  for (size_t k = 0; k < n; k += kChunk) {
    const size_t m = std::min(kChunk, n - k);
    heights(x + k, zc, m, hc);
    for (size_t i = 0; i < m; ++i) out[k + i] = static_cast<float>(hc[i]);
  }
}

glm::dvec3 FractalNoise::normal(double x, double z) const {
  double dx, dz;
  height_and_gradient(x, z, dx, dz);
  glm::dvec3 n(-dx, 1.0, -dz);
  return n / std::sqrt(n.x * n.x + n.y * n.y + n.z * n.z);
}

}  // namespace sylva::terrain
