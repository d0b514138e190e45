#pragma once
// `sylva`: a recipe → the graph of stage invocations → a dataset folder.
//
//   sylva run RECIPE [-o DIR] [--threads N] [--jobs J] [--only STAGE] [--from STAGE]
//                    [--set key=value]...
//   sylva status RECIPE     what is stale and why (nothing runs, nothing is written)
//   sylva clean RECIPE      removes the dataset folder
//   sylva validate RECIPE   checks the recipe and the species files; writes nothing
//   sylva stages [RECIPE]   lists the stages (and the recipe's graph)
//
// Graph (one node per stage invocation; arrows are files, DESIGN.md "Data flow"):
//   lsystem/<sp>/s<g>/v0  ──► mesh/<sp>/sizes ──► ecosystem ──► quadtree
//   terrain ─────────────────────────────────────┘   │ (expands)   ▲
//                                                    ▼             │
//           lsystem/<sp>/s<g>/v<v> ──► mesh/<sp>/s<g>/v<v> ────────┘
// The sizes table needs the module strings of every growth stage, so variant 0 of every
// stage is expanded up front (a skeleton pass: sizes are measured from module strings,
// without meshing). Full meshes (three LODs) are built only for the (species, growth
// stage, variant) triples that ecosystem/plants.csv places: those nodes are added to the
// graph when the ecosystem node is up to date.
//
// Each child runs in the dataset folder with `--recipe recipe.lock.yaml` (parameters
// pinned) and `--threads max(1, cores / jobs)`, so processes × threads ≤ cores.

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/driver/engine.h"
#include "pipeline/recipe/recipe.h"

namespace sylva::driver {

struct DriverOptions {
  fs::path recipe;
  fs::path out;                    // -o: the dataset folder (default out/<name>)
  int threads = 0;                 // cores to use in total (0 = all)
  int jobs = 0;                    // processes at once (0 = threads)
  std::vector<std::string> only;   // --only STAGE (repeatable)
  std::string from;                // --from STAGE
  std::vector<std::string> sets;   // --set key=value
  fs::path bin_dir;                // where the stage executables are
  int tty = -1;                    // progress: -1 detect, 0 plain lines, 1 live
  bool quiet = false;
  std::FILE* console = stderr;     // progress, summary, failures
};

struct StageInfo {
  std::string name;        // "lsystem"
  std::string program;     // "sylva-lsystem"
  std::string reads, writes;
};
// The stages in graph order.
const std::vector<StageInfo>& stage_table();
// True when `bin_dir/program` exists and is executable.
bool stage_available(const fs::path& bin_dir, const StageInfo& s);

// The dataset folder for a recipe: `out` if given, else out/<name> under the working dir.
fs::path dataset_dir(const LoadedRecipe& r, const fs::path& out);

// Builds the graph's initial nodes (expanders add the placed meshes later). Only stages
// whose executables exist are included, and never a stage whose inputs come from a
// missing one; `missing` receives the names of the stages left out.
std::vector<Node> build_graph(const LoadedRecipe& recipe, const fs::path& dataset,
                              const fs::path& bin_dir, std::vector<std::string>* missing);

// Writes recipe.lock.yaml and the resolved species files (only when their content
// changed, so that their modification times stay put on a no-op rerun).
void write_dataset_inputs(LoadedRecipe& recipe, const fs::path& dataset);

// Commands; each returns the process exit code (DESIGN.md). Library errors (bad recipe:
// InputError, I/O) propagate to main, which maps them.
int cmd_run(const DriverOptions& o);
int cmd_status(const DriverOptions& o);
int cmd_clean(const DriverOptions& o);
int cmd_validate(const DriverOptions& o);
int cmd_stages(const DriverOptions& o);

// Interrupt handling for `sylva run`: stop scheduling, SIGTERM the children (SIGKILL after
// a grace period), remove the outputs of the nodes that were running. Installed by main.
void install_driver_interrupt_handler();

}  // namespace sylva::driver
