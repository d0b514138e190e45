#pragma once
// What a recipe will make, computed from its parameters alone: the ground-cover instance
// counts of the seed paper's formula, the initial plant count of the ecosystem and the tile
// vertex count of the terrain. The recipe validation compares them with the stages' limits
// (terrain.ground_cover.max_instances, ecosystem.max_plants, quadtree.max_instances,
// export.max_instances, terrain.tiles.max_vertices) before any stage runs, and the stages
// compute their counts with the same functions, so the two never disagree.

#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/recipe/ecosystem_params.h"
#include "pipeline/recipe/terrain_params.h"

namespace sylva {

// Ground-cover instance ids are kGroundCoverIdBase + n, 0 ≤ n < kMaxGroundCoverInstances
// (plant ids stay below 2^30). The renderer writes 2^31 + id into the EXR instanceId layer and
// keeps 2^32 − 1 for "nothing", so the last id may be 2^31 − 2: a recipe whose ground cover
// asks for more is refused at validation (check_recipe_limits).
inline constexpr uint32_t kGroundCoverIdBase = 1u << 30;
inline constexpr int64_t kMaxGroundCoverInstances = (int64_t{1} << 30) - 1;

// n_I = d₀·ρ·w²/n_T (seed paper §2.5): instances of one ground-cover type of density ρ among
// n_T types of its kind sharing the base density d₀ on a terrain of side w; 0 when n_T ≤ 0.
double cover_instance_count(double base_density, double density, double width, int n_types);

// One ground-cover type as the terrain stage places it.
struct CoverEstimate {
  std::string name;         // "grass", "fern1", "fern2", "fallen_leaf", "twig", "model:<name>"
  std::string density_key;  // the recipe key of its density ("terrain.ground_cover.grass.density")
  double requested = 0;     // n_I
  int64_t total = 0;        // ⌊n_I⌋: the instances placed (before any trunk exclusion)
};

// The types sylva-terrain places, in its order: the billboards (grass, fern1, fern2) with
// density > 0 (n_T = how many of them), the fallen leaves, the twigs when `twigs` (the
// stage has twig models: the recipe has twig_species), each external model with density >
// 0 (n_T = how many of those).
std::vector<CoverEstimate> estimate_ground_cover(const TerrainParams& terrain, bool twigs);
int64_t total_instances(const std::vector<CoverEstimate>& types);

// ⌊w²·d₀·ρ_s/n_species⌋ for each species density ρ_s: the initial population of
// sylva-ecosystem before placement (plants that fit nowhere are dropped later).
std::vector<int64_t> estimate_initial_plants(const EcosystemParams& ecosystem, double width,
                                             const std::vector<double>& densities);

// Vertices of every tile of every level, skirts included: Σ_d 4^d·(n_d² + 4·n_d) with n_d the
// vertices per side of level d (terrain.tiles.vertices, or leaf_vertices everywhere).
// Entries of terrain.tiles.vertices that are not integers in [2, kMaxTileVertices] make it
// meaningless; check them first.
double estimate_tile_vertices(const TerrainParams& terrain);

}  // namespace sylva
