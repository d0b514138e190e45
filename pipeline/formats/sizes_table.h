#pragma once
// The `sizes` table of a species (written by sylva-mesh, read by sylva-ecosystem): per
// growth stage, the plant's 3D mask measured from the generated geometry, in metres with
// the species scale applied and scale factor 1. Averaged over the stage's variants.
//
// CSV (`mesh/<species>/sizes.csv`), one header line then one row per growth stage:
//   growth_stage,iterations,trunk_radius,trunk_height,canopy_radius,canopy_bottom,canopy_top,height
// where trunk_height is the height of the bare trunk (ground to the first branch or leaf),
// canopy_bottom/top are the canopy cylinder's lower and upper heights above the base, and
// height the total model height. Numbers shortest-round-trip.

#include <filesystem>
#include <string>
#include <vector>

namespace sylva {

struct GrowthStageSize {
  int growth_stage = 0;  // index 0 = youngest
  int iterations = 0;    // L-system iterations of this stage
  double trunk_radius = 0;
  double trunk_height = 0;
  double canopy_radius = 0;
  double canopy_bottom = 0;
  double canopy_top = 0;
  double height = 0;
};

struct SizesTable {
  std::string species;
  std::vector<GrowthStageSize> stages;  // ordered by growth_stage
};

std::string encode_sizes_csv(const SizesTable& t);
// `name` for messages (file:line:col); checks values are finite and non-negative and
// canopy_bottom <= canopy_top.
SizesTable decode_sizes_csv(const std::string& text, const std::string& name,
                            const std::string& species);
void write_sizes_csv(const std::filesystem::path& path, const SizesTable& t);
SizesTable read_sizes_csv(const std::filesystem::path& path, const std::string& species);

}  // namespace sylva
