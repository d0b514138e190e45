#include "stages/render/terrain_apron.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "pipeline/core/error.h"

namespace sylva::render {

GroundUv ground_uv_of(const MeshPrimitive& tile) {
  GroundUv g;
  const auto& p = tile.positions;
  const auto& t = tile.uvs;
  if (p.size() < 2 || t.size() != p.size()) return g;
  size_t ax = 0, bx = 0, az = 0, bz = 0;
  for (size_t i = 1; i < p.size(); ++i) {
    if (p[i].x < p[ax].x) ax = i;
    if (p[i].x > p[bx].x) bx = i;
    if (p[i].z < p[az].z) az = i;
    if (p[i].z > p[bz].z) bz = i;
  }
  if (p[bx].x > p[ax].x) {
    g.u_per_x = (t[bx].x - t[ax].x) / static_cast<double>(p[bx].x - p[ax].x);
    g.u0 = t[ax].x - g.u_per_x * p[ax].x;
  }
  if (p[bz].z > p[az].z) {
    g.v_per_z = (t[bz].y - t[az].y) / static_cast<double>(p[bz].z - p[az].z);
    g.v0 = t[az].y - g.v_per_z * p[az].z;
  }
  return g;
}

Mesh make_terrain_apron(const Heightfield& ground, const GroundUv& uv, double reach, double ease) {
  const int nx = ground.nx, nz = ground.nz;
  SYLVA_CHECK(nx >= 2 && nz >= 2);
  // The edge's samples, once around (counter-clockwise seen from above: +x along the
  // z = z0 side first), as grid coordinates.
  std::vector<std::pair<int, int>> loop;
  for (int i = 0; i < nx - 1; ++i) loop.emplace_back(i, 0);
  for (int k = 0; k < nz - 1; ++k) loop.emplace_back(nx - 1, k);
  for (int i = nx - 1; i > 0; --i) loop.emplace_back(i, nz - 1);
  for (int k = nz - 1; k > 0; --k) loop.emplace_back(0, k);
  double mean = 0;
  for (auto [i, k] : loop) mean += ground.heights[static_cast<size_t>(k) * nx + i];
  mean /= static_cast<double>(loop.size());

  // Rings at these distances from the edge (m); the first lies under the terrain's edge
  // (hidden by it), the second along it, a little low, so that the tiles' own edge, not the
  // apron, is what the eye sees there. Spacing grows outwards, where a ring covers few pixels.
  // (Inwards by less than a grid step, or the corners of that ring would fold over.)
  std::vector<double> rings = {-0.5 * std::min({1.0, ground.dx, ground.dz}), 0.0};
  for (double d = 1; d < reach; d *= 2) rings.push_back(d);
  rings.push_back(reach);
  const size_t L = loop.size(), R = rings.size();

  MeshPrimitive p;
  p.material = "terrain";
  p.positions.reserve(L * R);
  for (double d : rings) {
    const double w = d <= 0 ? 0 : std::clamp(d / ease, 0.0, 1.0);
    const double blend = w * w * (3 - 2 * w);  // smoothstep: level with the edge at first
    const double drop = d < 0 ? 0.3 : 0.02;
    for (auto [i, k] : loop) {
      double x = ground.x0 + i * ground.dx, z = ground.z0 + k * ground.dz;
      if (i == 0) x -= d;
      if (i == nx - 1) x += d;
      if (k == 0) z -= d;
      if (k == nz - 1) z += d;
      const double edge = ground.heights[static_cast<size_t>(k) * nx + i];
      const double y = edge + (mean - edge) * blend - drop;
      p.positions.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
    }
  }
  // Quads between neighbouring rings, wound so that they face up (+y).
  for (size_t r = 0; r + 1 < R; ++r)
    for (size_t s = 0; s < L; ++s) {
      const auto a = static_cast<uint32_t>(r * L + s), b = static_cast<uint32_t>(r * L + (s + 1) % L);
      const auto c = static_cast<uint32_t>(a + L), e = static_cast<uint32_t>(b + L);
      p.indices.insert(p.indices.end(), {a, c, b, b, c, e});
    }
  {  // judged on a quad in the middle of a side, outside the edge (corners fold inwards)
    const size_t q = 6 * (1 * L + static_cast<size_t>(nx - 1) / 2);
    const glm::vec3 &a = p.positions[p.indices[q]], &b = p.positions[p.indices[q + 1]],
                    &c = p.positions[p.indices[q + 2]];
    if (glm::cross(b - a, c - a).y < 0)
      for (size_t t = 0; t < p.indices.size(); t += 3) std::swap(p.indices[t + 1], p.indices[t + 2]);
  }
  // Smooth normals (area-weighted); tangents along +x as the tiles' (tiles.cpp: w = -1).
  p.normals.assign(p.positions.size(), glm::vec3(0));
  for (size_t t = 0; t < p.indices.size(); t += 3) {
    const uint32_t i0 = p.indices[t], i1 = p.indices[t + 1], i2 = p.indices[t + 2];
    glm::vec3 n = glm::cross(p.positions[i1] - p.positions[i0], p.positions[i2] - p.positions[i0]);
    p.normals[i0] += n, p.normals[i1] += n, p.normals[i2] += n;
  }
  p.tangents.reserve(p.positions.size());
  p.uvs.reserve(p.positions.size());
  for (size_t v = 0; v < p.positions.size(); ++v) {
    glm::vec3& n = p.normals[v];
    n = glm::length(n) > 0 ? glm::normalize(n) : glm::vec3(0, 1, 0);
    glm::vec3 t = glm::vec3(1, 0, 0) - n * n.x;
    t = glm::length(t) > 1e-6f ? glm::normalize(t) : glm::vec3(1, 0, 0);
    p.tangents.emplace_back(t, -1.0f);
    const glm::vec3& q = p.positions[v];
    p.uvs.emplace_back(static_cast<float>(uv.u_per_x * q.x + uv.u0),
                       static_cast<float>(uv.v_per_z * q.z + uv.v0));
  }
  Mesh m;
  m.name = "terrain_apron";
  m.primitives.push_back(std::move(p));
  return m;
}

}  // namespace sylva::render
