#pragma once
// Scenes built in code: analytic test scenes and a synthetic forest with the default
// scene's proportions (100 m terrain in 64 tiles, ~100 trees, grass, ferns, rocks) for
// benchmarks and previews until the quadtree stage's scene file is wired in.
// Their meshes are synthetic (cylinders, leaf cards, crossed boards), not the L-system
// trees of the mesh stage.

#include <cstdint>
#include <string>

#include <glm/vec3.hpp>

#include "stages/render/render_scene.h"

namespace sylva::render {

// A flat square of side 2·half_size at height y (material "plain": class terrain, no
// texture), instance id kTerrainIdBase.
RenderScene make_plane_scene(double half_size, double y = 0);

// The plane plus one vertical bark cylinder (base centre `base`, `sides` facets).
RenderScene make_trunk_scene(const glm::dvec3& base, double radius, double height, uint32_t id,
                             int sides = 96);

struct ForestSpec {
  double width = 100;          // terrain side (m), centred at the origin
  int tiles_per_side = 8;      // 64 tiles
  int tile_vertices = 139;     // vertices per tile side (seed default: 139 → 38,088 tris)
  int trees = 96;
  int tree_variants = 6;
  int grass = 153280;          // crossed-billboard instances
  int ferns = 2944;
  int rocks = 192;
  int fallen_leaves = 12992;
};
// Deterministic in (spec, seed).
RenderScene make_forest_scene(const ForestSpec& spec, uint64_t seed);

// Effect test scenes: "builtin:corner" (20 m floor at y = 0 and two 3 m walls meeting at
// the origin along +x and +z), "builtin:leaf" (a 1 m leaf quad at z = 0 centred at
// (0, 2, 0), front facing -z, instance 7) and "builtin:leaf-shadowed" (plus an opaque 6 × 4 m
// board at z = 3, y 1.5..5.5, instance 8, shading the leaf from a sun towards +z and up).
RenderScene make_corner_scene();
RenderScene make_leaf_scene(bool occluder);

// "builtin:plane" (4 km square at y = 0), "builtin:trunk" (the plane plus a bark cylinder
// of radius 0.5 m and height 20 m standing at (0, 0, 6), instance id 42), "builtin:forest"
// (the default proportions) or "builtin:forest-small" (30 m, 16 tiles, 12 trees: tests);
// InputError for anything else.
RenderScene make_builtin_scene(const std::string& name, uint64_t seed);

}  // namespace sylva::render
