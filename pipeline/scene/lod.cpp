#include "pipeline/scene/lod.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

namespace sylva::scene {

Frustum Frustum::from_matrix(const glm::dmat4& m) {
  // glm is column-major: row r of the matrix is (m[0][r], m[1][r], m[2][r], m[3][r]).
  auto row = [&](int r) { return glm::dvec4(m[0][r], m[1][r], m[2][r], m[3][r]); };
  glm::dvec4 r0 = row(0), r1 = row(1), r2 = row(2), r3 = row(3);
  Frustum f;
  f.planes = {r3 + r0, r3 - r0, r3 + r1, r3 - r1, r3 + r2, r3 - r2};
  for (auto& p : f.planes) {
    double len = glm::length(glm::dvec3(p));
    if (len > 0) p /= len;
  }
  return f;
}

bool Frustum::outside(const Sphere& s) const {
  for (const auto& p : planes)
    if (glm::dot(glm::dvec3(p), s.centre) + p.w < -s.radius) return true;
  return false;
}

bool Frustum::contains(const glm::dvec3& q) const {
  for (const auto& p : planes)
    if (glm::dot(glm::dvec3(p), q) + p.w < 0) return false;
  return true;
}

int lod_for_level(int level, int depth) {
  int from_bottom = depth - level;
  if (from_bottom <= 1) return 0;
  if (from_bottom == 2) return 1;
  return 2;
}

static Aabb bounds_or_square(const Scene& s, uint32_t node) {
  Aabb b = s.nodes[node].bounds;
  if (!b.empty()) return b;
  int level, i, j;
  Scene::key(node, level, i, j);
  glm::dvec2 c = s.node_centre(level, i, j);
  double h = 0.5 * s.node_width(level);
  b.extend(glm::dvec3(c.x - h, 0, c.y - h));
  b.extend(glm::dvec3(c.x + h, 0, c.y + h));
  return b;
}

glm::dvec3 node_centre(const Scene& s, uint32_t node) {
  Aabb b = bounds_or_square(s, node);
  return 0.5 * (b.min + b.max);
}

std::array<Sphere, 2> node_spheres(const Scene& s, uint32_t node) {
  Aabb b = bounds_or_square(s, node);
  glm::dvec3 c = 0.5 * (b.min + b.max);
  glm::dvec3 half = 0.5 * (b.max - b.min);
  // Each half-box has half-extents (hx, hy/2, hz).
  double r = std::sqrt(half.x * half.x + 0.25 * half.y * half.y + half.z * half.z);
  Sphere lower{{c.x, c.y - 0.5 * half.y, c.z}, r};
  Sphere upper{{c.x, c.y + 0.5 * half.y, c.z}, r};
  return {lower, upper};
}

namespace {
struct Selector {
  const Scene& s;
  glm::dvec3 camera;
  LodSettings settings;
  const Frustum* frustum;
  std::vector<SelectedNode> out;

  void visit(int level, int i, int j) {
    uint32_t n = static_cast<uint32_t>(Scene::index(level, i, j));
    if (frustum) {
      auto sp = node_spheres(s, n);
      if (frustum->outside(sp[0]) && frustum->outside(sp[1])) return;
    }
    double dist = glm::length(camera - node_centre(s, n));
    if (level == s.depth || dist > settings.threshold * s.node_width(level)) {
      out.push_back({n, level, lod_for_level(level, s.depth)});
      return;
    }
    for (int b = 0; b < 2; ++b)
      for (int a = 0; a < 2; ++a) visit(level + 1, 2 * i + a, 2 * j + b);
  }
};
}  // namespace

std::vector<SelectedNode> select_nodes(const Scene& scene, const glm::dvec3& camera,
                                       const LodSettings& settings, const Frustum* frustum) {
  Selector sel{scene, camera, settings, settings.frustum_culling ? frustum : nullptr, {}};
  if (!scene.nodes.empty()) sel.visit(0, 0, 0);
  return sel.out;
}

}  // namespace sylva::scene
