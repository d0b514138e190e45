// Terrain tiles: seams, crack-free level transitions, normals, uvs, levels.
#include <gtest/gtest.h>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include <cmath>
#include <memory>

#include "pipeline/core/error.h"
#include "stages/terrain/terrain_stage.h"
#include "stages/terrain/tiles.h"

using namespace sylva;
using namespace sylva::terrain;

namespace {

struct Scene {
  TerrainParams params;
  TerrainLayout layout;
  std::unique_ptr<FractalNoise> noise;
  Heightfield hf;
  std::unique_ptr<TileBuilder> tiles;

  explicit Scene(double width = 20, int depth = 3, int leaf = 9, std::vector<double> vertices = {},
                 double frequency = 0.08) {
    params.width = width;
    params.depth = depth;
    params.tiles.leaf_vertices = leaf;
    params.tiles.vertices = std::move(vertices);
    params.noise.frequency = frequency;  // 0.08: rough enough that levels really differ
    layout = make_layout(params);
    noise = std::make_unique<FractalNoise>(make_noise_settings(params, 3));
    hf = build_heightfield(layout, *noise);
    tiles = std::make_unique<TileBuilder>(layout, hf, *noise);
  }
};

// Border vertices (grid part) of a tile: edge e = 0 south, 1 east, 2 north, 3 west, in
// increasing x or z.
std::vector<uint32_t> border(int n, int e) {
  std::vector<uint32_t> v;
  for (int k = 0; k < n; ++k) {
    int a = e == 0 || e == 2 ? k : (e == 1 ? n - 1 : 0);
    int b = e == 1 || e == 3 ? k : (e == 0 ? 0 : n - 1);
    v.push_back(static_cast<uint32_t>(b * n + a));
  }
  return v;
}

// Height of a tile's edge polyline at coordinate `t` along it (x for south/north, z else).
double edge_height(const MeshPrimitive& p, int n, int e, double t) {
  auto idx = border(n, e);
  for (size_t k = 0; k + 1 < idx.size(); ++k) {
    const glm::vec3 a = p.positions[idx[k]], b = p.positions[idx[k + 1]];
    const double ta = (e == 0 || e == 2) ? a.x : a.z, tb = (e == 0 || e == 2) ? b.x : b.z;
    if (t >= ta && t <= tb) return a.y + (t - ta) / (tb - ta) * (b.y - a.y);
  }
  ADD_FAILURE() << "t outside the edge";
  return 0;
}

}  // namespace

TEST(terrain_tiles, neighbours_of_a_level_share_border_vertices_bitwise) {
  Scene s(20, 3, 9);
  const QuadtreeGrid& g = s.tiles->grid();
  int pairs = 0;
  for (int d = 0; d <= 3; ++d) {
    const int n = s.layout.vertices[static_cast<size_t>(d)];
    const int side = 1 << d;
    std::vector<Mesh> m;
    for (int j = 0; j < side; ++j)
      for (int i = 0; i < side; ++i) m.push_back(s.tiles->build({d, i, j}));
    for (int j = 0; j < side; ++j)
      for (int i = 0; i < side; ++i)
        for (int dir = 0; dir < 2; ++dir) {  // east neighbour, north neighbour
          int i2 = i + (dir == 0), j2 = j + (dir == 1);
          if (i2 >= side || j2 >= side) continue;
          const auto& a = m[static_cast<size_t>(j * side + i)].primitives[0];
          const auto& b = m[static_cast<size_t>(j2 * side + i2)].primitives[0];
          auto ea = border(n, dir == 0 ? 1 : 2), eb = border(n, dir == 0 ? 3 : 0);
          for (size_t k = 0; k < ea.size(); ++k) {
            EXPECT_EQ(std::memcmp(&a.positions[ea[k]], &b.positions[eb[k]], sizeof(glm::vec3)), 0);
            EXPECT_EQ(std::memcmp(&a.normals[ea[k]], &b.normals[eb[k]], sizeof(glm::vec3)), 0);
            EXPECT_EQ(std::memcmp(&a.tangents[ea[k]], &b.tangents[eb[k]], sizeof(glm::vec4)), 0);
            EXPECT_EQ(std::memcmp(&a.uvs[ea[k]], &b.uvs[eb[k]], sizeof(glm::vec2)), 0);
          }
          ++pairs;
        }
  }
  EXPECT_EQ(pairs, 0 + 4 + 24 + 112);
  (void)g;
}

TEST(terrain_tiles, levels_meet_without_cracks_through_skirts) {
  Scene s(20, 3, 9);
  const QuadtreeGrid& g = s.tiles->grid();
  // All tiles of all levels.
  std::vector<Mesh> all;
  for (int64_t k = 0; k < g.node_count(); ++k) all.push_back(s.tiles->build(g.key(k)));
  int checked = 0;
  double worst_gap = 0;
  for (size_t a = 0; a < all.size(); ++a)
    for (size_t b = 0; b < all.size(); ++b) {
      const TileKey ka = g.key(static_cast<int64_t>(a)), kb = g.key(static_cast<int64_t>(b));
      if (ka.level >= kb.level) continue;  // a coarser than b
      const Bounds2 A = g.bounds(ka), B = g.bounds(kb);
      // b's east edge on a's west edge, etc.: find a shared edge segment.
      for (int eb = 0; eb < 4; ++eb) {
        const int ea = (eb + 2) % 4;
        const bool horizontal = eb == 0 || eb == 2;
        const double line_b = eb == 0 ? B.z0 : eb == 1 ? B.x1 : eb == 2 ? B.z1 : B.x0;
        const double line_a = ea == 0 ? A.z0 : ea == 1 ? A.x1 : ea == 2 ? A.z1 : A.x0;
        if (line_a != line_b) continue;
        const double lo = std::max(horizontal ? A.x0 : A.z0, horizontal ? B.x0 : B.z0);
        const double hi = std::min(horizontal ? A.x1 : A.z1, horizontal ? B.x1 : B.z1);
        if (!(hi > lo)) continue;
        const auto& pa = all[a].primitives[0];
        const auto& pb = all[b].primitives[0];
        const int na = s.layout.vertices[static_cast<size_t>(ka.level)];
        const int nb = s.layout.vertices[static_cast<size_t>(kb.level)];
        // Skirt depth as built: border vertex minus its skirt copy.
        const float skirt_a = pa.positions[0].y - pa.positions[static_cast<size_t>(na) * na].y;
        const float skirt_b = pb.positions[0].y - pb.positions[static_cast<size_t>(nb) * nb].y;
        for (int k = 0; k <= 200; ++k) {
          const double t = lo + (hi - lo) * k / 200.0;
          const double ya = edge_height(pa, na, ea, t), yb = edge_height(pb, nb, eb, t);
          const double gap = std::abs(ya - yb);
          worst_gap = std::max(worst_gap, gap);
          // The higher edge's skirt must reach below the lower edge.
          EXPECT_LE(gap, (ya > yb ? skirt_a : skirt_b) + 1e-5) << ka.name() << " / " << kb.name();
        }
        ++checked;
      }
    }
  EXPECT_GT(checked, 50);
  EXPECT_GT(worst_gap, 1e-3);  // levels really differ, so the skirts matter
  EXPECT_GE(s.tiles->skirt_depth(), worst_gap);
}

TEST(terrain_tiles, skirts_hang_straight_down_and_face_outwards) {
  Scene s(20, 2, 9);
  Mesh m = s.tiles->build({1, 1, 0});
  const auto& p = m.primitives[0];
  const int n = 9;
  ASSERT_EQ(p.positions.size(), static_cast<size_t>(n * n + 4 * n));
  const double cx = m.extras["bounds"][0].get<double>() * 0.5 + m.extras["bounds"][2].get<double>() * 0.5;
  const double cz = m.extras["bounds"][1].get<double>() * 0.5 + m.extras["bounds"][3].get<double>() * 0.5;
  const size_t grid_tris = static_cast<size_t>((n - 1) * (n - 1) * 2);
  ASSERT_EQ(p.indices.size() / 3, grid_tris + 4u * (n - 1) * 2);
  for (size_t t = 0; t < p.indices.size() / 3; ++t) {
    glm::vec3 a = p.positions[p.indices[3 * t]], b = p.positions[p.indices[3 * t + 1]],
              c = p.positions[p.indices[3 * t + 2]];
    glm::vec3 fn = glm::cross(b - a, c - a);
    if (t < grid_tris) {
      EXPECT_GT(fn.y, 0) << "grid triangle " << t << " faces down";
    } else {
      glm::vec3 centre = (a + b + c) / 3.0f;
      glm::vec3 out(centre.x - cx, 0, centre.z - cz);
      EXPECT_GT(glm::dot(fn, out), 0) << "skirt triangle " << t << " faces inwards";
      EXPECT_NEAR(fn.y, 0, 1e-6);
    }
  }
}

TEST(terrain_tiles, normals_unit_and_match_the_noise) {
  Scene s(20, 2, 65, {}, 0.01);  // the reference noise; leaf spacing 0.078 m
  for (TileKey k : {TileKey{2, 1, 2}, TileKey{2, 0, 0}, TileKey{2, 3, 3}}) {
    Mesh m = s.tiles->build(k);
    const auto& p = m.primitives[0];
    double worst = 0;
    for (size_t v = 0; v < p.positions.size(); ++v) {
      const glm::vec3 n = p.normals[v];
      EXPECT_NEAR(glm::length(n), 1.0f, 1e-6f);
      const glm::vec4 t = p.tangents[v];
      EXPECT_NEAR(glm::length(glm::vec3(t)), 1.0f, 1e-6f);
      EXPECT_NEAR(glm::dot(glm::vec3(t), n), 0.0f, 1e-6f);
      EXPECT_EQ(t.w, -1.0f);
      const glm::dvec3 exact = s.noise->normal(p.positions[v].x, p.positions[v].z);
      worst = std::max(worst, std::acos(std::min(1.0, glm::dot(glm::dvec3(n), exact))));
    }
    // Central differences at 0.078 m; the finest octave has a 0.78 m wavelength.
    EXPECT_LT(worst, 2.0 * 3.14159 / 180) << k.name();
  }
}

TEST(terrain_tiles, upper_levels_are_coarser_samples_of_the_heightmap) {
  Scene s(20, 3, 17, {3, 5, 9, 17});
  EXPECT_EQ(s.hf.resolution(), 8 * 16 + 1);
  for (int d = 0; d <= 3; ++d) {
    Mesh m = s.tiles->build({d, 0, 0});
    const int n = s.layout.vertices[static_cast<size_t>(d)];
    const auto& p = m.primitives[0];
    EXPECT_EQ(p.positions.size(), static_cast<size_t>(n * n + 4 * n));
    const int64_t st = s.layout.stride(d);
    for (int b = 0; b < n; ++b)
      for (int a = 0; a < n; ++a) {
        const glm::vec3 v = p.positions[static_cast<size_t>(b * n + a)];
        EXPECT_EQ(v.y, s.hf.sample(static_cast<int>(a * st), static_cast<int>(b * st)));
        EXPECT_EQ(v.x, static_cast<float>(s.hf.grid_coord(a * st)));
        // uv = 2^(D+s)·(x + w/2)/w with D = 3, s = 2.
        EXPECT_NEAR(p.uvs[static_cast<size_t>(b * n + a)].x, 32.0 * (v.x + 10) / 20, 1e-4);
      }
  }
}

TEST(terrain_tiles, bad_vertex_counts_and_limits_are_reported) {
  TerrainParams p;
  TerrainInputs in;
  p.depth = 2;
  p.tiles.leaf_vertices = 9;
  p.tiles.vertices = {5, 7, 9};  // level 1 spans 16 steps: 6 does not divide it
  try {
    validate(p, in);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("terrain.tiles.vertices[1]"), std::string::npos) << e.what();
  }
  p.tiles.vertices = {5, 9};
  EXPECT_THROW(validate(p, in), InputError);
  p.tiles.vertices = {};
  p.tiles.max_vertices = 100;
  try {
    validate(p, in);
    FAIL();
  } catch (const LimitError& e) {
    EXPECT_NE(std::string(e.what()).find("terrain.tiles.max_vertices"), std::string::npos);
  }
}
