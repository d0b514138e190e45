// The batched noise (FractalNoise::heights, SIMD where the CPU has it) and the tile fast paths
// against their scalar references, bit for bit.
#include <gtest/gtest.h>

#include <glm/glm.hpp>

#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

#include "pipeline/core/rng.h"
#include "stages/terrain/terrain_stage.h"
#include "stages/terrain/tiles.h"

using namespace sylva;
using namespace sylva::terrain;

namespace {

using Kernel = FractalNoise::Kernel;

std::vector<Kernel> available_kernels() {
  std::vector<Kernel> ks;
  for (Kernel k : {Kernel::best, Kernel::portable, Kernel::avx2, Kernel::avx512})
    if (FractalNoise::kernel_available(k)) ks.push_back(k);
  return ks;
}

const char* kernel_name(Kernel k) {
  return k == Kernel::best ? "best" : k == Kernel::portable ? "portable" : k == Kernel::avx2 ? "avx2" : "avx512";
}

// Points that stress the kernels: random over a wide range, both signs, the simplex cell
// diagonal (x = z gives x0 = y0 exactly), lattice lines, signed zeros, tiny and huge values
// (the latter beyond the SIMD range, where heights() falls back to height()).
void stress_points(uint64_t seed, size_t random_count, std::vector<double>& x, std::vector<double>& z) {
  RandomStream rng(seed);
  for (size_t k = 0; k < random_count; ++k) {
    const double range = k % 3 == 0 ? 5.0 : k % 3 == 1 ? 500.0 : 1e5;
    x.push_back(rng.uniform(-range, range));
    z.push_back(k % 7 == 0 ? x.back() : rng.uniform(-range, range));
  }
  for (int a = -300; a <= 300; ++a)
    for (int b = -3; b <= 3; ++b) {
      x.push_back(a * 0.25);  // grid lines of a heightmap, integers and halves
      z.push_back(b * 12.5 + a * 0.125);
    }
  for (double v : {0.0, -0.0, 1e-300, -1e-300, 5e-324, 1.0, -1.0, 100.0, -100.0, 1e9, -1e9, 1e12,
                   -1e15, 1e300})
    for (double w : {0.0, -0.0, 3.25, -7.5, 1e12}) {
      x.push_back(v);
      z.push_back(w);
    }
}

void expect_bitwise_equal(const FractalNoise& n, const std::vector<double>& x,
                          const std::vector<double>& z, Kernel k) {
  std::vector<double> h(x.size());
  n.heights(x.data(), z.data(), x.size(), h.data(), k);
  size_t mismatches = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double ref = n.height(x[i], z[i]);
    if (std::bit_cast<uint64_t>(h[i]) != std::bit_cast<uint64_t>(ref)) {
      if (++mismatches <= 5)
        ADD_FAILURE() << kernel_name(k) << " at (" << x[i] << ", " << z[i] << "): " << h[i]
                      << " vs height() " << ref;
    }
  }
  EXPECT_EQ(mismatches, 0u) << kernel_name(k);
}

}  // namespace

TEST(terrain_noise_batch, every_kernel_matches_height_bitwise_on_random_and_edge_points) {
  std::vector<double> x, z;
  stress_points(17, 400000, x, z);
  const FractalNoise n(NoiseSettings{});  // the reference defaults
  for (Kernel k : available_kernels()) expect_bitwise_equal(n, x, z, k);
}

TEST(terrain_noise_batch, every_kernel_matches_height_bitwise_for_other_settings) {
  std::vector<double> x, z;
  stress_points(23, 20000, x, z);
  for (int variant = 0; variant < 4; ++variant) {
    NoiseSettings s;
    s.seed = 100 + static_cast<uint64_t>(variant);
    s.octaves = variant == 0 ? 1 : variant == 1 ? 3 : variant == 2 ? 12 : 20;
    s.frequency = variant == 0 ? 0.37 : 0.013;
    s.lacunarity = variant == 3 ? 1.5 : 2.1;
    s.gain = 0.6;
    s.vertical_scale = 7.0;
    s.x_scale = variant % 2 ? 0.5 : 3.0;
    s.z_scale = variant % 2 ? 2.0 : 0.75;
    const FractalNoise n(s);
    for (Kernel k : available_kernels()) expect_bitwise_equal(n, x, z, k);
  }
}

TEST(terrain_noise_batch, any_batch_length_and_alignment) {
  // The SIMD kernels step four or eight points at a time; tails and offsets must not change a bit.
  const FractalNoise n(NoiseSettings{});
  std::vector<double> x, z;
  stress_points(5, 64, x, z);
  for (Kernel k : available_kernels())
    for (size_t off = 0; off < 4; ++off)
      for (size_t len = 0; len <= 19; ++len) {
        std::vector<double> h(len + 1, 42.0);
        n.heights(x.data() + off, z.data() + off, len, h.data(), k);
        for (size_t i = 0; i < len; ++i)
          EXPECT_EQ(std::bit_cast<uint64_t>(h[i]), std::bit_cast<uint64_t>(n.height(x[off + i], z[off + i])))
              << kernel_name(k) << " off " << off << " len " << len << " i " << i;
        EXPECT_EQ(h[len], 42.0) << "wrote past the end";
      }
}

TEST(terrain_noise_batch, heights_row_is_float_of_height) {
  const FractalNoise n(NoiseSettings{});
  std::vector<double> x;
  for (int i = 0; i < 1000; ++i) x.push_back(-50.0 + i * 0.1001);
  std::vector<float> row(x.size());
  for (double z : {-50.0, -0.0, 13.37, 49.9}) {
    n.heights_row(x.data(), z, x.size(), row.data());
    for (size_t i = 0; i < x.size(); ++i)
      ASSERT_EQ(std::bit_cast<uint32_t>(row[i]), std::bit_cast<uint32_t>(static_cast<float>(n.height(x[i], z))))
          << x[i] << ", " << z;
  }
}

TEST(terrain_noise_batch, default_heightfield_equals_scalar_heights) {
  // The default scene's heightmap (w = 100, D = 4, 1025² samples), every sample.
  TerrainParams p;
  const TerrainLayout layout = make_layout(p);
  const FractalNoise noise(make_noise_settings(p, 1));
  const Heightfield hf = build_heightfield(layout, noise);
  ASSERT_EQ(hf.resolution(), 1025);
  size_t mismatches = 0;
  for (int j = 0; j < hf.resolution(); ++j)
    for (int i = 0; i < hf.resolution(); ++i) {
      const float ref = static_cast<float>(noise.height(hf.grid_coord(i), hf.grid_coord(j)));
      mismatches += std::bit_cast<uint32_t>(hf.sample(i, j)) != std::bit_cast<uint32_t>(ref);
    }
  EXPECT_EQ(mismatches, 0u);
}

TEST(terrain_tiles_fast_path, vertices_equal_the_per_vertex_reference) {
  // build() reads heights through a bordered block, a precomputed noise ring outside the
  // heightmap and SIMD shading; the reference computes each vertex from grid_height()
  // (noise.height() outside the heightmap) with the documented central differences.
  TerrainParams p;
  p.width = 30;
  p.depth = 2;
  p.tiles.leaf_vertices = 11;
  p.tiles.vertices = {6, 11, 11};
  p.noise.frequency = 0.09;
  const TerrainLayout layout = make_layout(p);
  const FractalNoise noise(make_noise_settings(p, 8));
  const Heightfield hf = build_heightfield(layout, noise);
  const TileBuilder tiles(layout, hf, noise);
  const QuadtreeGrid& grid = tiles.grid();
  const double uv_scale = static_cast<double>(int64_t{1} << (layout.depth + layout.texture_scale)) /
                          static_cast<double>(layout.leaf_steps());
  for (int64_t k = 0; k < grid.node_count(); ++k) {
    const TileKey key = grid.key(k);
    const Mesh m = tiles.build(key);
    const MeshPrimitive& pr = m.primitives.at(0);
    const int n = layout.vertices.at(static_cast<size_t>(key.level));
    const int64_t st = layout.stride(key.level);
    const double g = static_cast<double>(st) * hf.spacing();
    ASSERT_EQ(pr.positions.size(), static_cast<size_t>(layout.tile_vertex_count(key.level)));
    for (int b = 0; b < n; ++b)
      for (int a = 0; a < n; ++a) {
        const int64_t gi = key.i * layout.tile_steps(key.level) + a * st;
        const int64_t gj = key.j * layout.tile_steps(key.level) + b * st;
        const double hl = tiles.grid_height(gi - st, gj), hr = tiles.grid_height(gi + st, gj);
        const double hd = tiles.grid_height(gi, gj - st), hu = tiles.grid_height(gi, gj + st);
        glm::dvec3 nn((hl - hr) / (2 * g), 1.0, (hd - hu) / (2 * g));
        nn /= std::sqrt(nn.x * nn.x + nn.y * nn.y + nn.z * nn.z);
        glm::dvec3 t(2 * g, hr - hl, 0.0);
        t /= std::sqrt(t.x * t.x + t.y * t.y);
        const size_t v = static_cast<size_t>(b * n + a);
        EXPECT_EQ(pr.positions[v], glm::vec3(static_cast<float>(hf.grid_coord(gi)), tiles.grid_height(gi, gj),
                                             static_cast<float>(hf.grid_coord(gj))));
        EXPECT_EQ(pr.normals[v], glm::vec3(nn)) << key.name() << " " << a << "," << b;
        EXPECT_EQ(pr.tangents[v], glm::vec4(static_cast<float>(t.x), static_cast<float>(t.y), 0.0f, -1.0f));
        EXPECT_EQ(pr.uvs[v], glm::vec2(static_cast<float>(static_cast<double>(gi) * uv_scale),
                                       static_cast<float>(static_cast<double>(gj) * uv_scale)));
      }
    // Skirts copy their edge vertex (south, east, north, west), lowered by the skirt depth.
    for (int e = 0; e < 4; ++e)
      for (int q = 0; q < n; ++q) {
        const int a = e == 0 ? q : e == 1 ? n - 1 : e == 2 ? n - 1 - q : 0;
        const int b = e == 0 ? 0 : e == 1 ? q : e == 2 ? n - 1 : n - 1 - q;
        const size_t v = static_cast<size_t>(b * n + a), sv = static_cast<size_t>(n * n + e * n + q);
        glm::vec3 lowered = pr.positions[v];
        lowered.y -= static_cast<float>(tiles.skirt_depth());
        EXPECT_EQ(pr.positions[sv], lowered);
        EXPECT_EQ(pr.normals[sv], pr.normals[v]);
        EXPECT_EQ(pr.tangents[sv], pr.tangents[v]);
        EXPECT_EQ(pr.uvs[sv], pr.uvs[v]);
      }
  }
}
