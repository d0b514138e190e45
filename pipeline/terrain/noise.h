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

#include <array>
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

 private:
  std::array<uint8_t, 512> perm_{};
  std::array<uint8_t, 512> perm12_{};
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

 private:
  NoiseSettings s_;
  std::vector<SimplexNoise2> octaves_;
  double bounding_ = 1.0;  // 1 / Σ gain^k
};

}  // namespace sylva::terrain
