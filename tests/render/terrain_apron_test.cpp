// The ground drawn beyond the terrain's edge (stages/render/terrain_apron.h): its geometry
// around a bumpy 20 m heightfield.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <utility>

#include <glm/geometric.hpp>

#include "stages/render/terrain_apron.h"

using namespace sylva;
using namespace sylva::render;

namespace {
Heightfield bumpy() {
  Heightfield g;
  g.x0 = -10, g.z0 = -10, g.dx = g.dz = 0.5, g.nx = g.nz = 41;  // x, z ∈ [−10, 10]
  for (int k = 0; k < g.nz; ++k)
    for (int i = 0; i < g.nx; ++i)
      g.heights.push_back(static_cast<float>(2 + std::sin(0.3 * i) + 0.5 * std::cos(0.2 * k)));
  return g;
}
}  // namespace

TEST(render_terrain_apron, a_closed_upward_ring_from_under_the_edge_out_to_the_reach) {
  const Heightfield g = bumpy();
  GroundUv uv{0.25, 2.5, 0.25, 2.5};
  Mesh m = make_terrain_apron(g, uv, 200, 60);
  ASSERT_EQ(m.primitives.size(), 1u);
  const MeshPrimitive& p = m.primitives[0];
  EXPECT_EQ(p.material, "terrain");
  ASSERT_EQ(p.normals.size(), p.positions.size());
  ASSERT_EQ(p.tangents.size(), p.positions.size());
  ASSERT_EQ(p.uvs.size(), p.positions.size());
  ASSERT_EQ(p.indices.size() % 3, 0u);
  double edge_mean = 0;
  int edge_samples = 0;
  for (int k = 0; k < g.nz; ++k)
    for (int i = 0; i < g.nx; ++i)
      if (i == 0 || k == 0 || i == g.nx - 1 || k == g.nz - 1)
        edge_mean += g.heights[static_cast<size_t>(k * g.nx + i)], ++edge_samples;
  edge_mean /= edge_samples;
  double reach = 0;
  for (size_t v = 0; v < p.positions.size(); ++v) {
    const glm::vec3& q = p.positions[v];
    ASSERT_TRUE(std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z));
    EXPECT_NEAR(glm::length(p.normals[v]), 1.0f, 1e-4f);
    EXPECT_GT(p.normals[v].y, 0.0f);
    EXPECT_NEAR(p.uvs[v].x, 0.25f * q.x + 2.5f, 1e-3f);  // the tiles' texture mapping
    EXPECT_NEAR(p.uvs[v].y, 0.25f * q.z + 2.5f, 1e-3f);
    const double outside = std::max(std::abs(q.x), std::abs(q.z)) - 10;
    reach = std::max(reach, outside);
    if (outside < -1e-4) {  // the inner ring: under the terrain, within a grid step of its edge
      EXPECT_GT(outside, -0.5 - 1e-4);
      EXPECT_LT(q.y, g.at(q.x, q.z) - 0.1);
    }
    if (outside >= 60) {  // eased (over 60 m) to the mean of the edge, 2 cm low
      EXPECT_NEAR(q.y, edge_mean - 0.02, 1e-4);
    }
  }
  EXPECT_NEAR(reach, 200, 1e-3);
  // Every triangle faces up outside the edge (the inner ring's corners may fold, hidden
  // under the terrain), and every edge is shared by two triangles except the two rims.
  std::map<std::pair<uint32_t, uint32_t>, int> edges;
  for (size_t t = 0; t < p.indices.size(); t += 3) {
    const uint32_t a = p.indices[t], b = p.indices[t + 1], c = p.indices[t + 2];
    const glm::vec3 n = glm::cross(p.positions[b] - p.positions[a], p.positions[c] - p.positions[a]);
    const double outside = std::max(std::abs(p.positions[a].x), std::abs(p.positions[a].z)) - 10;
    if (outside > -1e-4) {
      EXPECT_GT(n.y, 0.0f) << "triangle " << t / 3;
    }
    for (auto [u, v] : {std::pair{a, b}, {b, c}, {c, a}}) ++edges[{std::min(u, v), std::max(u, v)}];
  }
  const size_t loop = 4 * 40;
  size_t rim = 0;
  for (const auto& [e, n] : edges) {
    EXPECT_LE(n, 2);
    rim += n == 1;
  }
  EXPECT_EQ(rim, 2 * loop);  // the inner and the outer rim: a closed ring, no gaps
}

TEST(render_terrain_apron, ground_uv_of_a_tile_is_its_linear_mapping) {
  MeshPrimitive tile;
  tile.positions = {{-5, 0, 3}, {5, 1, 3}, {5, 0, 13}, {-5, 2, 13}};
  for (const glm::vec3& q : tile.positions) tile.uvs.emplace_back(0.1f * q.x + 1, -0.2f * q.z + 4);
  GroundUv uv = ground_uv_of(tile);
  EXPECT_NEAR(uv.u_per_x, 0.1, 1e-6);
  EXPECT_NEAR(uv.u0, 1, 1e-6);
  EXPECT_NEAR(uv.v_per_z, -0.2, 1e-6);
  EXPECT_NEAR(uv.v0, 4, 1e-6);
}
