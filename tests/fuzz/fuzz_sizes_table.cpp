// Fuzzes the sizes-table reader (pipeline/formats/sizes_table.h, mesh/<species>/sizes.csv):
// an accepted table has consecutive growth stages from 0 and finite non-negative sizes with
// canopy_bottom <= canopy_top, and round-trips through the writer byte for byte.
#include <cmath>
#include <cstdint>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/formats/sizes_table.h"
#include "tests/fuzz/fuzz_support.h"

using sylva::fuzz::finding;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  sylva::SizesTable t;
  try {
    t = sylva::decode_sizes_csv(text, "fuzz.csv", "oak");
  } catch (const sylva::InputError&) {
    return 0;
  }
  if (t.stages.empty()) finding("accepted a table without growth stages");
  for (size_t k = 0; k < t.stages.size(); ++k) {
    const auto& r = t.stages[k];
    if (r.growth_stage != static_cast<int>(k)) finding("growth stages not consecutive from 0");
    for (double v : {r.trunk_radius, r.trunk_height, r.canopy_radius, r.canopy_bottom,
                     r.canopy_top, r.height})
      if (!std::isfinite(v) || v < 0) finding("accepted a non-finite or negative size");
    if (r.canopy_bottom > r.canopy_top) finding("accepted canopy_bottom > canopy_top");
  }
  const std::string e = sylva::encode_sizes_csv(t);
  try {
    if (sylva::encode_sizes_csv(sylva::decode_sizes_csv(e, "again.csv", "oak")) != e)
      finding("round trip differs");
  } catch (const sylva::Error& err) {
    std::fprintf(stderr, "%s\n", err.what());
    finding("an accepted table does not read back");
  }
  return 0;
}
