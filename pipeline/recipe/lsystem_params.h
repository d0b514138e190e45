#pragma once
// Recipe section `lsystem`: limits and output of the L-system stage.

#include <cstdint>
#include <string>

#include "pipeline/core/params.h"

namespace sylva {

// Default module limit: 50 M modules ≈ 50 MB of symbols + arities + parameters (8 B each),
// well inside the default memory of a farm task.
inline constexpr int64_t kDefaultMaxModules = 50'000'000;
// Default iteration limit: far above any species (the shipped ones stop at 13), far below
// what a typo asks for (-n 2000000000 on a one-module grammar runs for tens of minutes).
inline constexpr int64_t kDefaultMaxLsystemIterations = 1000;

struct LsystemParams {
  int64_t max_modules = kDefaultMaxModules;  // stop with exit code 4 beyond this
  int64_t max_iterations = kDefaultMaxLsystemIterations;  // and beyond this many steps
  std::string format = "binary";            // module string files written by the driver

  template <class V> void visit(V& v) {
    v.field("max_modules", max_modules,
            "largest module string an expansion may produce; beyond it the stage stops with "
            "exit code 4 and writes nothing",
            params::between(1, 4e9));
    v.field("max_iterations", max_iterations,
            "most derivation steps a species may ask for (its max_iterations); beyond it the "
            "stage stops with exit code 4 and writes nothing",
            params::between(0, 1e9));
    v.field("format", format, "module string file format", params::one_of({"binary", "text"}));
  }
};

}  // namespace sylva
