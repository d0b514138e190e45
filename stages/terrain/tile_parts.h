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
#include <vector>

#include "pipeline/recipe/terrain_params.h"
#include "pipeline/terrain/quadtree_grid.h"
#include "stages/terrain/tiles.h"

namespace sylva::terrain {

inline constexpr char kTilePartMagic[] = "SYLVATPT";
inline constexpr uint32_t kTilePartVersion1 = 1;  // first release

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
