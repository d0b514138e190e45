// The far LOD of the 3D Tiles export (stages/export/far_lod.h): the crown impostors of real
// trees (sylva-lsystem + the mesh stage's LOD 0) are closed, outward, NaN-free and fill the
// tree's bounds; the colour rule on a known texture; determinism (ctest -R export_tiles).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include <glm/geometric.hpp>
#include <tbb/global_control.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/materials/image.h"
#include "pipeline/recipe/species.h"
#include "stages/export/far_lod.h"
#include "stages/mesh/mesh_stage.h"
#include "tests/support/demo_forest.h"
#include "tests/support/scratch_dir.h"

namespace sylva::exporter {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  return sylva::test::scratch_dir("far_lod_test_" + name);
}

// LOD 0 of a real tree: the species file expanded by sylva-lsystem, meshed by the mesh stage.
Mesh real_tree(const std::string& species, int stage) {
  const fs::path dir = scratch(species);
  const fs::path file = fs::path(SYLVA_SOURCE_DIR) / "recipes/species" / (species + ".yaml");
  const Species sp = load_species(file);
  const int n = sp.params.growth.min_iterations + stage;
  const char* bin = std::getenv("SYLVA_BIN_DIR");
  const fs::path exe = fs::path(bin ? bin : SYLVA_BINARY_DIR "/bin") / "sylva-lsystem";
  const fs::path mods = dir / "tree.mods";
  const std::string cmd = exe.string() + " " + file.string() + " -n " + std::to_string(n) +
                          " --seed 1 --model 0 -q -o " + mods.string();
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  Mesh lod0 = mesh::make_tree(sp, read_module_file(mods), 1, stage, 0, species).lods[0];
  fs::remove_all(dir);
  return lod0;
}

struct Box {
  glm::dvec3 min{1e30}, max{-1e30};
  void add(const glm::vec3& p) { min = glm::min(min, glm::dvec3(p)), max = glm::max(max, glm::dvec3(p)); }
};
Box bounds(const Mesh& m) {
  Box b;
  for (const MeshPrimitive& p : m.primitives)
    for (const glm::vec3& v : p.positions) b.add(v);
  return b;
}

// Closed and consistently wound: with vertices welded by position, every directed edge
// appears once and its reverse once (so every edge is in exactly two triangles).
void expect_closed(const MeshPrimitive& p, const std::string& what) {
  std::map<std::tuple<float, float, float>, uint32_t> weld;
  std::vector<uint32_t> id(p.positions.size());
  for (size_t v = 0; v < p.positions.size(); ++v) {
    const glm::vec3& x = p.positions[v];
    id[v] = weld.emplace(std::make_tuple(x.x, x.y, x.z), static_cast<uint32_t>(weld.size())).first->second;
  }
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  for (size_t k = 0; k < p.indices.size(); k += 3)
    for (int e = 0; e < 3; ++e)
      ++directed[{id[p.indices[k + e]], id[p.indices[k + (e + 1) % 3]]}];
  size_t bad = 0;
  for (const auto& [edge, n] : directed) {
    const auto back = directed.find({edge.second, edge.first});
    bad += n != 1 || back == directed.end() || back->second != 1;
  }
  EXPECT_EQ(bad, 0u) << what << ": edges not shared by exactly two triangles of opposite direction";
}

// Outward: the enclosed volume (divergence theorem) is positive, and every vertex normal is
// unit, finite and on the outer side of every triangle around the vertex.
void expect_outward(const MeshPrimitive& p, const std::string& what) {
  ASSERT_EQ(p.normals.size(), p.positions.size()) << what;
  double volume = 0;
  size_t bad = 0;
  for (size_t k = 0; k < p.indices.size(); k += 3) {
    const glm::dvec3 a(p.positions[p.indices[k]]), b(p.positions[p.indices[k + 1]]),
        c(p.positions[p.indices[k + 2]]);
    volume += glm::dot(a, glm::cross(b, c)) / 6.0;
    const glm::dvec3 f = glm::cross(b - a, c - a);
    for (int e = 0; e < 3; ++e) bad += glm::dot(glm::dvec3(p.normals[p.indices[k + e]]), f) <= 0;
  }
  EXPECT_GT(volume, 0) << what;
  EXPECT_EQ(bad, 0u) << what << ": vertex normals facing into a triangle";
  for (size_t v = 0; v < p.positions.size(); ++v) {
    const glm::vec3 x = p.positions[v], n = p.normals[v];
    ASSERT_TRUE(std::isfinite(x.x) && std::isfinite(x.y) && std::isfinite(x.z)) << what;
    ASSERT_NEAR(glm::length(n), 1.0f, 1e-5f) << what << " vertex " << v;
  }
}

class RealTrees : public testing::TestWithParam<std::pair<const char*, int>> {};

TEST_P(RealTrees, TheImpostorIsClosedOutwardSmallAndFillsTheTreesBounds) {
  const auto [species, stage] = GetParam();
  const Mesh lod0 = real_tree(species, stage);
  ASSERT_GT(lod0.triangle_count(), 1000u);
  const Mesh far = tree_far_lod(lod0, {});  // neutral materials: the mesh stage's "leaf" slot
  ASSERT_EQ(far.primitives.size(), 2u) << species;
  EXPECT_EQ(far.primitives[0].material, far_lod_slot(std::string(species) == "pine" ? "needle" : "leaf"));
  EXPECT_EQ(far.primitives[1].material, "bark#far");
  EXPECT_EQ(far.primitives[0].indices.size() / 3, 20u << (2 * kCrownSubdivisions));
  EXPECT_LE(far.triangle_count(), kFarLodMaxTriangles);
  EXPECT_LT(far.triangle_count() * 20, lod0.triangle_count()) << "not a far LOD";
  for (const MeshPrimitive& p : far.primitives) {
    const std::string what = std::string(species) + " " + p.material;
    EXPECT_TRUE(p.uvs.empty() && p.tangents.empty() && !p.alpha_mask && !p.double_sided) << what;
    expect_closed(p, what);
    expect_outward(p, what);
  }
  // inside the tree's LOD-0 box and close to it on every axis
  const Box b0 = bounds(lod0), bf = bounds(far);
  for (int a = 0; a < 3; ++a) {
    EXPECT_GE(bf.min[a], b0.min[a] - 1e-4) << species << " axis " << a;
    EXPECT_LE(bf.max[a], b0.max[a] + 1e-4) << species << " axis " << a;
    EXPECT_GE(bf.max[a] - bf.min[a], 0.8 * (b0.max[a] - b0.min[a])) << species << " axis " << a;
  }
  // the same mesh again: a function of its input
  const Mesh again = tree_far_lod(lod0, {});
  for (size_t k = 0; k < far.primitives.size(); ++k) {
    EXPECT_EQ(far.primitives[k].positions, again.primitives[k].positions);
    EXPECT_EQ(far.primitives[k].normals, again.primitives[k].normals);
    EXPECT_EQ(far.primitives[k].indices, again.primitives[k].indices);
  }
}

INSTANTIATE_TEST_SUITE_P(export_tiles_far_lod, RealTrees,
                         testing::Values(std::make_pair("oak", 2), std::make_pair("pine", 2),
                                         std::make_pair("aspen", 3), std::make_pair("branching", 2),
                                         std::make_pair("poplar", 4)),
                         [](const auto& i) { return std::string(i.param.first) + std::to_string(i.param.second); });

TEST(export_tiles_far_lod, ColourIsTheFactorTimesTheMeanDrawnTexel) {
  // left half transparent red (not drawn by a MASK material), right half opaque texels of
  // two greens: the mean is the right half's, linear, times the factor
  const fs::path dir = scratch("colour");
  const int w = 8, h = 4;
  std::vector<uint8_t> px(static_cast<size_t>(w * h * 4));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* q = &px[static_cast<size_t>((y * w + x) * 4)];
      const bool drawn = x >= w / 2;
      q[0] = drawn ? 40 : 255, q[1] = drawn ? (y % 2 ? 100 : 200) : 0, q[2] = 20, q[3] = drawn ? 255 : 0;
    }
  test::write_png(dir / "leaf.png", w, h, 4, px.data());
  std::map<std::string, MaterialDef> m;
  m["leaf_oak"].base_color = {0.5f, 1.0f, 1.0f, 1.0f};
  m["leaf_oak"].base_color_texture = dir / "leaf.png";
  m["leaf_oak"].alpha_mask = true;
  const glm::vec4 c = far_lod_colour("leaf_oak", m);
  using materials::srgb_decode;
  EXPECT_NEAR(c.r, 0.5 * srgb_decode(40 / 255.0f), 1e-4);
  EXPECT_NEAR(c.g, 0.5 * (srgb_decode(100 / 255.0f) + srgb_decode(200 / 255.0f)), 1e-4);
  EXPECT_NEAR(c.b, srgb_decode(20 / 255.0f), 1e-4);
  EXPECT_EQ(c.a, 1.0f) << "the impostor is opaque";
  // an opaque material averages every texel; no definition: the encoder's neutral grey
  m["leaf_oak"].alpha_mask = false;
  EXPECT_GT(far_lod_colour("leaf_oak", m).r, c.r);
  EXPECT_EQ(far_lod_colour("bark_oak", m), glm::vec4(0.6f, 0.6f, 0.6f, 1.0f));
}

TEST(export_tiles_far_lod, AddedToEveryTreeModelAfterItsLodsTheSameForAnyThreadCount) {
  const fs::path dir = scratch("scene");
  test::DemoSpec spec = test::tiny_demo();
  spec.species = 3;
  auto build = [&](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    ExportScene s = test::make_demo_scene(spec, dir);
    const std::vector<int> far = add_far_lods(s);
    return std::make_pair(std::move(s), far);
  };
  const auto [one, far1] = build(1);
  const auto [two, far2] = build(2);
  EXPECT_EQ(far1, far2);
  ASSERT_EQ(one.models.size(), far1.size());
  size_t trees = 0;
  for (size_t m = 0; m < one.models.size(); ++m) {
    const PooledModel& pm = one.models[m];
    if (pm.kind != ModelKind::kTree) {
      EXPECT_EQ(far1[m], -1) << pm.name << ": ground cover keeps its LODs";
      continue;
    }
    ++trees;
    ASSERT_EQ(far1[m], spec.lods) << pm.name << ": after the mesh LODs";
    ASSERT_EQ(pm.lods.size(), static_cast<size_t>(spec.lods + 1));
    const Mesh& a = pm.lods.back();
    const Mesh& b = two.models[m].lods.back();
    ASSERT_EQ(a.primitives.size(), b.primitives.size());
    for (size_t k = 0; k < a.primitives.size(); ++k) {
      EXPECT_EQ(a.primitives[k].positions, b.primitives[k].positions);
      EXPECT_EQ(a.primitives[k].normals, b.primitives[k].normals);
      // an opaque, untextured material of the leaf's mean colour: greener than it is red
      const MaterialDef& d = one.materials.at(a.primitives[k].material);
      EXPECT_FALSE(d.alpha_mask || d.double_sided || !d.base_color_texture.empty());
      if (a.primitives[k].material == far_lod_slot("leaf")) {
        EXPECT_GT(d.base_color.g, d.base_color.r);
      }
    }
  }
  EXPECT_EQ(trees, static_cast<size_t>(spec.species));
}

}  // namespace
}  // namespace sylva::exporter
