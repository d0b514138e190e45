#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pipeline/core/atomic_file.h"
#include "pipeline/recipe/recipe.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

static fs::path write_recipe(const std::string& name, const std::string& text) {
  // One folder for the process: a test may write several recipes that name each other.
  static const fs::path d = sylva::test::scratch_dir("recipe");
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

TEST(recipe, species_list_with_overrides_and_lock) {
  fs::path d = sylva::test::scratch_dir("species");
  fs::create_directories(d / "species");
  write_file_atomic(d / "species/oak.yaml",
                    "grammar:\n  axiom: A\n  rules: []\ndensity: 0.5\nmin_iterations: 8\nmax_iterations: 13\n");
  write_file_atomic(d / "r.yaml",
                    "sylva_recipe: 1\nname: s\nspecies:\n  - use: species/oak.yaml\n    density: 0.8\n"
                    "  - {use: species/oak.yaml, name: oak2, max_age: 100}\n");
  auto r = load_recipe(d / "r.yaml");
  ASSERT_EQ(r.recipe.species.size(), 2u);
  EXPECT_EQ(r.recipe.species[0].name, "oak");
  EXPECT_DOUBLE_EQ(r.recipe.species[0].params.ecology.density, 0.8);
  EXPECT_EQ(r.recipe.species[0].params.growth.min_iterations, 8);
  EXPECT_EQ(r.recipe.species[1].name, "oak2");
  EXPECT_EQ(r.recipe.species[1].params.ecology.max_age, 100);
  EXPECT_DOUBLE_EQ(r.recipe.species[1].params.ecology.density, 0.5);
  // The lock lives elsewhere: `use` is rewritten relative to it and the lock reloads.
  fs::create_directories(d / "out/s");
  std::string lock = lock_yaml(r.recipe, r.dir, d / "out/s");
  EXPECT_NE(lock.find("use: \"../../species/oak.yaml\""), std::string::npos) << lock;
  write_file_atomic(d / "out/s/recipe.lock.yaml", lock);
  auto back = load_recipe(d / "out/s/recipe.lock.yaml");
  ASSERT_EQ(back.recipe.species.size(), 2u);
  EXPECT_DOUBLE_EQ(back.recipe.species[0].params.ecology.density, 0.8);
}

TEST(recipe, species_errors_point_at_the_recipe) {
  fs::path d = sylva::test::scratch_dir("species_bad");
  fs::create_directories(d / "species");
  write_file_atomic(d / "species/oak.yaml", "grammar: {axiom: A}\ndensity: 0.5\n");
  write_file_atomic(d / "r.yaml",
                    "sylva_recipe: 1\nname: s\nspecies:\n  - use: species/nope.yaml\n"
                    "  - use: species/oak.yaml\n    denisty: 2\n  - use: species/oak.yaml\n");
  try {
    load_recipe(d / "r.yaml");
    FAIL();
  } catch (const InputError& e) {
    std::string m = e.what();
    ASSERT_EQ(e.diagnostics().size(), 3u) << m;
    EXPECT_NE(m.find("r.yaml:4:10: 'species[0].use': cannot read species file 'species/nope.yaml'"),
              std::string::npos) << m;
    EXPECT_NE(m.find("r.yaml:6:5: unknown key 'denisty' in 'species[1]' (did you mean 'density'?)"),
              std::string::npos) << m;
    EXPECT_NE(m.find("used twice"), std::string::npos) << m;
  }
}

// ---- includes -----------------------------------------------------------------------

static fs::path include_dir(const std::string& name) {
  fs::path d = sylva::test::scratch_dir("include_" + name);
  fs::create_directories(d / "species");
  fs::create_directories(d / "base");
  write_file_atomic(d / "species/oak.yaml", "grammar: {axiom: A}\ndensity: 0.5\n");
  return d;
}

TEST(recipe, includes_merge_maps_and_replace_lists) {
  fs::path d = include_dir("merge");
  // The base lives in another folder: its species path is relative to it.
  write_file_atomic(d / "base/base.yaml",
                    "sylva_recipe: 1\nname: base\nseed: 3\nlsystem: {max_modules: 77, format: text}\n"
                    "species:\n  - use: ../species/oak.yaml\n    density: 0.9\n");
  write_file_atomic(d / "top.yaml", "sylva_recipe: 1\ninclude: base/base.yaml\nname: top\n"
                                    "lsystem: {max_modules: 99}\n");
  auto r = load_recipe(d / "top.yaml");
  EXPECT_EQ(r.recipe.name, "top");
  EXPECT_EQ(r.recipe.seed, 3u);
  EXPECT_EQ(r.recipe.lsystem.max_modules, 99);
  EXPECT_EQ(r.recipe.lsystem.format, "text");  // merged, not replaced
  ASSERT_EQ(r.recipe.species.size(), 1u);
  EXPECT_DOUBLE_EQ(r.recipe.species[0].params.ecology.density, 0.9);
  // A list given by the including file replaces the included one.
  write_file_atomic(d / "top2.yaml", "include: [base/base.yaml]\nname: top2\nspecies:\n"
                                     "  - {use: species/oak.yaml, name: a}\n  - {use: species/oak.yaml, name: b}\n");
  auto r2 = load_recipe(d / "top2.yaml", {"seed=8"});
  ASSERT_EQ(r2.recipe.species.size(), 2u);
  EXPECT_DOUBLE_EQ(r2.recipe.species[0].params.ecology.density, 0.5);
  EXPECT_EQ(r2.recipe.seed, 8u);
  // The lock file is self-contained (no include) and reloads to the same recipe.
  std::string lock = lock_yaml(r.recipe, r.dir, d);
  EXPECT_EQ(lock.find("include"), std::string::npos);
  write_file_atomic(d / "top.lock.yaml", lock);
  auto back = load_recipe(d / "top.lock.yaml");
  EXPECT_EQ(lock_yaml(back.recipe, d, d), lock);
}

TEST(recipe, texture_overrides_of_an_included_species_entry_resolve_against_the_included_file) {
  fs::path d = include_dir("textures");
  // Relative to the species file when the species file names them ...
  write_file_atomic(d / "species/aspen.yaml",
                    "grammar: {axiom: A}\ndensity: 0.5\ntextures: {leaf: {albedo: tex/leaf.png}}\n");
  // ... and to the included recipe when its species entry overrides them.
  write_file_atomic(d / "base/base.yaml",
                    "sylva_recipe: 1\nname: base\nspecies:\n  - use: ../species/aspen.yaml\n"
                    "    textures: {bark: {albedo: maps/bark.png}}\n");
  write_file_atomic(d / "top.yaml", "sylva_recipe: 1\ninclude: base/base.yaml\nname: top\n");
  auto r = load_recipe(d / "top.yaml");
  ASSERT_EQ(r.recipe.species.size(), 1u);
  const auto& t = r.recipe.species[0].params.textures;
  EXPECT_EQ(fs::path(t.bark.albedo), (d / "base/maps/bark.png").lexically_normal());
  EXPECT_EQ(fs::path(t.leaf.albedo), (d / "species/tex/leaf.png").lexically_normal());
  // The lock names both relative to itself and reloads to the same files.
  std::string lock = lock_yaml(r.recipe, r.dir, d / "base");
  EXPECT_EQ(lock.find(d.string()), std::string::npos) << lock;
  write_file_atomic(d / "base/top.lock.yaml", lock);
  auto back = load_recipe(d / "base/top.lock.yaml");
  ASSERT_EQ(back.recipe.species.size(), 1u);
  EXPECT_EQ(back.recipe.species[0].params.textures.bark.albedo, t.bark.albedo);
  EXPECT_EQ(back.recipe.species[0].params.textures.leaf.albedo, t.leaf.albedo);
}

TEST(recipe, textures_of_a_twig_species_are_an_error_naming_the_shared_twig_material) {
  fs::path d = include_dir("twig_textures");
  write_file_atomic(d / "species/twig.yaml",
                    "grammar: {axiom: A}\ntextures:\n  bark: {albedo: tex/twig.png}\n");
  write_file_atomic(d / "top.yaml", "sylva_recipe: 1\nname: top\ntwig_species:\n"
                                    "  - use: species/twig.yaml\n"
                                    "    textures: {leaf: {albedo: maps/l.png}}\n");
  try {
    load_recipe(d / "top.yaml");
    FAIL() << "a twig species' textures were accepted";
  } catch (const InputError& e) {
    std::string m = e.what();
    ASSERT_EQ(e.diagnostics().size(), 2u) << m;
    EXPECT_NE(m.find("twig.yaml:3:18: twig species 'twig': 'textures.bark.albedo' is not used"),
              std::string::npos) << m;
    // The suggested path is relative to the recipe, not to the species file.
    EXPECT_NE(m.find("{files: [{name: twig, albedo: species/tex/twig.png}]}"), std::string::npos) << m;
    EXPECT_NE(m.find("top.yaml:5:31: twig species 'twig': 'textures.leaf.albedo'"),
              std::string::npos) << m;
  }
  // Without textures the same twig species loads.
  write_file_atomic(d / "species/twig.yaml", "grammar: {axiom: A}\n");
  write_file_atomic(d / "top.yaml", "sylva_recipe: 1\nname: top\ntwig_species:\n  - use: species/twig.yaml\n");
  EXPECT_EQ(load_recipe(d / "top.yaml").recipe.twig_species.size(), 1u);
}

TEST(recipe, include_errors_name_the_included_file) {
  fs::path d = include_dir("errors");
  write_file_atomic(d / "base/base.yaml", "lsystem:\n  max_modlues: 5\n");
  write_file_atomic(d / "top.yaml", "sylva_recipe: 1\nname: t\ninclude:\n  - base/base.yaml\n  - nope.yaml\n");
  try {
    load_recipe(d / "top.yaml");
    FAIL();
  } catch (const InputError& e) {
    std::string m = e.what();
    ASSERT_EQ(e.diagnostics().size(), 2u) << m;
    EXPECT_NE(m.find("base.yaml:2:3: unknown key 'max_modlues'"), std::string::npos) << m;
    EXPECT_NE(m.find("top.yaml:5:5: cannot read included recipe 'nope.yaml'"), std::string::npos) << m;
  }
}

TEST(recipe, include_cycles_are_listed) {
  fs::path d = include_dir("cycle");
  write_file_atomic(d / "a.yaml", "sylva_recipe: 1\nname: a\ninclude: b.yaml\n");
  write_file_atomic(d / "b.yaml", "include: [c.yaml]\n");
  write_file_atomic(d / "c.yaml", "include: a.yaml\n");
  try {
    load_recipe(d / "a.yaml");
    FAIL();
  } catch (const InputError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("c.yaml:1:10: include cycle: "), std::string::npos) << m;
    EXPECT_NE(m.find("a.yaml -> "), std::string::npos) << m;
    EXPECT_NE(m.find("b.yaml -> "), std::string::npos) << m;
    EXPECT_NE(m.find("c.yaml -> "), std::string::npos) << m;
  }
}
