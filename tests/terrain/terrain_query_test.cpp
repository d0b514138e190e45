// The shared terrain query library: noise, heightfield + EXR, quadtree node geometry.
#include <gtest/gtest.h>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include <cmath>
#include <cstring>

#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "pipeline/terrain/heightfield.h"
#include "pipeline/terrain/noise.h"
#include "pipeline/terrain/quadtree_grid.h"
#include "terrain_test_util.h"

using namespace sylva;
using namespace sylva::terrain;
using namespace sylva::terrain::testing;

static const char* const GOLDEN_NOISE_HASH = "5db2c0f6d35024c2712e36efba097564";

namespace {
NoiseSettings reference_settings(uint64_t seed) {
  NoiseSettings s;  // the reference defaults: 8 octaves, lacunarity 2, gain 0.5, 0.01, ×3
  s.seed = seed;
  return s;
}
}  // namespace

TEST(terrain_noise, deterministic_and_seeded) {
  FractalNoise a(reference_settings(5)), b(reference_settings(5)), c(reference_settings(6));
  int differ = 0;
  for (int k = 0; k < 200; ++k) {
    const double x = -50 + k * 0.537, z = 30 - k * 0.291;
    EXPECT_EQ(a.height(x, z), b.height(x, z));
    differ += a.height(x, z) != c.height(x, z);
  }
  EXPECT_GT(differ, 190);
}

TEST(terrain_noise, golden_heights_identical_on_every_machine) {
  // XXH3 of the exact bits of 64×64 heights of seed 42: a change of the kernel, the
  // permutation shuffle or a fused multiply-add anywhere changes it.
  FractalNoise n(reference_settings(42));
  std::string bits;
  for (int j = 0; j < 64; ++j)
    for (int i = 0; i < 64; ++i) {
      double h = n.height(-50 + i * 1.5625, -50 + j * 1.5625);
      bits.append(reinterpret_cast<const char*>(&h), sizeof h);
    }
  EXPECT_EQ(hash_text(bits).hex(), GOLDEN_NOISE_HASH);
}

TEST(terrain_noise, range_about_vertical_scale) {
  FractalNoise n(reference_settings(3));
  double lo = 1e9, hi = -1e9;
  for (int j = 0; j < 300; ++j)
    for (int i = 0; i < 300; ++i) {
      double h = n.height(i * 0.71 - 100, j * 0.71 - 100);
      lo = std::min(lo, h), hi = std::max(hi, h);
    }
  EXPECT_LT(hi, 3.0);
  EXPECT_GT(lo, -3.0);
  EXPECT_GT(hi - lo, 1.0);  // not flat
}

TEST(terrain_noise, analytic_gradient_matches_finite_differences) {
  FractalNoise n(reference_settings(11));
  const double e = 1e-5;
  for (int k = 0; k < 500; ++k) {
    const double x = -60 + k * 0.2413, z = 45 - k * 0.1771;
    double gx, gz;
    const double h = n.height_and_gradient(x, z, gx, gz);
    EXPECT_EQ(h, n.height(x, z));
    const double fx = (n.height(x + e, z) - n.height(x - e, z)) / (2 * e);
    const double fz = (n.height(x, z + e) - n.height(x, z - e)) / (2 * e);
    EXPECT_NEAR(gx, fx, 1e-5 + 1e-4 * std::abs(fx)) << x << "," << z;
    EXPECT_NEAR(gz, fz, 1e-5 + 1e-4 * std::abs(fz));
    glm::dvec3 nn = n.normal(x, z);
    EXPECT_NEAR(glm::dot(nn, nn), 1.0, 1e-12);
    EXPECT_NEAR(nn.x / nn.y, -gx, 1e-9);
  }
}

TEST(terrain_grid, index_key_round_trip_and_shared_edges) {
  QuadtreeGrid g(100, 4);
  EXPECT_EQ(g.node_count(), 1 + 4 + 16 + 64 + 256);
  for (int64_t k = 0; k < g.node_count(); ++k) EXPECT_EQ(g.index(g.key(k)), k);
  EXPECT_EQ(g.key(1), (TileKey{1, 0, 0}));
  EXPECT_EQ(g.key(5 + 4 + 1), (TileKey{2, 1, 1}));
  Bounds2 a = g.bounds({4, 3, 7}), b = g.bounds({4, 4, 7});
  EXPECT_EQ(a.x1, b.x0);
  EXPECT_DOUBLE_EQ(a.width(), 6.25);
  EXPECT_EQ(g.bounds({0, 0, 0}).x0, -50.0);
  EXPECT_EQ(g.bounds({0, 0, 0}).z1, 50.0);
  EXPECT_EQ(g.leaf_at(-50, -50), (TileKey{4, 0, 0}));
  EXPECT_EQ(g.leaf_at(50, 50), (TileKey{4, 15, 15}));
  EXPECT_EQ(g.leaf_at(0.1, -0.1), (TileKey{4, 8, 7}));
  EXPECT_EQ(TileKey({4, 3, 12}).name(), "L4_3_12");
}

TEST(terrain_heightfield, queries_follow_the_tile_triangles) {
  Heightfield hf(4.0, 5);  // spacing 1, samples at -2, -1, 0, 1, 2
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 5; ++i) hf.at(i, j) = static_cast<float>(i * i + 2 * j);
  EXPECT_EQ(hf.height(-1, 0), hf.sample(1, 2));
  // Cell (1, 1) spans x ∈ [-1, 0], z ∈ [-1, 0]; diagonal (2,1)–(1,2).
  const double h00 = hf.sample(1, 1), h10 = hf.sample(2, 1), h01 = hf.sample(1, 2), h11 = hf.sample(2, 2);
  EXPECT_DOUBLE_EQ(hf.height(-0.75, -0.75), h00 + 0.25 * (h10 - h00) + 0.25 * (h01 - h00));
  EXPECT_DOUBLE_EQ(hf.height(-0.25, -0.25), h11 + 0.25 * (h01 - h11) + 0.25 * (h10 - h11));
  EXPECT_DOUBLE_EQ(hf.height_bilinear(-0.5, -0.5), 0.25 * (h00 + h10 + h01 + h11));
  EXPECT_EQ(hf.height(-10, -10), hf.sample(0, 0));  // clamped
  glm::dvec3 n = hf.normal(0.3, 0.6);
  EXPECT_NEAR(glm::length(n), 1.0, 1e-12);
  EXPECT_LT(n.x, 0);  // height grows with x and z: the normal leans back
  EXPECT_LT(n.z, 0);
}

TEST(terrain_heightfield, exr_round_trip_is_bitwise_with_extent) {
  fs::path d = scratch("exr");
  Heightfield hf(12.5, 33);
  FractalNoise n(reference_settings(9));
  for (int j = 0; j < 33; ++j)
    for (int i = 0; i < 33; ++i) hf.at(i, j) = static_cast<float>(n.height(hf.grid_coord(i), hf.grid_coord(j)));
  hf.noise_description = "terrain.noise.octaves = 8\n";
  hf.seed = "9";
  write_heightmap_exr(d / "h.exr", hf);
  Heightfield back = read_heightmap_exr(d / "h.exr");
  EXPECT_EQ(back.width(), 12.5);
  EXPECT_EQ(back.resolution(), 33);
  EXPECT_EQ(back.samples(), hf.samples());
  EXPECT_EQ(back.seed, "9");
  EXPECT_EQ(back.noise_description, hf.noise_description);
  EXPECT_EQ(slurp(d / "h.exr").substr(0, 4), std::string("\x76\x2f\x31\x01", 4));  // EXR magic
  // Not a heightmap / missing.
  write_text(d / "junk.exr", "not an exr");
  EXPECT_THROW(read_heightmap_exr(d / "junk.exr"), InputError);
  EXPECT_THROW(read_heightmap_exr(d / "missing.exr"), IoError);
  // A flat heightmap (ZIP compresses it most) of 1025² samples still reads.
  Heightfield flat(100, 1025);
  write_heightmap_exr(d / "flat.exr", flat);
  EXPECT_EQ(read_heightmap_exr(d / "flat.exr").samples(), flat.samples());
  // Soak finding: a 10 KB file whose header declares a 20001² window made the reader
  // allocate 1.6 GB: it cannot hold the samples, and is refused before any allocation.
  const fs::path regression =
      fs::path(SYLVA_SOURCE_DIR) / "tests/fuzz/regressions/fuzz_heightmap_exr/data_window_20001.exr";
  try {
    read_heightmap_exr(regression);
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("holds even compressed"), std::string::npos) << e.what();
  }
}
