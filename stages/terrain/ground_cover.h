#pragma once
// Ground cover after the seed paper (Newlands & Zauner §3.4 and supplement): crossed
// billboards (grass, ferns), fallen leaves, twigs and external models, with instance counts
// n_I = d₀·ρ·w²/n_T and per-leaf-tile placement.
//
// Counts. The total ⌊n_I⌋ of a ground-cover type is split over the T = 4^D leaf tiles as
// ⌊n_I⌋ div T each, and the remainder r = ⌊n_I⌋ mod T goes one each to r tiles chosen by a
// random permutation keyed by the type's name, so no instance is lost (the reference's
// per-tile floor drops up to T−1) and the result does not depend on thread count.
//
// Placement. Each (type, leaf tile) has its own random stream: position uniform in the
// tile, y = surface height (Heightfield::height, the tile triangles) + y_offset, yaw
// U[0, 2π), tilt U·π·pitch_variability about a horizontal axis of uniform direction, scale
// = scale·U[min, max). Positions within trunk_exclusion (+ trunk radius) of a plant are
// redrawn up to 32 times, then the instance is dropped. Ids are assigned from the planned
// counts (tile-major, then type order), so they are stable across runs and threads.

#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec2.hpp>

#include "pipeline/formats/instance_list.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/recipe/terrain_params.h"
#include "pipeline/terrain/heightfield.h"
#include "pipeline/terrain/quadtree_grid.h"

namespace sylva::terrain {

inline constexpr double kPi = 3.14159265358979323846;

// Ground-cover instance ids start here: plant ids (FORMATS.md "Plant list") stay below 2^30,
// so both can share the renderer's instance-id layer.
inline constexpr uint32_t kGroundCoverIdBase = 1u << 30;

// Kinds of the instance lists, in this order (InstanceList::kinds).
enum class CoverKind : uint16_t { kBillboard = 0, kFallenLeaf = 1, kTwig = 2, kModel = 3 };
inline const std::vector<std::string>& cover_kind_names() {
  static const std::vector<std::string> k{"billboard", "fallen_leaf", "twig", "model"};
  return k;
}

// Placement settings common to all types.
struct Placement {
  double scale = 1.0;
  double min_scale_factor = 0.75, max_scale_factor = 1.2;
  double y_offset = 0.0;
  double pitch_variability = 0.0;
};

// One ground-cover type as placed: a billboard, the fallen leaf, the twigs (several models,
// `types_per_tile` used per tile) or one external model.
struct CoverType {
  std::string name;      // stable id of its random streams ("grass", "twig", "rock1")
  CoverKind kind = CoverKind::kBillboard;
  double requested = 0;  // n_I before flooring
  int64_t total = 0;     // ⌊n_I⌋
  Placement placement;
  std::vector<uint32_t> models;  // model indices (InstanceList::models) it draws from
  int types_per_tile = 1;
};

// n_I = d₀·ρ·w²/n_T is sylva::cover_instance_count (pipeline/recipe/estimates.h): the
// recipe validation estimates the counts with the same function.

// ⌊total / tiles⌋ each plus one for `total mod tiles` tiles picked by a permutation keyed by
// `key`. Sums exactly to `total`.
std::vector<int64_t> distribute_counts(int64_t total, int64_t tiles, uint64_t key);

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

// ---- placement ------------------------------------------------------------------------

struct PlantDisc {
  glm::dvec2 centre;  // (x, z)
  double radius = 0;  // exclusion radius (trunk_exclusion + trunk radius)
};

// Spatial hash over plant discs for the exclusion test.
class ExclusionMap {
 public:
  ExclusionMap() = default;
  explicit ExclusionMap(std::vector<PlantDisc> discs);
  bool excluded(double x, double z) const;
  bool empty() const { return discs_.empty(); }

 private:
  std::vector<PlantDisc> discs_;
  double cell_ = 1;
  std::vector<std::vector<uint32_t>> buckets_;
  int64_t nx_ = 0;
  double x0_ = 0, z0_ = 0;
  int64_t nz_ = 0;
};

struct TilePlacement {
  std::vector<Instance> instances;
  int64_t excluded = 0;
};

// Instances of `type` in leaf tile `key` (its `count` from distribute_counts), ids
// first_id, first_id + 1, ….
TilePlacement place_in_tile(const CoverType& type, const TileKey& key, const Bounds2& bounds,
                            int64_t count, uint32_t first_id, const Heightfield& hf,
                            const ExclusionMap& exclusion, uint64_t seed);

// Rotation (x, y, z, w) of yaw about +y followed by a tilt about the horizontal axis
// (cos α, 0, sin α).
glm::vec4 yaw_tilt_quaternion(double yaw, double tilt, double axis_angle);

}  // namespace sylva::terrain
