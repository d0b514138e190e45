#pragma once
// Ground cover on demand: the instances of any leaf tile, generated from the recipe alone,
// after the seed paper (Newlands & Zauner §3.4 and supplement): crossed billboards (grass,
// ferns), fallen leaves, twigs and external models with instance counts n_I = d₀·ρ·w²/n_T.
//
// sylva-terrain places the ground cover with this library and stores it as per-tile
// instance lists unless terrain.ground_cover.store_instances is false; a reader (today
// sylva-quadtree, when terrain.json says instances_stored: false) calls
// generate_tile_cover() for the tiles it needs and gets the same instances bit for bit, in
// the same order with the same ids, without the whole-terrain heightmap. The generation is
// specified in FORMATS.md "Instance list" so another implementation can reproduce it.
//
// Counts. The total ⌊n_I⌋ of a type is split over the T = 4^D leaf tiles as ⌊n_I⌋ div T
// each, and the remainder r = ⌊n_I⌋ mod T goes one each to the r tiles that come first in a
// random order keyed by the type's name (distribute_counts), so no instance is lost and the
// result does not depend on the thread count. Ids are assigned from these planned counts:
// kGroundCoverIdBase + a running number, leaf tiles in QuadtreeGrid order (row-major, j
// then i) and inside a tile the types in plan order.
//
// Placement. Each (type, leaf tile) has its own random stream: position uniform in the
// tile, y = surface height (Heightfield::height: the tile triangles) + y_offset, yaw
// U[0, 2π), tilt U·π·pitch_variability about a horizontal axis of uniform direction, scale
// = scale·U[min, max). Positions inside an exclusion disc are redrawn up to 32 times, then
// the instance is dropped (its id stays unused).
//
// Units: metres, radians, y up; the terrain square [-w/2, w/2]² centred at the origin.
// Thread-safety: a CoverPlan and a TileSurface are immutable after construction; every
// const function may run concurrently. Compiled with -ffp-contract=off: the heights are
// bitwise those of the heightmap on every machine.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "pipeline/core/hash.h"
#include "pipeline/formats/instance_list.h"
#include "pipeline/recipe/estimates.h"
#include "pipeline/recipe/terrain_params.h"
#include "pipeline/terrain/heightfield.h"
#include "pipeline/terrain/noise.h"
#include "pipeline/terrain/quadtree_grid.h"

namespace sylva::terrain {

inline constexpr double kPi = 3.14159265358979323846;

// Ground-cover ids: kGroundCoverIdBase + n, n < kMaxGroundCoverInstances (both in
// pipeline/recipe/estimates.h, which the recipe validation checks against).
using sylva::kGroundCoverIdBase;
using sylva::kMaxGroundCoverInstances;

// Kinds of the instance lists, in this order (InstanceList::kinds).
enum class CoverKind : uint16_t { kBillboard = 0, kFallenLeaf = 1, kTwig = 2, kModel = 3 };
const std::vector<std::string>& cover_kind_names();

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
  std::string name;      // stable id of its random streams ("grass", "twig", "model:rock")
  CoverKind kind = CoverKind::kBillboard;
  double requested = 0;  // n_I before flooring
  int64_t total = 0;     // ⌊n_I⌋
  Placement placement;
  std::vector<uint32_t> models;  // model indices (InstanceList::models) it draws from
  int types_per_tile = 1;
};

// ⌊total / tiles⌋ each plus one for `total mod tiles` tiles picked by a permutation keyed by
// `key`. Sums exactly to `total`.
std::vector<int64_t> distribute_counts(int64_t total, int64_t tiles, uint64_t key);

// The noise of the terrain heightmap (key derive_key(seed, "terrain.noise")).
NoiseSettings noise_settings(const TerrainParams& p, uint64_t seed);

// ---- the plan ---------------------------------------------------------------------------

// The types a run places (in order) and the model table of its instance lists, from the
// recipe alone. `twig_models`: how many twig meshes the terrain stage had (--twig-model
// files; ground_cover.twig_models in terrain.json); twigs are placed only when > 0.
struct CoverTypes {
  std::vector<CoverType> types;
  std::vector<InstanceModel> models;
};
CoverTypes plan_cover_types(const TerrainParams& p, size_t twig_models);

// Everything a tile's cover depends on: the types, the model table, the per-leaf counts and
// first ids (computed once, O(leaves × types)) and the terrain noise.
class CoverPlan {
 public:
  // LimitError (naming the keys to change) when the planned count exceeds the id space.
  CoverPlan(const TerrainParams& p, uint64_t seed, size_t twig_models);

  uint64_t seed() const { return seed_; }
  const QuadtreeGrid& grid() const { return grid_; }
  int depth() const { return grid_.depth(); }
  double width() const { return grid_.width(); }
  // Heightmap samples per side: 2^D·(leaf_vertices − 1) + 1.
  int resolution() const { return resolution_; }
  int leaf_vertices() const { return leaf_vertices_; }
  double trunk_exclusion() const { return trunk_exclusion_; }
  const std::vector<CoverType>& types() const { return types_; }
  const std::vector<InstanceModel>& models() const { return models_; }
  const FractalNoise& noise() const { return *noise_; }
  // Key of type t's placement streams: derive_key(derive_key(seed, "terrain.ground_cover.place"), name).
  uint64_t type_key(size_t t) const { return type_keys_.at(t); }

  int64_t leaf_count() const { return grid_.leaf_count(); }
  // Leaf index j·2^D + i of a leaf key (InputError-free: SYLVA_CHECKs the level and range).
  int64_t leaf_index(const TileKey& leaf) const;
  TileKey leaf_key(int64_t leaf) const;
  // Planned instances of type `t` in leaf `leaf`, and the id of its first one.
  int64_t count(int64_t leaf, size_t t) const;
  uint32_t first_id(int64_t leaf, size_t t) const;
  // Planned instances of a whole leaf (its ids are [first_id(leaf, 0), + this)).
  int64_t leaf_total(int64_t leaf) const;
  // Σ ⌊n_I⌋ over the types: the instances placed when nothing is excluded.
  int64_t planned_total() const { return planned_total_; }

 private:
  uint64_t seed_ = 1;
  QuadtreeGrid grid_{1.0, 0};
  int leaf_vertices_ = 2;
  int resolution_ = 2;
  double trunk_exclusion_ = 0;
  std::vector<CoverType> types_;
  std::vector<InstanceModel> models_;
  std::vector<uint64_t> type_keys_;     // placement stream key per type
  std::vector<uint32_t> counts_;        // [leaf · types + t]
  std::vector<uint32_t> leaf_first_id_; // leaves + 1 entries
  int64_t planned_total_ = 0;
  std::shared_ptr<const FractalNoise> noise_;
};

// Hash of every terrain parameter the generation reads (the canonical text of the terrain
// section, store_instances left out): terrain.json "ground_cover.cover_params", which
// load_cover_plan compares with the reader's recipe.
Hash128 cover_params_hash(const TerrainParams& p);

// How many twig models a terrain run used, from its terrain.json (InputError when absent).
size_t twig_models_of_terrain_info(const std::filesystem::path& terrain_json);
// A reader's plan: the lock file's terrain section and seed, plus terrain/terrain.json of the
// same dataset for the twig model count; InputError naming terrain.json when its seed,
// parameter hash or planned counts disagree with the recipe (a stale or foreign terrain
// folder).
CoverPlan load_cover_plan(const TerrainParams& p, uint64_t seed, const std::filesystem::path& terrain_dir);

// ---- the surface of one tile ------------------------------------------------------------

// The heightmap samples a leaf tile's cover reads: the tile's grid points plus a two-sample
// border, so height() and normal() anywhere in the tile equal Heightfield::height() and
// Heightfield::normal() of the whole heightmap bit for bit (same samples, same arithmetic;
// tests/terrain prove it). Samples outside the window (never needed for points inside the
// tile) come from the noise or heightfield the surface was made from.
class TileSurface {
 public:
  // From the noise (no heightmap needed): (n_D + 4)² noise evaluations, batched. `plan`
  // must outlive the surface.
  TileSurface(const CoverPlan& plan, const TileKey& leaf);
  // From a whole heightfield (sylva-terrain, tests): a copy of the window around `bounds`.
  // `hf` must outlive the surface.
  TileSurface(const Heightfield& hf, const Bounds2& bounds);

  // Height on the tile triangles (Heightfield::height), metres.
  double height(double x, double z) const;
  // Unit upward normal (Heightfield::normal).
  glm::dvec3 normal(double x, double z) const;
  // Sample (gi, gj) of the global heightmap grid (0 ≤ gi, gj < resolution).
  float sample(int gi, int gj) const;

  double width() const { return width_; }
  int resolution() const { return n_; }

 private:
  void allocate(int gi0, int gj0, int gi1, int gj1);

  double width_ = 0;
  int n_ = 0;
  int gi0_ = 0, gj0_ = 0, ni_ = 0, nj_ = 0;  // window origin and size
  std::vector<float> h_;                     // window samples, row j·ni + i
  const FractalNoise* noise_ = nullptr;      // fallback outside the window
  const Heightfield* hf_ = nullptr;
};

// ---- exclusion --------------------------------------------------------------------------

struct PlantDisc {
  glm::dvec2 centre;  // (x, z)
  double radius = 0;  // exclusion radius (trunk_exclusion + trunk radius)
};

// The disc of a trunk as sylva-terrain excludes it: radius trunk_exclusion + trunk_radius.
// Pass no disc at all when plan.trunk_exclusion() is 0 (exclusion off).
PlantDisc trunk_disc(const CoverPlan& plan, double x, double z, double trunk_radius);

// Spatial hash over discs for the exclusion test: excluded(x, z) is true exactly when some
// disc holds (x, z) strictly inside (|p − c|² < r²), whatever the bucketing.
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

// ---- generation -------------------------------------------------------------------------

// Per type of one tile: instances placed and dropped by exclusion (placed + dropped =
// planned count).
struct CoverTileStats {
  std::vector<int64_t> placed, excluded;  // [type]
};

// The ground cover of leaf tile `leaf`: exactly the instances sylva-terrain stores in
// instances/<leaf>.inst — same instances, order, ids and float bits — for the same
// exclusion. `surface` must be TileSurface(plan, leaf) or a heightfield surface of the same
// terrain. `exclusion`: discs whose interior gets no cover; the result equals the one with
// every plant of the forest as long as the list holds every disc that intersects the tile's
// bounds (extra discs change nothing). Empty = no exclusion (sylva-terrain's default).
std::vector<Instance> generate_tile_cover(const CoverPlan& plan, const TileSurface& surface,
                                          const TileKey& leaf,
                                          std::span<const PlantDisc> exclusion = {},
                                          CoverTileStats* stats = nullptr);
// The same with a prebuilt exclusion map (sylva-terrain: one map of all plants).
std::vector<Instance> generate_tile_cover(const CoverPlan& plan, const TileSurface& surface,
                                          const TileKey& leaf, const ExclusionMap& exclusion,
                                          CoverTileStats* stats = nullptr);
// Convenience: the surface from the noise, then the above.
std::vector<Instance> generate_tile_cover(const CoverPlan& plan, const TileKey& leaf,
                                          std::span<const PlantDisc> exclusion = {});

// The instance list of a leaf tile as sylva-terrain writes it (tile, kinds, model table,
// generate_tile_cover's instances).
InstanceList tile_instance_list(const CoverPlan& plan, const TileKey& leaf,
                                std::vector<Instance> instances);

// ---- building blocks (tests, benchmarks) ------------------------------------------------

struct TilePlacement {
  std::vector<Instance> instances;
  int64_t excluded = 0;
};

// Instances of `type` in leaf tile `key` (`count` of them planned), ids first_id,
// first_id + 1, …; its stream key derive_key(derive_key(seed,
// "terrain.ground_cover.place"), type.name).
TilePlacement place_in_tile(const CoverType& type, const TileKey& key, const Bounds2& bounds,
                            int64_t count, uint32_t first_id, const TileSurface& surface,
                            const ExclusionMap& exclusion, uint64_t seed);

// Rotation (x, y, z, w) of yaw about +y followed by a tilt about the horizontal axis
// (cos α, 0, sin α).
glm::vec4 yaw_tilt_quaternion(double yaw, double tilt, double axis_angle);

}  // namespace sylva::terrain
