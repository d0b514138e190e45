#pragma once
// Terrain tiles in parts (farm generation, `sylva-terrain --part K/N --parts-dir D`): part K
// of N builds the tiles of nodes [⌊K·T/N⌋, ⌊(K+1)·T/N⌋) of the T quadtree nodes (node order)
// into D/part-K-of-N/tiles/ with a record (part.sylvatiles: each tile's triangle count, size
// and XXH3-64, and a key over the terrain parameters, the seed and N), written as a
// temporary folder renamed whole. The stage run with the parts (SYLVA_TERRAIN_PARTS=D:N)
// checks every record and tile against its own inputs and hard-links the tiles into
// terrain/tiles/ instead of building them: the same terrain folder, byte for byte.
// Errors: a missing or foreign part, or a tile that differs from its record, is an IoError
// (exit code 3) naming it.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/recipe/terrain_params.h"
#include "pipeline/terrain/quadtree_grid.h"
#include "stages/terrain/tiles.h"

namespace sylva::terrain {

inline constexpr char kTilePartMagic[] = "SYLVATPT";
inline constexpr uint32_t kTilePartVersion1 = 1;  // first release

// A part's record: its tiles' triangle counts, sizes and XXH3-64, node order.
struct TilePartRecord {
  uint32_t part = 0, parts = 1;
  uint64_t key = 0;
  uint64_t first = 0, end = 0;  // nodes [first, end)
  struct Tile {
    int64_t triangles = 0;
    uint64_t bytes = 0, hash = 0;
  };
  std::vector<Tile> tiles;      // end − first entries
};
std::string encode_tile_part_record(const TilePartRecord& r);
// InputError naming `name` when malformed (the checksum covers every byte).
TilePartRecord decode_tile_part_record(std::string_view bytes, const std::string& name);

// Nodes [first, end) of part K of N over `nodes` nodes.
void tile_part_range(int part, int parts, int64_t nodes, int64_t& first, int64_t& end);
uint64_t tile_parts_key(const TerrainParams& p, uint64_t seed, int parts, int64_t nodes);

// Builds and writes part `part` of `parts` into parts_dir (in parallel; atomic as a folder).
void write_tile_part(const TileBuilder& tiles, int part, int parts, const std::filesystem::path& parts_dir,
                     uint64_t key);
// Links every part's tiles into out/tiles/ (each atomically) and fills tile_tris (node order).
void adopt_tile_parts(const QuadtreeGrid& grid, int parts, const std::filesystem::path& parts_dir, uint64_t key,
                      const std::filesystem::path& out, std::vector<int64_t>& tile_tris);

}  // namespace sylva::terrain
