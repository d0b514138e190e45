// The sylva-materials executable on small recipes: the set holds the recipe's species with
// section entries and name defaults, every map exists, --threads does not change a byte,
// bad input exits 2 with the recipe location and writes nothing; and the recipe section's
// lock file and includes keep user texture paths pointing at the same files.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/hash.h"
#include "pipeline/materials/image.h"
#include "pipeline/materials/material_set.h"
#include "pipeline/recipe/recipe.h"
#include "tests/support/run_command.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

namespace {

std::string exe() {
  const char* bin = std::getenv("SYLVA_BIN_DIR");
  return (fs::path(bin ? bin : SYLVA_BINARY_DIR "/bin") / "sylva-materials").string();
}

// A fresh folder holding species/oak.yaml and species/elm.yaml (grammars are not read).
fs::path work(const std::string& name) {
  fs::path d = sylva::test::scratch_dir("materials_stage_" + name);
  fs::create_directories(d / "species");
  write_file_atomic(d / "species/oak.yaml", "grammar: {axiom: A}\n");
  write_file_atomic(d / "species/elm.yaml", "grammar: {axiom: A}\n");
  return d;
}

// Runs sylva-materials; returns the exit code, the combined output in `out`.
int run(const std::string& args, std::string* out = nullptr) {
  return sylva::test::run_command(exe() + " " + args + " 2>&1", out);
}

// 16-texel maps everywhere: the test is about the set, not the textures.
const std::string kTiny =
    " --set materials.bark_size=16 --set materials.leaf_width=16 --set materials.leaf_height=16"
    " --set materials.card_size=16 --set materials.ground_size=16 --set materials.twig_size=16";

std::string recipe_text(const std::string& materials_section) {
  return "sylva_recipe: 1\nname: mat\nseed: 3\n" + materials_section +
         "species:\n  - use: species/oak.yaml\n  - use: species/elm.yaml\n";
}

std::map<std::string, std::string> file_hashes(const fs::path& dir) {
  std::map<std::string, std::string> h;
  for (const auto& e : fs::directory_iterator(dir))
    h[e.path().filename().string()] = hash_file(e.path()).hex();
  return h;
}

}  // namespace

TEST(materials_stage, writes_the_recipe_species_and_the_shared_materials) {
  const fs::path d = work("set");
  // oak has an entry (a needle leaf, to tell it from the by-name lobed default); elm has none.
  write_file_atomic(d / "recipe.yaml", recipe_text("materials:\n  species:\n"
                                                   "    - {name: oak, leaf: needle}\n"));
  std::string out;
  ASSERT_EQ(run("--recipe " + (d / "recipe.yaml").string() + kTiny + " --threads 2 -o " +
                    (d / "m2").string(), &out), 0) << out;
  const materials::MaterialSet set = materials::read_material_set(d / "m2/materials.json");
  std::set<std::string> names;
  for (const auto& m : set.materials) names.insert(m.name);
  EXPECT_EQ(names, (std::set<std::string>{"bark_elm", "bark_oak", "fallen_leaf", "fern1", "fern2",
                                          "grass", "leaf_elm", "leaf_oak", "rock", "terrain", "twig"}));
  ASSERT_NE(set.find("leaf_oak"), nullptr);
  EXPECT_EQ(set.find("leaf_oak")->style, "needle");                      // the section's entry
  EXPECT_EQ(set.find("bark_oak")->style, materials::default_bark_style("oak"));  // entry left it empty
  ASSERT_NE(set.find("leaf_elm"), nullptr);
  EXPECT_EQ(set.find("leaf_elm")->style, materials::default_leaf_shape("elm"));  // by name
  size_t maps = 0;
  for (const auto& m : set.materials) {
    EXPECT_EQ(m.width, 16) << m.name;  // --set reached the section
    EXPECT_FALSE(m.maps.empty()) << m.name;
    for (const auto& [kind, file] : m.maps) {
      EXPECT_TRUE(fs::is_regular_file(d / "m2" / file)) << m.name << " " << kind << ": " << file;
      EXPECT_GT(fs::file_size(d / "m2" / file), 0u) << file;
      ++maps;
    }
  }
  // Exactly the named maps and materials.json: nothing else.
  EXPECT_EQ(file_hashes(d / "m2").size(), maps + 1);

  // One thread: byte-identical files.
  ASSERT_EQ(run("--recipe " + (d / "recipe.yaml").string() + kTiny + " --threads 1 -o " +
                    (d / "m1").string(), &out), 0) << out;
  EXPECT_EQ(file_hashes(d / "m1"), file_hashes(d / "m2"));

  // Another seed changes the maps (the stage passes it on).
  ASSERT_EQ(run("--recipe " + (d / "recipe.yaml").string() + kTiny + " --seed 4 -o " +
                    (d / "s4").string(), &out), 0) << out;
  EXPECT_NE(file_hashes(d / "s4")["bark_elm_albedo.png"], file_hashes(d / "m1")["bark_elm_albedo.png"]);

  // A species removed from the recipe: its maps go too, the others stay identical.
  write_file_atomic(d / "recipe.yaml", "sylva_recipe: 1\nname: mat\nseed: 3\n"
                                       "species:\n  - use: species/elm.yaml\n");
  const auto before = file_hashes(d / "m1");
  ASSERT_EQ(run("--recipe " + (d / "recipe.yaml").string() + kTiny + " -o " + (d / "m1").string(), &out), 0)
      << out;
  const auto after = file_hashes(d / "m1");
  for (const auto& [file, hash] : after) {
    EXPECT_EQ(file.find("oak"), std::string::npos) << file;
    if (file != "materials.json") { EXPECT_EQ(before.at(file), hash) << file; }
  }
  EXPECT_TRUE(after.count("bark_elm_albedo.png"));
}

TEST(materials_stage, user_files_resolve_against_the_recipe_and_are_copied) {
  const fs::path d = work("user");
  fs::create_directories(d / "textures");
  write_file_atomic(d / "textures/rock.jpg", "not really a jpeg, copied as is");
  write_file_atomic(d / "recipe.yaml",
                    recipe_text("materials:\n  files:\n    - {name: rock, albedo: textures/rock.jpg}\n"));
  std::string out;
  // Run from another folder: the path is relative to the recipe, not to the working dir.
  ASSERT_EQ(run("--recipe " + (d / "recipe.yaml").string() + kTiny + " -o " + (d / "m").string(), &out), 0)
      << out;
  const materials::MaterialSet set = materials::read_material_set(d / "m/materials.json");
  const materials::MaterialEntry* rock = set.find("rock");
  ASSERT_NE(rock, nullptr);
  EXPECT_EQ(rock->user_maps, std::vector<std::string>{"albedo"});
  EXPECT_EQ(read_file(d / "m" / rock->maps.at("albedo")), "not really a jpeg, copied as is");
  EXPECT_TRUE(fs::is_regular_file(d / "m" / rock->maps.at("normal")));  // still generated
}

TEST(materials_stage, bad_input_exits_2_with_the_recipe_location_and_writes_nothing) {
  const fs::path d = work("bad");
  struct Case {
    const char* file;
    std::string section;
    std::string expect;
  } cases[] = {
      {"unknown.yaml", "materials:\n  bark_sise: 16\n",
       "unknown.yaml:5:3: unknown key 'bark_sise' in 'materials' (did you mean 'bark_size'?)"},
      {"range.yaml", "materials:\n  leaf_width: 2\n", "range.yaml:5:15: 'materials.leaf_width'"},
      {"material.yaml", "materials:\n  files:\n    - name: leaf_oka\n      albedo: a.png\n",
       "material.yaml:6:13: 'materials.files[0].name': unknown material 'leaf_oka' (did you mean "
       "'leaf_oak'?)"},
      {"missing.yaml", "materials:\n  files:\n    - name: leaf_oak\n      albedo: nowhere.png\n",
       "missing.yaml:7:15: 'materials.files[0].albedo': cannot read 'nowhere.png'"},
      {"species.yaml", "materials:\n  species:\n    - {name: eml, bark: smooth}\n",
       "species.yaml:6:14: 'materials.species[0].name': 'eml' is not a species of this recipe (did "
       "you mean 'elm'?)"},
      {"twice.yaml", "materials:\n  species:\n    - name: elm\n    - name: elm\n",
       "twice.yaml:7:13: 'materials.species[1].name': species 'elm' is listed twice"},
  };
  for (const auto& c : cases) {
    write_file_atomic(d / c.file, recipe_text(c.section));
    std::string out;
    const fs::path o = d / (std::string(c.file) + ".out");
    EXPECT_EQ(run("--recipe " + (d / c.file).string() + " -o " + o.string(), &out), 2) << c.file << ": " << out;
    EXPECT_NE(out.find((d / c.expect).string()), std::string::npos) << c.file << ": " << out;
    EXPECT_FALSE(fs::exists(o)) << c.file << ": something was written";
  }
  // A bad --set points at the command line.
  write_file_atomic(d / "ok.yaml", recipe_text(""));
  std::string out;
  EXPECT_EQ(run("--recipe " + (d / "ok.yaml").string() + " --set materials.bark_size=4 -o " +
                    (d / "set.out").string(), &out), 2) << out;
  EXPECT_NE(out.find("--set materials.bark_size=4"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(d / "set.out"));
}

TEST(materials_stage, the_lock_file_and_includes_keep_user_files_pointing_at_the_same_file) {
  const fs::path d = work("lock");
  fs::create_directories(d / "base/textures");
  write_file_atomic(d / "base/textures/bark.png", "png");
  // The included recipe names its file relative to itself.
  write_file_atomic(d / "base/base.yaml",
                    "materials:\n  bark_size: 64\n  files:\n    - {name: bark_oak, albedo: textures/bark.png}\n");
  write_file_atomic(d / "recipe.yaml", "sylva_recipe: 1\nname: lock\ninclude: base/base.yaml\n"
                                       "species:\n  - use: species/oak.yaml\n");
  LoadedRecipe lr = load_recipe(d / "recipe.yaml", {"materials.leaf_width=32"});
  ASSERT_EQ(lr.recipe.materials.files.size(), 1u);
  EXPECT_TRUE(fs::equivalent(lr.dir / lr.recipe.materials.files[0].albedo, d / "base/textures/bark.png"))
      << lr.recipe.materials.files[0].albedo;
  // The lock lives elsewhere: the section comes back whole, the path rebased to the same file.
  const fs::path ds = d / "out/lock";
  fs::create_directories(ds);
  write_file_atomic(ds / "recipe.lock.yaml", lock_yaml(lr.recipe, lr.dir, ds));
  const std::string lock = read_file(ds / "recipe.lock.yaml");
  EXPECT_NE(lock.find("materials:\n  bark_size: 64\n  leaf_width: 32\n"), std::string::npos) << lock;
  LoadedRecipe again = load_recipe(ds / "recipe.lock.yaml");
  EXPECT_EQ(again.recipe.materials.bark_size, 64);
  EXPECT_EQ(again.recipe.materials.leaf_width, 32);
  ASSERT_EQ(again.recipe.materials.files.size(), 1u);
  EXPECT_TRUE(fs::equivalent(again.dir / again.recipe.materials.files[0].albedo,
                             d / "base/textures/bark.png"))
      << again.recipe.materials.files[0].albedo;
  EXPECT_EQ(lock_yaml(again.recipe, again.dir, ds), lock);  // a fixed point
}

// ---- textures named in a species file ------------------------------------------------

namespace {

// A 4×4 albedo PNG of one colour, written as a user would.
void write_albedo_png(const fs::path& file, float red) {
  fs::create_directories(file.parent_path());
  materials::Image img(4, 4, 3, 0.2f);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) img.at(x, y, 0) = red;
  materials::write_png(img, file, materials::Encoding::kSrgb);
}

}  // namespace

TEST(materials_stage, species_file_textures_become_the_species_materials) {
  const fs::path d = work("species_tex");
  // Relative to the species file (species/tex/...); nothing lies at <recipe dir>/tex/.
  write_albedo_png(d / "species/tex/oak_bark.png", 0.9f);
  write_albedo_png(d / "species/tex/oak_leaf.png", 0.1f);
  write_file_atomic(d / "species/oak.yaml",
                    "grammar: {axiom: A}\n"
                    "textures:\n"
                    "  bark: {albedo: tex/oak_bark.png}\n"
                    "  leaf: {albedo: tex/oak_leaf.png}\n");
  write_file_atomic(d / "recipe.yaml", recipe_text(""));
  std::string out;
  ASSERT_EQ(run("--recipe " + (d / "recipe.yaml").string() + kTiny + " -o " + (d / "m").string(), &out), 0)
      << out;
  const materials::MaterialSet set = materials::read_material_set(d / "m/materials.json");
  for (const char* name : {"bark_oak", "leaf_oak"}) {
    const materials::MaterialEntry* m = set.find(name);
    ASSERT_NE(m, nullptr) << name;
    EXPECT_EQ(m->user_maps, std::vector<std::string>{"albedo"}) << name;
    ASSERT_TRUE(m->maps.count("normal")) << name;
    EXPECT_TRUE(fs::is_regular_file(d / "m" / m->maps.at("normal"))) << name;  // still generated
  }
  EXPECT_EQ(read_file(d / "m" / set.find("bark_oak")->maps.at("albedo")),
            read_file(d / "species/tex/oak_bark.png"));
  EXPECT_EQ(read_file(d / "m" / set.find("leaf_oak")->maps.at("albedo")),
            read_file(d / "species/tex/oak_leaf.png"));
  // The other species keeps its generated maps.
  ASSERT_NE(set.find("bark_elm"), nullptr);
  EXPECT_TRUE(set.find("bark_elm")->user_maps.empty());

  // From a lock file in another folder (as the driver runs the stage): the same files.
  LoadedRecipe lr = load_recipe(d / "recipe.yaml");
  const fs::path ds = d / "out/ds";
  fs::create_directories(ds);
  write_file_atomic(ds / "recipe.lock.yaml", lock_yaml(lr.recipe, lr.dir, ds));
  ASSERT_EQ(run("--recipe " + (ds / "recipe.lock.yaml").string() + kTiny + " -o " + (ds / "m").string(),
                &out), 0) << out << read_file(ds / "recipe.lock.yaml");
  EXPECT_EQ(file_hashes(ds / "m"), file_hashes(d / "m"));
}

TEST(materials_stage, the_recipe_files_entry_wins_over_the_species_file_map_by_map) {
  const fs::path d = work("species_prec");
  write_albedo_png(d / "species/tex/bark.png", 0.9f);
  write_albedo_png(d / "species/tex/bark_n.png", 0.5f);
  write_albedo_png(d / "recipe_bark.png", 0.3f);
  write_file_atomic(d / "species/oak.yaml",
                    "grammar: {axiom: A}\n"
                    "textures:\n"
                    "  bark:\n"
                    "    albedo: tex/bark.png\n"
                    "    normal: tex/bark_n.png\n");
  write_file_atomic(d / "recipe.yaml",
                    recipe_text("materials:\n  files:\n    - {name: bark_oak, albedo: recipe_bark.png}\n"));
  std::string out;
  ASSERT_EQ(run("--recipe " + (d / "recipe.yaml").string() + kTiny + " -o " + (d / "m").string(), &out), 0)
      << out;
  const materials::MaterialSet set = materials::read_material_set(d / "m/materials.json");
  const materials::MaterialEntry* bark = set.find("bark_oak");
  ASSERT_NE(bark, nullptr);
  EXPECT_EQ(bark->user_maps, (std::vector<std::string>{"albedo", "normal"}));
  EXPECT_EQ(read_file(d / "m" / bark->maps.at("albedo")), read_file(d / "recipe_bark.png"));  // recipe
  EXPECT_EQ(read_file(d / "m" / bark->maps.at("normal")), read_file(d / "species/tex/bark_n.png"));
  // The unused species map is reported at both keys.
  EXPECT_NE(out.find((d / "species/oak.yaml").string() + ":4:13: 'textures.bark.albedo'"), std::string::npos)
      << out;
  EXPECT_NE(out.find("'materials.files[0].albedo' at " + (d / "recipe.yaml").string() + ":6:"),
            std::string::npos) << out;
}

TEST(materials_stage, bad_species_textures_exit_2_with_the_species_file_location) {
  const fs::path d = work("species_bad");
  struct Case {
    const char* name;
    std::string textures;
    std::string expect;  // after "<d>/species/oak.yaml:"
  } cases[] = {
      {"missing", "textures:\n  bark:\n    albedo: tex/nowhere.png\n",
       "4:13: 'textures.bark.albedo': cannot read 'tex/nowhere.png' (resolved relative to the "
       "species file: " + (d / "species/tex/nowhere.png").string() + ")"},
      {"unknown", "textures:\n  leaf: {albedoo: a.png}\n",
       "3:10: unknown key 'albedoo' in 'textures.leaf' (did you mean 'albedo'?)"},
      {"material", "textures:\n  barc: {albedo: a.png}\n",
       "3:3: unknown key 'barc' in 'textures' (did you mean 'bark'?)"},
  };
  for (const auto& c : cases) {
    write_file_atomic(d / "species/oak.yaml", "grammar: {axiom: A}\n" + c.textures);
    write_file_atomic(d / "recipe.yaml", recipe_text(""));
    std::string out;
    const fs::path o = d / (std::string(c.name) + ".out");
    EXPECT_EQ(run("--recipe " + (d / "recipe.yaml").string() + " -o " + o.string(), &out), 2)
        << c.name << ": " << out;
    EXPECT_NE(out.find((d / "species/oak.yaml").string() + ":" + c.expect), std::string::npos)
        << c.name << ": " << out;
    EXPECT_FALSE(fs::exists(o)) << c.name << ": something was written";
  }
  // Run from a lock file elsewhere (the driver's way), a missing file is still reported at
  // the species file's key, not at the lock's restatement of it.
  write_file_atomic(d / "species/oak.yaml", "grammar: {axiom: A}\n" + cases[0].textures);
  LoadedRecipe lr = load_recipe(d / "recipe.yaml");
  fs::create_directories(d / "ds");
  write_file_atomic(d / "ds/recipe.lock.yaml", lock_yaml(lr.recipe, lr.dir, d / "ds"));
  std::string out;
  EXPECT_EQ(run("--recipe " + (d / "ds/recipe.lock.yaml").string() + " -o " + (d / "ds/m").string(), &out), 2)
      << out;
  // (the species file as the lock names it: ds/../species/oak.yaml)
  EXPECT_NE(out.find("/species/oak.yaml:" + cases[0].expect), std::string::npos) << out;
  EXPECT_EQ(out.find("recipe.lock.yaml:"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(d / "ds/m"));
}
