// Terrain benchmark: heightmap samples/s (8-octave simplex FBm), tile vertices/s (grid,
// normals, tangents, uvs, skirts for every quadtree level; no file writing), their
// combination as terrain vertices/s, and ground-cover instances/s, each with 1 and 2
// threads in one run, the cost of one leaf tile's cover generated on demand (surface from
// the noise + placement, µs per tile), and checksums of the heightmap and tile bits (an optimisation must
// leave them unchanged). Default scene: w = 100, D = 4, 65 vertices per tile side.
// Prints figures; asserts nothing. Target (issue 4): ≥ 20 M terrain vertices/s per core.
#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <functional>
#include <utility>
#include <vector>

#include "pipeline/core/hash.h"
#include "pipeline/recipe/estimates.h"
#include "pipeline/terrain/ground_cover.h"
#include "stages/terrain/terrain_stage.h"
#include "stages/terrain/tiles.h"

using namespace sylva;
using namespace sylva::terrain;

namespace {
double cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
// Best wall-clock seconds of `repeats` runs; `cpu` receives the process CPU seconds of that
// run (on a shared, oversubscribed VM the CPU time gives the per-core rate).
double best_seconds(int repeats, const std::function<void()>& f, double* cpu = nullptr) {
  double best = 1e30;
  for (int r = 0; r < repeats; ++r) {
    const double c0 = cpu_now();
    auto t0 = std::chrono::steady_clock::now();
    f();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (wall < best) {
      best = wall;
      if (cpu) *cpu = cpu_now() - c0;
    }
  }
  return best;
}
}  // namespace

int main() {
  TerrainParams p;  // default scene, with the default recipe's rock model
  p.ground_cover.models.push_back({"rock", "models/rock.obj", "rock", 1.0, 0.3, {0.75, 1.2}, -0.1, 0.1});
  const TerrainLayout layout = make_layout(p);
  const CoverPlan plan(p, 1, 0);
  const FractalNoise noise(make_noise_settings(p, 1));
  Heightfield hf = build_heightfield(layout, noise);
  const TileBuilder tiles(layout, hf, noise);
  const QuadtreeGrid& grid = tiles.grid();
  const double samples = static_cast<double>(hf.resolution()) * hf.resolution();
  const double verts = static_cast<double>(layout.total_vertices());

  const FractalNoise::Kernel kernel = FractalNoise::best_kernel();
  std::printf("terrain_bench: w=%g D=%d, %d vertices/tile side, heightmap %d^2, %lld tiles, %.0f tile vertices, "
              "noise kernel %s\n",
              p.width, p.depth, layout.vertices.back(), hf.resolution(),
              static_cast<long long>(grid.node_count()), verts,
              kernel == FractalNoise::Kernel::avx512 ? "avx512"
              : kernel == FractalNoise::Kernel::avx2 ? "avx2"
                                                     : "portable");
  {
    // Fingerprint of the exact output bits: an optimisation must leave it unchanged.
    Hasher hm, tl;
    auto bytes = [](const auto& v) {
      return std::string_view(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(v[0]));
    };
    hm.add(bytes(hf.samples()));
    for (int64_t k = 0; k < grid.node_count(); ++k) {
      const Mesh m = tiles.build(grid.key(k));
      for (const auto& pr : m.primitives)
        tl.add(bytes(pr.positions)).add(bytes(pr.normals)).add(bytes(pr.tangents)).add(bytes(pr.uvs)).add(bytes(pr.indices));
      tl.add(m.extras.dump());
    }
    std::printf("checksums: heightmap %s | tiles %s\n", hm.finish().hex().c_str(), tl.finish().hex().c_str());
  }
  double t_hm[3] = {}, t_tiles[3] = {}, t_gc[3] = {}, c_hm[3] = {}, c_tiles[3] = {}, c_gc[3] = {};
  double instances = 0;
  for (int threads : {1, 2}) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
    t_hm[threads] = best_seconds(3, [&] { Heightfield h = build_heightfield(layout, noise); }, &c_hm[threads]);
    // Tiles include the TileBuilder set-up (skirt depth, the noise ring outside the heightmap).
    t_tiles[threads] = best_seconds(3, [&] {
      const TileBuilder builder(layout, hf, noise);
      tbb::parallel_for(tbb::blocked_range<int64_t>(0, grid.node_count(), 1), [&](const auto& r) {
        for (int64_t k = r.begin(); k < r.end(); ++k) {
          Mesh m = builder.build(grid.key(k));
          if (m.primitives.empty()) std::abort();
        }
      });
    }, &c_tiles[threads]);
    // Ground cover: the default densities (grass, ferns, leaves, the rock) placed in every
    // leaf tile by the shared generator on the heightmap's samples (what sylva-terrain does).
    instances = static_cast<double>(plan.planned_total());
    t_gc[threads] = best_seconds(3, [&] {
      tbb::parallel_for(tbb::blocked_range<int64_t>(0, plan.leaf_count(), 1), [&](const auto& r) {
        for (int64_t l = r.begin(); l < r.end(); ++l) {
          const TileKey key = plan.leaf_key(l);
          const auto cover = generate_tile_cover(plan, TileSurface(hf, grid.bounds(key)), key);
          if (static_cast<int64_t>(cover.size()) != plan.leaf_total(l)) std::abort();
        }
      });
    }, &c_gc[threads]);
  }
  for (int threads : {1, 2}) {
    std::printf("threads %d: heightmap %.1f M samples/s | tile meshes %.1f M vertices/s | terrain total "
                "(heightmap + tiles) %.1f M vertices/s | ground cover %.2f M instances/s\n",
                threads, samples / t_hm[threads] / 1e6, verts / t_tiles[threads] / 1e6,
                verts / (t_hm[threads] + t_tiles[threads]) / 1e6, instances / t_gc[threads] / 1e6);
  }
  std::printf("per core (1 thread, CPU time): heightmap %.1f M samples/s | tile meshes %.1f M vertices/s | "
              "terrain total %.1f M vertices/s | ground cover %.2f M instances/s\n",
              samples / c_hm[1] / 1e6, verts / c_tiles[1] / 1e6, verts / (c_hm[1] + c_tiles[1]) / 1e6,
              instances / c_gc[1] / 1e6);
  std::printf("2-thread speed-up: heightmap %.2fx, tiles %.2fx, ground cover %.2fx\n", t_hm[1] / t_hm[2],
              t_tiles[1] / t_tiles[2], t_gc[1] / t_gc[2]);
  // Ground cover on demand (1 thread, CPU time): what a reader pays per leaf tile without the
  // heightmap: the tile's surface from the noise ((n + 4)² samples), then the placement.
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    const int64_t leaves = plan.leaf_count();
    double c_surface = 0, c_tile = 0, c_place = 0;
    best_seconds(3, [&] {
      for (int64_t l = 0; l < leaves; ++l) {
        const TileSurface s(plan, plan.leaf_key(l));
        if (s.resolution() != hf.resolution()) std::abort();
      }
    }, &c_surface);
    best_seconds(3, [&] {
      for (int64_t l = 0; l < leaves; ++l)
        if (static_cast<int64_t>(generate_tile_cover(plan, plan.leaf_key(l)).size()) != plan.leaf_total(l)) std::abort();
    }, &c_tile);
    best_seconds(3, [&] {
      for (int64_t l = 0; l < leaves; ++l) {
        const TileKey key = plan.leaf_key(l);
        if (generate_tile_cover(plan, TileSurface(hf, grid.bounds(key)), key).empty()) std::abort();
      }
    }, &c_place);
    double c_plan = 0;
    best_seconds(3, [&] {
      const CoverPlan again(p, 1, 0);
      if (again.planned_total() != plan.planned_total()) std::abort();
    }, &c_plan);
    std::printf("ground cover on demand (1 thread, CPU time): %.0f instances per leaf tile; per tile %.0f us "
                "(surface from the noise %.0f us, placement on the heightmap %.0f us); plan %.2f ms for %lld leaves\n",
                static_cast<double>(plan.planned_total()) / static_cast<double>(leaves), c_tile / leaves * 1e6,
                c_surface / leaves * 1e6, c_place / leaves * 1e6, c_plan * 1e3, static_cast<long long>(leaves));
    // A landscape plan: 1 km², depth 9 (4^9 leaves), counts and ids computed once.
    TerrainParams big = p;
    big.width = 1000;
    big.depth = 9;
    big.tiles.leaf_vertices = 9;
    best_seconds(1, [&] { const CoverPlan lp(big, 1, 0); }, &c_plan);
    std::printf("plan of w = 1000, D = 9 (262144 leaves): %.0f ms\n", c_plan * 1e3);
  }
  // Each available noise kernel alone, 1 thread, on the same grid (the heightmap row by row):
  // what a CPU without AVX-512 or AVX2 gets.
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    const int n = hf.resolution();
    std::vector<double> xs(static_cast<size_t>(n)), zs(static_cast<size_t>(n)), out(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) xs[static_cast<size_t>(i)] = hf.grid_coord(i);
    for (auto [k, name] : {std::pair{FractalNoise::Kernel::avx512, "avx512"},
                           std::pair{FractalNoise::Kernel::avx2, "avx2"},
                           std::pair{FractalNoise::Kernel::portable, "portable"}}) {
      if (!FractalNoise::kernel_available(k)) continue;
      double cpu = 0;
      best_seconds(3, [&] {
        for (int j = 0; j < n; ++j) {
          std::fill(zs.begin(), zs.end(), hf.grid_coord(j));
          noise.heights(xs.data(), zs.data(), xs.size(), out.data(), k);
        }
      }, &cpu);
      std::printf("noise kernel %s alone (1 thread, CPU time): %.1f M samples/s\n", name, samples / cpu / 1e6);
    }
  }
  return 0;
}
