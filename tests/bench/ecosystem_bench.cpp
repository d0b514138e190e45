// Benchmark of the ecosystem simulation (issue 5): time per step against plant count on
// forests from 1 ha to 1 km², the fitted exponent (must be ≤ 1.15), 400 steps on 1 km²
// (budget ≤ 30 s on 2 cores), and the 1 vs 2 thread ratio measured in the same run.
// Species: the reference's default.yaml set (6 species at density 0.5) with synthetic sizes
// tables (tests/ecosystem/synthetic_species.h).
//
//   ecosystem_bench [--maps DIR] [--sizes 100,200,500,1000,2000] [--steps 400]
// --maps writes DIR/<scene>/{plants.csv,map_initial.png,map.png,stats.json} for the default
// scene (100 m, 400 steps), the paper's figure (100 m, 1000 steps) and the 1 km² forest.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <tbb/global_control.h>

#include "pipeline/core/progress.h"
#include "pipeline/core/text.h"
#include "stages/ecosystem/ecosystem.h"
#include "tests/ecosystem/synthetic_species.h"

using namespace sylva;
using namespace sylva::ecosystem;

namespace {

struct Run {
  double width = 0;
  int steps = 0;
  int threads = 0;
  double seconds = 0;           // simulate() wall time
  double mean_plants = 0;       // mean population during the collision phase
  double seconds_per_step = 0;  // mean over steps
  size_t initial = 0, final = 0;
};

Run bench(double width, int steps, int threads, const std::string& maps_dir = "",
          const std::string& scene = "") {
  SimulationInput in;
  in.width = width;
  in.params.steps = steps;
  in.species = testing::default_scene_species();
  in.seed = 1;
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism,
                         static_cast<size_t>(threads));
  auto t0 = std::chrono::steady_clock::now();
  SimulationResult res = simulate(in);
  Run r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.width = width, r.steps = steps, r.threads = threads;
  r.initial = res.initial.size(), r.final = res.final.size();
  double sum_n = 0, sum_t = 0;
  for (size_t i = 0; i < res.step_seconds.size(); ++i)
    sum_n += static_cast<double>(res.step_plants[i]), sum_t += res.step_seconds[i];
  if (!res.step_seconds.empty()) {
    r.mean_plants = sum_n / static_cast<double>(res.step_seconds.size());
    r.seconds_per_step = sum_t / static_cast<double>(res.step_seconds.size());
  }
  if (!maps_dir.empty()) {
    in.params.map_size = 1024;
    write_outputs(std::filesystem::path(maps_dir) / scene, in, res, summarise(in, res));
  }
  return r;
}

void print(const Run& r) {
  std::printf("  w = %6.0f m  threads %d  steps %4d  plants %7zu -> %7zu  mean %9.0f  "
              "%8.3f ms/step  total %7.2f s\n",
              r.width, r.threads, r.steps, r.initial, r.final, r.mean_plants,
              1e3 * r.seconds_per_step, r.seconds);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  Progress::set_enabled(false);
  std::string maps;
  std::vector<double> widths = {100, 200, 500, 1000, 2000};
  int steps = 400;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--maps") maps = argv[i + 1];
    else if (a == "--steps") steps = std::atoi(argv[i + 1]);
    else if (a == "--sizes") {
      widths.clear();
      for (const std::string& s : split(argv[i + 1], ',')) widths.push_back(*parse_double(s));
    }
  }
  if (!maps.empty()) {
    std::printf("maps into %s\n", maps.c_str());
    print(bench(100, 400, 2, maps, "default_scene"));
    print(bench(100, 1000, 2, maps, "figure_1000_steps"));
  }

  std::printf("time per step against plant count (%d steps, 2 threads):\n", steps);
  std::vector<Run> runs;
  for (double w : widths) {
    bool big = w == 1000;
    runs.push_back(bench(w, steps, 2, big && !maps.empty() ? maps : "", "forest_1km2"));
    print(runs.back());
  }
  // Least-squares slope of log(seconds per step) against log(mean plants).
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (const Run& r : runs) {
    if (r.mean_plants <= 0 || r.seconds_per_step <= 0) continue;
    double x = std::log(r.mean_plants), y = std::log(r.seconds_per_step);
    sx += x, sy += y, sxx += x * x, sxy += x * y, ++n;
  }
  if (n >= 2) {
    double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    std::printf("fitted exponent (time per step ~ plants^k): k = %.3f (budget <= 1.15)\n", slope);
  }
  for (const Run& r : runs)
    if (r.width == 1000)
      std::printf("%d steps on %.0f m x %.0f m: %.2f s (budget <= 30 s on 2 cores)\n", r.steps,
                  r.width, r.width, r.seconds);

  std::printf("threads (same run, w = 2000 m):\n");
  Run one = bench(2000, steps, 1), two = bench(2000, steps, 2);
  print(one);
  print(two);
  std::printf("speed-up 2 vs 1 threads: %.2fx\n", one.seconds / two.seconds);
  return 0;
}
