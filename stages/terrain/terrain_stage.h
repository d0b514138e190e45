#pragma once
// sylva-terrain: the noise heightmap, the quadtree of terrain tiles and the ground cover.
//
// Outputs, all under the output folder, every path inside them relative to it:
//   heightmap.exr                      leaf-resolution heights (FORMATS.md "Heightmap")
//   tiles/L<d>_<i>_<j>.glb             one mesh per quadtree node, every level 0..D
//   ground_cover/<name>_lod<k>.glb     grass/fern1/fern2 (lod 0, 1), fallen_leaf, twig<k>,
//                                      external models (lod 0) + textures/<model>/…
//   instances/L<D>_<i>_<j>.inst        ground-cover instances per leaf tile
//   terrain.json                       summary: counts per type, vertices, skirt depth
// Nothing is written when the inputs are invalid; files of an earlier run that this run
// does not produce (another depth) are removed from tiles/, instances/ and ground_cover/.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pipeline/core/params.h"
#include "pipeline/formats/instance_list.h"
#include "pipeline/recipe/terrain_params.h"
#include "pipeline/terrain/noise.h"
#include "stages/terrain/tiles.h"

namespace sylva::terrain {

struct TerrainOptions {
  std::filesystem::path recipe;                  // recipe or recipe.lock.yaml
  std::vector<std::string> sets;                 // --set overrides
  std::optional<uint64_t> seed;                  // --seed (else the recipe's seed)
  std::vector<std::filesystem::path> twig_models;  // --twig-model (sylva-mesh .glb files)
  std::filesystem::path plants;                  // --plants plants.csv (optional)
  std::filesystem::path out;                     // -o
  InstanceFormat format = InstanceFormat::kBinary;
  // Farm parts of the tiles (stages/terrain/tile_parts.h): part >= 0 writes only that part's
  // tiles into parts_dir; merge builds the terrain with the tiles taken from the parts.
  int part = -1, parts = 0;
  bool merge = false;
  std::filesystem::path parts_dir;
};

// Everything the stage reads besides the parameters.
struct TerrainInputs {
  uint64_t seed = 1;
  std::filesystem::path recipe_dir;              // external model paths resolve against it
  std::string recipe_name = "recipe";            // for messages
  params::LocationMap locations;                 // key path → recipe location
  std::vector<std::filesystem::path> twig_models;
  std::filesystem::path plants;
  InstanceFormat format = InstanceFormat::kBinary;
  int part = -1, parts = 0;  // as TerrainOptions
  bool merge = false;
  std::filesystem::path parts_dir;
};

// Checks every constraint the parameter table cannot express (vertex counts per level,
// scale-factor ranges, model names) and the limits: InputError listing every problem,
// LimitError naming the limit.
void validate(const TerrainParams& p, const TerrainInputs& in);

TerrainLayout make_layout(const TerrainParams& p);
NoiseSettings make_noise_settings(const TerrainParams& p, uint64_t seed);

// Runs the stage; returns the summary also written to terrain.json.
nlohmann::json run(const TerrainParams& p, const TerrainInputs& in,
                   const std::filesystem::path& out);
// Loads the recipe (with --set) and runs.
nlohmann::json run(const TerrainOptions& options);

}  // namespace sylva::terrain
