#include "pipeline/terrain/ground_cover.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <glm/gtc/quaternion.hpp>
#include <nlohmann/json.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/params.h"
#include "pipeline/core/rng.h"
#include "pipeline/core/text.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/terrain/surface_interp.h"

namespace sylva::terrain {

namespace fs = std::filesystem;

const std::vector<std::string>& cover_kind_names() {
  static const std::vector<std::string> k{"billboard", "fallen_leaf", "twig", "model"};
  return k;
}

std::vector<int64_t> distribute_counts(int64_t total, int64_t tiles, uint64_t key) {
  SYLVA_CHECK(tiles > 0 && total >= 0);
  std::vector<int64_t> counts(static_cast<size_t>(tiles), total / tiles);
  const int64_t rest = total % tiles;
  if (rest == 0) return counts;
  std::vector<std::pair<uint64_t, int64_t>> order(static_cast<size_t>(tiles));
  RandomStream r(key);
  for (int64_t t = 0; t < tiles; ++t) order[static_cast<size_t>(t)] = {r.at(static_cast<uint64_t>(t)), t};
  std::partial_sort(order.begin(), order.begin() + rest, order.end());
  for (int64_t k = 0; k < rest; ++k) ++counts[static_cast<size_t>(order[static_cast<size_t>(k)].second)];
  return counts;
}

NoiseSettings noise_settings(const TerrainParams& p, uint64_t seed) {
  NoiseSettings s;
  s.seed = derive_key(seed, "terrain.noise");
  s.octaves = p.noise.octaves;
  s.frequency = p.noise.frequency;
  s.lacunarity = p.noise.lacunarity;
  s.gain = p.noise.gain;
  s.vertical_scale = p.noise.vertical_scale;
  s.x_scale = p.noise.x_scale;
  s.z_scale = p.noise.z_scale;
  return s;
}

// ---- the plan ---------------------------------------------------------------------------

namespace {

Placement placement_of(double scale, const std::array<double, 2>& sf, double y_offset, double pitch) {
  return {scale, sf[0], sf[1], y_offset, pitch};
}

}  // namespace

CoverTypes plan_cover_types(const TerrainParams& p, size_t twig_models) {
  const auto& gc = p.ground_cover;
  CoverTypes plan;
  const double w = p.width;
  std::vector<std::pair<std::string, const BillboardParams*>> boards;
  for (auto& [n, b] : {std::pair<std::string, const BillboardParams*>{"grass", &gc.grass},
                       {"fern1", &gc.fern1}, {"fern2", &gc.fern2}})
    if (b->density > 0) boards.emplace_back(n, b);
  for (auto& [n, b] : boards) {
    CoverType t;
    t.name = n;
    t.kind = CoverKind::kBillboard;
    t.requested = cover_instance_count(kBillboardBaseDensity, b->density, w, static_cast<int>(boards.size()));
    t.placement = placement_of(b->scale, b->scale_factor, b->y_offset, b->pitch_variability);
    t.models = {static_cast<uint32_t>(plan.models.size())};
    plan.models.push_back({0, n, {dataset::cover_mesh_name(n, 0), dataset::cover_mesh_name(n, 1)}});
    plan.types.push_back(t);
  }
  if (gc.fallen_leaves.density > 0) {
    const auto& f = gc.fallen_leaves;
    CoverType t;
    t.name = "fallen_leaf";
    t.kind = CoverKind::kFallenLeaf;
    t.requested = cover_instance_count(kFallenLeafBaseDensity, f.density, w, 1);
    t.placement = placement_of(f.scale, f.scale_factor, f.y_offset, f.pitch_variability);
    t.models = {static_cast<uint32_t>(plan.models.size())};
    plan.models.push_back({1, "fallen_leaf", {dataset::cover_mesh_name("fallen_leaf", 0)}});
    plan.types.push_back(t);
  }
  if (gc.twigs.density > 0 && twig_models > 0) {
    const auto& tw = gc.twigs;
    CoverType t;
    t.name = "twig";
    t.kind = CoverKind::kTwig;
    t.requested = cover_instance_count(kTwigBaseDensity, tw.density, w, 1);
    // Twig meshes are in metres after prepare_twig(): the instance scale is the factor.
    t.placement = placement_of(1.0, tw.scale_factor, tw.y_offset, tw.pitch_variability);
    t.types_per_tile = tw.types_per_tile;
    for (size_t k = 0; k < twig_models; ++k) {
      t.models.push_back(static_cast<uint32_t>(plan.models.size()));
      const std::string n = "twig" + std::to_string(k);
      plan.models.push_back({2, n, {dataset::cover_mesh_name(n, 0)}});
    }
    plan.types.push_back(t);
  }
  int n_models = 0;
  for (const auto& m : gc.models) n_models += m.density > 0 ? 1 : 0;
  for (const auto& m : gc.models) {
    if (m.density <= 0) continue;
    CoverType t;
    t.name = "model:" + m.name;
    t.kind = CoverKind::kModel;
    t.requested = cover_instance_count(kModelBaseDensity, m.density, w, n_models);
    t.placement = placement_of(m.scale, m.scale_factor, m.y_offset, m.pitch_variability);
    t.models = {static_cast<uint32_t>(plan.models.size())};
    plan.models.push_back({3, m.name, {dataset::cover_mesh_name(m.name, 0)}});
    plan.types.push_back(t);
  }
  for (auto& t : plan.types)
    t.total = t.requested < 9.2e18 ? static_cast<int64_t>(std::floor(t.requested)) : INT64_MAX;
  return plan;
}

CoverPlan::CoverPlan(const TerrainParams& p, uint64_t seed, size_t twig_models)
    : seed_(seed), grid_(p.width, p.depth), leaf_vertices_(p.tiles.leaf_vertices),
      trunk_exclusion_(p.ground_cover.trunk_exclusion) {
  SYLVA_CHECK(p.depth >= 0 && p.depth <= kMaxTerrainDepth);
  SYLVA_CHECK(p.tiles.leaf_vertices >= 2);
  const int64_t n = (int64_t{1} << p.depth) * (p.tiles.leaf_vertices - 1) + 1;
  SYLVA_CHECK_LE(n, int64_t{1} << 30);
  resolution_ = static_cast<int>(n);
  CoverTypes ct = plan_cover_types(p, twig_models);
  types_ = std::move(ct.types);
  models_ = std::move(ct.models);
  int64_t total = 0;
  for (const auto& t : types_) total = total > INT64_MAX - t.total ? INT64_MAX : total + t.total;
  if (total > kMaxGroundCoverInstances)
    throw LimitError("the ground-cover densities ask for " + std::to_string(total) +
                     " instances on a terrain of " + format_double(p.width) +
                     " m, more than the " + std::to_string(kMaxGroundCoverInstances) +
                     " ground-cover ids (2^30 + n, n < 2^30 - 1); lower terrain.width or the "
                     "densities terrain.ground_cover.<type>.density");
  planned_total_ = total;
  const uint64_t place_key = derive_key(seed, "terrain.ground_cover.place");
  for (const auto& t : types_) type_keys_.push_back(derive_key(place_key, t.name));

  const int64_t leaves = grid_.leaf_count();
  const size_t nt = types_.size();
  counts_.assign(static_cast<size_t>(leaves) * nt, 0);
  const uint64_t count_key = derive_key(seed, "terrain.ground_cover.count");
  for (size_t t = 0; t < nt; ++t) {
    const std::vector<int64_t> c = distribute_counts(types_[t].total, leaves, derive_key(count_key, types_[t].name));
    for (int64_t l = 0; l < leaves; ++l) counts_[static_cast<size_t>(l) * nt + t] = static_cast<uint32_t>(c[static_cast<size_t>(l)]);
  }
  leaf_first_id_.resize(static_cast<size_t>(leaves) + 1);
  uint64_t next = kGroundCoverIdBase;
  for (int64_t l = 0; l < leaves; ++l) {
    leaf_first_id_[static_cast<size_t>(l)] = static_cast<uint32_t>(next);
    for (size_t t = 0; t < nt; ++t) next += counts_[static_cast<size_t>(l) * nt + t];
  }
  SYLVA_CHECK_EQ(next, kGroundCoverIdBase + static_cast<uint64_t>(total));
  leaf_first_id_.back() = static_cast<uint32_t>(next);
  noise_ = std::make_shared<const FractalNoise>(noise_settings(p, seed));
}

int64_t CoverPlan::leaf_index(const TileKey& leaf) const {
  SYLVA_CHECK_EQ(leaf.level, grid_.depth());
  const int64_t side = grid_.side(leaf.level);
  SYLVA_CHECK(leaf.i >= 0 && leaf.i < side && leaf.j >= 0 && leaf.j < side);
  return static_cast<int64_t>(leaf.j) * side + leaf.i;
}

TileKey CoverPlan::leaf_key(int64_t leaf) const {
  SYLVA_CHECK(leaf >= 0 && leaf < leaf_count());
  const int64_t side = grid_.side(grid_.depth());
  return {grid_.depth(), static_cast<int>(leaf % side), static_cast<int>(leaf / side)};
}

int64_t CoverPlan::count(int64_t leaf, size_t t) const {
  return counts_.at(static_cast<size_t>(leaf) * types_.size() + t);
}

uint32_t CoverPlan::first_id(int64_t leaf, size_t t) const {
  uint32_t id = leaf_first_id_.at(static_cast<size_t>(leaf));
  for (size_t k = 0; k < t; ++k) id += counts_[static_cast<size_t>(leaf) * types_.size() + k];
  return id;
}

int64_t CoverPlan::leaf_total(int64_t leaf) const {
  return static_cast<int64_t>(leaf_first_id_.at(static_cast<size_t>(leaf) + 1)) -
         leaf_first_id_.at(static_cast<size_t>(leaf));
}

namespace {

nlohmann::json read_terrain_info(const fs::path& file) {
  nlohmann::json j = nlohmann::json::parse(read_file(file), nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.value("format", "") != "sylva-terrain-summary")
    throw InputError(SourceLoc{file.generic_string()}, "not a terrain summary (sylva-terrain's terrain.json)");
  return j;
}

size_t twig_models_of(const nlohmann::json& j, const fs::path& file) {
  const nlohmann::json* gc = j.contains("ground_cover") ? &j["ground_cover"] : nullptr;
  if (!gc || !gc->is_object()) throw InputError(SourceLoc{file.generic_string()}, "no 'ground_cover' section");
  if (gc->contains("twig_models") && (*gc)["twig_models"].is_number_unsigned())
    return (*gc)["twig_models"].get<size_t>();
  // terrain.json before 'twig_models': the twig type's meshes, one per model.
  if (gc->contains("types") && (*gc)["types"].is_object() && (*gc)["types"].contains("twig"))
    return (*gc)["types"]["twig"].value("meshes", nlohmann::json::array()).size();
  if (gc->contains("types") && (*gc)["types"].is_object()) return 0;
  throw InputError(SourceLoc{file.generic_string()}, "no 'ground_cover.twig_models'");
}

}  // namespace

Hash128 cover_params_hash(const TerrainParams& p) {
  TerrainParams q = p;
  q.ground_cover.store_instances = GroundCoverParams{}.store_instances;
  return hash_text(params::canonical_text(q, "terrain"));
}

size_t twig_models_of_terrain_info(const fs::path& terrain_json) {
  return twig_models_of(read_terrain_info(terrain_json), terrain_json);
}

CoverPlan load_cover_plan(const TerrainParams& p, uint64_t seed, const fs::path& terrain_dir) {
  const fs::path file = terrain_dir / dataset::kTerrainInfoName;
  const nlohmann::json j = read_terrain_info(file);
  const std::string where = file.generic_string();
  if (j.value("seed", "") != std::to_string(seed))
    throw InputError(SourceLoc{where}, "made with seed " + j.value("seed", std::string("?")) +
                                           ", the recipe says " + std::to_string(seed) +
                                           " (rerun sylva-terrain)");
  const nlohmann::json& gc = j["ground_cover"];
  if (gc.contains("cover_params") && gc["cover_params"] != cover_params_hash(p).hex())
    throw InputError(SourceLoc{where}, "made with other terrain parameters than the recipe's terrain section "
                                       "(rerun sylva-terrain)");
  CoverPlan plan(p, seed, twig_models_of(j, file));
  const auto& types = j["ground_cover"].value("types", nlohmann::json::object());
  bool same = types.is_object() && types.size() == plan.types().size();
  for (const auto& t : plan.types())
    same = same && types.contains(t.name) && types[t.name].value("planned", int64_t{-1}) == t.total;
  if (!same)
    throw InputError(SourceLoc{where}, "its ground-cover types and counts differ from the recipe's terrain "
                                       "section (rerun sylva-terrain)");
  return plan;
}

// ---- the surface of one tile ------------------------------------------------------------

void TileSurface::allocate(int gi0, int gj0, int gi1, int gj1) {
  gi0_ = std::clamp(gi0, 0, n_ - 1);
  gj0_ = std::clamp(gj0, 0, n_ - 1);
  ni_ = std::clamp(gi1, 0, n_ - 1) - gi0_ + 1;
  nj_ = std::clamp(gj1, 0, n_ - 1) - gj0_ + 1;
  h_.assign(static_cast<size_t>(ni_) * static_cast<size_t>(nj_), 0.0f);
}

TileSurface::TileSurface(const CoverPlan& plan, const TileKey& leaf)
    : width_(plan.width()), n_(plan.resolution()), noise_(&plan.noise()) {
  plan.leaf_index(leaf);  // checks the key
  const int steps = plan.leaf_vertices() - 1;
  // The tile's grid lines plus two on each side: every cell a point of the tile can fall in
  // (a float position may round onto the neighbour's edge) and its normals' neighbours.
  allocate(leaf.i * steps - 2, leaf.j * steps - 2, (leaf.i + 1) * steps + 2, (leaf.j + 1) * steps + 2);
  const detail::GridFrame g{width_, n_};
  std::vector<double> xs(static_cast<size_t>(ni_));
  for (int a = 0; a < ni_; ++a) xs[static_cast<size_t>(a)] = g.coord(gi0_ + a);
  for (int b = 0; b < nj_; ++b)
    noise_->heights_row(xs.data(), g.coord(gj0_ + b), xs.size(), &h_[static_cast<size_t>(b) * ni_]);
}

TileSurface::TileSurface(const Heightfield& hf, const Bounds2& bounds)
    : width_(hf.width()), n_(hf.resolution()), hf_(&hf) {
  const detail::GridFrame g{width_, n_};
  int i0, j0, i1, j1;
  double fx, fz;
  detail::locate(g, bounds.x0, bounds.z0, i0, j0, fx, fz);
  detail::locate(g, bounds.x1, bounds.z1, i1, j1, fx, fz);
  allocate(i0 - 2, j0 - 2, i1 + 3, j1 + 3);
  for (int b = 0; b < nj_; ++b)
    for (int a = 0; a < ni_; ++a) h_[static_cast<size_t>(b) * ni_ + a] = hf.sample(gi0_ + a, gj0_ + b);
}

float TileSurface::sample(int gi, int gj) const {
  const int a = gi - gi0_, b = gj - gj0_;
  if (static_cast<unsigned>(a) < static_cast<unsigned>(ni_) && static_cast<unsigned>(b) < static_cast<unsigned>(nj_))
    return h_[static_cast<size_t>(b) * ni_ + a];
  if (hf_) return hf_->sample(gi, gj);
  const detail::GridFrame g{width_, n_};
  return static_cast<float>(noise_->height(g.coord(gi), g.coord(gj)));
}

double TileSurface::height(double x, double z) const {
  return detail::triangle_height(detail::GridFrame{width_, n_}, x, z,
                                 [this](int i, int j) { return sample(i, j); });
}

glm::dvec3 TileSurface::normal(double x, double z) const {
  return detail::interpolated_normal(detail::GridFrame{width_, n_}, x, z,
                                     [this](int i, int j) { return sample(i, j); });
}

// ---- exclusion --------------------------------------------------------------------------

PlantDisc trunk_disc(const CoverPlan& plan, double x, double z, double trunk_radius) {
  return {{x, z}, plan.trunk_exclusion() + trunk_radius};
}

ExclusionMap::ExclusionMap(std::vector<PlantDisc> discs) : discs_(std::move(discs)) {
  if (discs_.empty()) return;
  double rmax = 0, x0 = discs_[0].centre.x, x1 = x0, z0 = discs_[0].centre.y, z1 = z0;
  for (const auto& d : discs_) {
    rmax = std::max(rmax, d.radius);
    x0 = std::min(x0, d.centre.x), x1 = std::max(x1, d.centre.x);
    z0 = std::min(z0, d.centre.y), z1 = std::max(z1, d.centre.y);
  }
  cell_ = std::max(2 * rmax, 1e-3);
  // Keep the bucket grid bounded (≤ ~4 M cells) whatever the plant spread.
  while ((x1 - x0) / cell_ * (z1 - z0) / cell_ > 4e6) cell_ *= 2;
  x0_ = x0 - cell_, z0_ = z0 - cell_;
  nx_ = static_cast<int64_t>((x1 - x0_) / cell_) + 2;
  nz_ = static_cast<int64_t>((z1 - z0_) / cell_) + 2;
  buckets_.resize(static_cast<size_t>(nx_ * nz_));
  for (uint32_t k = 0; k < discs_.size(); ++k) {
    const auto& d = discs_[k];
    const int64_t a0 = static_cast<int64_t>((d.centre.x - d.radius - x0_) / cell_);
    const int64_t a1 = static_cast<int64_t>((d.centre.x + d.radius - x0_) / cell_);
    const int64_t b0 = static_cast<int64_t>((d.centre.y - d.radius - z0_) / cell_);
    const int64_t b1 = static_cast<int64_t>((d.centre.y + d.radius - z0_) / cell_);
    for (int64_t b = std::max<int64_t>(b0, 0); b <= std::min(b1, nz_ - 1); ++b)
      for (int64_t a = std::max<int64_t>(a0, 0); a <= std::min(a1, nx_ - 1); ++a)
        buckets_[static_cast<size_t>(b * nx_ + a)].push_back(k);
  }
}

bool ExclusionMap::excluded(double x, double z) const {
  if (discs_.empty()) return false;
  const double fa = (x - x0_) / cell_, fb = (z - z0_) / cell_;
  if (fa < 0 || fb < 0 || fa >= static_cast<double>(nx_) || fb >= static_cast<double>(nz_)) return false;
  const auto& bucket = buckets_[static_cast<size_t>(static_cast<int64_t>(fb) * nx_ + static_cast<int64_t>(fa))];
  for (uint32_t k : bucket) {
    const auto& d = discs_[k];
    const double dx = x - d.centre.x, dz = z - d.centre.y;
    if (dx * dx + dz * dz < d.radius * d.radius) return true;
  }
  return false;
}

// ---- placement ------------------------------------------------------------------------

glm::vec4 yaw_tilt_quaternion(double yaw, double tilt, double axis_angle) {
  const glm::dquat qy = glm::angleAxis(yaw, glm::dvec3(0, 1, 0));
  const glm::dquat qt = glm::angleAxis(tilt, glm::dvec3(std::cos(axis_angle), 0, std::sin(axis_angle)));
  const glm::dquat q = glm::normalize(qt * qy);
  return {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z),
          static_cast<float>(q.w)};
}

namespace {

// place_in_tile with the type's stream key already derived; appends to `out`.
int64_t place(const CoverType& type, uint64_t type_key, const TileKey& key, const Bounds2& b,
              int64_t count, uint32_t first_id, const TileSurface& surface,
              const ExclusionMap& exclusion, std::vector<Instance>& out) {
  int64_t excluded = 0;
  if (count <= 0 || type.models.empty()) return excluded;
  RandomStream r(derive_key(type_key, {static_cast<uint64_t>(key.level), static_cast<uint64_t>(key.i),
                                       static_cast<uint64_t>(key.j)}));
  // The models this tile uses (the reference's typesPerQuad for twigs).
  std::vector<uint32_t> models = type.models;
  if (static_cast<int>(models.size()) > type.types_per_tile) {
    for (size_t k = 0; k < static_cast<size_t>(type.types_per_tile); ++k) {
      auto pick = static_cast<size_t>(r.uniform_int(static_cast<int64_t>(k), static_cast<int64_t>(models.size()) - 1));
      std::swap(models[k], models[pick]);
    }
    models.resize(static_cast<size_t>(type.types_per_tile));
  }
  const Placement& pl = type.placement;
  for (int64_t k = 0; k < count; ++k) {
    // A fixed number of draws per instance keeps every instance's values independent of
    // how many position retries the previous ones needed.
    RandomStream ri = r.child(static_cast<uint64_t>(k));
    double x = 0, z = 0;
    bool placed = false;
    for (int attempt = 0; attempt < 32 && !placed; ++attempt) {
      x = ri.uniform(b.x0, b.x1);
      z = ri.uniform(b.z0, b.z1);
      placed = !exclusion.excluded(x, z);
      if (exclusion.empty()) break;
    }
    if (!placed) { ++excluded; continue; }
    RandomStream rp = ri.child(1);
    Instance in;
    in.kind = static_cast<uint16_t>(type.kind);
    in.model = models[models.size() == 1 ? 0 : static_cast<size_t>(rp.uniform_int(0, static_cast<int64_t>(models.size()) - 1))];
    in.id = first_id + static_cast<uint32_t>(k);
    const double yaw = rp.uniform(0, 2 * kPi);
    const double tilt = rp.next_double() * kPi * pl.pitch_variability;
    const double axis = rp.uniform(0, 2 * kPi);
    const double s = pl.scale * rp.uniform(pl.min_scale_factor, pl.max_scale_factor);
    // Height at the stored (float) position, so the instance sits exactly on the surface.
    const float fx = static_cast<float>(x), fz = static_cast<float>(z);
    in.position = glm::vec3(fx, static_cast<float>(surface.height(fx, fz) + pl.y_offset), fz);
    in.rotation = yaw_tilt_quaternion(yaw, tilt, axis);
    in.scale = glm::vec3(static_cast<float>(s));
    out.push_back(in);
  }
  return excluded;
}

}  // namespace

TilePlacement place_in_tile(const CoverType& type, const TileKey& key, const Bounds2& b,
                            int64_t count, uint32_t first_id, const TileSurface& surface,
                            const ExclusionMap& exclusion, uint64_t seed) {
  TilePlacement out;
  const uint64_t type_key = derive_key(derive_key(seed, "terrain.ground_cover.place"), type.name);
  out.instances.reserve(static_cast<size_t>(std::max<int64_t>(count, 0)));
  out.excluded = place(type, type_key, key, b, count, first_id, surface, exclusion, out.instances);
  return out;
}

std::vector<Instance> generate_tile_cover(const CoverPlan& plan, const TileSurface& surface,
                                          const TileKey& leaf, const ExclusionMap& exclusion,
                                          CoverTileStats* stats) {
  const int64_t l = plan.leaf_index(leaf);
  const Bounds2 b = plan.grid().bounds(leaf);
  const size_t nt = plan.types().size();
  std::vector<Instance> out;
  out.reserve(static_cast<size_t>(plan.leaf_total(l)));
  if (stats) stats->placed.assign(nt, 0), stats->excluded.assign(nt, 0);
  uint32_t first = plan.first_id(l, 0);
  for (size_t t = 0; t < nt; ++t) {
    const int64_t n = plan.count(l, t);
    const size_t before = out.size();
    const int64_t dropped = place(plan.types()[t], plan.type_key(t), leaf, b, n, first, surface, exclusion, out);
    if (stats) {
      stats->placed[t] = static_cast<int64_t>(out.size() - before);
      stats->excluded[t] = dropped;
    }
    first += static_cast<uint32_t>(n);
  }
  return out;
}

std::vector<Instance> generate_tile_cover(const CoverPlan& plan, const TileSurface& surface,
                                          const TileKey& leaf, std::span<const PlantDisc> exclusion,
                                          CoverTileStats* stats) {
  if (exclusion.empty()) return generate_tile_cover(plan, surface, leaf, ExclusionMap(), stats);
  const ExclusionMap map(std::vector<PlantDisc>(exclusion.begin(), exclusion.end()));
  return generate_tile_cover(plan, surface, leaf, map, stats);
}

std::vector<Instance> generate_tile_cover(const CoverPlan& plan, const TileKey& leaf,
                                          std::span<const PlantDisc> exclusion) {
  return generate_tile_cover(plan, TileSurface(plan, leaf), leaf, exclusion);
}

InstanceList tile_instance_list(const CoverPlan& plan, const TileKey& leaf, std::vector<Instance> instances) {
  InstanceList list;
  list.tile_level = leaf.level, list.tile_i = leaf.i, list.tile_j = leaf.j;
  list.kinds = cover_kind_names();
  list.models = plan.models();
  list.instances = std::move(instances);
  return list;
}

}  // namespace sylva::terrain
