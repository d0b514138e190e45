#pragma once
// Ground-cover meshes after the seed paper (Newlands & Zauner §3.4 and supplement): crossed
// billboards (grass, ferns), the fallen leaf quad and twig models made ready to lie on the
// ground. The counts, ids and placement of the instances are the shared library
// pipeline/terrain/ground_cover.h (CoverPlan, generate_tile_cover), which readers use to
// regenerate a tile's cover on demand.

#include <cstdint>
#include <string>

#include "pipeline/formats/mesh_glb.h"
#include "pipeline/recipe/terrain_params.h"
#include "pipeline/terrain/ground_cover.h"

namespace sylva::terrain {

// ---- meshes ---------------------------------------------------------------------------

// High LOD (lod 0): N boards, board k tilted by φ ∈ [4π/24, 10π/24) about a random
// horizontal axis then turned by kπ/N about y; low LOD (lod 1): two upright perpendicular
// boards. Board: width x_scale, height y_scale, bottom edge centred at the origin.
Mesh build_billboard_mesh(const std::string& name, const BillboardParams& p, int lod,
                          uint64_t key);
// A flat two-sided leaf quad (length along x, width along z) `lift` above the origin.
Mesh build_fallen_leaf_mesh(const FallenLeafParams& p);
// A twig model (sylva-mesh output of recipes/species/twig.yaml) made ready to lie on the
// ground: rotated π/2 about x (growth axis +y → +z) when `lay_flat` is "always", or "auto"
// and the mesh is taller than its horizontal extent; scaled by `model_scale` unless its
// extras say units = metres; shifted so its lowest point is at y = 0; materials "twig".
Mesh prepare_twig(Mesh twig, const std::string& name, double model_scale,
                  const std::string& lay_flat);

}  // namespace sylva::terrain
