// Fuzzes the farm generation's part records: a scene part's `part.sylvapart` (magic SYLVAPRT,
// stages/quadtree/streamed.h) and a terrain part's `part.sylvatiles` (SYLVATPT,
// stages/terrain/tile_parts.h). The merges read them before trusting any count, so an
// accepted record must hold consistent numbers (ranges in order, one entry per leaf, tile
// and page) and re-encode to a record that decodes to the same fields.
#include <cstdint>
#include <cstring>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "stages/quadtree/streamed.h"
#include "stages/terrain/tile_parts.h"
#include "tests/fuzz/fuzz_support.h"

using sylva::fuzz::finding;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  // The trailing XXH3-64 is recomputed so that mutations reach the decoders' payload checks.
  std::string fixed;
  if (size >= 20) {
    fixed.assign(bytes);
    const uint64_t h = sylva::hash64(std::string_view(fixed).substr(0, size - 8));
    std::memcpy(fixed.data() + size - 8, &h, 8);
    bytes = fixed;
  }
  if (bytes.substr(0, 8) == std::string_view(sylva::quadtree::kPartMagic, 8)) {
    sylva::quadtree::PartRecord p;
    try {
      p = sylva::quadtree::decode_part_record(bytes, "fuzz.sylvapart");
    } catch (const sylva::InputError&) {
      return 0;
    }
    if (p.counts.size() != p.bounds.size()) finding("part record: counts and bounds differ in number");
    if (p.part >= p.parts || p.row1 < p.row0 || p.leaf_row1 < p.leaf_row0) finding("part record: ranges out of order");
    const std::string a = sylva::quadtree::encode_part_record(p);
    if (sylva::quadtree::encode_part_record(sylva::quadtree::decode_part_record(a, "again")) != a)
      finding("part record round trip differs");
    return 0;
  }
  if (bytes.substr(0, 8) == std::string_view(sylva::terrain::kTilePartMagic, 8)) {
    sylva::terrain::TilePartRecord t;
    try {
      t = sylva::terrain::decode_tile_part_record(bytes, "fuzz.sylvatiles");
    } catch (const sylva::InputError&) {
      return 0;
    }
    if (t.end < t.first || t.tiles.size() != t.end - t.first || t.part >= t.parts)
      finding("tile part record: inconsistent ranges");
    const std::string a = sylva::terrain::encode_tile_part_record(t);
    if (sylva::terrain::encode_tile_part_record(sylva::terrain::decode_tile_part_record(a, "again")) != a)
      finding("tile part record round trip differs");
    return 0;
  }
  return 0;
}
