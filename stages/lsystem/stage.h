#pragma once
// The `sylva-lsystem` stage: reads a grammar (standalone or a species file's `grammar:`),
// expands it and writes the module string; `cat` prints a module file as text.

#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/recipe/lsystem_params.h"
#include "stages/lsystem/expand.h"

namespace sylva::lsystem {

struct StageOptions {
  std::string grammar;                       // grammar or species file (YAML)
  int iterations = -1;                       // -n: derivation steps (required, >= 0)
  std::string format;                        // text|binary; "" = binary with -o, text on stdout
  std::string out;                           // output file; "" = stdout
  int64_t max_modules = kDefaultMaxModules;  // exit code 4 beyond this
  int max_iterations = kDefaultMaxIterations;  // exit code 4 when -n asks for more
  uint64_t seed = 0;                         // root of every random stream
  uint64_t model_id = 0;                     // model (variant) id: keys per-model constants
  int64_t grain = 65536;                     // modules per parallel chunk (speed only)
  bool final_rules = true;                   // apply `final_rules` after the last iteration
  std::vector<std::string> sets;             // --set overrides, relative to the grammar

  // Throws InputError listing every violated constraint.
  void validate() const;
};

// Expands and writes. Nothing is written when the grammar is invalid or a limit is hit;
// files are written atomically.
void run(const StageOptions& options);

struct CatOptions {
  std::string file;             // a module file, binary or text
  std::string format = "text";  // output form
  std::string out;              // "" = stdout
  void validate() const;
};

void run_cat(const CatOptions& options);

}  // namespace sylva::lsystem
