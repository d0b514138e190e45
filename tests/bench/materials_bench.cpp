// Materials benchmark: procedural texture texels/s (bark of each style, a leaf with its HL2
// maps, grass and fern cards, forest floor, rock) and Preetham sky texels/s, each with 1 and
// 2 threads in one run; also the sun estimation on a 1024×512 map. Generation only (no PNG
// encoding). Prints the best of 3 wall-clock runs and the process CPU time of that run (on
// the shared VM the CPU time gives the per-core rate). Asserts nothing.
#include <tbb/global_control.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

#include "pipeline/materials/sky.h"
#include "pipeline/materials/textures.h"

using namespace sylva::materials;

namespace {
double cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double best_seconds(int repeats, const std::function<void()>& f, double* cpu) {
  double best = 1e30;
  for (int r = 0; r < repeats; ++r) {
    const double c0 = cpu_now();
    const auto t0 = std::chrono::steady_clock::now();
    f();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (wall < best) best = wall, *cpu = cpu_now() - c0;
  }
  return best;
}
struct Case {
  std::string name;
  double texels;
  std::function<void()> run;
};
}  // namespace

int main() {
  const uint64_t key = material_key(1, "bench");
  std::vector<Case> cases;
  for (BarkStyle s : {BarkStyle::kSmooth, BarkStyle::kFurrowed, BarkStyle::kPlated, BarkStyle::kGeneric})
    cases.push_back({"bark " + std::string(to_string(s)) + " 512^2", 512.0 * 512, [s, key] {
                       BarkOptions o;
                       o.style = s;
                       make_bark(o, key);
                     }});
  cases.push_back({"leaf lobed 256x512 (+HL2)", 256.0 * 512, [key] {
                     LeafOptions o;
                     o.shape = LeafShape::kLobed;
                     make_leaf(o, key);
                   }});
  cases.push_back({"grass card 512^2", 512.0 * 512, [key] { make_grass_card({}, key); }});
  cases.push_back({"fern2 card 512^2", 512.0 * 512, [key] { make_fern_card({512, 512, 2}, key); }});
  cases.push_back({"terrain 512^2", 512.0 * 512, [key] { make_terrain({}, key); }});
  cases.push_back({"rock 512^2", 512.0 * 512, [key] { make_rock({}, key); }});
  cases.push_back({"preetham sky 1024x512", 1024.0 * 512, [] {
                     PreethamOptions o;
                     o.sun_direction = solar_position(10.0, 48.0, 172).direction;
                     make_preetham_sky(o);
                   }});
  PreethamOptions so;
  so.sun_direction = solar_position(10.0, 48.0, 172).direction;
  const Image sky = make_preetham_sky(so).environment;
  cases.push_back({"estimate_sun 1024x512", 1024.0 * 512, [&sky] { estimate_sun(sky); }});

  std::printf("materials_bench: best of 3; Mtexels/s (wall) at 1 and 2 threads, speed-up, and per-core Mtexels/s (CPU time)\n");
  std::printf("%-28s %10s %10s %8s %12s\n", "case", "1 thread", "2 threads", "ratio", "per core");
  double total1 = 0, total2 = 0, texels = 0;
  for (const Case& c : cases) {
    double cpu1 = 0, cpu2 = 0, t1, t2;
    {
      tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
      t1 = best_seconds(3, c.run, &cpu1);
    }
    {
      tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 2);
      t2 = best_seconds(3, c.run, &cpu2);
    }
    std::printf("%-28s %10.2f %10.2f %8.2f %12.2f\n", c.name.c_str(), c.texels / t1 * 1e-6,
                c.texels / t2 * 1e-6, t1 / t2, c.texels / cpu2 * 1e-6);
    total1 += t1, total2 += t2, texels += c.texels;
  }
  std::printf("%-28s %10.2f %10.2f %8.2f\n", "all", texels / total1 * 1e-6, texels / total2 * 1e-6,
              total1 / total2);
  return 0;
}
