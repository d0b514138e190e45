// L-system rewriting throughput (issue 2): modules produced per second with 1 and 2
// threads for (a) a deterministic bracketed tree and (b) a parametric stochastic species,
// the 2-thread speedup, and the ratio to memcpy of the same output bytes (the physical
// limit of writing them). Prints one table; run on an otherwise idle machine.
//
//   lsystem_bench [--target-modules N] [--repeats R] [--only a|b] [--phases 1]
//
// --repeats R: rounds of six runs (1 thread on each of two CPUs, 2 threads twice, 1 thread on
// each CPU again); the speedup, and the ceiling the two CPUs' own speeds allow, are medians
// over the rounds (see measure()).
//
// --phases 1 adds, per thread count, where the time goes: the rewriting steps, the final
// join into a ModuleString, and freeing the result, each as wall time, process CPU time
// (user and system: first-touch page faults and unmapping are system time) and minor page
// faults. CPU time and fault counts do not depend on other load, wall time does.
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <time.h>

#include <algorithm>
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

struct Run {
  double wall = 0;  // wall-clock seconds
  double cpu = 0;   // CPU time of the process over the same run (all threads)
};

// The two CPUs the bench runs on: the first two it may use. The whole process is confined
// to them (main() does it before TBB starts its worker), so the 2-thread runs use exactly
// the two CPUs whose single-thread speeds are measured.
struct CpuPair {
  int cpu[2] = {-1, -1};
  cpu_set_t both{};
};
CpuPair g_cpus;

void set_thread_cpus(const cpu_set_t& set) {
  if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) != 0) std::abort();
}

// One expansion with `threads` TBB threads; with `pin` >= 0 (and 1 thread) the calling
// thread, which then does all the work, runs on that CPU only.
Run run_once(const Grammar& g, int n, int threads, int pin = -1) {
  if (pin >= 0) {
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(pin, &one);
    set_thread_cpus(one);
  }
  tbb::global_control c(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
  ExpandOptions o;
  o.iterations = n;
  o.seed = 1;
  double c0 = cpu_seconds();
  auto t0 = Clock::now();
  ModuleString s = expand(g, o);
  Run r{std::chrono::duration<double>(Clock::now() - t0).count(), cpu_seconds() - c0};
  if (s.empty()) std::abort();
  if (pin >= 0) set_thread_cpus(g_cpus.both);
  return r;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// Why the bench measures each CPU alone: on the shared VMs of CI the host does not give
// both vCPUs the same speed, and the gap moves from minute to minute (BENCHMARKS.md
// "L-system": one vCPU at 65 % of the other's speed for this workload). An unpinned 1-thread
// run lands on either one, and no 2-thread run can beat the two speeds added. So each round
// times the work on each CPU alone; the 2-thread speedup is taken over the faster one (the
// honest baseline), and the ceiling is what both together could do at best: 1 + slow/fast.
// Rounds are mirrored (cpu A, cpu B, 2 threads, 2 threads, cpu B, cpu A), which cancels a
// drift that is steady over a round, and the medians of the rounds are reported.
struct Rounds {
  Run best1{1e30, 1e30}, best2{1e30, 1e30};  // fastest run (wall; its CPU time) per thread count
  std::vector<double> solo[2], two;          // per round: seconds on each CPU alone, 2 threads
  std::vector<double> speedup, ceiling;      // per round
};

Rounds measure(const Grammar& g, int n, int rounds) {
  Rounds out;
  run_once(g, n, 2);  // warm-up: TBB's worker thread and the allocator's first mappings
  auto keep = [](Run& best, const Run& r) {
    if (r.wall < best.wall) best = r;
  };
  const int c0 = g_cpus.cpu[0], c1 = g_cpus.cpu[1];
  for (int i = 0; i < rounds; ++i) {
    Run a0 = run_once(g, n, 1, c0), a1 = run_once(g, n, 1, c1);
    Run b = run_once(g, n, 2), c = run_once(g, n, 2);
    Run d1 = run_once(g, n, 1, c1), d0 = run_once(g, n, 1, c0);
    for (const Run* r : {&a0, &a1, &d1, &d0}) keep(out.best1, *r);
    keep(out.best2, b), keep(out.best2, c);
    double t0 = 0.5 * (a0.wall + d0.wall), t1 = 0.5 * (a1.wall + d1.wall);
    double t2 = 0.5 * (b.wall + c.wall);
    double fast = std::min(t0, t1), slow = std::max(t0, t1);
    out.solo[0].push_back(t0), out.solo[1].push_back(t1), out.two.push_back(t2);
    out.speedup.push_back(fast / t2);
    out.ceiling.push_back(1 + fast / slow);
  }
  return out;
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
  Rounds m = measure(g, n, repeats);
  double tm = memcpy_seconds(w.bytes, repeats);
  const double mods = static_cast<double>(w.modules);
  std::vector<double> eff;
  for (size_t i = 0; i < m.speedup.size(); ++i) eff.push_back(m.speedup[i] / m.ceiling[i]);
  auto range = [](const std::vector<double>& v) {
    auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    char t[64];
    std::snprintf(t, sizeof t, "%.2f-%.2f", *lo, *hi);
    return std::string(t);
  };
  int at_target = 0;
  for (double x : m.speedup) at_target += x >= 1.7;
  std::printf("%s: n=%d, %llu modules and %.1f MB produced over all iterations\n", name, n,
              static_cast<unsigned long long>(w.modules), static_cast<double>(w.bytes) / 1e6);
  std::printf("  1 thread on CPU %d alone %6.1f ms | on CPU %d alone %6.1f ms | 2 threads %6.1f ms "
              "(medians of %zu rounds)\n",
              g_cpus.cpu[0], 1e3 * median(m.solo[0]), g_cpus.cpu[1], 1e3 * median(m.solo[1]),
              1e3 * median(m.two), m.two.size());
  std::printf("  speedup 1 -> 2 threads (over the faster CPU): median %.2f (range %s, %d of %zu "
              "rounds >= 1.7)\n",
              median(m.speedup), range(m.speedup).c_str(), at_target, m.speedup.size());
  std::printf("  ceiling (1 + slower/faster CPU's speed): median %.2f (range %s); speedup / ceiling: "
              "median %.2f (range %s)\n",
              median(m.ceiling), range(m.ceiling).c_str(), median(eff), range(eff).c_str());
  std::printf("  fastest runs: 1 thread %7.1f M modules/s (%7.1f M per CPU-second) | 2 threads %7.1f "
              "M modules/s (%7.1f M per CPU-second) | ratio %.2f\n",
              mods / m.best1.wall / 1e6, mods / m.best1.cpu / 1e6, mods / m.best2.wall / 1e6,
              mods / m.best2.cpu / 1e6, m.best1.wall / m.best2.wall);
  std::printf("  memcpy of the same bytes: %.2f GB/s, %.3f s; 1-thread expand takes %.0fx as long\n",
              static_cast<double>(w.bytes) / tm / 1e9, tm, m.best1.wall / tm);
  if (with_phases) {
    phases(g, n, 1, repeats);
    phases(g, n, 2, repeats);
  }
}

}  // namespace

int main(int argc, char** argv) {
  uint64_t target = 20'000'000;
  int repeats = 9;  // rounds; (a) lasts ≈ 40 ms per run, so one scheduler hiccup is one round
  std::string only;
  bool with_phases = false;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--target-modules")) target = std::strtoull(argv[i + 1], nullptr, 10);
    if (!std::strcmp(argv[i], "--repeats")) repeats = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--only")) only = argv[i + 1];
    if (!std::strcmp(argv[i], "--phases")) with_phases = std::atoi(argv[i + 1]) != 0;
  }
  // Confine the process to two CPUs before TBB creates its worker (which inherits this).
  cpu_set_t allowed;
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) std::abort();
  CPU_ZERO(&g_cpus.both);
  for (int c = 0, k = 0; c < CPU_SETSIZE && k < 2; ++c)
    if (CPU_ISSET(c, &allowed)) g_cpus.cpu[k++] = c, CPU_SET(c, &g_cpus.both);
  if (g_cpus.cpu[1] < 0) {
    std::fprintf(stderr, "lsystem_bench: needs two CPUs; this process may use one\n");
    return 1;
  }
  set_thread_cpus(g_cpus.both);
  std::printf("lsystem_bench: CPUs %d and %d, final strings up to %llu modules, %d rounds\n",
              g_cpus.cpu[0], g_cpus.cpu[1], static_cast<unsigned long long>(target), repeats);
  if (only.empty() || only == "a") bench("(a) bracketed", kBracketed, target, repeats, with_phases);
  if (only.empty() || only == "b") bench("(b) stochastic species", kSpecies, target, repeats, with_phases);
  return 0;
}
