// Benchmark of the ecosystem simulation at region scale (issue 17) with a real species set:
// the recipe's species and the sizes tables sylva-mesh measured for them (not the synthetic
// tables of ecosystem_bench). For each forest side it prints the initial placement time,
// the mean time per step against the mean population, the peak population and the peak
// RSS; then the fitted exponent k of time per step ~ plants^k (issue 17: k <= 1.1) and of
// the whole simulate() against the initial plants.
//
//   ecosystem_region_bench --recipe recipes/default.yaml --mesh-dir DATASET/mesh
//                          [--widths 250,500,1000,2000] [--steps 400] [--threads 0]
//                          [--set key=value]...
// Flat ground: the default species accept every elevation and slope, so the heightmap does
// not change their simulation (simulation.cpp skips the lookups; only plant heights differ).
// Widths run in increasing order, so the peak RSS printed after each is that run's.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <tbb/global_control.h>
#include <tbb/info.h>

#include "pipeline/core/log.h"
#include "pipeline/core/progress.h"
#include "pipeline/core/text.h"
#include "stages/ecosystem/ecosystem.h"

using namespace sylva;
using namespace sylva::ecosystem;

namespace {

struct Run {
  double width = 0;
  double seconds = 0;            // simulate()
  double placement_seconds = 0;  // simulate() minus the steps
  double step_seconds = 0;       // mean over steps
  double mean_plants = 0;        // mean population during the collision phase
  int64_t peak_plants = 0, initial = 0, final = 0;
  double rss_mib = 0;            // peak RSS of the process so far
};

double slope(const std::vector<double>& x, const std::vector<double>& y) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    double a = std::log(x[i]), b = std::log(y[i]);
    sx += a, sy += b, sxx += a * a, sxy += a * b;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

}  // namespace

int main(int argc, char** argv) {
  Progress::set_enabled(false);
  log::set_level(log::Level::kWarn);
  Options o;
  std::vector<double> widths = {250, 500, 1000, 2000};
  int steps = 400, threads = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--recipe") o.recipe = argv[i + 1];
    else if (a == "--mesh-dir") o.mesh_dir = argv[i + 1];
    else if (a == "--steps") steps = std::atoi(argv[i + 1]);
    else if (a == "--threads") threads = std::atoi(argv[i + 1]);
    else if (a == "--set") o.sets.push_back(argv[i + 1]);
    else if (a == "--widths") {
      widths.clear();
      for (const std::string& s : split(argv[i + 1], ',')) widths.push_back(*parse_double(s));
    } else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (o.recipe.empty() || o.mesh_dir.empty()) {
    std::fprintf(stderr,
                 "usage: ecosystem_region_bench --recipe RECIPE --mesh-dir DATASET/mesh "
                 "[--widths 250,500,1000] [--steps 400] [--threads N] [--set k=v]...\n");
    return 2;
  }
  std::sort(widths.begin(), widths.end());
  const int nthreads = threads > 0 ? threads : tbb::info::default_concurrency();
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism,
                         static_cast<size_t>(nthreads));
  std::printf("real species of %s (sizes from %s), %d steps, %d threads, flat ground\n",
              o.recipe.c_str(), o.mesh_dir.c_str(), steps, nthreads);
  std::vector<Run> runs;
  for (double w : widths) {
    o.width = w;
    SimulationInput in = load_input(o);
    in.params.steps = steps;
    // The population limit is the memory bound of the stage; the bench measures beyond it.
    in.params.max_plants = std::max<int64_t>(in.params.max_plants, 1'000'000'000);
    auto t0 = std::chrono::steady_clock::now();
    SimulationResult res = simulate(in);
    Run r;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    r.width = w;
    r.initial = static_cast<int64_t>(res.initial.size());
    r.final = static_cast<int64_t>(res.final.size());
    double sum_n = 0, sum_t = 0;
    for (size_t i = 0; i < res.step_seconds.size(); ++i) {
      sum_n += static_cast<double>(res.step_plants[i]), sum_t += res.step_seconds[i];
      r.peak_plants = std::max(r.peak_plants, res.step_plants[i]);
    }
    if (!res.step_seconds.empty()) {
      r.mean_plants = sum_n / static_cast<double>(res.step_seconds.size());
      r.step_seconds = sum_t / static_cast<double>(res.step_seconds.size());
    }
    r.placement_seconds = r.seconds - sum_t;
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    r.rss_mib = static_cast<double>(ru.ru_maxrss) / 1024.0;
    std::printf("  %7.0f m (%8.2f km²)  plants %9lld -> %9lld  mean %10.0f  peak %10lld  "
                "placement %8.2f s  %9.3f ms/step  simulate %8.2f s  peak RSS %7.0f MiB\n",
                w, w * w * 1e-6, static_cast<long long>(r.initial),
                static_cast<long long>(r.final), r.mean_plants,
                static_cast<long long>(r.peak_plants), r.placement_seconds,
                1e3 * r.step_seconds, r.seconds, r.rss_mib);
    std::fflush(stdout);
    runs.push_back(r);
  }
  if (runs.size() >= 2) {
    std::vector<double> n, t, n0, total;
    for (const Run& r : runs) {
      if (r.mean_plants <= 0 || r.step_seconds <= 0 || r.initial <= 0) continue;
      n.push_back(r.mean_plants), t.push_back(r.step_seconds);
      n0.push_back(static_cast<double>(r.initial)), total.push_back(r.seconds);
    }
    if (n.size() >= 2) {
      std::printf("fitted exponent, time per step ~ mean plants^k: k = %.3f (issue 17: <= 1.1)\n",
                  slope(n, t));
      std::printf("fitted exponent, simulate() ~ initial plants^k: k = %.3f\n", slope(n0, total));
    }
  }
  return 0;
}
