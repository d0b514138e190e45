#pragma once
// A synthetic forest at a chosen scale for the export tests, the client checks and the export
// benchmark: tapered-tube trees with alpha-masked leaf quads in LOD chains, a height-field
// terrain in tiles, crossed-billboard grass per tile, and procedural PNG textures.
// Deterministic: RandomStream(seed, {kind, id}).
//
// make_demo_scene() builds the exporter's in-memory scene (tests that call the export library
// directly); write_demo_dataset() writes the same forest as a real dataset (scene file,
// meshes, materials.json and its maps) for tests that run sylva-export on files.

#include <cstdint>
#include <filesystem>

#include "stages/export/export_scene.h"
#include "tests/support/scene_writer.h"

namespace sylva::test {

using exporter::ExportScene;

struct DemoSpec {
  int species = 5;             // tree models (one per species)
  int lods = 3;                // LOD chain length; LOD k has ~1/3^k of LOD 0's vertices
  int lod0_vertices = 150000;  // approximate vertices of a LOD-0 tree
  int trees = 100;             // tree instances
  int tiles_per_side = 8;      // terrain tiles = tiles_per_side²
  int tile_resolution = 32;    // quads per tile side
  int grass = 150000;          // grass instances (split evenly over the tiles)
  float world_size = 100.0f;   // metres per side, centred on the origin
  uint64_t seed = 1;
};

// The "default scale": 5 trees × 3 LODs (150k/50k/17k vertices), 100 trees,
// 64 tiles, 150k grass.
inline DemoSpec default_demo() { return {}; }
// A few thousand vertices in all, for unit tests.
inline DemoSpec tiny_demo() {
  DemoSpec s;
  s.species = 2, s.lods = 3, s.lod0_vertices = 1500, s.trees = 7, s.tiles_per_side = 2,
  s.tile_resolution = 4, s.grass = 40, s.world_size = 20.0f;
  return s;
}

// Terrain height (metres) at (x, z): the same function places every instance.
float demo_height(float x, float z);

// Builds the scene; texture PNGs are written into `texture_dir` (created) and referenced by
// the materials. An empty `texture_dir` gives materials without textures.
ExportScene make_demo_scene(const DemoSpec& spec, const std::filesystem::path& texture_dir);

// The forest as a real dataset in `dir`: quadtree/scene.sylvascene (a quadtree of depth
// log2(tiles_per_side) with the terrain tiles at its leaves, the trees as species
// oak/aspen/... at growth stage 2, the grass as ground cover), the meshes where the stages
// put them, and materials/materials.json with the textures ("bark", "leaf", "grass",
// "terrain"). Returns the scene file.
std::filesystem::path write_demo_dataset(const DemoSpec& spec, const std::filesystem::path& dir);

// The scene part of write_demo_dataset() (no files written).
TestScene demo_test_scene(const DemoSpec& spec);

// Minimal PNG writer (8-bit, 3 or 4 channels, zlib), atomic.
void write_png(const std::filesystem::path& path, int width, int height, int channels,
               const uint8_t* pixels);

}  // namespace sylva::test
