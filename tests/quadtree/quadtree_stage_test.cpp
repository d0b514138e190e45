// sylva-quadtree's library on synthetic inputs: a terrain folder (heightmap, tiles,
// instance lists), meshes and a plant list written by the test; and on the real terrain
// stage's output with and without stored instance lists (ground cover on demand).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/formats/instance_list.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/terrain/heightfield.h"
#include "pipeline/terrain/quadtree_grid.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/terrain/ground_cover.h"
#include "stages/quadtree/quadtree_stage.h"
#include "tests/quadtree/quadtree_test_util.h"
#include "stages/terrain/terrain_stage.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

namespace {

using quadtree_testing::box_mesh;

struct Fixture {
  fs::path dir;
  Fixture(int depth, const std::string& plants) {
    dir = sylva::test::scratch_dir("qt_" + std::to_string(depth) + "_" + std::to_string(plants.size()));
    fs::create_directories(dir / "species");
    write_file_atomic(dir / "species/oak.yaml", "grammar: {axiom: A}\nmin_iterations: 2\nmax_iterations: 4\nvariants: 2\n");
    write_file_atomic(dir / "recipe.yaml",
                      "sylva_recipe: 1\nname: qt\nterrain: {width: 40, depth: " + std::to_string(depth) +
                          "}\nspecies:\n  - use: species/oak.yaml\n");
    // Heightmap: h = x / 10 on a 2^D·4 + 1 grid.
    int n = (1 << depth) * 4 + 1;
    terrain::Heightfield hf(40, n);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) hf.at(i, j) = static_cast<float>(hf.grid_coord(i) / 10);
    write_heightmap_exr(dir / "terrain/heightmap.exr", hf);
    terrain::QuadtreeGrid grid(40, depth);
    for (int64_t k = 0; k < grid.node_count(); ++k)
      write_mesh_glb(dir / "terrain/tiles" / (grid.key(k).name() + ".glb"),
                     box_mesh({0, 0, 0}, {1, 0, 1}));
    write_file_atomic(dir / "terrain/terrain.json", "{\"tiles\": {\"skirt_depth\": 0.5}}\n");
    write_mesh_glb(dir / "terrain/ground_cover/grass_lod0.glb", box_mesh({-0.5f, 0, -0.5f}, {0.5f, 0.4f, 0.5f}));
    // One grass instance in leaf (0, 0) and two in the last leaf.
    int last = (1 << depth) - 1;
    for (auto [i, j, count] : {std::tuple{0, 0, 1}, std::tuple{last, last, 2}}) {
      InstanceList l;
      l.tile_level = depth, l.tile_i = i, l.tile_j = j;
      l.kinds = {"billboard"};
      l.models = {{0, "grass", {"ground_cover/grass_lod0.glb"}}};
      terrain::Bounds2 b = grid.bounds({depth, i, j});
      for (int c = 0; c < count; ++c) {
        Instance in;
        in.id = static_cast<uint32_t>(i * 10 + c);
        in.position = {float(b.centre_x()), 0.f, float(b.centre_z())};
        in.scale = glm::vec3(2.0f);
        l.instances.push_back(in);
      }
      write_instance_file(dir / "terrain/instances" / (terrain::TileKey{depth, i, j}.name() + ".inst"), l,
                          InstanceFormat::kBinary);
    }
    for (const char* s : {"s0_v0", "s2_v1"})
      for (int lod = 0; lod < 3; ++lod)
        write_mesh_glb(dir / "mesh/oak" / (std::string(s) + "_lod" + std::to_string(lod) + ".glb"),
                       box_mesh({-1, 0, -1}, {1, 8, 1}));
    write_file_atomic(dir / "ecosystem/plants.csv", plants);
  }
  quadtree::Options options() const {
    quadtree::Options o;
    o.recipe = dir / "recipe.yaml";
    o.terrain = dir / "terrain";
    o.plants = dir / "ecosystem/plants.csv";
    o.mesh = dir / "mesh";
    o.out = dir / "quadtree/scene.sylvascene";
    return o;
  }
};

const char* kHeader =
    "# sylva plants.csv 1\n"
    "id,species,x,y,z,age,growth_stage,iterations,variant,scale,yaw,viability,height,"
    "crown_radius,crown_bottom,crown_top,trunk_radius\n";

}  // namespace

TEST(quadtree_stage, assembles_tiles_cover_and_trees) {
  std::string plants = std::string(kHeader) +
                       "3,oak,-15,-1.5,-15,10,0,2,0,1,0,0.5,8,1,1,8,0.1\n"
                       "7,oak,15,1.5,15,150,2,4,1,0.5,1.5707963267948966,0.5,4,0.5,1,4,0.1\n";
  Fixture f(2, plants);
  quadtree::run(f.options());
  scene::Scene s = scene::read_scene_file(f.dir / "quadtree/scene.sylvascene");
  EXPECT_EQ(s.depth, 2);
  EXPECT_EQ(s.nodes.size(), 21u);
  ASSERT_EQ(s.trees.size(), 2u);
  ASSERT_EQ(s.cover.size(), 3u);
  ASSERT_EQ(s.models.size(), 3u);  // grass, oak s0_v0, oak s2_v1
  // Paths are relative to the scene file's folder.
  EXPECT_EQ(s.nodes[0].tile, "../terrain/tiles/L0_0_0.glb");
  for (const auto& m : s.models) {
    EXPECT_EQ(m.lods[0].rfind("../", 0), 0u) << m.lods[0];
    if (m.kind == scene::ModelKind::kTree) { EXPECT_EQ(m.lods.size(), 3u); }
  }
  // The second plant: yaw 90° turns +x into -z; scale 0.5; its 8 m box becomes 4 m.
  const scene::TreeInstance* t7 = nullptr;
  for (const auto& t : s.trees)
    if (t.plant_id == 7) t7 = &t;
  ASSERT_NE(t7, nullptr);
  glm::dvec3 x = t7->rotation * glm::dvec3(1, 0, 0);
  EXPECT_NEAR(x.z, -1, 1e-12);
  EXPECT_DOUBLE_EQ(t7->scale, 0.5);
  EXPECT_EQ(s.models[t7->model].name, "oak/s2_v1");
  // Node bounds: the last leaf holds plant 7 (top at 1.5 + 4) and terrain up to 2 m.
  int64_t leaf = scene::Scene::index(2, 3, 3);
  const auto& b = s.nodes[static_cast<size_t>(leaf)].bounds;
  EXPECT_NEAR(b.max.y, 5.5, 1e-6);
  EXPECT_EQ(s.nodes[static_cast<size_t>(leaf)].tree_count, 1u);
  EXPECT_EQ(s.nodes[static_cast<size_t>(leaf)].cover_count, 2u);
  // Heights: h = x/10 → leaf (0, *) spans x in [-20, -10]: min -2 minus the 0.5 m skirt.
  const auto& b0 = s.nodes[static_cast<size_t>(scene::Scene::index(2, 0, 1))].bounds;
  EXPECT_NEAR(b0.min.y, -2.5, 1e-6);
  EXPECT_NEAR(b0.max.y, -1.0, 1e-6);
  // The root covers everything.
  EXPECT_NEAR(s.nodes[0].bounds.max.y, 6.5, 1e-6);  // plant 3: -1.5 + 8
  EXPECT_NEAR(s.nodes[0].bounds.min.y, -2.5, 1e-6);
}

TEST(quadtree_stage, missing_mesh_and_bad_rows_are_input_errors) {
  {
    Fixture f(1, std::string(kHeader) + "1,oak,0,0,0,1,1,3,0,1,0,0.5,1,1,1,1,0.1\n");
    try {
      quadtree::build(f.options());
      FAIL();
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("missing mesh of oak growth stage 1 variant 0"), std::string::npos) << e.what();
    }
  }
  {
    Fixture f(1, std::string(kHeader) + "1,oak,0,0,0,1,0,2,0,1,0,0.5,1,1,1,1,0.1\n2,oak,x,0,0,1,0,2,0\n");
    try {
      quadtree::build(f.options());
      FAIL();
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("plants.csv:4:"), std::string::npos) << e.what();
    }
  }
}

TEST(quadtree_stage, instance_limit_is_a_limit_error) {
  Fixture f(1, std::string(kHeader) + "1,oak,0,0,0,1,0,2,0,1,0,0.5,1,1,1,1,0.1\n");
  quadtree::Options o = f.options();
  o.sets = {"quadtree.max_instances=2"};
  EXPECT_THROW(quadtree::build(o), LimitError);
  o.sets = {};
  EXPECT_NO_THROW(quadtree::build(o));
}

TEST(quadtree_stage, output_is_deterministic) {
  Fixture f(2, std::string(kHeader) + "1,oak,0,0,0,1,0,2,0,1,0,0.5,1,1,1,1,0.1\n");
  std::string a = scene::encode_scene_binary(quadtree::build(f.options()));
  std::string b = scene::encode_scene_binary(quadtree::build(f.options()));
  EXPECT_EQ(a, b);
}

namespace {

// A real sylva-terrain run (depth 2, four cover types) into <dir>/<name>/terrain.
nlohmann::json run_terrain(const fs::path& dir, const std::string& name, bool store) {
  terrain::TerrainOptions t;
  t.recipe = dir / "recipe.yaml";
  t.out = dir / name / dataset::kTerrainDir;
  t.sets = {std::string("terrain.ground_cover.store_instances=") + (store ? "true" : "false")};
  return terrain::run(t);
}

quadtree::Options scene_options(const fs::path& dir, const std::string& name) {
  quadtree::Options o;
  o.recipe = dir / "recipe.yaml";
  o.terrain = dir / name / dataset::kTerrainDir;
  o.mesh = dir / name / dataset::kMeshDir;
  o.out = dir / name / dataset::scene_path();
  return o;
}

}  // namespace

TEST(quadtree_stage, cover_regenerated_on_demand_equals_the_stored_lists) {
  const fs::path d = sylva::test::scratch_dir("qt_demand");
  write_file_atomic(d / "recipe.yaml",
                    "sylva_recipe: 1\nname: qt\nseed: 7\nterrain:\n  width: 16\n  depth: 2\n"
                    "  tiles: {leaf_vertices: 9}\n  noise: {vertical_scale: 3}\n"
                    "  ground_cover:\n    grass: {density: 0.5}\n    fern1: {density: 0.2}\n"
                    "    fern2: {density: 0.2}\n    fallen_leaves: {density: 0.5}\n");
  const nlohmann::json stored = run_terrain(d, "stored", true);
  const nlohmann::json demand = run_terrain(d, "demand", false);
  // The stage without lists writes none and says so; the counts are the same.
  ASSERT_TRUE(fs::exists(d / "stored/terrain" / dataset::kInstancesDir));
  EXPECT_FALSE(fs::exists(d / "demand/terrain" / dataset::kInstancesDir));
  EXPECT_TRUE(stored["ground_cover"]["instances_stored"].get<bool>());
  EXPECT_FALSE(demand["ground_cover"]["instances_stored"].get<bool>());
  const int64_t n = stored["ground_cover"]["instances"].get<int64_t>();
  EXPECT_EQ(demand["ground_cover"]["instances"].get<int64_t>(), n);
  EXPECT_GT(n, 300);

  // The scene from regenerated cover is the scene from the stored lists, byte for byte
  // (every instance, id, float bit, model pool entry, node bound and count).
  const scene::Scene a = quadtree::build(scene_options(d, "stored"));
  const scene::Scene b = quadtree::build(scene_options(d, "demand"));
  ASSERT_EQ(static_cast<int64_t>(a.cover.size()), n);
  EXPECT_EQ(a.cover, b.cover);
  EXPECT_EQ(scene::encode_scene_binary(a), scene::encode_scene_binary(b));
  // Ids: the scene orders instances by node; sorted they are 2^30, 2^30 + 1, … (no exclusion:
  // every planned id is used exactly once).
  std::vector<uint32_t> ids;
  for (const auto& c : b.cover) ids.push_back(c.id);
  std::sort(ids.begin(), ids.end());
  for (size_t k = 0; k < ids.size(); ++k) ASSERT_EQ(ids[k], terrain::kGroundCoverIdBase + k);

  // A recipe whose terrain section differs from the run's cannot regenerate that run's cover.
  quadtree::Options o = scene_options(d, "demand");
  o.sets = {"terrain.ground_cover.grass.scale=0.9"};
  try {
    quadtree::build(o);
    FAIL() << "accepted a stale terrain folder";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("terrain.json"), std::string::npos) << e.what();
  }
  o.sets = {"seed=8"};
  EXPECT_THROW(quadtree::build(o), InputError);
}
