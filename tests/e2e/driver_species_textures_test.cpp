// The driver's materials node and the texture files a species file names (`textures:`):
// they are inputs of the node by content (so editing the picture reruns it), their path
// text is not a parameter, and a recipe and its lock file give the same node.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include "pipeline/core/atomic_file.h"
#include "pipeline/driver/engine.h"
#include "pipeline/driver/pipeline.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

namespace {

fs::path root() {
  static const fs::path r = sylva::test::scratch_dir("species_textures");
  return r;
}

// Stand-in executables: the graph only checks that the programs exist.
fs::path stand_in_bin() {
  fs::path d = root() / "bin";
  fs::create_directories(d);
  for (const auto& s : driver::stage_table()) {
    write_file_atomic(d / s.program, "#!/bin/sh\nexit 0\n");
    fs::permissions(d / s.program, fs::perms::owner_all);
  }
  return d;
}

const driver::Node* materials_node(const std::vector<driver::Node>& nodes) {
  for (const auto& n : nodes)
    if (n.id == "materials") return &n;
  return nullptr;
}

}  // namespace

TEST(e2e_graph, species_file_textures_are_inputs_of_the_materials_node) {
  const fs::path d = root() / "recipe";
  fs::create_directories(d / "species/tex");
  write_file_atomic(d / "species/tex/oak_bark.png", "png");
  write_file_atomic(d / "species/oak.yaml", "grammar: {axiom: A}\n"
                                            "textures:\n  bark: {albedo: tex/oak_bark.png}\n");
  write_file_atomic(d / "species/elm.yaml", "grammar: {axiom: A}\n");
  write_file_atomic(d / "recipe.yaml", "sylva_recipe: 1\nname: t\n"
                                       "species:\n  - use: species/oak.yaml\n  - use: species/elm.yaml\n");
  const LoadedRecipe lr = load_recipe(d / "recipe.yaml");
  const auto nodes = driver::build_graph(lr, d / "out", stand_in_bin(), nullptr);
  const driver::Node* m = materials_node(nodes);
  ASSERT_NE(m, nullptr);
  // Relative to the species file, not to the recipe.
  // An input outside the dataset: named by where the recipe puts it, hashed by content.
  EXPECT_TRUE(m->inputs.empty());
  ASSERT_EQ(m->external_inputs.size(), 1u);
  EXPECT_EQ(m->external_inputs[0].key, "recipe:species.oak.textures.bark.albedo");
  EXPECT_TRUE(fs::equivalent(m->external_inputs[0].file, d / "species/tex/oak_bark.png"))
      << m->external_inputs[0].file;
  // By content: the path text is not a parameter, the map it fills is.
  EXPECT_EQ(m->params.find("oak_bark.png"), std::string::npos) << m->params;
  EXPECT_NE(m->params.find("species.oak.textures.bark.albedo = <input>.png\n"), std::string::npos)
      << m->params;
  // Only the materials node reads the textures: every other node is as without them.
  write_file_atomic(d / "species/plain.yaml", "grammar: {axiom: A}\n");
  write_file_atomic(d / "plain.yaml", "sylva_recipe: 1\nname: t\nspecies:\n"
                                      "  - {use: species/plain.yaml, name: oak}\n  - use: species/elm.yaml\n");
  const LoadedRecipe plain = load_recipe(d / "plain.yaml");
  const auto plain_nodes = driver::build_graph(plain, d / "out", stand_in_bin(), nullptr);
  ASSERT_EQ(plain_nodes.size(), nodes.size());
  for (size_t i = 0; i < nodes.size(); ++i) {
    ASSERT_EQ(plain_nodes[i].id, nodes[i].id);
    if (nodes[i].id == "materials") {
      EXPECT_NE(plain_nodes[i].params, nodes[i].params);
      EXPECT_TRUE(plain_nodes[i].inputs.empty());
      EXPECT_TRUE(plain_nodes[i].external_inputs.empty());
    } else if (nodes[i].stage != "lsystem") {  // (the grammar is read from another file)
      EXPECT_EQ(plain_nodes[i].params, nodes[i].params) << nodes[i].id;
      EXPECT_EQ(plain_nodes[i].inputs, nodes[i].inputs) << nodes[i].id;
    }
  }
  // The lock file, written into the dataset, names the same file and gives the same node.
  const fs::path ds = root() / "elsewhere/out";
  fs::create_directories(ds);
  LoadedRecipe copy = lr;
  const std::string lock_text = lock_yaml(copy.recipe, copy.dir, ds);
  // relocatable: the texture is named relative to the lock, never by an absolute path
  EXPECT_EQ(lock_text.find(root().string()), std::string::npos) << lock_text;
  write_file_atomic(ds / "recipe.lock.yaml", lock_text);
  const LoadedRecipe locked = load_recipe(ds / "recipe.lock.yaml");
  const auto again = driver::build_graph(locked, ds, stand_in_bin(), nullptr);
  const driver::Node* m2 = materials_node(again);
  ASSERT_NE(m2, nullptr);
  EXPECT_EQ(m2->inputs, m->inputs);
  ASSERT_EQ(m2->external_inputs.size(), 1u);
  EXPECT_EQ(m2->external_inputs[0].key, m->external_inputs[0].key);
  EXPECT_TRUE(fs::equivalent(m2->external_inputs[0].file, m->external_inputs[0].file));
  EXPECT_EQ(m2->params, m->params);

  // The engine on that node (its command replaced by a stand-in writing the set): a rerun
  // skips it; new picture content reruns it, naming the texture.
  auto run_node = [&](const std::string& run_id) {
    driver::Node n = *m2;
    n.argv = {"/bin/sh", "-c", "mkdir -p materials && echo set > materials/materials.json"};
    n.threaded = false;
    driver::EngineOptions o;
    o.dataset = ds;
    o.jobs = 1;
    o.run_id = run_id;
    driver::Engine e(o);
    e.add(std::move(n));
    const driver::RunSummary s = e.run();
    EXPECT_EQ(s.nodes.size(), 1u);
    return s.nodes.empty() ? driver::NodeReport{} : s.nodes[0];
  };
  EXPECT_EQ(run_node("r1").outcome, driver::Outcome::kRan);
  EXPECT_EQ(run_node("r2").outcome, driver::Outcome::kSkipped);
  write_file_atomic(d / "species/tex/oak_bark.png", "another png");
  const driver::NodeReport third = run_node("r3");
  EXPECT_EQ(third.outcome, driver::Outcome::kRan);
  EXPECT_NE(third.reason.find("input 'recipe:species.oak.textures.bark.albedo' changed"), std::string::npos)
      << third.reason;
  // The manifest names the texture by its recipe key and content hash, never by its path.
  const std::string manifest = read_file(ds / "materials/_stage.json");
  EXPECT_NE(manifest.find("recipe:species.oak.textures.bark.albedo"), std::string::npos) << manifest;
  EXPECT_EQ(manifest.find(root().string()), std::string::npos) << manifest;
  EXPECT_EQ(manifest.find("oak_bark.png"), std::string::npos) << manifest;
}
