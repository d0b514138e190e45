#include "stages/terrain/tile_parts.h"

// The tile part record's codec alone (FORMATS.md "Terrain tiles in parts"): the fuzz target
// tests/fuzz/fuzz_parts.cpp compiles it in.
#include "pipeline/core/error.h"
#include "pipeline/formats/binary_io.h"

namespace sylva::terrain {

using TileRef = TilePartRecord::Tile;

std::string encode_tile_part_record(const TilePartRecord& r) {
  SYLVA_CHECK_EQ(r.tiles.size(), r.end - r.first);
  bin::Writer w;
  bin::write_header(w, kTilePartMagic, kTilePartVersion1);
  w.u32(r.part), w.u32(r.parts);
  w.u64(r.key);
  w.u64(r.first), w.u64(r.end);
  for (const TileRef& t : r.tiles) w.u64(static_cast<uint64_t>(t.triangles)), w.u64(t.bytes), w.u64(t.hash);
  bin::append_checksum(w);
  return w.take();
}

TilePartRecord decode_tile_part_record(std::string_view bytes, const std::string& name) {
  bin::Reader r(bin::verify_checksum(bytes, name), name);
  bin::read_header(r, kTilePartMagic, "terrain part record", kTilePartVersion1);
  TilePartRecord p;
  p.part = r.u32(), p.parts = r.u32();
  p.key = r.u64();
  p.first = r.u64(), p.end = r.u64();
  if (p.parts == 0 || p.part >= p.parts || p.end < p.first) r.fail("inconsistent part or node numbers");
  if (p.end - p.first > r.remaining() / 24) r.fail("truncated: " + std::to_string(p.end - p.first) + " tiles do not fit");
  p.tiles.resize(p.end - p.first);
  for (TileRef& t : p.tiles) {
    t.triangles = static_cast<int64_t>(r.u64());
    t.bytes = r.u64(), t.hash = r.u64();
  }
  if (r.remaining() != 0) r.fail(std::to_string(r.remaining()) + " unexpected trailing bytes");
  return p;
}

}  // namespace sylva::terrain
