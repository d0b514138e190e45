// sylva-export on the default-scale synthetic forest (5 species × 3 LODs of 150k/50k/17k
// vertices, 100 trees, 64 terrain tiles, 150k grass; tests/support/demo_forest.h, written as a
// real dataset by the sylva_test_scene tool beside this executable and read back through the
// exporter's scene reader): file size and time of the
// uncompressed, Draco and meshopt exports, 1 vs 2 threads, against `gltf-transform draco`
// run on our uncompressed file with its default quantisation (14/10/12, generic 10, speed
// 5; Sylva's Draco defaults: POSITION the fewest bits ≤ 14 within 1 mm, NORMAL 8), all in
// one run. Medians of `kRuns` repetitions. tests/bench/export_peers_bench.sh compares a
// real dataset against gltf-transform and gltfpack.
//
//   export_bench [GLTF_TRANSFORM]   (default: tests/export/node_modules/.bin/gltf-transform)

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <sys/resource.h>
#include <ctime>

#include <tbb/global_control.h>

#include "pipeline/core/atomic_file.h"
#include "stages/export/export.h"
#include "stages/export/stage.h"

namespace fs = std::filesystem;
using namespace sylva;
using namespace sylva::exporter;

namespace {
constexpr int kRuns = 3;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Figure {
  size_t bytes = 0;
  double seconds = 0;  // wall clock, median
  double cpu = 0;      // CPU seconds of all threads, median (robust on a loaded machine)
};

double cpu_self() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}
double cpu_children() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

Figure ours(const ExportScene& scene, const std::string& compression, int threads,
           bool compress_instances = true) {
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
  ExportParams p;
  p.compression = compression;
  p.instances.compress = compress_instances;
  std::vector<double> t, c;
  Figure f;
  for (int i = 0; i < kRuns; ++i) {
    ExportStats s;
    const double c0 = cpu_self();
    f.bytes = export_glb(scene, p, &s).size();
    c.push_back(cpu_self() - c0);
    t.push_back(s.total_seconds);
  }
  f.seconds = median(t);
  f.cpu = median(c);
  return f;
}

Figure timed_system(const std::string& cmd) {
  std::vector<double> t, c;
  for (int i = 0; i < kRuns; ++i) {
    const double c0 = cpu_children();
    const auto t0 = std::chrono::steady_clock::now();
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "failed: %s\n", cmd.c_str());
      std::exit(1);
    }
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    c.push_back(cpu_children() - c0);
  }
  Figure f;
  f.seconds = median(t);
  f.cpu = median(c);
  return f;
}
}  // namespace

int main(int argc, char** argv) {
  const std::string gt = argc > 1 ? argv[1] : SYLVA_SOURCE_DIR "/tests/export/node_modules/.bin/gltf-transform";
  const fs::path dir = fs::temp_directory_path() / ("sylva_export_bench_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path tool = fs::path(argv[0]).parent_path() / "sylva_test_scene";
  const std::string write = "'" + tool.string() + "' demo '" + (dir / "dataset").string() + "' >/dev/null";
  if (std::system(write.c_str()) != 0) {
    std::fprintf(stderr, "export_bench: %s failed (build the sylva_test_scene target)\n", write.c_str());
    return 1;
  }
  RunOptions scene_options;
  scene_options.scene = dir / "dataset/quadtree/scene.sylvascene";
  const ExportScene scene = load_scene(scene_options);
  size_t vertices = 0;
  for (const PooledModel& m : scene.models)
    for (const Mesh& l : m.lods) vertices += l.vertex_count();
  for (const TerrainTile& t : scene.terrain) vertices += t.mesh.vertex_count();
  std::printf("scene: %zu models, %zu pooled vertices, %zu terrain tiles, %zu trees, %zu instances (built in %.2f s)\n",
              scene.models.size(), vertices, scene.terrain.size(), scene.plant_count(),
              scene.instance_count(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());

  const Figure none = ours(scene, "none", 2);
  const Figure draco1 = ours(scene, "draco", 1), draco2 = ours(scene, "draco", 2);
  const Figure meshopt2 = ours(scene, "meshopt", 2);
  const Figure draco_raw = ours(scene, "draco", 2, /*compress_instances=*/false);
  {
    ExportParams p;
    p.compression = "none";
    write_file_atomic(dir / "forest_none.glb", export_glb(scene, p));
  }
  const std::string env = "NO_COLOR=1 FORCE_COLOR=0 ";
  const std::string in = (dir / "forest_none.glb").string(), out = (dir / "forest_gt.glb").string();
  const Figure gt_copy = timed_system(env + gt + " copy " + in + " " + (dir / "copy.glb").string() + " >/dev/null 2>&1");
  const Figure gt_draco = timed_system(env + gt + " draco " + in + " " + out +
                                       " --method edgebreaker --encode-speed 5 --decode-speed 5"
                                       " --quantize-position 14 --quantize-normal 10"
                                       " --quantize-texcoord 12 --quantize-generic 10 >/dev/null 2>&1");
  const size_t gt_bytes = fs::file_size(out);

  auto mib = [](size_t b) { return static_cast<double>(b) / (1024.0 * 1024.0); };
  auto row = [&](const char* name, const Figure& f, size_t bytes) {
    std::printf("| %s | %.2f | %.2f | %.2f | 1/%.1f |\n", name, mib(bytes), f.seconds, f.cpu,
                double(none.bytes) / double(bytes));
  };
  std::printf("\n| export | size (MiB) | wall (s) | CPU (s) | size vs uncompressed |\n|---|---|---|---|---|\n");
  row("sylva none, 2 threads", none, none.bytes);
  row("sylva draco, 1 thread", draco1, draco1.bytes);
  row("sylva draco, 2 threads", draco2, draco2.bytes);
  row("sylva draco, raw float instance streams (only KHR_draco required), 2 threads", draco_raw, draco_raw.bytes);
  row("sylva meshopt, 2 threads", meshopt2, meshopt2.bytes);
  row("gltf-transform draco (whole process)", gt_draco, gt_bytes);
  std::printf("| gltf-transform copy (read + write only) | — | %.2f | %.2f | — |\n", gt_copy.seconds, gt_copy.cpu);
  std::printf("\nratios (same run): size draco-with-raw-instances/gltf-transform = %.3f\n", double(draco_raw.bytes) / double(gt_bytes));
  std::printf("ratios (same run): size draco/gltf-transform = %.3f; wall draco(2 thr)/gltf-transform = %.3f; "
              "CPU draco/gltf-transform = %.3f; CPU draco/gltf-transform draco-only (minus copy) = %.3f; "
              "wall 1->2 threads speed-up %.2fx\n",
              double(draco2.bytes) / double(gt_bytes), draco2.seconds / gt_draco.seconds,
              draco2.cpu / gt_draco.cpu, draco2.cpu / std::max(gt_draco.cpu - gt_copy.cpu, 1e-3),
              draco1.seconds / draco2.seconds);
  fs::remove_all(dir);
  return 0;
}
