#pragma once
// The render tests' scenes, as real scenes (scene_writer.h): analytic scenes whose EXR values
// the tests compute independently, and a synthetic forest with the default recipe's
// proportions for benchmarks and previews. Their meshes are synthetic (cylinders, leaf cards,
// crossed boards), not the L-system trees of the mesh stage. Deterministic in their arguments.
//
//   plane          a flat square of side 4 km at y = 0, material "plain" (class terrain,
//                  no texture), one tile at the root: instance id kTerrainIdBase
//   trunk          the plane plus a vertical bark cylinder of radius 0.5 m and height 20 m
//                  (96 facets) standing at (0, 0, 6): a tree with plant id 42
//   corner         a 20 m floor at y = 0 and two 3 m walls, 6 m long, meeting at the origin
//                  along +x (z = 0) and +z (x = 0), all "plain" and double-sided: one tile
//   leaf           a 1 m leaf quad at z = 0 centred at (0, 2, 0), front facing -z, slot
//                  "leaf" without a species: a tree with plant id 7; no terrain
//   leaf-shadowed  the leaf plus an opaque 6 × 4 m board at z = 3, y 1.5..5.5 (plant id 8),
//                  shading the leaf from a sun towards +z and up
//   forest         100 m terrain in 8 × 8 leaf tiles (a tile per quadtree node, every level),
//                  96 trees of 6 variants × 2 LODs, grass, ferns, rocks, fallen leaves
//   forest-small   30 m, 4 × 4 leaf tiles, 12 trees of 3 variants, less cover (tests)

#include <cstdint>
#include <string>

#include "tests/support/scene_writer.h"

namespace sylva::test {

TestScene plane_scene(double half_size = 2000, double y = 0);
TestScene trunk_scene();
TestScene corner_scene();
TestScene leaf_scene(bool occluder);

struct ForestSpec {
  double width = 100;          // terrain side (m), centred at the origin
  int depth = 3;               // 2^depth tiles per side (8 × 8 = 64 leaf tiles)
  int tile_vertices = 139;     // vertices per tile side at every level (seed: 139 → 38,088 tris)
  int trees = 96;
  int tree_variants = 6;
  int grass = 153280;          // crossed-billboard instances
  int ferns = 2944;
  int rocks = 192;
  int fallen_leaves = 12992;
};
ForestSpec small_forest();
TestScene forest_scene(const ForestSpec& spec, uint64_t seed);

// One of the scenes above by name; throws InputError for another name.
TestScene named_scene(const std::string& name, uint64_t seed = 1);

// Terrain height (m) of the synthetic forest at (x, z).
double forest_height(double x, double z);

}  // namespace sylva::test
