// LOD selection (distance test, LOD by depth) and view-frustum culling.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include <glm/gtc/matrix_transform.hpp>

#include "pipeline/core/rng.h"
#include "pipeline/scene/lod.h"

using namespace sylva;
using namespace sylva::scene;

// A scene with flat terrain bounds (y in [-1, 1]) and no instances.
static Scene flat_scene(double width, int depth) {
  Scene s;
  s.width = width;
  s.depth = depth;
  s.nodes.resize(static_cast<size_t>(Scene::node_count(depth)));
  for (int64_t k = 0; k < Scene::node_count(depth); ++k) {
    int l, i, j;
    Scene::key(k, l, i, j);
    glm::dvec2 c = s.node_centre(l, i, j);
    double h = 0.5 * s.node_width(l);
    s.nodes[static_cast<size_t>(k)].bounds.extend({c.x - h, -1, c.y - h});
    s.nodes[static_cast<size_t>(k)].bounds.extend({c.x + h, 1, c.y + h});
  }
  return s;
}

// The reference's split test (forestgenerator.md §6.3): stop iff |dx| > τw AND |dz| > τw.
static void reference_select(const Scene& s, glm::dvec3 p, double tau, int level, int i, int j,
                             std::map<int, int>& lods) {
  glm::dvec2 c = s.node_centre(level, i, j);
  double w = s.node_width(level);
  if (level == s.depth || (std::abs(c.x - p.x) > tau * w && std::abs(c.y - p.z) > tau * w)) {
    lods[lod_for_level(level, s.depth)]++;
    return;
  }
  for (int b = 0; b < 2; ++b)
    for (int a = 0; a < 2; ++a) reference_select(s, p, tau, level + 1, 2 * i + a, 2 * j + b, lods);
}

TEST(quadtree_lod, level_to_lod_deepest_two_levels_are_lod0) {
  EXPECT_EQ(lod_for_level(4, 4), 0);
  EXPECT_EQ(lod_for_level(3, 4), 0);
  EXPECT_EQ(lod_for_level(2, 4), 1);
  EXPECT_EQ(lod_for_level(1, 4), 2);
  EXPECT_EQ(lod_for_level(0, 4), 2);
  EXPECT_EQ(lod_for_level(0, 0), 0);
}

TEST(quadtree_lod, default_settings_reach_the_low_lod_unlike_the_reference) {
  Scene s = flat_scene(100, 4);
  LodSettings set;  // τ = 1.5
  glm::dvec3 cam(0, 1.7, 0);
  std::map<int, int> ours;
  for (const auto& n : select_nodes(s, cam, set, nullptr)) ours[n.lod]++;
  std::map<int, int> ref;
  reference_select(s, cam, 1.5, 0, 0, 0, ref);
  EXPECT_EQ(ref.count(1), 0u) << "the reference never selects LOD 1 here (its bug)";
  EXPECT_GT(ours[1], 0) << "the distance test reaches LOD 1";
  EXPECT_GT(ours[0], 0);
}

TEST(quadtree_lod, selection_tiles_the_square_once_and_is_symmetric) {
  Scene s = flat_scene(100, 5);
  LodSettings set;
  set.threshold = 1.1;
  std::vector<SelectedNode> sel = select_nodes(s, {0, 1, 0}, set, nullptr);
  double area = 0;
  std::set<std::tuple<int, int, int>> keys;
  for (const auto& n : sel) {
    int l, i, j;
    Scene::key(n.node, l, i, j);
    EXPECT_EQ(l, n.level);
    area += s.node_width(l) * s.node_width(l);
    keys.insert({l, i, j});
  }
  EXPECT_NEAR(area, 100.0 * 100.0, 1e-6);
  // No selected node lies inside another (a partition, so nothing is drawn twice).
  for (const auto& [l, i, j] : keys)
    for (int up = 1; up <= l; ++up) { EXPECT_FALSE(keys.count({l - up, i >> up, j >> up})); }
  // A camera at the centre: the selection is invariant under a quarter turn (i, j) →
  // (side-1-j, i), i.e. a disc, not the reference's cross.
  for (const auto& [l, i, j] : keys) {
    int side = 1 << l;
    EXPECT_TRUE(keys.count({l, side - 1 - j, i})) << l << " " << i << " " << j;
  }
  // Farther from the camera never means finer.
  for (const auto& a : sel)
    for (const auto& b : sel) {
      double da = glm::length(node_centre(s, a.node) - glm::dvec3(0, 1, 0));
      double db = glm::length(node_centre(s, b.node) - glm::dvec3(0, 1, 0));
      if (da + s.node_width(a.level) < db - s.node_width(b.level)) { EXPECT_GE(a.level, b.level); }
    }
}

TEST(quadtree_lod, threshold_zero_draws_the_root_and_huge_threshold_the_leaves) {
  Scene s = flat_scene(100, 3);
  LodSettings set;
  set.threshold = 0;
  auto sel = select_nodes(s, {0, 1, 0}, set, nullptr);
  ASSERT_EQ(sel.size(), 1u);
  EXPECT_EQ(sel[0].node, 0u);
  EXPECT_EQ(sel[0].lod, 2);
  set.threshold = 1e6;
  sel = select_nodes(s, {0, 1, 0}, set, nullptr);
  EXPECT_EQ(sel.size(), 64u);
  for (const auto& n : sel) { EXPECT_EQ(n.lod, 0); }
}

TEST(quadtree_cull, gribb_hartmann_planes_contain_what_the_camera_sees) {
  glm::dmat4 proj = glm::perspective(glm::radians(60.0), 16.0 / 9.0, 0.1, 300.0);
  glm::dmat4 view = glm::lookAt(glm::dvec3(0, 2, 0), glm::dvec3(0, 2, 10), glm::dvec3(0, 1, 0));
  Frustum f = Frustum::from_matrix(proj * view);
  EXPECT_TRUE(f.contains({0, 2, 50}));
  EXPECT_FALSE(f.contains({0, 2, -5}));     // behind
  EXPECT_FALSE(f.contains({0, 2, 400}));    // beyond the far plane
  EXPECT_FALSE(f.contains({200, 2, 50}));   // far to the side
  for (const auto& p : f.planes) { EXPECT_NEAR(glm::length(glm::dvec3(p)), 1.0, 1e-12); }
  // Agreement with clip space for random points.
  RandomStream rng(3, {9});
  glm::dmat4 m = proj * view;
  for (int k = 0; k < 2000; ++k) {
    glm::dvec3 p(rng.uniform(-100, 100), rng.uniform(-50, 50), rng.uniform(-50, 350));
    glm::dvec4 c = m * glm::dvec4(p, 1);
    bool inside = std::abs(c.x) <= c.w && std::abs(c.y) <= c.w && std::abs(c.z) <= c.w;
    EXPECT_EQ(f.contains(p), inside) << p.x << " " << p.y << " " << p.z;
  }
}

TEST(quadtree_cull, culling_drops_only_nodes_outside_the_frustum) {
  Scene s = flat_scene(100, 4);
  LodSettings set;
  RandomStream rng(5, {1});
  for (int trial = 0; trial < 20; ++trial) {
    glm::dvec3 eye(rng.uniform(-45, 45), rng.uniform(1, 20), rng.uniform(-45, 45));
    double yaw = rng.uniform(0, 6.283);
    glm::dvec3 dir(std::sin(yaw), -0.2, std::cos(yaw));
    glm::dmat4 m = glm::perspective(glm::radians(45.0), 1.5, 0.1, 300.0) *
                   glm::lookAt(eye, eye + dir, glm::dvec3(0, 1, 0));
    Frustum f = Frustum::from_matrix(m);
    auto all = select_nodes(s, eye, set, nullptr);
    auto culled = select_nodes(s, eye, set, &f);
    EXPECT_LT(culled.size(), all.size()) << "a 45° view sees part of the terrain";
    std::set<uint32_t> kept;
    for (const auto& n : culled) kept.insert(n.node);
    // Every leaf with a visible sample point is covered by a kept node.
    for (int64_t k = Scene::node_count(s.depth - 1); k < Scene::node_count(s.depth); ++k) {
      const Aabb& b = s.nodes[static_cast<size_t>(k)].bounds;
      bool visible = false;
      for (int a = 0; a <= 4 && !visible; ++a)
        for (int c = 0; c <= 4 && !visible; ++c)
          for (int y = 0; y <= 1 && !visible; ++y)
            visible = f.contains({b.min.x + (b.max.x - b.min.x) * a / 4, y ? b.max.y : b.min.y,
                                  b.min.z + (b.max.z - b.min.z) * c / 4});
      if (!visible) continue;
      int l, i, j;
      Scene::key(k, l, i, j);
      bool covered = false;
      for (int up = 0; up <= l && !covered; ++up)
        covered = kept.count(static_cast<uint32_t>(Scene::index(l - up, i >> up, j >> up))) > 0;
      EXPECT_TRUE(covered) << "visible leaf " << k << " was culled";
    }
  }
  set.frustum_culling = false;
  Frustum f = Frustum::from_matrix(glm::perspective(1.0, 1.0, 0.1, 10.0));
  EXPECT_EQ(select_nodes(s, {0, 1, 0}, set, &f).size(), select_nodes(s, {0, 1, 0}, set, nullptr).size());
}

TEST(quadtree_cull, two_spheres_enclose_the_node_bounds) {
  Scene s = flat_scene(100, 2);
  s.nodes[5].bounds.max.y = 30;  // a tall node (trees)
  for (uint32_t n : {0u, 5u, 20u}) {
    auto sp = node_spheres(s, n);
    const Aabb& b = s.nodes[n].bounds;
    for (int k = 0; k < 8; ++k) {
      glm::dvec3 c((k & 1) ? b.max.x : b.min.x, (k & 2) ? b.max.y : b.min.y, (k & 4) ? b.max.z : b.min.z);
      bool in = glm::length(c - sp[0].centre) <= sp[0].radius + 1e-9 ||
                glm::length(c - sp[1].centre) <= sp[1].radius + 1e-9;
      EXPECT_TRUE(in) << n << " corner " << k;
    }
  }
}
