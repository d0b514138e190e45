#pragma once
// sylva-mesh: turtle interpretation of module strings into tree meshes (three LODs per
// species × growth stage × variant) and the species' sizes table (sizes_table.h).
//
// Units: meshes in metres with the species scale applied (a scene applies only the
// per-instance scale factor); y up.

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/formats/mesh_glb.h"
#include "pipeline/formats/module_string.h"
#include "pipeline/formats/sizes_table.h"
#include "pipeline/recipe/species.h"
#include "stages/mesh/tree_mesh.h"
#include "stages/mesh/turtle.h"

namespace sylva::mesh {

// Turtle options for one (species, growth stage, variant) node; the leaf jitter stream is
// keyed by (seed, "mesh", species name, growth stage, variant).
TurtleOptions turtle_options(const Species& species, uint64_t seed, int growth_stage,
                             int variant, std::string source);

// Everything one node produces, in memory.
struct TreeModel {
  std::array<Mesh, kLodCount> lods;
  std::array<LodCounts, kLodCount> counts;
  size_t clamped_radii = 0;
};

// Interprets and meshes; fills names and extras (species, growth_stage, iterations, variant,
// lod, vertex/triangle counts, scale).
TreeModel make_tree(const Species& species, const ModuleString& modules, uint64_t seed,
                    int growth_stage, int variant, const std::string& source);

// ---- the executable's two commands ------------------------------------------------------

struct MeshCommand {
  std::filesystem::path species_file;
  std::filesystem::path modules;  // module string file (binary or text)
  int growth_stage = 0;
  int variant = 0;
  uint64_t seed = 1;
  std::filesystem::path out_dir;  // receives s<S>_v<V>_lod{0,1,2}.glb and s<S>_v<V>.json
};

struct SizesCommand {
  std::filesystem::path species_file;
  // (growth stage, module file) pairs; several files of one stage are variants, averaged.
  std::vector<std::pair<int, std::filesystem::path>> modules;
  uint64_t seed = 1;          // as for the meshes (leaf jitter enters the canopy extent)
  std::filesystem::path out;  // sizes.csv
};

// Output file names of a node: dataset::lod_mesh_name, dataset::model_counts_name.

void run_mesh(const MeshCommand& c);
void run_sizes(const SizesCommand& c);

// The sizes table of in-memory module strings (for tests and the sizes command). The k-th
// string of a stage is variant k.
SizesTable sizes_table(const Species& species,
                       const std::vector<std::pair<int, const ModuleString*>>& modules,
                       uint64_t seed = 1);

}  // namespace sylva::mesh
