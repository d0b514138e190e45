#include "stages/terrain/ground_cover.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/quaternion.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"

namespace sylva::terrain {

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

}  // namespace sylva::terrain
