#pragma once
// Parallel, deterministic L-system derivation.
//
// Every iteration rewrites all modules simultaneously (Prusinkiewicz & Lindenmayer 1990,
// §1.1). The input string is cut into chunks of `grain` modules — a partition that depends
// only on the string and the grain, never on the thread count — each chunk is rewritten
// into its own buffer by one TBB task (context matching reads the whole input, so contexts
// cross chunk boundaries), and the buffers are concatenated in order.
//
// Random numbers come from counter-based streams (pipeline/core/rng.h), so the output is
// byte-identical for any --threads and any grain. Every stream of a species descends from
//   root = stream_root(seed, species) = derive_key(derive_key(seed, "lsystem"), species)
// (species = Grammar::species, the species' name), so that species with the same grammar
// (oak variant 0 and pine variant 0) draw different numbers (DESIGN.md "Determinism"):
//   axiom                          RandomStream(root, {model_id, 0, 0})
//   module i of iteration k (1..n) RandomStream(root, {model_id, k, i}); the final rules
//                                  use k = n + 1. Draws are taken in this order: conditions
//                                  (uniform(), per-use constants), the stochastic choice,
//                                  then the successor's parameters left to right.
//   per-model constant c           RandomStream(root, {model_id, 2^64-1, hash64(name)}).at(0)
//   per-slot constant c, slot s    RandomStream(derive_key(root, {model_id, 2^64-2,
//                                  hash64(name)})).at(s)
// (i = the module's index in the string being rewritten; model_id = the variant). Keying
// constants by name keeps a constant's values when other constants are added or removed.
// The growth stage is not a key of its own: stage g is the derivation for n = min + g
// iterations, and iteration k draws the same numbers whatever n is, so the tree of stage g+1
// is the tree of stage g grown one more step (only the final rules, k = n + 1, differ).
//
// Errors: a division by zero, a NaN/infinite parameter or a bad slot index or repeat count is
// an InputError naming the rule (file:line:col), the module and its parameter values; the
// first such module in string order is reported. A string that would exceed max_modules is a
// LimitError naming the iteration and the limit; so is asking for more than max_iterations
// iterations (checked before any work).

#include <cstdint>
#include <functional>
#include <string_view>
#include <vector>

#include "pipeline/formats/module_string.h"
#include "pipeline/recipe/lsystem_params.h"
#include "stages/lsystem/grammar.h"

namespace sylva::lsystem {

// Default limit on derivation steps (GRAMMAR.md §9). Species grow for 5-12 iterations; a
// string that grows at all reaches max_modules long before 1000, so more is a mistake (a
// typo in -n), which would otherwise spin for hours on a grammar that does not grow.
inline constexpr int kDefaultMaxIterations = 1000;
// The largest max_iterations (the final rules run as iteration n + 1).
inline constexpr int kMaxMaxIterations = 1'000'000'000;

// Root key of every random stream of `species` (see above).
uint64_t stream_root(uint64_t seed, std::string_view species);

// LimitError when `iterations` > `max_iterations`, naming the limit and --max-iterations.
void check_iteration_limit(int iterations, int max_iterations);

struct ExpandOptions {
  int iterations = 0;                        // derivation steps n >= 0
  uint64_t seed = 0;                         // root of every random stream
  uint64_t model_id = 0;                     // which model (variant): keys per-model draws
  int64_t max_modules = kDefaultMaxModules;  // LimitError beyond this many modules
  int max_iterations = kDefaultMaxIterations;  // LimitError beyond this many iterations
  size_t grain = 65536;                      // modules per chunk (>= 1); speed only
  bool apply_final = true;                   // run `final_rules` after the last iteration
  // Called after each iteration (k = 1..n, then n+1 for the final rules) with the sizes.
  std::function<void(int iteration, size_t modules, size_t params)> on_iteration;
};

// The values a grammar takes for one model.
struct ModelValues {
  uint64_t stream_root = 0;         // stream_root(seed, grammar's species)
  std::vector<double> model;        // per-model constants, by index
  std::vector<uint64_t> slot_keys;  // stream keys of per-slot constants, by index
  // Cumulative probabilities of each stochastic group (empty for deterministic groups).
  std::vector<std::vector<double>> cdf, final_cdf;
};

// Draws the per-model values; InputError if a group's probabilities do not sum to 1.
ModelValues draw_model(const Grammar& g, uint64_t seed, uint64_t model_id);

// Value of per-slot constant `name` at `slot` for a model (for tests and tools).
double slot_constant(const Grammar& g, const ModelValues& m, const std::string& name, uint64_t slot);
// Value of per-model constant `name`.
double model_constant(const Grammar& g, const ModelValues& m, const std::string& name);

// The axiom, evaluated.
ModuleString evaluate_axiom(const Grammar& g, const ExpandOptions& o);

// n iterations from the axiom (then the final rules). Thread-safe; uses the TBB arena of the
// caller (one tbb::global_control sets the thread count, see pipeline/core/threads.h).
ModuleString expand(const Grammar& g, const ExpandOptions& o);

// One iteration `k` of `rules` over `in` (exposed for tests of single derivation steps).
ModuleString rewrite(const Grammar& g, const RuleSet& rules, const ModelValues& m,
                     const ModuleString& in, int k, const ExpandOptions& o);

}  // namespace sylva::lsystem
