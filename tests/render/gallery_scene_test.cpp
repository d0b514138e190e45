// Gallery scenes (stages/render/gallery_scene.h): layout of tree meshes from a list file.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include <glm/common.hpp>

#include "pipeline/core/error.h"
#include "pipeline/formats/mesh_glb.h"
#include "stages/render/gallery_scene.h"
#include "tests/support/scratch_dir.h"

using namespace sylva;
using namespace sylva::render;
namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name) : path(sylva::test::scratch_dir("gallery_" + name)) {}
  void write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name) << text;
  }
};

// A "tree" as an axis-aligned box of bark (a trunk-sized cube) and leaf quads filling
// [lo, hi]: only its bounds matter to the layout.
Mesh box_tree(const std::string& name, glm::vec3 lo, glm::vec3 hi) {
  Mesh m;
  m.name = name;
  MeshPrimitive bark, leaf;
  bark.material = "bark";
  leaf.material = "leaf";
  leaf.double_sided = leaf.alpha_mask = true;
  auto quad = [](MeshPrimitive& p, glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 d) {
    uint32_t base = static_cast<uint32_t>(p.positions.size());
    for (glm::vec3 v : {a, b, c, d}) {
      p.positions.push_back(v);
      p.normals.emplace_back(0, 0, 1);
      p.tangents.emplace_back(1, 0, 0, 1);
      p.uvs.emplace_back(0, 0);
    }
    p.indices.insert(p.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  };
  // the trunk: a thin quad from the bottom to the middle at the box's xz centre
  glm::vec3 c = (lo + hi) * 0.5f;
  quad(bark, {c.x - 0.1f, lo.y, c.z}, {c.x + 0.1f, lo.y, c.z}, {c.x + 0.1f, c.y, c.z}, {c.x - 0.1f, c.y, c.z});
  // the crown: two crossed quads spanning the box
  quad(leaf, {lo.x, c.y, c.z}, {hi.x, c.y, c.z}, {hi.x, hi.y, c.z}, {lo.x, hi.y, c.z});
  quad(leaf, {c.x, c.y, lo.z}, {c.x, c.y, hi.z}, {c.x, hi.y, hi.z}, {c.x, hi.y, lo.z});
  m.primitives = {bark, leaf};
  return m;
}

struct WorldBox {
  glm::vec3 min, max;
};
WorldBox world_box(const RenderScene& s, const DrawBatch& b) {
  const MeshBounds& mb = s.meshes[b.lods[0]].bounds;
  glm::vec3 t(b.world_from_object[0][3]);  // the layout only translates
  return {mb.min + t, mb.max + t};
}
bool overlap_xz(const WorldBox& a, const WorldBox& b) {
  return a.min.x < b.max.x && b.min.x < a.max.x && a.min.z < b.max.z && b.min.z < a.max.z;
}

// Writes three meshes of very different sizes, the large one off-centre and below the
// ground, the medium one floating.
void write_meshes(const TempDir& d) {
  fs::create_directories(d.path / "meshes");
  Mesh sapling = box_tree("sapling", {-0.5f, 0, -0.5f}, {0.5f, 2, 0.5f});
  sapling.extras["species"] = "aspen";
  write_mesh_glb(d.path / "meshes" / "sapling.glb", sapling);
  write_mesh_glb(d.path / "meshes" / "old oak.glb", box_tree("old", {-2, -0.5f, -3}, {10, 15, 5}));
  write_mesh_glb(d.path / "meshes" / "medium.glb", box_tree("medium", {-1.5f, 0.3f, -1}, {1.5f, 6, 2}));
  write_mesh_glb(d.path / "meshes" / "medium_lod1.glb", box_tree("medium1", {-1.4f, 0.3f, -1}, {1.4f, 5.8f, 2}));
}

std::string error_of(const fs::path& list) {
  try {
    make_gallery_scene(list);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

}  // namespace

TEST(render_gallery, grid_layout_keeps_trees_apart_and_on_the_ground) {
  TempDir d("layout");
  write_meshes(d);
  // 2 rows × 2 columns with a hole (pine has no "old"); a reused mesh; LODs; comments
  d.write("list.txt",
          "# species  stage  meshes\n"
          "\n"
          "aspen   young  meshes/sapling.glb\n"
          "aspen   old    \"meshes/old oak.glb\"   # the big one\n"
          "pine    young  meshes/medium.glb meshes/medium_lod1.glb\n"
          "\"pine\"  \"older\" \"meshes/old oak.glb\"\n");
  RenderScene s = make_gallery_scene(d.path / "list.txt");

  ASSERT_EQ(s.batches.size(), 5u);  // ground + 4 cells
  EXPECT_EQ(s.batches[0].kind, BatchKind::kTerrain);
  EXPECT_EQ(s.batches[0].instance_ids, std::vector<uint32_t>{kTerrainIdBase});
  std::vector<WorldBox> trees;
  for (uint32_t k = 0; k < 4; ++k) {
    const DrawBatch& b = s.batches[k + 1];
    EXPECT_EQ(b.kind, BatchKind::kTree);
    EXPECT_TRUE(b.casts_shadow);
    EXPECT_EQ(b.instance_ids, std::vector<uint32_t>{k}) << "instance id = cell index";
    trees.push_back(world_box(s, b));
    EXPECT_NEAR(trees.back().min.y, 0.0f, 1e-5f) << "cell " << k << " stands on the ground";
  }
  EXPECT_EQ(s.batches[3].lods.size(), 2u);
  EXPECT_EQ(s.trunks.size(), 4u);

  for (size_t i = 0; i < trees.size(); ++i)
    for (size_t j = i + 1; j < trees.size(); ++j)
      EXPECT_FALSE(overlap_xz(trees[i], trees[j])) << "cells " << i << " and " << j << " overlap";

  // columns along +x (young left of old), rows along +z (aspen in front of pine); cells of one
  // column share their x centre, cells of one row their z centre
  auto cx = [&](int k) { return 0.5f * (trees[k].min.x + trees[k].max.x); };
  auto cz = [&](int k) { return 0.5f * (trees[k].min.z + trees[k].max.z); };
  EXPECT_LT(cx(0), cx(1));
  EXPECT_NEAR(cx(0), cx(2), 1e-4f);
  EXPECT_LT(cz(0), cz(2));
  EXPECT_NEAR(cz(0), cz(1), 1e-4f);
  EXPECT_NEAR(cz(2), cz(3), 1e-4f);
  // "older" is a third column: a hole under aspen
  EXPECT_LT(cx(1), cx(3));

  // the scene box holds every tree and the ground, and the ground reaches beyond the trees
  const MeshBounds& ground = s.meshes[s.batches[0].lods[0]].bounds;
  for (const WorldBox& t : trees) {
    EXPECT_TRUE(glm::all(glm::lessThanEqual(s.bounds_min, t.min)));
    EXPECT_TRUE(glm::all(glm::greaterThanEqual(s.bounds_max, t.max)));
    EXPECT_LT(ground.min.x, t.min.x);
    EXPECT_LT(ground.min.z, t.min.z);
    EXPECT_GT(ground.max.x, t.max.x);
    EXPECT_GT(ground.max.z, t.max.z);
  }
  EXPECT_EQ(ground.min.y, 0.0f);
  EXPECT_EQ(ground.max.y, 0.0f);
  EXPECT_TRUE(glm::all(glm::lessThanEqual(s.bounds_min, ground.min)));
  EXPECT_TRUE(glm::all(glm::greaterThanEqual(s.bounds_max, ground.max)));

  // species: from the mesh stage's extras, else the row label; names say where a mesh sits
  EXPECT_EQ(s.meshes[s.batches[1].lods[0]].species, "aspen");
  EXPECT_EQ(s.meshes[s.batches[3].lods[1]].species, "pine");
  EXPECT_EQ(s.meshes[s.batches[3].lods[1]].mesh.name, "pine/young/lod1");
  EXPECT_EQ(s.meshes[s.batches[1].lods[0]].materials.at(1).cls, SemanticClass::kLeaves);
}

TEST(render_gallery, spacing_follows_the_largest_tree) {
  TempDir d("spacing");
  write_meshes(d);
  // one row: the big tree between two small ones pushes both away from it
  d.write("list.txt",
          "r a meshes/sapling.glb\n"
          "r b \"meshes/old oak.glb\"\n"
          "r c meshes/sapling.glb\n");
  RenderScene s = make_gallery_scene(d.path / "list.txt");
  ASSERT_EQ(s.batches.size(), 4u);
  WorldBox a = world_box(s, s.batches[1]), b = world_box(s, s.batches[2]), c = world_box(s, s.batches[3]);
  EXPECT_GE(b.min.x - a.max.x, 1.0f);
  EXPECT_GE(c.min.x - b.max.x, 1.0f);
  EXPECT_NEAR(b.min.x - a.max.x, c.min.x - b.max.x, 1e-4f) << "one gap for the whole grid";
  EXPECT_NEAR(a.min.x + c.max.x, 0.0f, 1e-3f) << "the grid is centred at the origin";
}

TEST(render_gallery, bad_list_files_name_file_and_line) {
  TempDir d("errors");
  write_meshes(d);
  auto check = [&](const std::string& text, const std::string& where, const std::string& what) {
    d.write("bad.txt", text);
    std::string e = error_of(d.path / "bad.txt");
    EXPECT_NE(e.find((d.path / "bad.txt").string() + ":" + where), std::string::npos) << e;
    EXPECT_NE(e.find(what), std::string::npos) << e;
  };
  check("# header\naspen young meshes/sapling.glb\naspen old\n", "3:", "expected ROW COLUMN MESH.glb");
  check("a b meshes/sapling.glb\na b meshes/medium.glb\n", "2:1", "already given on line 1");
  check("a b meshes/missing.glb\n", "1:5", "no mesh file");
  check("a \"b meshes/sapling.glb\n", "1:3", "unterminated quote");
  check("a b \"\"\n", "1:5", "empty field");
  check("# nothing\n\n", "1", "no cells");
  d.write("broken.glb", "glTF but not really");
  check("a b broken.glb\n", "1:5", "broken.glb");
  EXPECT_THROW(make_gallery_scene(d.path / "absent.txt"), IoError);
}
