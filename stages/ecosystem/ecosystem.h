#pragma once
// sylva-ecosystem: the tree distribution of a forest by the seed paper's competition
// simulation (simulation.h), written as
//   OUT/plants.csv        one row per plant (FORMATS.md "Plant list")
//   OUT/map_initial.png   top-down map after the initial placement
//   OUT/map.png           top-down map of the result
//   OUT/stats.json        population per species over time, placement, clustering
//                         statistics of the initial and final patterns (FORMATS.md)
// Every file is written atomically, and only after the whole simulation succeeded.

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/formats/plants_csv.h"
#include "stages/ecosystem/simulation.h"
#include "stages/ecosystem/statistics.h"

namespace sylva::ecosystem {

struct Options {
  std::filesystem::path recipe;             // --recipe
  std::vector<std::string> sets;            // --set key=value
  std::map<std::string, std::filesystem::path> sizes;  // --sizes NAME=FILE
  std::filesystem::path mesh_dir;           // --mesh-dir: default sizes at DIR/<name>/sizes.csv
  std::filesystem::path heightmap;          // --heightmap (empty: flat ground, y = 0)
  std::optional<double> width;              // --width (default: recipe terrain.width)
  std::optional<uint64_t> seed;             // --seed (default: recipe seed)
  std::filesystem::path out;                // -o
};

// Loads the recipe, the sizes tables and the heightmap into a SimulationInput. Throws
// InputError (every problem together) or IoError.
SimulationInput load_input(const Options& options);

// The outputs of a finished simulation.
struct Outputs {
  std::vector<PlantRecord> initial, final;
  PatternStats initial_pattern, final_pattern;
};
Outputs summarise(const SimulationInput& in, const SimulationResult& result);

// The rows of plants.csv (pipeline/formats/plants_csv.h) and the file text.
std::vector<PlantRow> plant_rows(const SimulationInput& in, const std::vector<PlantRecord>& plants);
std::string plants_csv(const SimulationInput& in, const std::vector<PlantRecord>& plants);
std::string stats_json(const SimulationInput& in, const SimulationResult& result,
                       const Outputs& outputs);
// RGB8, size × size, row-major from the −z edge, +x to the right: the terrain square
// inside a small white margin and a dark frame (exact mapping in ecosystem.cpp).
std::vector<uint8_t> render_map(const SimulationInput& in, const std::vector<PlantRecord>& plants,
                                int size);
// sRGB colour of species `s` on the maps (also listed in stats.json).
std::array<uint8_t, 3> species_colour(size_t s);

// Writes every output into `dir` (created if missing).
void write_outputs(const std::filesystem::path& dir, const SimulationInput& in,
                   const SimulationResult& result, const Outputs& outputs);

// load_input → simulate → summarise → write_outputs.
void run(const Options& options);

}  // namespace sylva::ecosystem
