#pragma once
// Seeded 2D simplex noise and its fractal (FBm) sum: the terrain height function.
//
// Simplex noise after Perlin (2001, "Noise hardware") in Stefan Gustavson's public-domain
// formulation ("Simplex noise demystified", 2005), in double precision with a permutation
// shuffled by a RandomStream, plus its analytic gradient. The FBm follows FastNoiseLite's
// (used by the reference, forestgenerator.md §6.1): octave k samples at frequency·lacunarity^k
// with amplitude gain^k / Σ gain^i and its own permutation, so the sum stays in ≈ [-1, 1].
//
// Machine independence: the kernel uses only +, -, ×, comparisons and table look-ups (no
// libm), and is compiled with -ffp-contract=off, so a seed gives bitwise-identical heights
// on every IEEE-754 machine.
//
// Units: metres, y up. height(x, z) = vertical_scale · fbm(x / x_scale, z / z_scale).
// Thread-safety: all const member functions may be called concurrently.
//
// Batched heights. heights() evaluates many points at once, eight per step with AVX-512 or
// four with AVX2 where the CPU has them, and gives the same bits as height() point by point:
// it performs the same IEEE operations in the same order. Two changes keep it exact: each octave's lattice table stores
// the gradient of corner (a, b) directly (one look-up instead of perm12[a + perm[b]], same
// gradient), and corners outside the kernel radius contribute +0.0 instead of being skipped
// (the running sum starts at +0.0 and never becomes −0.0, so adding +0.0 leaves it unchanged).
// height() stays the reference; tests compare the two bit for bit.

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

namespace sylva::terrain {

// One octave: simplex noise with a seeded permutation. Values in about [-1, 1].
class SimplexNoise2 {
 public:
  explicit SimplexNoise2(uint64_t key);
  double value(double x, double y) const;
  // Value and its partial derivatives (∂/∂x, ∂/∂y).
  double value_and_gradient(double x, double y, double& dx, double& dy) const;

  // Lattice table of the batched kernels: entry a + 257·b, 0 ≤ a, b ≤ 256, is the index into
  // kGradients8 of corner (a, b)'s gradient, kGrad[perm12[a + perm[b]]]; 3 bytes of padding
  // let a SIMD gather read 4 bytes at any entry.
  static constexpr int kLatticeSide = 257;
  const uint8_t* lattice() const { return lattice_.data(); }

 private:
  std::array<uint8_t, 512> perm_{};
  std::array<uint8_t, 512> perm12_{};
  std::vector<uint8_t> lattice_;
};

struct NoiseSettings {
  uint64_t seed = 1;
  int octaves = 8;
  double frequency = 0.01;
  double lacunarity = 2.0;
  double gain = 0.5;
  double vertical_scale = 3.0;
  double x_scale = 1.0;
  double z_scale = 1.0;
};

class FractalNoise {
 public:
  explicit FractalNoise(const NoiseSettings& s);
  const NoiseSettings& settings() const { return s_; }

  // Height (m) at world (x, z).
  double height(double x, double z) const;
  // Height and its gradient (∂h/∂x, ∂h/∂z).
  double height_and_gradient(double x, double z, double& dhdx, double& dhdz) const;
  // Unit upward surface normal (-∂h/∂x, 1, -∂h/∂z) / |…|, analytic.
  glm::dvec3 normal(double x, double z) const;

  // out[k] = height(x[k], z[k]) bit for bit, k < n (see "Batched heights" above).
  void heights(const double* x, const double* z, size_t n, double* out) const;
  // One grid row: out[k] = float(height(x[k], z)).
  void heights_row(const double* x, double z, size_t n, float* out) const;

  // The kernels heights() can use; `best` picks the widest the CPU has (AVX-512, AVX2, else
  // portable scalar code). Tests force each available one to check it against height().
  enum class Kernel { best, portable, avx2, avx512 };
  static bool kernel_available(Kernel k);
  static Kernel best_kernel();
  void heights(const double* x, const double* z, size_t n, double* out, Kernel k) const;

 private:
  void heights_portable(const double* x, const double* z, size_t n, double* out) const;
  void heights_avx2(const double* x, const double* z, size_t n, double* out) const;
  void heights_avx512(const double* x, const double* z, size_t n, double* out) const;

  NoiseSettings s_;
  std::vector<SimplexNoise2> octaves_;
  double bounding_ = 1.0;  // 1 / Σ gain^k
  std::vector<double> amplitudes_;        // bounding_·gain^k, multiplied up as height() does
  // The SIMD kernel floors in doubles where height() converts to int: the two agree while
  // |x|, |z| ≤ simd_limit_ (every octave's skewed coordinate stays below 2^30); points
  // beyond it go through height().
  double simd_limit_ = -1;
};

}  // namespace sylva::terrain
