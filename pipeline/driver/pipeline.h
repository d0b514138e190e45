#pragma once
// `sylva`: a recipe → the graph of stage invocations → a dataset folder.
//
//   sylva run RECIPE [-o DIR] [--threads N] [--jobs J] [--only STAGE] [--from STAGE]
//                    [--skip STAGE] [--frames SPEC] [--render-chunk N] [--set key=value]...
//   sylva view DATASET [--port P]   exec `sylva-export view`
//   sylva farm submit|status|resume RECIPE ...   (pipeline/farm)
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
//   materials (materials/materials.json + PNG maps; reads only the recipe's `materials`
//             section, the species names and the user texture files by content)
//   quadtree, materials ──► export (export/forest.glb; also reads the placed meshes)
//   quadtree, materials ──► render/<shot>/<frames> (one node per chunk of --render-chunk frames; reads
//                exactly the `render` section, the scene and the HDRI file by content;
//                the renderer skips finished frames itself, so its outputs are never
//                removed before a rerun)
// The sizes table needs the module strings of every growth stage, so variant 0 of every
// stage is expanded up front (a skeleton pass: sizes are measured from module strings,
// without meshing). Full meshes (three LODs) are built only for the (species, growth
// stage, variant) triples that ecosystem/plants.csv places: those nodes are added to the
// graph when the ecosystem node is up to date. Export and render get `--materials
// materials/materials.json` only when the materials node is in the graph (built and not
// skipped); otherwise they run without it (neutral / built-in textures).
//
// Each child runs in the dataset folder with `--recipe recipe.lock.yaml` (parameters
// pinned) and `--threads max(1, cores / jobs)`, so processes × threads ≤ cores.

#include <cstdio>
#include <filesystem>
#include <set>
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
  std::vector<std::string> skip;   // --skip STAGE (repeatable): leave out it and its dependents
  std::string frames;              // --frames SPEC: render only these frames of the shot
  int render_chunk = 10;           // --render-chunk N: frames per render node
  // --scene-parts N (> 1): the scene as N page-row parts (nodes quadtree/part-K-of-N, then
  // the quadtree node merges them; stages/quadtree/streamed.h), which farm tasks run at
  // once; --scene-part K: only part K's node (a farm task), nothing that needs the scene.
  int scene_parts = 0;
  int scene_part = -1;
  // --terrain-parts N (> 1): the terrain's tiles as N parts (nodes terrain/part-K-of-N, then
  // the terrain node takes its tiles from them); --terrain-part K: only part K's node.
  int terrain_parts = 0;
  int terrain_part = -1;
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

struct GraphOptions {
  std::set<std::string> skip;  // stages left out, with everything that depends on them
  std::string frames;          // restrict the render nodes to these frames ("" = the shot)
  int render_chunk = 10;       // frames per render node
  int scene_parts = 0;         // > 1: the scene built in this many parts (DriverOptions)
  int scene_part = -1;         // >= 0: only this part's node
  int terrain_parts = 0;       // > 1: the terrain's tiles built in this many parts
  int terrain_part = -1;       // >= 0: only this part's node (the graph holds nothing else)
};

// Builds the graph's initial nodes (expanders add the placed meshes later). Only stages
// whose executables exist are included, and never a stage whose inputs come from a
// missing one; `missing` receives the names of the stages left out.
std::vector<Node> build_graph(const LoadedRecipe& recipe, const fs::path& dataset,
                              const fs::path& bin_dir, std::vector<std::string>* missing,
                              const GraphOptions& options = {});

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

// `sylva view DATASET [--port P]`: execs `sylva-export view` (returns only on failure).
int cmd_view(const fs::path& bin_dir, const fs::path& dataset, int port);

struct FarmOptions {
  std::string scheduler = "slurm";
  int chunk = 10;              // frames per array task
  std::string partition;
  std::string time;            // --time limit of each job
  int cpus_per_task = 2;
  bool dry_run = false;
  int scene_parts = 0;         // generation tasks for the scene (0 = by its size; 1 = one job)
};
// `sylva farm submit|status|resume` (pipeline/farm/farm.h). Exit codes: 0 ok, 2 bad input,
// 3 when sbatch/squeue fail or are missing.
int cmd_farm_submit(const DriverOptions& o, const FarmOptions& f);
int cmd_farm_status(const DriverOptions& o);
int cmd_farm_resume(const DriverOptions& o, bool dry_run);

// Interrupt handling for `sylva run`: stop scheduling, SIGTERM the children (SIGKILL after
// a grace period), remove the outputs of the nodes that were running. Installed by main.
void install_driver_interrupt_handler();

}  // namespace sylva::driver
