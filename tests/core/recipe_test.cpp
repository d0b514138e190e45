#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pipeline/core/atomic_file.h"
#include "pipeline/recipe/recipe.h"

namespace fs = std::filesystem;
using namespace sylva;

static fs::path write_recipe(const std::string& name, const std::string& text) {
  fs::path d = fs::temp_directory_path() / ("sylva_recipe_" + std::to_string(getpid()));
  fs::create_directories(d);
  write_file_atomic(d / name, text);
  return d / name;
}

TEST(recipe, minimal_recipe_loads) {
  auto r = load_recipe(write_recipe("ok.yaml", "sylva_recipe: 1\nname: test\nseed: 7\n"));
  EXPECT_EQ(r.recipe.name, "test");
  EXPECT_EQ(r.recipe.seed, 7u);
  EXPECT_EQ(r.recipe.lsystem.max_modules, kDefaultMaxModules);
}

TEST(recipe, missing_header_and_name_reported_together) {
  fs::path p = write_recipe("bad.yaml", "seed: 3\nlsystem:\n  max_modlues: 5\n");
  try {
    load_recipe(p);
    FAIL();
  } catch (const InputError& e) {
    ASSERT_EQ(e.diagnostics().size(), 3u) << e.what();
    EXPECT_NE(std::string(e.what()).find("did you mean 'max_modules'"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("sylva_recipe: 1"), std::string::npos);
    EXPECT_EQ(e.diagnostics()[0].loc.line, 3);
  }
}

TEST(recipe, unsupported_version_and_overrides) {
  fs::path p = write_recipe("v2.yaml", "sylva_recipe: 2\nname: x\n");
  EXPECT_THROW(load_recipe(p), InputError);
  auto r = load_recipe(write_recipe("o.yaml", "sylva_recipe: 1\nname: x\n"),
                       {"lsystem.max_modules=1000"});
  EXPECT_EQ(r.recipe.lsystem.max_modules, 1000);
}

TEST(recipe, lock_file_is_a_loadable_recipe) {
  auto r = load_recipe(write_recipe("l.yaml", "sylva_recipe: 1\nname: lock-me\nseed: 99\n"));
  std::string lock = lock_yaml(r.recipe);
  auto back = load_recipe(write_recipe("l.lock.yaml", lock));
  EXPECT_EQ(lock_yaml(back.recipe), lock);
  EXPECT_EQ(back.recipe.seed, 99u);
}
