// L-system rewriting throughput (issue 2): modules produced per second with 1 and 2
// threads for (a) a deterministic bracketed tree and (b) a parametric stochastic species,
// the 2-thread speedup, and the ratio to memcpy of the same output bytes (the physical
// limit of writing them). Prints one table; run on an otherwise idle machine.
//
//   lsystem_bench [--target-modules N] [--repeats R] [--only a|b] [--phases 1]
//
// --phases 1 adds, per thread count, where the time goes: the rewriting steps, the final
// join into a ModuleString, and freeing the result, each as wall time, process CPU time
// (user and system: first-touch page faults and unmapping are system time) and minor page
// faults. CPU time and fault counts do not depend on other load, wall time does.
#include <sys/resource.h>
#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <tbb/global_control.h>
#include <tbb/info.h>

#include "stages/lsystem/expand.h"
#include "stages/lsystem/grammar.h"

using namespace sylva;
using namespace sylva::lsystem;

namespace {

const char* kBracketed = R"Y(
# ABOP Fig. 1.24(b)-like: deterministic, bracketed, no parameters
axiom: X
rules:
  - "X -> F[+X][-X]FX"
  - "F -> FF"
)Y";

const char* kSpecies = R"Y(
# The reference "Branching" species (forestgenerator.md §3.4): stochastic splits, every
# segment and width grows each iteration by a factor drawn at every use.
axiom: "!(1)F(200)A"
constants:
  a0: [15, 30]
  a1: [15, 30]
  a2: [-15, 15]
  l1: [45, 55]
  bO: [0, 20]
  t1: [120, 240]
  t2: [60, 110]
  t3: [120, 150]
  rl: [1, 1.3]
  rw: [1.8, 1.82]
rules:
  - "A -> (0.3) !(1)/(a2)F(l1)[&(a0)F(l1)A]F(bO)/(t1)[&(a1)F(l1)A]"
  - "A -> (0.7) !(1)/(a2)F(l1)[&(a0)F(l1)A]F(bO)/(t2)[&(a1)F(l1)A]F(bO)/(t3)[&(a1)F(l1)A]"
  - "F(l) -> F(l*rl)"
  - "!(w) -> !(w*rw)"
)Y";

using Clock = std::chrono::steady_clock;

struct Work {
  uint64_t modules = 0;  // produced over all iterations
  uint64_t bytes = 0;    // symbol + arity + 8 per parameter, over all iterations
};

// Iteration count whose final string is the largest not above `target` modules, and the
// work of expanding that far.
int pick_iterations(const Grammar& g, uint64_t target, Work& w) {
  std::vector<Work> per;  // work up to and including iteration k + 1
  ExpandOptions o;
  o.iterations = 64;
  o.max_modules = static_cast<int64_t>(target);
  Work acc;
  o.on_iteration = [&](int, size_t modules, size_t params) {
    acc.modules += modules;
    acc.bytes += modules * 2 + params * 8;
    per.push_back(acc);
  };
  try {
    expand(g, o);
  } catch (const LimitError&) {
  }
  if (per.empty()) std::abort();
  w = per.back();
  return static_cast<int>(per.size());
}

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct Timing {
  double wall = 1e30;  // best wall-clock time
  double cpu = 1e30;   // CPU time of that process over the same run (all threads)
};

// Best of `repeats`. On a shared machine the wall time includes waiting for a core; the CPU
// time does not, so modules per CPU-second is the per-core throughput.
Timing best_seconds(const Grammar& g, int n, int threads, int repeats) {
  tbb::global_control c(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
  Timing best;
  for (int r = 0; r < repeats; ++r) {
    ExpandOptions o;
    o.iterations = n;
    o.seed = 1;
    double c0 = cpu_seconds();
    auto t0 = Clock::now();
    ModuleString s = expand(g, o);
    double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    double dc = cpu_seconds() - c0;
    if (s.empty()) std::abort();
    best.wall = std::min(best.wall, dt);
    best.cpu = std::min(best.cpu, dc);
  }
  return best;
}

// A point in time for the phase breakdown.
struct Stamp {
  double wall = 0, user = 0, sys = 0;
  long faults = 0;
  static Stamp now() {
    Stamp s;
    s.wall = std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    auto secs = [](const timeval& t) {
      return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
    };
    s.user = secs(u.ru_utime);
    s.sys = secs(u.ru_stime);
    s.faults = u.ru_minflt;
    return s;
  }
};

struct Phase {
  double wall = 0, user = 0, sys = 0;
  long faults = 0;
  void add(const Stamp& a, const Stamp& b) {
    wall += b.wall - a.wall, user += b.user - a.user, sys += b.sys - a.sys;
    faults += b.faults - a.faults;
  }
};

// Phases of the fastest of `repeats` runs: the steps before the last, the last step, the
// join into the returned ModuleString (expand's return) and freeing that string.
void phases(const Grammar& g, int n, int threads, int repeats) {
  tbb::global_control c(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
  Phase best[4];
  double best_wall = 1e30;
  for (int r = 0; r < repeats; ++r) {
    Phase ph[4];
    std::vector<Stamp> at;
    at.reserve(static_cast<size_t>(n) + 2);
    ExpandOptions o;
    o.iterations = n;
    o.seed = 1;
    o.on_iteration = [&](int, size_t, size_t) { at.push_back(Stamp::now()); };
    Stamp t0 = Stamp::now();
    auto s = std::make_unique<ModuleString>(expand(g, o));
    Stamp t1 = Stamp::now();
    s.reset();
    Stamp t2 = Stamp::now();
    if (at.size() < 2) std::abort();
    ph[0].add(t0, at[at.size() - 2]);
    ph[1].add(at[at.size() - 2], at.back());
    ph[2].add(at.back(), t1);
    ph[3].add(t1, t2);
    if (t1.wall - t0.wall < best_wall) {
      best_wall = t1.wall - t0.wall;
      for (int i = 0; i < 4; ++i) best[i] = ph[i];
    }
  }
  const char* names[4] = {"steps 1..n-1", "step n", "join", "free result"};
  std::printf("  phases, %d thread%s (fastest run; ms):\n", threads, threads > 1 ? "s" : "");
  for (int i = 0; i < 4; ++i)
    std::printf("    %-13s wall %7.2f | user %7.2f | sys %7.2f | %6ld page faults\n", names[i],
                1e3 * best[i].wall, 1e3 * best[i].user, 1e3 * best[i].sys, best[i].faults);
}

double memcpy_seconds(uint64_t bytes, int repeats) {
  std::vector<char> src(bytes, 1), dst(bytes, 0);  // touched, so no page faults are timed
  double best = 1e30;
  for (int r = 0; r < repeats; ++r) {
    auto t0 = Clock::now();
    std::memcpy(dst.data(), src.data(), bytes);
    double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    if (dst[bytes / 2] != 1) std::abort();
    best = std::min(best, dt);
  }
  return best;
}

void bench(const char* name, const char* yaml, uint64_t target, int repeats, bool with_phases) {
  Grammar g = parse_grammar_text(yaml, name);
  Work w;
  int n = pick_iterations(g, target, w);
  // Each iteration's string is written twice (chunk buffers, then the in-order join); the
  // memcpy reference copies the bytes produced once.
  Timing t1 = best_seconds(g, n, 1, repeats);
  Timing t2 = best_seconds(g, n, 2, repeats);
  double tm = memcpy_seconds(w.bytes, repeats);
  const double mods = static_cast<double>(w.modules);
  std::printf("%s: n=%d, %llu modules and %.1f MB produced over all iterations\n", name, n,
              static_cast<unsigned long long>(w.modules), static_cast<double>(w.bytes) / 1e6);
  std::printf("  wall:  1 thread %7.1f M modules/s | 2 threads %7.1f M modules/s | speedup %.2f\n",
              mods / t1.wall / 1e6, mods / t2.wall / 1e6, t1.wall / t2.wall);
  std::printf("  per CPU-second (= per core): 1 thread %7.1f M/s | 2 threads %7.1f M/s\n",
              mods / t1.cpu / 1e6, mods / t2.cpu / 1e6);
  std::printf("  memcpy of the same bytes: %.2f GB/s, %.3f s; 1-thread expand takes %.0fx as long\n",
              static_cast<double>(w.bytes) / tm / 1e9, tm, t1.wall / tm);
  if (with_phases) {
    phases(g, n, 1, repeats);
    phases(g, n, 2, repeats);
  }
}

}  // namespace

int main(int argc, char** argv) {
  uint64_t target = 20'000'000;
  int repeats = 9;  // (a) lasts ≈ 40 ms per run: best of a few is decided by one scheduler hiccup
  std::string only;
  bool with_phases = false;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--target-modules")) target = std::strtoull(argv[i + 1], nullptr, 10);
    if (!std::strcmp(argv[i], "--repeats")) repeats = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--only")) only = argv[i + 1];
    if (!std::strcmp(argv[i], "--phases")) with_phases = std::atoi(argv[i + 1]) != 0;
  }
  std::printf("lsystem_bench: %d hardware threads, final strings up to %llu modules, best of %d\n",
              tbb::info::default_concurrency(), static_cast<unsigned long long>(target), repeats);
  if (only.empty() || only == "a") bench("(a) bracketed", kBracketed, target, repeats, with_phases);
  if (only.empty() || only == "b") bench("(b) stochastic species", kSpecies, target, repeats, with_phases);
  return 0;
}
