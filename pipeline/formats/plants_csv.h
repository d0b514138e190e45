#pragma once
// The plant list `ecosystem/plants.csv` (FORMATS.md "Plant list"): written by
// sylva-ecosystem, read by the driver (which meshes are placed), sylva-quadtree (the
// scene) and sylva-terrain (ground-cover exclusion around trunks). This is its only
// reader and writer.
//
//   # sylva plants.csv 1
//   id,species,x,y,z,age,growth_stage,iterations,variant,scale,yaw,viability,height,crown_radius,crown_bottom,crown_top,trunk_radius
//   0,oak,-12.5,3.25,40,120,3,9,1,1.02,4.7,0.81,14.2,4.1,5.5,14.2,0.31
//
// The first line names the format and its version; the header is fixed for a version.
// Numbers are shortest round-trip text (locale-independent). The reader checks every row:
// ids unique and ascending and < 2^30 (the renderer's tree-id space), every number finite
// and in its column's range, positions inside the terrain square when its width is known,
// species names valid dataset names (and known, when a list is given). A violation is an
// InputError naming `file:line:col` (col = the field's first character) and the column.
//
// Units: metres, radians, simulation steps. Frame: y up, the terrain square
// [-w/2, w/2]² in (x, z).

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sylva {

// Version 1: the first versioned plant list (earlier files had no version line).
inline constexpr int kPlantsCsvVersion1 = 1;
inline constexpr int kPlantsCsvVersion = kPlantsCsvVersion1;
// Ids at or above this collide with the renderer's terrain / ground-cover id ranges.
inline constexpr uint32_t kPlantIdLimit = 1u << 30;

struct PlantRow {
  uint32_t id = 0;             // unique, ascending in the file, < kPlantIdLimit
  std::string species;         // species name as in the recipe
  double x = 0, y = 0, z = 0;  // stem base (m); y = terrain height under it
  int age = 0;                 // simulation steps, >= 0
  int growth_stage = 0;        // row of the species' sizes table, >= 0
  int iterations = 0;          // L-system iterations of that stage, >= 0
  int variant = 0;             // model variant, >= 0
  double scale = 1;            // uniform instance scale, > 0
  double yaw = 0;              // radians about +y, [0, 2π)
  double viability = 0;        // [0, 1]
  // The simulation mask (m above the base): trunk cylinder of radius trunk_radius over
  // [0, height], canopy cylinder of radius crown_radius over [crown_bottom, crown_top].
  double height = 0, crown_radius = 0, crown_bottom = 0, crown_top = 0, trunk_radius = 0;

  bool operator==(const PlantRow&) const = default;
};

// What the reader checks beyond the format itself.
struct PlantsCheck {
  std::optional<double> terrain_width;       // positions inside [-w/2, w/2]²
  std::optional<std::vector<std::string>> species;  // every row's species is one of these
};

// The file text of `rows` (which must already satisfy the format: SYLVA_CHECK on ids).
std::string format_plants_csv(const std::vector<PlantRow>& rows);
// Writes atomically; IoError on failure.
void write_plants_csv(const std::filesystem::path& file, const std::vector<PlantRow>& rows);

// Parses the text of a plant list; `name` is used in messages. InputError listing every
// problem (up to a cap) with file:line:col.
std::vector<PlantRow> parse_plants_csv(std::string_view text, const std::string& name,
                                       const PlantsCheck& check = {});
// Reads and parses; IoError when the file cannot be read.
std::vector<PlantRow> read_plants_csv(const std::filesystem::path& file,
                                      const PlantsCheck& check = {});

}  // namespace sylva
