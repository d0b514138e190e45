// `sylva validate/run` on bad recipes (exit code 2, clear locations, nothing written) and
// on every shipped recipe.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>

#include "pipeline/core/atomic_file.h"
#include "pipeline/recipe/recipe.h"
#include "tests/support/run_command.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

namespace {

std::string bin(const std::string& exe) {
  const char* b = std::getenv("SYLVA_BIN_DIR");
  return (fs::path(b ? b : SYLVA_BINARY_DIR "/bin") / exe).string();
}

// Runs a shell command; returns its exit code and combined output.
int shell(const std::string& cmd, std::string* out = nullptr) {
  return sylva::test::run_command(cmd + " 2>&1", out);
}

fs::path work(const std::string& name) {
  fs::path d = sylva::test::scratch_dir("recipes_" + name);
  fs::create_directories(d / "species");
  write_file_atomic(d / "species/oak.yaml", "grammar: {axiom: A}\ndensity: 0.5\n");
  return d;
}

}  // namespace

TEST(e2e_recipes, shipped_recipes_load) {
  for (const char* r : {"default", "ci", "dense", "sparse", "single-species", "single-tree", "large", "path"}) {
    fs::path p = fs::path(SYLVA_SOURCE_DIR) / "recipes" / (std::string(r) + ".yaml");
    LoadedRecipe lr;
    ASSERT_NO_THROW(lr = load_recipe(p)) << r;
    EXPECT_EQ(lr.recipe.name, r);
    EXPECT_FALSE(lr.recipe.species.empty()) << r;
  }
  auto d = load_recipe(fs::path(SYLVA_SOURCE_DIR) / "recipes/default.yaml").recipe;
  EXPECT_DOUBLE_EQ(d.terrain.width, 100);
  EXPECT_EQ(d.terrain.depth, 4);
  auto dense = load_recipe(fs::path(SYLVA_SOURCE_DIR) / "recipes/dense.yaml").recipe;
  EXPECT_EQ(dense.seed, 926441221539677877ull);
  EXPECT_EQ(dense.species.size(), 3u);
  EXPECT_EQ(dense.species[1].params.growth.min_iterations, 11);
  EXPECT_EQ(dense.ecosystem.steps, 0);
  auto tree = load_recipe(fs::path(SYLVA_SOURCE_DIR) / "recipes/single-tree.yaml").recipe;
  EXPECT_EQ(tree.terrain.depth, 0);
  EXPECT_DOUBLE_EQ(tree.terrain.ground_cover.grass.density, 0);
  EXPECT_FALSE(tree.quadtree.frustum_culling);
}

TEST(e2e_recipes, validate_accepts_the_ci_recipe) {
  std::string out;
  int rc = shell(bin("sylva") + " validate " + SYLVA_SOURCE_DIR "/recipes/ci.yaml", &out);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("valid recipe 'ci'"), std::string::npos) << out;
}

TEST(e2e_recipes, bad_recipes_exit_2_with_locations_and_write_nothing) {
  fs::path d = work("bad");
  struct Case {
    const char* file;
    const char* text;
    const char* expect;
  } cases[] = {
      {"unknown.yaml", "sylva_recipe: 1\nname: u\nterrain:\n  widht: 10\n",
       "unknown.yaml:4:3: unknown key 'widht' in 'terrain' (did you mean 'width'?)"},
      {"type.yaml", "sylva_recipe: 1\nname: t\nterrain:\n  depth: deep\n",
       "type.yaml:4:10: 'terrain.depth': expected an integer"},
      {"species.yaml", "sylva_recipe: 1\nname: s\nspecies:\n  - use: species/elm.yaml\n",
       "species.yaml:4:10: 'species[0].use': cannot read species file 'species/elm.yaml'"},
      {"cycle.yaml", "sylva_recipe: 1\nname: c\ninclude: cycle2.yaml\n", "include cycle: "},
  };
  write_file_atomic(d / "cycle2.yaml", "include: cycle.yaml\n");
  for (const auto& c : cases) {
    write_file_atomic(d / c.file, c.text);
    for (const char* cmd : {"validate", "run"}) {
      std::string out;
      int rc = shell("cd " + d.string() + " && " + bin("sylva") + " " + cmd + " " + c.file, &out);
      EXPECT_EQ(rc, 2) << c.file << ": " << out;
      EXPECT_NE(out.find(c.expect), std::string::npos) << c.file << ": " << out;
    }
    EXPECT_FALSE(fs::exists(d / "out")) << c.file << ": something was written";
  }
  std::string out;
  EXPECT_EQ(shell(bin("sylva") + " run " + SYLVA_SOURCE_DIR "/recipes/ci.yaml --only mesher -o " +
                      (d / "o").string(), &out), 2) << out;
  EXPECT_NE(out.find("unknown stage 'mesher' (did you mean 'mesh'?)"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(d / "o"));
}
