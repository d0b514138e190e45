// Grammar parsing time against expression length (issue 15, defect 5): a flat sum
// `1+1+...+1`, a parametric sum `x + x*2 - 1 + ...` (compiled, not folded) and a mixed
// conditional chain, at 10k ... 200k terms, plus the refusals of hostile nesting. Parsing is
// linear when the time per term stays flat down the table; the last column is the time per
// term relative to the 10k row (1.0 = linear; it was ~20 at 200k when each operator copied
// the tree so far). Before the fix: 10k terms 5-8 s, 20k 26-44 s or a stack overflow.
//
//   lsystem_parse_bench [--repeats R]     (best of R parses per row; default 5)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "pipeline/core/error.h"
#include "stages/lsystem/grammar.h"

using namespace sylva;
using namespace sylva::lsystem;

namespace {

std::string repeat(const std::string& s, size_t n) {
  std::string r;
  r.reserve(s.size() * n);
  for (size_t i = 0; i < n; ++i) r += s;
  return r;
}

// Best wall time of `repeats` runs of f, in seconds.
double best_of(int repeats, const std::function<void()>& f) {
  double best = 1e300;
  for (int r = 0; r < repeats; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    f();
    const std::chrono::duration<double> dt = std::chrono::steady_clock::now() - t0;
    best = std::min(best, dt.count());
  }
  return best;
}

struct Shape {
  const char* name;
  std::function<std::string(size_t)> yaml;  // a grammar with an n-term expression
};

}  // namespace

int main(int argc, char** argv) {
  int repeats = 5;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--repeats") == 0) repeats = std::max(1, std::atoi(argv[++i]));

  const std::vector<Shape> shapes = {
      {"sum 1+1+...", [](size_t n) { return "axiom: \"F(1" + repeat("+1", n - 1) + ")\"\n"; }},
      {"x + x*2 - 1 ...",
       [](size_t n) {
         // two terms per repetition
         return "axiom: \"A(1)\"\nrules:\n  - \"A(x) -> A(x" + repeat(" + x*2 - 1", n / 2) +
                ")\"\n";
       }},
      {"x>0 && x<2 || ...",
       [](size_t n) {
         // four terms per repetition, as a condition
         return "axiom: \"A(1)\"\nrules:\n  - \"A(x) : x>0" + repeat(" && x<2 || x==1", n / 4) +
                " -> A(x)\"\n";
       }},
  };
  const size_t sizes[] = {10000, 20000, 50000, 100000, 200000};

  std::printf("L-system grammar parsing (parse_grammar_text: YAML, expression parser, compiler), "
              "best of %d\n\n", repeats);
  std::printf("%-20s %8s %10s %10s %10s %10s\n", "expression", "terms", "bytes", "ms", "ns/term",
              "vs 10k");
  for (const Shape& sh : shapes) {
    double per_term_10k = 0;
    for (size_t n : sizes) {
      std::string y = sh.yaml(n);
      double t = best_of(repeats, [&] { parse_grammar_text(y, "bench.yaml"); });
      double per_term = t / static_cast<double>(n) * 1e9;
      if (n == sizes[0]) per_term_10k = per_term;
      std::printf("%-20s %8zu %10zu %10.2f %10.1f %10.2f\n", sh.name, n, y.size(), t * 1e3,
                  per_term, per_term / per_term_10k);
    }
  }

  // Hostile nesting: refused at level 257, so the time does not depend on the length.
  std::printf("\nrefusals (InputError), ms:\n");
  struct Hostile {
    const char* name;
    std::string e;
  };
  const size_t n = 500000;
  const Hostile hostile[] = {
      {"(((...1...)))", repeat("(", n) + "1" + repeat(")", n)},
      {"---...1", repeat("-", n) + "1"},
      {"1^1^1...", "1" + repeat("^1", n)},
      {"sin(sin(...))", repeat("sin(", n / 4) + "1" + repeat(")", n / 4)},
  };
  for (const Hostile& h : hostile) {
    std::string y = "axiom: \"F(" + h.e + ")\"\n";
    bool refused = false;
    double t = best_of(repeats, [&] {
      try {
        parse_grammar_text(y, "bench.yaml");
      } catch (const InputError&) {
        refused = true;
      }
    });
    std::printf("  %-16s %8zu bytes %8.2f ms %s\n", h.name, y.size(), t * 1e3,
                refused ? "refused" : "ACCEPTED (unexpected)");
  }
  return 0;
}
