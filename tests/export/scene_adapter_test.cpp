// The adapter from sylva-quadtree's scene (pipeline/scene) to the export scene.
#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/scene/scene.h"
#include "stages/export/export.h"
#include "stages/export/scene_adapter.h"
#include "stages/export/stage.h"
#include "tests/support/demo_forest.h"
#include "tests/support/scratch_dir.h"

namespace sylva::exporter {
namespace {

namespace fs = std::filesystem;
using test::make_demo_scene;
using test::tiny_demo;

// A depth-1 scene (5 nodes, 4 leaves) with 2 tree LODs, 1 cover model, 6 trees and 10
// cover instances, its files under dir/quadtree (meshes) and dir/materials.
fs::path write_quadtree_dataset(const fs::path& dir) {
  fs::remove_all(dir);
  const ExportScene demo = make_demo_scene(tiny_demo(), dir / "materials");
  fs::create_directories(dir / "quadtree/meshes");
  scene::Scene s;
  s.width = 20;
  s.depth = 1;
  s.models.push_back({scene::ModelKind::kTree, "oak/s2/v0", "oak", 2, 0,
                      {"meshes/oak_lod0.glb", "meshes/oak_lod1.glb"}});
  s.models.push_back({scene::ModelKind::kGroundCover, "grass", "grass", -1, -1, {"meshes/grass.glb"}});
  write_mesh_glb(dir / "quadtree/meshes/oak_lod0.glb", demo.models[0].lods[0]);
  write_mesh_glb(dir / "quadtree/meshes/oak_lod1.glb", demo.models[0].lods[1]);
  write_mesh_glb(dir / "quadtree/meshes/grass.glb", demo.models.back().lods[0]);
  s.nodes.resize(static_cast<size_t>(scene::Scene::node_count(1)));
  for (size_t k = 0; k < s.nodes.size(); ++k) {
    const std::string tile = "meshes/tile" + std::to_string(k) + ".glb";
    write_mesh_glb(dir / "quadtree" / tile, demo.terrain[k % demo.terrain.size()].mesh);
    s.nodes[k].tile = tile;
    s.nodes[k].bounds.extend(glm::dvec3(-10, -3, -10));
    s.nodes[k].bounds.extend(glm::dvec3(10, 3, 10));
  }
  std::vector<scene::Aabb> tb, cb;
  for (uint32_t t = 0; t < 6; ++t) {
    scene::TreeInstance ti;
    ti.plant_id = 100 + t;
    ti.position = {-8.0 + 3.0 * t, 0.5, 4.0 - 1.5 * t};
    ti.scale = 1.1;
    ti.age = 40.0f + static_cast<float>(t);
    ti.height = 10;
    ti.crown_radius = 2;
    s.trees.push_back(ti);
    scene::Aabb b;
    b.extend(ti.position);
    tb.push_back(b);
  }
  for (uint32_t c = 0; c < 10; ++c) {
    scene::CoverInstance ci;
    ci.model = 1;
    ci.id = c;
    ci.position = {-9.0f + 2.0f * static_cast<float>(c), 0.1f, 9.0f - 2.0f * static_cast<float>(c)};
    s.cover.push_back(ci);
    scene::Aabb b;
    b.extend(glm::dvec3(ci.position));
    cb.push_back(b);
  }
  scene::build_index(s, tb, cb);
  scene::write_scene_file(dir / "quadtree/scene.sylvascene", s, scene::SceneFormat::kBinary);

  // materials.json in the material set's format (pipeline/materials/material_set.h).
  nlohmann::json mats = nlohmann::json::array();
  auto entry = [&](const std::string& name, const std::string& kind, const std::string& albedo, bool mask) {
    mats.push_back({{"name", name}, {"kind", kind}, {"style", ""}, {"width", 128}, {"height", 128},
                    {"tileable", !mask}, {"maps", {{"albedo", albedo}}}, {"user_maps", nlohmann::json::array()},
                    {"base_color_factor", {1, 1, 1, 1}}, {"metallic_factor", 0}, {"roughness_factor", 0.9},
                    {"alpha_mode", mask ? "MASK" : "OPAQUE"}, {"alpha_cutoff", 0.5}, {"double_sided", mask},
                    {"specular", 0.04}, {"translucency_factor", 0.1}});
  };
  // the demo's textures (tests/support/demo_forest.h)
  entry("bark_oak", "bark", "bark_albedo.png", false);
  entry("grass", "grass", "grass_albedo.png", true);
  entry("leaf_oak", "leaf", "leaf_albedo.png", true);
  entry("terrain", "terrain", "terrain_albedo.png", false);
  write_file_atomic(dir / "materials/materials.json",
                    nlohmann::json({{"sylva_materials", 1}, {"materials", mats}}).dump(1));
  return dir / "quadtree/scene.sylvascene";
}

TEST(export_adapter, quadtree_scene_to_export_scene) {
  const fs::path dir = sylva::test::scratch_dir("export_adapter");
  const fs::path file = write_quadtree_dataset(dir);
  ASSERT_TRUE(is_quadtree_scene(file));
  RunOptions o;
  o.scene = file;  // materials found at ../materials/materials.json
  const ExportScene e = load_scene(o);
  EXPECT_EQ(e.models.size(), 2u);
  EXPECT_EQ(e.models[0].lods.size(), 2u);
  EXPECT_EQ(e.terrain.size(), 4u);  // leaves only
  EXPECT_EQ(e.plant_count(), 6u);
  EXPECT_EQ(e.instance_count(), 16u);
  std::set<uint32_t> ids;
  for (const InstanceGroup& g : e.groups)
    for (const PlantInfo& p : g.plants) {
      ids.insert(p.plant_id);
      EXPECT_EQ(p.species, "oak");
      EXPECT_EQ(p.growth_stage, 2u);
    }
  EXPECT_EQ(ids.size(), 6u);
  // Generic slots were renamed to the species' materials.
  std::set<std::string> slots;
  for (const MeshPrimitive& p : e.models[0].lods[0].primitives) slots.insert(p.material);
  EXPECT_EQ(slots, (std::set<std::string>{"bark_oak", "leaf_oak"}));
  EXPECT_TRUE(e.materials.at("leaf_oak").alpha_mask);
  // And it exports: every plant once, textures embedded.
  const std::string glb = export_glb(e, ExportParams{});
  EXPECT_GT(glb.size(), 1000u);
  EXPECT_NE(glb.find("leaf_oak"), std::string::npos);
  EXPECT_NE(glb.find("image/png"), std::string::npos);
  o.out = dir / "export/forest.glb";
  EXPECT_EQ(run(o).plants, 6u);
  EXPECT_TRUE(fs::exists(o.out));
}

}  // namespace
}  // namespace sylva::exporter
