// The streamed scene write (quadtree::write_streamed, what sylva-quadtree does when the cover
// is regenerated on demand): the same index and pages, byte for byte, as the in-memory build
// written whole, on the real terrain stage's cover and on synthetic cover that sits on leaf
// and page edges; a failing writer leaves the previous scene untouched.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <map>
#include <stdexcept>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/scene/paged.h"
#include "pipeline/terrain/quadtree_grid.h"
#include "stages/quadtree/quadtree_stage.h"
#include "tests/quadtree/quadtree_test_util.h"
#include "stages/terrain/terrain_stage.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

namespace {

// Every file under `dir` (relative path -> bytes).
std::map<std::string, std::string> files_under(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out[fs::relative(e.path(), dir).generic_string()] = read_file(e.path());
  return out;
}

using quadtree_testing::box_mesh;

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name) : path(sylva::test::scratch_dir(name)) {}
};

}  // namespace

TEST(quadtree_streamed, real_cover_and_trees_give_the_whole_build_byte_for_byte) {
  TempDir d("qt_streamed");
  fs::create_directories(d.path / "species");
  write_file_atomic(d.path / "species/oak.yaml",
                    "grammar: {axiom: A}\nmin_iterations: 2\nmax_iterations: 4\nvariants: 2\n");
  // Depth 3 with 4 m pages: page level 2, so each page holds 2 × 2 leaves and cover that
  // falls on a leaf edge can change page.
  write_file_atomic(d.path / "recipe.yaml",
                    "sylva_recipe: 1\nname: qt\nseed: 11\nterrain:\n  width: 16\n  depth: 3\n"
                    "  tiles: {leaf_vertices: 5}\n  noise: {vertical_scale: 3}\n"
                    "  ground_cover:\n    store_instances: false\n    grass: {density: 3}\n"
                    "    fern1: {density: 0.3}\n    fallen_leaves: {density: 1}\n"
                    "quadtree: {page_width: 4}\nspecies:\n  - use: species/oak.yaml\n");
  terrain::TerrainOptions t;
  t.recipe = d.path / "recipe.yaml";
  t.out = d.path / dataset::kTerrainDir;
  terrain::run(t);
  for (int lod = 0; lod < 3; ++lod)
    write_mesh_glb(d.path / "mesh/oak" / ("s0_v1_lod" + std::to_string(lod) + ".glb"),
                   box_mesh({-1, 0, -1}, {1, 8, 1}));
  write_file_atomic(d.path / "ecosystem/plants.csv",
                    "# sylva plants.csv 1\n"
                    "id,species,x,y,z,age,growth_stage,iterations,variant,scale,yaw,viability,height,"
                    "crown_radius,crown_bottom,crown_top,trunk_radius\n"
                    "1,oak,-6,0,-6,10,0,2,1,1,0.3,0.5,8,1,1,8,0.1\n"
                    "2,oak,4,0,0,12,0,2,1,0.9,1.1,0.5,7,1,1,7,0.1\n"
                    "3,oak,2.5,0,7.5,9,0,2,1,1.1,2.0,0.5,8,1,1,8,0.1\n");
  quadtree::Options o;
  o.recipe = d.path / "recipe.yaml";
  o.terrain = d.path / dataset::kTerrainDir;
  o.plants = d.path / "ecosystem/plants.csv";
  o.mesh = d.path / dataset::kMeshDir;

  o.out = d.path / "streamed/scene.sylvascene";
  quadtree::run(o);  // streamed: terrain.json says the cover is not stored

  // The in-memory build, written whole, beside it (same relative paths to the inputs).
  quadtree::Options w = o;
  w.out = d.path / "whole/scene.sylvascene";
  scene::PagedSceneOptions paged;
  const scene::Scene s = quadtree::build(w, &paged);
  ASSERT_GT(s.cover.size(), 1000u);
  ASSERT_EQ(s.trees.size(), 3u);
  scene::write_scene_file(w.out, s, scene::SceneFormat::kBinary, paged);

  const auto a = files_under(d.path / "streamed"), b = files_under(d.path / "whole");
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.size(), 1u + 16u);  // the index and 4 × 4 pages
  for (const auto& [name, bytes] : b) {
    ASSERT_TRUE(a.count(name)) << name;
    EXPECT_TRUE(a.at(name) == bytes) << name << " differs";
  }
  EXPECT_EQ(scene::read_scene_file(o.out), s);

  // ---- farm parts: three tasks and a merge give the same files (4 page rows: 1, 1, 2)
  quadtree::Options part = o;
  part.parts_dir = d.path / "parts";
  part.parts = 3;
  for (int k = 2; k >= 0; --k) {  // any order
    part.part = k;
    quadtree::run(part);
    EXPECT_TRUE(fs::exists(part.parts_dir / ("part-" + std::to_string(k) + "-of-3") / "part.sylvapart"));
  }
  quadtree::Options merge = o;
  merge.out = d.path / "merged/scene.sylvascene";
  merge.merge = true;
  merge.parts = 3;
  merge.parts_dir = part.parts_dir;
  quadtree::run(merge);
  const auto m = files_under(d.path / "merged");
  ASSERT_EQ(m.size(), a.size());
  for (const auto& [name, bytes] : a) {
    ASSERT_TRUE(m.count(name)) << name;
    EXPECT_TRUE(m.at(name) == bytes) << name << " differs";
  }
  // More parts than page rows, a missing part, a part made from other inputs: refused,
  // and the merged scene stays as it was.
  part.parts = 5, part.part = 0;
  EXPECT_THROW(quadtree::run(part), InputError);
  fs::rename(part.parts_dir / "part-1-of-3", d.path / "part-1-aside");
  try {
    quadtree::run(merge);
    FAIL() << "merged without part 1";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("part 1 of 3 is missing"), std::string::npos) << e.what();
  }
  fs::rename(d.path / "part-1-aside", part.parts_dir / "part-1-of-3");
  quadtree::Options stale = part;
  stale.parts = 3, stale.part = 2;
  stale.sets = {"terrain.ground_cover.fern1.scale=0.8"};
  // (the terrain must match the recipe it is read with: one made for the changed recipe)
  terrain::TerrainOptions t2 = t;
  t2.out = d.path / "terrain-stale";
  t2.sets = stale.sets;
  terrain::run(t2);
  stale.terrain = t2.out;
  quadtree::run(stale);
  try {
    quadtree::run(merge);
    FAIL() << "merged a part made from other inputs";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("other inputs"), std::string::npos) << e.what();
  }
  EXPECT_EQ(files_under(d.path / "merged"), m);
}

namespace {

// A depth-2 head (4 × 4 leaves of 4 m, pages at level 1: 2 × 2 leaves each) with one cover
// and one tree model.
scene::Scene synthetic_head() {
  scene::Scene s;
  s.width = 16;
  s.depth = 2;
  s.nodes.resize(static_cast<size_t>(scene::Scene::node_count(2)));
  terrain::QuadtreeGrid grid(16, 2);
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) {
      const terrain::Bounds2 b = grid.bounds({2, i, j});
      scene::Aabb& bb = s.nodes[static_cast<size_t>(grid.index({2, i, j}))].bounds;
      bb.extend(glm::dvec3(b.x0, -0.5, b.z0));
      bb.extend(glm::dvec3(b.x1, 0.25 * (i + j), b.z1));
    }
  s.models.push_back({scene::ModelKind::kGroundCover, "grass", "billboard", -1, -1, {"grass.glb"}});
  s.models.push_back({scene::ModelKind::kTree, "oak/s0_v0", "oak", 0, 0, {"oak.glb"}});
  scene::TreeInstance t;
  t.model = 1;
  t.plant_id = 5;
  t.position = {3.9, 0, -4.0};  // on the edge of leaves (2, 0)/(3, 0) and (·, 0)/(·, 1)
  s.trees.push_back(t);
  t.plant_id = 6;
  t.position = {-7.5, 0, 7.5};
  s.trees.push_back(t);
  return s;
}

// Leaf (i, j)'s cover: a few instances inside, plus ones a float position puts on the next
// leaf's edge (x = x1, z = z1) and just below the leaf's first edge — the spill cases.
std::vector<scene::CoverInstance> synthetic_cover(int i, int j) {
  terrain::QuadtreeGrid grid(16, 2);
  const terrain::Bounds2 b = grid.bounds({2, i, j});
  std::vector<scene::CoverInstance> out;
  uint32_t id = static_cast<uint32_t>(100 * (j * 4 + i));
  auto add = [&](double x, double z) {
    scene::CoverInstance c;
    c.model = 0;
    c.id = id++;
    c.position = {float(x), float(0.1 * (i + j)), float(z)};
    c.rotation = {0.0f, 0.38268343f, 0.0f, 0.92387953f};
    c.scale = glm::vec3(0.7f + 0.01f * float(c.id % 7));
    out.push_back(c);
  };
  add(b.centre_x(), b.centre_z());
  add(b.x0 + 0.3, b.z0 + 0.7);
  add(b.x1, b.centre_z());                           // next leaf along x
  add(b.centre_x(), b.z1);                           // next leaf along z (another page row)
  add(b.x1, b.z1);                                   // diagonal neighbour
  add(std::nextafter(b.x0, -1e9), b.centre_z());     // the previous leaf along x
  add(b.centre_x(), std::nextafter(b.z0, -1e9));     // the previous leaf along z
  return out;
}

}  // namespace

TEST(quadtree_streamed, cover_on_leaf_and_page_edges_is_binned_as_the_whole_build_bins_it) {
  TempDir d("qt_streamed_edges");
  scene::PagedSceneOptions o;
  o.page_width = 8;  // level 1
  const std::vector<scene::Aabb> local = {
      [] { scene::Aabb b; b.extend(glm::dvec3(-0.5, 0, -0.5)); b.extend(glm::dvec3(0.5, 0.4, 0.5)); return b; }(),
      [] { scene::Aabb b; b.extend(glm::dvec3(-1, 0, -1)); b.extend(glm::dvec3(1, 8, 1)); return b; }()};

  // The whole build: cover concatenated leaf by leaf, row-major, then build_index etc.
  scene::Scene whole = synthetic_head();
  std::vector<scene::Aabb> tb, cb;
  auto world = [&](const scene::Aabb& l, const glm::dvec3& p, const glm::dquat& q, const glm::dvec3& sc) {
    scene::Aabb out;
    for (int k = 0; k < 8; ++k) {
      glm::dvec3 c((k & 1) ? l.max.x : l.min.x, (k & 2) ? l.max.y : l.min.y, (k & 4) ? l.max.z : l.min.z);
      out.extend(p + q * (sc * c));
    }
    return out;
  };
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i)
      for (const auto& c : synthetic_cover(i, j)) whole.cover.push_back(c);
  std::vector<scene::Aabb> base;
  for (const auto& n : whole.nodes) base.push_back(n.bounds);
  for (const auto& t : whole.trees) tb.push_back(world(local[1], t.position, t.rotation, glm::dvec3(t.scale)));
  for (const auto& c : whole.cover)
    cb.push_back(world(local[0], glm::dvec3(c.position), glm::dquat(c.rotation.w, c.rotation.x, c.rotation.y, c.rotation.z),
                       glm::dvec3(c.scale)));
  scene::build_index(whole, tb, cb);
  scene::quantise_cover(whole, 1);
  tb.clear(), cb.clear();
  for (const auto& t : whole.trees) tb.push_back(world(local[1], t.position, t.rotation, glm::dvec3(t.scale)));
  for (const auto& c : whole.cover)
    cb.push_back(world(local[0], glm::dvec3(c.position), glm::dquat(c.rotation.w, c.rotation.x, c.rotation.y, c.rotation.z),
                       glm::dvec3(c.scale)));
  scene::update_bounds(whole, base, tb, cb);
  scene::write_paged_scene(d.path / "whole/scene.sylvascene", whole, o);

  // Some instances really did change leaf and page (else the test proves nothing).
  int moved_page = 0;
  terrain::QuadtreeGrid grid(16, 2);
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i)
      for (const auto& c : synthetic_cover(i, j)) {
        const terrain::TileKey leaf = grid.leaf_at(c.position.x, c.position.z);
        moved_page += (leaf.i >> 1) != (i >> 1) || (leaf.j >> 1) != (j >> 1);
      }
  EXPECT_GT(moved_page, 10);

  const quadtree::StreamedTotals t =
      quadtree::write_streamed(d.path / "streamed/scene.sylvascene", synthetic_head(), local, synthetic_cover, o);
  EXPECT_EQ(t.cover, whole.cover.size());
  EXPECT_EQ(t.trees, 2u);
  EXPECT_EQ(t.pages, 4u);
  const auto a = files_under(d.path / "streamed"), b = files_under(d.path / "whole");
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : b) {
    ASSERT_TRUE(a.count(name)) << name;
    EXPECT_TRUE(a.at(name) == bytes) << name << " differs";
  }
  EXPECT_EQ(scene::read_scene_file(d.path / "streamed/scene.sylvascene"), whole);
}

TEST(quadtree_streamed, a_failing_write_leaves_the_previous_scene_and_no_temporary_folder) {
  TempDir d("qt_streamed_fail");
  scene::PagedSceneOptions o;
  o.page_width = 8;
  const std::vector<scene::Aabb> local(2, [] { scene::Aabb b; b.extend(glm::dvec3(-1, 0, -1)); b.extend(glm::dvec3(1, 1, 1)); return b; }());
  const fs::path index = d.path / "q/scene.sylvascene";
  quadtree::write_streamed(index, synthetic_head(), local, synthetic_cover, o);
  const auto before = files_under(d.path / "q");
  // A leaf that cannot be generated (a reader's error) in the third row: pages of the first
  // row are already written into the temporary folder by then.
  auto failing = [](int i, int j) {
    if (j == 2 && i == 1) throw IoError("leaf (1, 2): cannot read its input");
    return synthetic_cover(i, j);
  };
  EXPECT_THROW(quadtree::write_streamed(index, synthetic_head(), local, failing, o), IoError);
  EXPECT_EQ(files_under(d.path / "q"), before);
  // A cover instance that names a tree model is refused, naming the scene.
  auto wrong_model = [](int i, int j) {
    auto c = synthetic_cover(i, j);
    c[0].model = 1;
    return c;
  };
  EXPECT_THROW(quadtree::write_streamed(index, synthetic_head(), local, wrong_model, o), InputError);
  EXPECT_EQ(files_under(d.path / "q"), before);
}
