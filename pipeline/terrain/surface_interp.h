#pragma once
// Private to pipeline/terrain: the one implementation of the heightfield interpolation that
// Heightfield (the whole heightmap) and TileSurface (one tile's window of it) share, so the
// two give the same bits. Include it only from sources compiled with -ffp-contract=off
// (this folder's targets): a fused a*b+c would change the results.
//
// `sample(i, j)` returns the float sample at global grid indices 0 ≤ i, j < n.

#include <algorithm>
#include <cmath>

#include <glm/vec3.hpp>

namespace sylva::terrain::detail {

struct GridFrame {
  double width;  // side of the square (m)
  int n;         // samples per side
  double spacing() const { return width / (n - 1); }
  double coord(int64_t g) const { return -0.5 * width + static_cast<double>(g) * (width / (n - 1)); }
};

// Cell (i, j) and fractions (fx, fz) ∈ [0, 1] of a point clamped to the square.
inline void locate(const GridFrame& g, double x, double z, int& i, int& j, double& fx, double& fz) {
  const double s = g.spacing();
  double u = std::clamp((x + 0.5 * g.width) / s, 0.0, static_cast<double>(g.n - 1));
  double v = std::clamp((z + 0.5 * g.width) / s, 0.0, static_cast<double>(g.n - 1));
  i = std::min(static_cast<int>(u), g.n - 2);
  j = std::min(static_cast<int>(v), g.n - 2);
  fx = u - i;
  fz = v - j;
}

// Height on the tile triangles: each cell split along the diagonal (i+1, j)–(i, j+1).
template <class Sample>
double triangle_height(const GridFrame& g, double x, double z, const Sample& sample) {
  int i, j;
  double fx, fz;
  locate(g, x, z, i, j, fx, fz);
  const double h00 = sample(i, j), h10 = sample(i + 1, j), h01 = sample(i, j + 1),
               h11 = sample(i + 1, j + 1);
  if (fx + fz <= 1.0) return h00 + fx * (h10 - h00) + fz * (h01 - h00);
  return h11 + (1.0 - fx) * (h01 - h11) + (1.0 - fz) * (h10 - h11);
}

template <class Sample>
double bilinear_height(const GridFrame& g, double x, double z, const Sample& sample) {
  int i, j;
  double fx, fz;
  locate(g, x, z, i, j, fx, fz);
  const double a = sample(i, j) + fx * (sample(i + 1, j) - sample(i, j));
  const double b = sample(i, j + 1) + fx * (sample(i + 1, j + 1) - sample(i, j + 1));
  return a + fz * (b - a);
}

// Central-difference normal of sample (i, j) (one-sided at the border).
template <class Sample>
glm::dvec3 sample_normal(const GridFrame& g, int i, int j, const Sample& sample) {
  const int n = g.n;
  auto s = [&](int a, int b) {
    return static_cast<double>(sample(std::clamp(a, 0, n - 1), std::clamp(b, 0, n - 1)));
  };
  const int il = std::max(i - 1, 0), ir = std::min(i + 1, n - 1);
  const int jd = std::max(j - 1, 0), ju = std::min(j + 1, n - 1);
  const double dhdx = (s(ir, j) - s(il, j)) / ((ir - il) * g.spacing());
  const double dhdz = (s(i, ju) - s(i, jd)) / ((ju - jd) * g.spacing());
  glm::dvec3 nn(-dhdx, 1.0, -dhdz);
  return nn / std::sqrt(nn.x * nn.x + nn.y * nn.y + nn.z * nn.z);
}

// Bilinear over the four corner samples' normals, renormalised.
template <class Sample>
glm::dvec3 interpolated_normal(const GridFrame& g, double x, double z, const Sample& sample) {
  int i, j;
  double fx, fz;
  locate(g, x, z, i, j, fx, fz);
  glm::dvec3 n = (1 - fx) * (1 - fz) * sample_normal(g, i, j, sample) +
                 fx * (1 - fz) * sample_normal(g, i + 1, j, sample) +
                 (1 - fx) * fz * sample_normal(g, i, j + 1, sample) +
                 fx * fz * sample_normal(g, i + 1, j + 1, sample);
  return n / std::sqrt(n.x * n.x + n.y * n.y + n.z * n.z);
}

}  // namespace sylva::terrain::detail
