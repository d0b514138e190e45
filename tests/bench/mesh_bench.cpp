// Meshing throughput (issue 3): output vertices per second of sylva-mesh's library over
// the species × growth stage × variant set, with 1 and 2 threads in one run, plus the
// per-species vertex table of BENCHMARKS.md.
//
//   mesh_bench [--variants N] [--repeat R]
//
// Module strings come from the sylva-lsystem executable next to this one (build/bin),
// generated once into a temporary folder before anything is timed.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <malloc.h>
#include <string>
#include <unistd.h>
#include <vector>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include "pipeline/formats/module_string.h"
#include "pipeline/recipe/species.h"
#include "stages/mesh/mesh_stage.h"

using namespace sylva;
using namespace sylva::mesh;
using Clock = std::chrono::steady_clock;

namespace {
struct Node {
  const Species* sp;
  int stage, variant;
  ModuleString mods;
};
double cpu_seconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}
double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}
}  // namespace

int main(int argc, char** argv) {
  // Keep freed memory in the process between passes (a long-running driver does the same):
  // on this VM a fresh page costs more than meshing it.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  int variants = 3, repeat = 3;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--variants") variants = std::atoi(argv[i + 1]);
    else if (a == "--repeat") repeat = std::atoi(argv[i + 1]);
  }
  const std::filesystem::path bin = std::filesystem::canonical("/proc/self/exe").parent_path();
  const std::filesystem::path src = SYLVA_SOURCE_DIR;
  const auto tmp = std::filesystem::temp_directory_path() / ("sylva_mesh_bench_" + std::to_string(::getpid()));
  std::filesystem::create_directories(tmp);

  std::vector<Species> species;
  for (const char* n : {"aspen", "branching", "oak", "pine", "poplar", "twig"})
    species.push_back(load_species(src / "recipes" / "species" / (std::string(n) + ".yaml")));
  std::vector<Node> nodes;
  for (const auto& sp : species) {
    const auto& g = sp.params.growth;
    for (int s = 0; s <= g.max_iterations - g.min_iterations; ++s)
      for (int v = 0; v < std::min(variants, g.variants); ++v) {
        auto f = tmp / (sp.name + "_" + std::to_string(s) + "_" + std::to_string(v) + ".mods");
        std::string cmd = (bin / "sylva-lsystem").string() + " " + sp.file.string() + " -n " +
                          std::to_string(g.min_iterations + s) + " --seed 1 --model " +
                          std::to_string(v) + " -q -o " + f.string() + " 2>/dev/null";
        if (std::system(cmd.c_str()) != 0) {
          std::fprintf(stderr, "failed: %s\n", cmd.c_str());
          return 1;
        }
        nodes.push_back({&sp, s, v, read_module_file(f)});
      }
  }
  std::filesystem::remove_all(tmp);
  // Largest first, so that two threads finish together.
  std::stable_sort(nodes.begin(), nodes.end(),
                   [](const Node& a, const Node& b) { return a.mods.size() > b.mods.size(); });
  std::printf("mesh_bench: %zu nodes (species x growth stage x variant), %d variant(s)\n",
              nodes.size(), variants);

  // Per-phase cost on one thread: interpretation, LOD 0+1, LOD 2 (simplification).
  {
    double t_interp = 0, t_lods = 0;
    size_t v01 = 0, v2 = 0;
    for (const auto& n : nodes) {
      auto t0 = Clock::now();
      Skeleton sk = interpret(n.mods, turtle_options(*n.sp, 1, n.stage, n.variant, "bench"));
      t_interp += seconds_since(t0);
      auto t1 = Clock::now();
      std::array<LodCounts, kLodCount> c;
      auto lods = build_lods(sk, n.sp->params.geometry, n.sp->params.growth.scale, &c);
      t_lods += seconds_since(t1);
      v01 += c[0].branch_vertices + c[0].canopy_vertices + c[1].branch_vertices + c[1].canopy_vertices;
      v2 += c[2].branch_vertices + c[2].canopy_vertices;
    }
    std::printf("phases (1 thread): interpret %.3f s, build LOD 0/1/2 %.3f s; output %zu LOD 0+1 "
                "and %zu LOD 2 vertices\n", t_interp, t_lods, v01, v2);
  }

  auto pass = [&](int threads, size_t& vertices, double& cpu) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
    std::vector<size_t> counts(nodes.size());
    double c0 = cpu_seconds();
    auto t0 = Clock::now();
    tbb::parallel_for(size_t(0), nodes.size(), [&](size_t i) {
      const Node& n = nodes[i];
      TreeModel t = make_tree(*n.sp, n.mods, 1, n.stage, n.variant, "bench");
      size_t v = 0;
      for (const auto& c : t.counts) v += c.branch_vertices + c.canopy_vertices;
      counts[i] = v;
    }, tbb::simple_partitioner());
    double s = seconds_since(t0);
    cpu = cpu_seconds() - c0;
    vertices = 0;
    for (size_t c : counts) vertices += c;
    return s;
  };
  std::vector<double> one, two, cpu1;
  size_t vertices = 0;
  double cpu = 0;
  pass(1, vertices, cpu);  // warm-up: page in the allocator's arenas
  for (int r = 0; r < repeat; ++r) {
    one.push_back(pass(1, vertices, cpu));
    cpu1.push_back(cpu);
    two.push_back(pass(2, vertices, cpu));
  }
  double b1 = *std::min_element(one.begin(), one.end());
  double b2 = *std::min_element(two.begin(), two.end());
  double c1 = *std::min_element(cpu1.begin(), cpu1.end());
  const double mv = static_cast<double>(vertices) / 1e6;
  std::printf("all LODs: %zu output vertices per pass (best of %d passes)\n", vertices, repeat);
  std::printf("1 thread : wall %.3f s  %.2f M vertices/s; CPU %.3f s  %.2f M vertices/s per core\n", b1,
              mv / b1, c1, mv / c1);
  std::printf("2 threads: wall %.3f s  %.2f M vertices/s  speedup %.2f\n", b2, mv / b2, b1 / b2);

  // The paper-style table at the oldest growth stage, variant 0.
  std::printf("\n| species | N | stage (iterations) | LOD 0 branches / canopy | LOD 1 branches / canopy | LOD 2 branches / canopy |\n|---|---|---|---|---|---|\n");
  for (const auto& sp : species) {
    const auto& g = sp.params.growth;
    int last = g.max_iterations - g.min_iterations;
    for (const auto& n : nodes)
      if (n.sp == &sp && n.stage == last && n.variant == 0) {
        TreeModel t = make_tree(sp, n.mods, 1, n.stage, 0, "bench");
        const auto& c = t.counts;
        std::printf("| %s | %d | %d (%d) | %zu / %zu | %zu / %zu | %zu / %zu |\n", sp.name.c_str(),
                    sp.params.geometry.edges, last, g.max_iterations, c[0].branch_vertices,
                    c[0].canopy_vertices, c[1].branch_vertices, c[1].canopy_vertices,
                    c[2].branch_vertices, c[2].canopy_vertices);
      }
  }
  return 0;
}
