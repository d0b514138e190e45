// Fuzzes the plant-list reader (pipeline/formats/plants_csv.h, ecosystem/plants.csv), with
// no extra checks and with a terrain width and a species list. An accepted list has what
// the header promises (ids unique, ascending, < 2^30; every number finite and in its range;
// positions inside the terrain when its width is given; species from the list when given)
// and round-trips through format_plants_csv exactly.
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/formats/plants_csv.h"
#include "tests/fuzz/fuzz_support.h"

using sylva::fuzz::finding;

namespace {

void check_rows(const std::vector<sylva::PlantRow>& rows, const sylva::PlantsCheck& check) {
  int64_t previous = -1;
  for (const auto& p : rows) {
    if (static_cast<int64_t>(p.id) <= previous || p.id >= sylva::kPlantIdLimit)
      finding("ids not unique, ascending and below 2^30");
    previous = p.id;
    for (double v : {p.x, p.y, p.z, p.scale, p.yaw, p.viability, p.height, p.crown_radius,
                     p.crown_bottom, p.crown_top, p.trunk_radius})
      if (!std::isfinite(v)) finding("accepted a non-finite number");
    if (p.age < 0 || p.growth_stage < 0 || p.iterations < 0 || p.variant < 0)
      finding("accepted a negative count");
    if (!(p.scale > 0) || p.yaw < 0 || p.yaw >= 2 * std::numbers::pi || p.viability < 0 ||
        p.viability > 1 || p.height < 0 || p.crown_radius < 0 || p.crown_bottom < 0 ||
        p.crown_top < p.crown_bottom || p.trunk_radius < 0)
      finding("accepted a value outside its column's range");
    if (p.species.empty()) finding("accepted an empty species name");
    if (check.terrain_width) {
      const double h = 0.5 * *check.terrain_width;
      if (p.x < -h || p.x > h || p.z < -h || p.z > h) finding("accepted a plant outside the terrain");
    }
    if (check.species) {
      bool known = false;
      for (const auto& s : *check.species) known |= s == p.species;
      if (!known) finding("accepted an unknown species");
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  std::vector<sylva::PlantRow> rows;
  try {
    rows = sylva::parse_plants_csv(text, "fuzz.csv");
  } catch (const sylva::InputError&) {
    return 0;
  }
  check_rows(rows, {});
  sylva::PlantsCheck strict;
  strict.terrain_width = 20;
  strict.species = std::vector<std::string>{"oak", "pine"};
  try {
    check_rows(sylva::parse_plants_csv(text, "fuzz.csv", strict), strict);
  } catch (const sylva::InputError&) {
  }
  try {
    const std::string again = sylva::format_plants_csv(rows);
    if (sylva::parse_plants_csv(again, "again.csv") != rows) finding("round trip differs");
  } catch (const sylva::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    finding("an accepted plant list does not round-trip through its writer");
  }
  return 0;
}
