#include "stages/terrain/ground_cover.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <glm/gtc/quaternion.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"

namespace sylva::terrain {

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

// ---- meshes ---------------------------------------------------------------------------

namespace {

// Appends one upright board (xy-plane, normal +z) transformed by `m`.
void add_board(MeshPrimitive& p, double w, double h, const glm::dmat3& m) {
  const uint32_t base = static_cast<uint32_t>(p.positions.size());
  const glm::dvec3 corners[4] = {{-0.5 * w, 0, 0}, {0.5 * w, 0, 0}, {0.5 * w, h, 0}, {-0.5 * w, h, 0}};
  const glm::vec2 uvs[4] = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};  // glTF: v = 0 at the image top
  const glm::dvec3 n = glm::normalize(m * glm::dvec3(0, 0, 1));
  const glm::dvec3 t = glm::normalize(m * glm::dvec3(1, 0, 0));
  for (int k = 0; k < 4; ++k) {
    p.positions.emplace_back(m * corners[k]);
    p.normals.emplace_back(n);
    // cross(n, t) = board up; v grows downwards, so w = -1.
    p.tangents.emplace_back(glm::vec3(t), -1.0f);
    p.uvs.push_back(uvs[k]);
  }
  p.indices.insert(p.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
}

glm::dmat3 rotation(double angle, glm::dvec3 axis) {
  return glm::dmat3(glm::mat3_cast(glm::angleAxis(angle, glm::normalize(axis))));
}

}  // namespace

Mesh build_billboard_mesh(const std::string& name, const BillboardParams& bp, int lod,
                          uint64_t key) {
  SYLVA_CHECK(lod == 0 || lod == 1);
  Mesh mesh;
  mesh.name = name + "_lod" + std::to_string(lod);
  MeshPrimitive p;
  p.material = name;
  p.double_sided = true;
  p.alpha_mask = true;
  if (lod == 0) {
    RandomStream r(key);
    for (int k = 0; k < bp.boards; ++k) {
      const double phi = r.uniform(4 * kPi / 24, 10 * kPi / 24);
      const double axis = r.uniform(0, 2 * kPi);
      const glm::dmat3 tilt = rotation(phi, {std::cos(axis), 0, std::sin(axis)});
      const glm::dmat3 turn = rotation(k * kPi / bp.boards, {0, 1, 0});
      add_board(p, bp.x_scale, bp.y_scale, turn * tilt);
    }
  } else {
    add_board(p, bp.x_scale, bp.y_scale, glm::dmat3(1.0));
    add_board(p, bp.x_scale, bp.y_scale, rotation(kPi / 2, {0, 1, 0}));
  }
  mesh.primitives.push_back(std::move(p));
  mesh.extras = {{"ground_cover", "billboard"}, {"name", name}, {"lod", lod},
                 {"boards", lod == 0 ? bp.boards : 2}};
  return mesh;
}

Mesh build_fallen_leaf_mesh(const FallenLeafParams& fp) {
  Mesh mesh;
  mesh.name = "fallen_leaf_lod0";
  MeshPrimitive p;
  p.material = "fallen_leaf";
  p.double_sided = true;
  p.alpha_mask = true;
  const float hl = static_cast<float>(0.5 * fp.length), hw = static_cast<float>(0.5 * fp.width);
  const float y = static_cast<float>(fp.lift);
  p.positions = {{-hl, y, -hw}, {hl, y, -hw}, {-hl, y, hw}, {hl, y, hw}};
  p.normals.assign(4, {0, 1, 0});
  p.tangents.assign(4, {1, 0, 0, -1});  // u along +x, v along +z
  p.uvs = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
  p.indices = {0, 2, 1, 1, 2, 3};  // counter-clockwise seen from +y
  mesh.primitives.push_back(std::move(p));
  mesh.extras = {{"ground_cover", "fallen_leaf"}, {"lod", 0}};
  return mesh;
}

Mesh prepare_twig(Mesh twig, const std::string& name, double model_scale,
                  const std::string& lay_flat) {
  glm::vec3 lo(1e30f), hi(-1e30f);
  for (const auto& p : twig.primitives)
    for (const auto& v : p.positions) lo = glm::min(lo, v), hi = glm::max(hi, v);
  const glm::vec3 ext = hi - lo;
  const bool rotate = lay_flat == "always" || (lay_flat == "auto" && ext.y > std::max(ext.x, ext.z));
  const bool in_metres = twig.extras.is_object() && twig.extras.value("units", "") == "metres";
  const float s = in_metres ? 1.0f : static_cast<float>(model_scale);
  // Rotation by +π/2 about x: (x, y, z) → (x, −z, y).
  auto rot = [rotate](glm::vec3 v) { return rotate ? glm::vec3(v.x, -v.z, v.y) : v; };
  float ymin = 1e30f;
  for (auto& p : twig.primitives) {
    for (auto& v : p.positions) v = rot(v) * s, ymin = std::min(ymin, v.y);
    for (auto& v : p.normals) v = rot(v);
    for (auto& t : p.tangents) t = glm::vec4(rot(glm::vec3(t)), t.w);
    p.material = "twig";
  }
  if (ymin < 1e30f)
    for (auto& p : twig.primitives)
      for (auto& v : p.positions) v.y -= ymin;
  twig.name = name;
  nlohmann::json extras = nlohmann::json::object();
  extras["ground_cover"] = "twig";
  extras["lod"] = 0;
  extras["units"] = "metres";
  extras["laid_flat_here"] = rotate;
  if (twig.extras.is_object() && !twig.extras.empty()) extras["source_extras"] = twig.extras;
  twig.extras = extras;
  return twig;
}

// ---- exclusion ------------------------------------------------------------------------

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

TilePlacement place_in_tile(const CoverType& type, const TileKey& key, const Bounds2& b,
                            int64_t count, uint32_t first_id, const Heightfield& hf,
                            const ExclusionMap& exclusion, uint64_t seed) {
  TilePlacement out;
  if (count <= 0 || type.models.empty()) return out;
  const uint64_t type_key = derive_key(derive_key(seed, "terrain.ground_cover.place"), type.name);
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
  out.instances.reserve(static_cast<size_t>(count));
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
    if (!placed) { ++out.excluded; continue; }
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
    in.position = glm::vec3(fx, static_cast<float>(hf.height(fx, fz) + pl.y_offset), fz);
    in.rotation = yaw_tilt_quaternion(yaw, tilt, axis);
    in.scale = glm::vec3(static_cast<float>(s));
    out.instances.push_back(in);
  }
  return out;
}

}  // namespace sylva::terrain
