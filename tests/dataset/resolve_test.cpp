// The recipe-relative resolver and the recipe's content hash: the same recipe and files give
// the same hash wherever they are, and through the lock file that rebases their paths.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>

#include "pipeline/core/atomic_file.h"
#include "pipeline/dataset/resolve.h"
#include "tests/support/scratch_dir.h"

using namespace sylva;
namespace fs = std::filesystem;

namespace {

const fs::path kRecipes = fs::path(SYLVA_SOURCE_DIR) / "recipes";

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& tag) : path(sylva::test::scratch_dir("resolve-" + tag)) {}
};

// A copy of recipes/ci.yaml with its species files (and a sky map of its own) under `dir`.
fs::path copy_ci(const fs::path& dir) {
  fs::create_directories(dir / "species");
  fs::create_directories(dir / "hdri");
  for (const char* f : {"species/branching.yaml", "species/pine.yaml", "hdri/sunset.exr"})
    fs::copy_file(kRecipes / f, dir / f);
  std::string text = read_file(kRecipes / "ci.yaml");
  text += "\n";
  write_file_atomic(dir / "ci.yaml", text);
  return dir / "ci.yaml";
}

}  // namespace

TEST(dataset_resolve, relative_paths_resolve_beside_the_naming_file_and_skies_fall_back) {
  EXPECT_EQ(dataset::resolve_input("/a/b", "species/oak.yaml", dataset::InputKind::kSpecies),
            fs::path("/a/b/species/oak.yaml"));
  EXPECT_EQ(dataset::resolve_input("/a/b", "/abs/x.png", dataset::InputKind::kTexture),
            fs::path("/abs/x.png"));
  EXPECT_EQ(dataset::resolve_input("", "x.png", dataset::InputKind::kTexture), fs::path("x.png"));
  // a sky map not beside the recipe is the shipped one
  TempDir d("sky");
  fs::path shipped = dataset::resolve_input(d.path, "hdri/forest.exr", dataset::InputKind::kSky);
  EXPECT_TRUE(fs::equivalent(shipped, kRecipes / "hdri/forest.exr")) << shipped;
  // ... but one beside it wins
  fs::create_directories(d.path / "hdri");
  write_file_atomic(d.path / "hdri/forest.exr", "x");
  EXPECT_EQ(dataset::resolve_input(d.path, "hdri/forest.exr", dataset::InputKind::kSky),
            d.path / "hdri/forest.exr");
  // other kinds never fall back
  TempDir e("nosky");
  EXPECT_EQ(dataset::resolve_input(e.path, "hdri/forest.exr", dataset::InputKind::kTexture),
            e.path / "hdri/forest.exr");
}

TEST(dataset_resolve, recipe_hash_depends_on_content_not_on_location) {
  TempDir a("a"), b("b");
  fs::path ra = copy_ci(a.path), rb = copy_ci(b.path / "deeper/and/deeper");
  const std::vector<std::string> sets = {"render.hdri=hdri/sunset.exr"};
  std::string ha = dataset::recipe_hash(load_recipe(ra, sets));
  std::string hb = dataset::recipe_hash(load_recipe(rb, sets));
  EXPECT_EQ(ha.size(), 32u);
  EXPECT_EQ(ha, hb);
  // through the lock file, written into a dataset somewhere else entirely
  LoadedRecipe lr = load_recipe(ra, sets);
  fs::path ds = b.path / "out/ci";
  fs::create_directories(ds);
  write_file_atomic(ds / "recipe.lock.yaml", lock_yaml(lr.recipe, lr.dir, ds));
  EXPECT_EQ(dataset::recipe_hash(load_recipe(ds / "recipe.lock.yaml")), ha);
  // the dataset name is not content
  EXPECT_EQ(dataset::recipe_hash(load_recipe(ra, {"render.hdri=hdri/sunset.exr", "name=other"})), ha);
  // a parameter, a species file's bytes and the sky map's bytes are
  EXPECT_NE(dataset::recipe_hash(load_recipe(ra, {"render.hdri=hdri/sunset.exr", "seed=6"})), ha);
  write_file_atomic(b.path / "deeper/and/deeper/species/pine.yaml",
                    read_file(kRecipes / "species/pine.yaml") + "\n# edited\n");
  EXPECT_NE(dataset::recipe_hash(load_recipe(rb, sets)), ha);
  fs::copy_file(kRecipes / "hdri/forest.exr", a.path / "hdri/sunset.exr", fs::copy_options::overwrite_existing);
  EXPECT_NE(dataset::recipe_hash(load_recipe(ra, sets)), ha);
}
