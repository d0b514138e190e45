// Driver benchmarks (figures, not tests):
//   1. overhead per node: N tiny copy nodes through the engine vs the same N processes
//      started back to back without it;
//   2. no-op rerun of those N nodes (everything up to date);
//   3. with a recipe argument (`driver_bench recipes/default.yaml`): a cold `sylva run` up
//      to the scene with --jobs 2 and with --jobs 1 (same 2 cores), and the no-op rerun.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/core/atomic_file.h"
#include "pipeline/driver/engine.h"
#include "pipeline/driver/process.h"

namespace fs = std::filesystem;
using namespace sylva;
using namespace sylva::driver;
using Clock = std::chrono::steady_clock;

static double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

static double run_graph(const fs::path& ds, int n, int jobs, bool* all_skipped = nullptr) {
  EngineOptions o;
  o.dataset = ds;
  o.jobs = jobs;
  o.run_id = "bench";
  Engine e(o);
  for (int k = 0; k < n; ++k) {
    Node node;
    node.id = "copy/" + std::to_string(k);
    node.stage = "copy";
    node.argv = {"/bin/cp", "src.txt", "copy/" + std::to_string(k) + ".txt"};
    node.threaded = false;
    node.tool = "cp";
    node.params = "k = " + std::to_string(k);
    node.inputs = {"src.txt"};
    node.outputs = {"copy/" + std::to_string(k) + ".txt"};
    e.add(node);
  }
  auto t0 = Clock::now();
  RunSummary s = e.run();
  double t = since(t0);
  if (all_skipped) {
    *all_skipped = s.count(Outcome::kSkipped) == n;
    for (const auto& r : s.nodes)
      if (r.outcome != Outcome::kSkipped) {
        std::printf("  %s: %s (%s)\n", r.id.c_str(), outcome_name(r.outcome), r.reason.c_str());
        break;
      }
  }
  return t;
}

static fs::path g_bin;  // build/bin: the benchmark lands beside `sylva`

static int run_sylva(const std::string& args) {
  std::string cmd = (g_bin / "sylva").string() + " " + args;
  int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : 1;
}

int main(int argc, char** argv) {
  g_bin = fs::read_symlink("/proc/self/exe").parent_path();
  fs::path root = fs::temp_directory_path() / ("sylva_driver_bench_" + std::to_string(getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "copy");
  write_file_atomic(root / "src.txt", "x\n");
  const int n = 200;
  std::vector<double> raw, engine1, engine2, noop;
  for (int rep = 0; rep < 3; ++rep) {
    auto t0 = Clock::now();
    for (int k = 0; k < n; ++k)
      run_process({"/bin/cp", "src.txt", "copy/raw.txt"}, root, root / "logs/raw.log");
    raw.push_back(since(t0));
    fs::remove_all(root / "copy");  // outputs and manifest
    fs::create_directories(root / "copy");
    engine1.push_back(run_graph(root, n, 1));
    bool skipped = false;
    noop.push_back(run_graph(root, n, 1, &skipped));
    if (!skipped) std::printf("warning: the no-op rerun ran nodes\n");
    fs::remove_all(root / "copy");
    fs::create_directories(root / "copy");
    engine2.push_back(run_graph(root, n, 2));
    fs::remove_all(root / "copy");
    fs::create_directories(root / "copy");
  }
  auto med = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  std::printf("driver_bench: %d nodes (cp of a 2-byte file), median of 3\n", n);
  std::printf("  processes alone, serial       %8.1f ms  (%.2f ms/process)\n", med(raw) * 1e3, med(raw) * 1e3 / n);
  std::printf("  engine, --jobs 1              %8.1f ms  (%.2f ms/node)\n", med(engine1) * 1e3, med(engine1) * 1e3 / n);
  std::printf("  engine overhead per node      %8.2f ms\n", (med(engine1) - med(raw)) * 1e3 / n);
  std::printf("  engine, --jobs 2              %8.1f ms  (speedup %.2fx over 1 job)\n", med(engine2) * 1e3,
              med(engine1) / med(engine2));
  std::printf("  no-op rerun (all up to date)  %8.1f ms  (%.3f ms/node)\n", med(noop) * 1e3, med(noop) * 1e3 / n);
  fs::remove_all(root);

  if (argc > 1) {
    std::string recipe = argv[1];
    fs::path a = fs::temp_directory_path() / ("sylva_bench_j2_" + std::to_string(getpid()));
    fs::path b = fs::temp_directory_path() / ("sylva_bench_j1_" + std::to_string(getpid()));
    fs::remove_all(a);
    fs::remove_all(b);
    auto t0 = Clock::now();
    int rc2 = run_sylva("run " + recipe + " -o " + a.string() + " --threads 2 --jobs 2 -q");
    double cold2 = since(t0);
    t0 = Clock::now();
    int rcn = run_sylva("run " + recipe + " -o " + a.string() + " --threads 2 --jobs 2 -q");
    double noop_run = since(t0);
    t0 = Clock::now();
    int rc1 = run_sylva("run " + recipe + " -o " + b.string() + " --threads 2 --jobs 1 -q");
    double cold1 = since(t0);
    uint64_t bytes = 0;
    for (auto& e : fs::recursive_directory_iterator(a))
      if (e.is_regular_file()) bytes += e.file_size();
    std::printf("driver_bench: %s up to the scene (exit codes %d %d %d)\n", recipe.c_str(), rc2, rcn, rc1);
    std::printf("  cold run, 2 cores, --jobs 2   %8.1f s\n", cold2);
    std::printf("  cold run, 2 cores, --jobs 1   %8.1f s  (2 jobs: %.2fx faster)\n", cold1, cold1 / cold2);
    std::printf("  no-op rerun                   %8.2f s\n", noop_run);
    std::printf("  dataset size                  %8.1f MiB\n", bytes / 1048576.0);
    fs::remove_all(b);
    std::printf("  (dataset kept in %s)\n", a.c_str());
  }
  return 0;
}
