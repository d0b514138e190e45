// Tree meshes from hand-written module strings: LOD construction, leaf merging, the far
// LOD budget, sub-model shapes, determinism.
#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include "mesh_test_util.h"
#include "stages/mesh/tree_mesh.h"
#include "stages/mesh/turtle.h"

using namespace sylva;
using namespace sylva::mesh;

namespace {
Skeleton run(const std::string& text) {
  TurtleOptions o;
  o.jitter_key = 42;
  return interpret(parse_module_text(text, "test"), o);
}
// A small bushy tree: a trunk with 3 levels of leafy branches.
std::string bush() {
  std::string s = "T(0,-1,0,0.02)!(0.3)F(2)";
  for (int i = 0; i < 12; ++i) {
    s += "/(137.5)[&(50)!(0.08)F(1,6,0,140,40)";
    for (int j = 0; j < 4; ++j) s += "[+(40)!(0.03)F(0.5,8,0,140,40)%]F(0.3,3,0,140,40)";
    s += "%]!(" + std::to_string(0.3 - 0.02 * i) + ")F(0.4)";
  }
  return s + "%";
}
}  // namespace

TEST(mesh_lod, three_lods_are_valid_and_reduce) {
  Skeleton s = run(bush());
  SpeciesGeometry g;
  std::array<LodCounts, kLodCount> c;
  auto lods = build_lods(s, g, 1.0, &c);
  for (int l = 0; l < kLodCount; ++l) mesh::test::expect_valid_mesh(lods[static_cast<size_t>(l)], "lod" + std::to_string(l));
  // LOD 0 counts follow the skeleton: (N+1) per ring, N per tip ring; 2N triangles per
  // segment, N per closing fan; 4 vertices / 2 triangles per quad leaf.
  size_t rings = s.rings.size(), tips = s.closed_count(), segs = s.segment_count();
  EXPECT_EQ(c[0].branch_vertices, (rings - tips) * 7 + tips * 6);
  EXPECT_EQ(c[0].branch_triangles, (segs - tips) * 12 + tips * 6);
  EXPECT_EQ(c[0].canopy_vertices, s.instances.size() * 4);
  EXPECT_EQ(c[0].canopy_triangles, s.instances.size() * 2);
  // LOD 1: the trunk axis keeps its tube; 2-vertex ribbons, 1 quad per segment elsewhere;
  // leaves merged pairwise.
  size_t t_rings = 0, t_tips = 0, t_segs = 0;
  for (const auto& r : s.rings)
    if (r.depth == 0) ++t_rings, t_tips += r.radius == 0, t_segs += r.prev >= 0;
  EXPECT_EQ(c[1].branch_vertices, (t_rings - t_tips) * 7 + t_tips * 6 +
                                      (rings - t_rings - tips + t_tips) * 2 + (tips - t_tips));
  EXPECT_EQ(c[1].branch_triangles, (t_segs - t_tips) * 12 + t_tips * 6 +
                                       (segs - t_segs - tips + t_tips) * 2 + (tips - t_tips));
  EXPECT_EQ(c[1].canopy_vertices, merge_leaf_pairs(s.instances).size() * 4);
  EXPECT_LE(c[1].canopy_vertices, c[0].canopy_vertices / 2 + 4 * 20);
  EXPECT_TRUE(lods[1].primitives[0].double_sided);
  // LOD 2: at most 10 % of LOD 0's vertices.
  size_t v0 = c[0].branch_vertices + c[0].canopy_vertices;
  size_t v2 = c[2].branch_vertices + c[2].canopy_vertices;
  EXPECT_GT(v2, 0u);
  EXPECT_LE(v2 * 10, v0);
  EXPECT_GT(c[2].branch_vertices, 0u);
  EXPECT_GT(c[2].canopy_vertices, 0u);
}

TEST(mesh_lod, leaf_pairs_merge_to_double_width_and_longer) {
  std::vector<SubModelInstance> in(5);
  for (size_t i = 0; i < in.size(); ++i) {
    in[i].position = glm::dvec3(static_cast<double>(i), 0, 0);
    in[i].heading = glm::normalize(glm::dvec3(1, static_cast<double>(i) * 0.1, 0));
    in[i].up = glm::normalize(glm::cross(glm::dvec3(0, 0, 1), in[i].heading));
  }
  in[4].model = 1;
  auto m = merge_leaf_pairs(in);
  ASSERT_EQ(m.size(), 3u);  // (0,1) (2,3) and the lone leaf of another sub-model
  EXPECT_EQ(m[0].position, glm::dvec3(0.5, 0, 0));
  EXPECT_DOUBLE_EQ(m[0].width_scale, 2.0);
  EXPECT_DOUBLE_EQ(m[0].length_scale, 1.1);
  EXPECT_NEAR(glm::dot(m[0].heading, m[0].up), 0, 1e-12);
  EXPECT_NEAR(glm::length(m[0].heading), 1, 1e-12);
  glm::dvec3 avg = glm::normalize(in[0].heading + in[1].heading);
  EXPECT_NEAR(glm::dot(m[0].heading, avg), 1, 1e-12);
  EXPECT_EQ(m[2].model, 1u);
  EXPECT_EQ(m[2].width_scale, 1.0);
  auto k = cluster_leaves(in, 4);
  ASSERT_EQ(k.size(), 2u);
  EXPECT_DOUBLE_EQ(k[0].width_scale, 2.0);  // √4
}

TEST(mesh_lod, sub_model_shapes_materials_and_orientation) {
  SpeciesGeometry g;
  g.sub_models.resize(2);
  g.sub_models[1].name = "cone";
  g.sub_models[1].material = "cone";
  g.sub_models[1].outline = {0, 0, 0.5, -0.5, 1, 0, 0.5, 0.5, 0.2, 0.3};  // clockwise, 5 points
  g.sub_models[0].length = 0.2;
  g.sub_models[0].width = 0.1;
  TurtleOptions o;
  o.sub_model_count = 2;
  Skeleton s = interpret(parse_module_text("F(1)~(0)+(30)~(1)~(0)", "t"), o);
  auto prims = build_sub_models(s.instances, 2.0, g, false);
  ASSERT_EQ(prims.size(), 2u);
  EXPECT_EQ(prims[0].material, "leaf");
  EXPECT_EQ(prims[1].material, "cone");
  EXPECT_TRUE(prims[0].double_sided);
  EXPECT_EQ(prims[0].positions.size(), 8u);
  EXPECT_EQ(prims[1].positions.size(), 5u);
  EXPECT_EQ(prims[1].indices.size(), 9u);
  // The first leaf sits at (0, 2, 0) (scale 2), its length along the heading is 0.2 m.
  EXPECT_NEAR(glm::length(prims[0].positions[1] - prims[0].positions[0]), 0.2, 1e-6);
  EXPECT_NEAR(prims[0].positions[0].y, 2.0, 1e-6);
  // Every triangle faces along its vertex normal (the turtle's up), whatever the outline's
  // orientation.
  for (const auto& p : prims)
    for (size_t t = 0; t < p.indices.size(); t += 3) {
      glm::vec3 a = p.positions[p.indices[t]], b = p.positions[p.indices[t + 1]],
                c = p.positions[p.indices[t + 2]];
      EXPECT_GT(glm::dot(glm::cross(b - a, c - a), p.normals[p.indices[t]]), 0) << p.material;
    }
}

TEST(mesh_lod, same_input_same_bytes_and_jitter_key_matters) {
  Skeleton a = run(bush()), b = run(bush());
  SpeciesGeometry g;
  auto la = build_lods(a, g, 0.5, nullptr), lb = build_lods(b, g, 0.5, nullptr);
  for (int l = 0; l < kLodCount; ++l)
    EXPECT_EQ(encode_mesh_glb(la[static_cast<size_t>(l)]), encode_mesh_glb(lb[static_cast<size_t>(l)]));
  TurtleOptions o;
  o.jitter_key = 43;
  Skeleton c = interpret(parse_module_text(bush(), "t"), o);
  auto lc = build_lods(c, g, 0.5, nullptr);
  EXPECT_NE(encode_mesh_glb(la[0]), encode_mesh_glb(lc[0]));
}

TEST(mesh_lod, empty_or_non_drawing_strings_are_input_errors) {
  SpeciesGeometry g;
  EXPECT_THROW(build_lods(run("A(1)+(3)F(0)"), g, 1.0, nullptr), InputError);
  EXPECT_THROW(build_lods(run(""), g, 1.0, nullptr), InputError);
}

TEST(mesh_lod, ground_rotation_lays_the_model_flat) {
  SpeciesGeometry g;
  g.ground_rotation = 90;
  auto lods = build_lods(run("F(2)"), g, 1.0, nullptr);
  float zmax = 0;
  for (const auto& v : lods[0].primitives[0].positions) {
    EXPECT_LE(std::hypot(v.x, v.y), 0.5f + 1e-5f);  // the tube lies along +z now
    EXPECT_GE(v.z, -1e-5f);
    zmax = std::max(zmax, v.z);
  }
  EXPECT_NEAR(zmax, 2.0f, 1e-5f);
}
