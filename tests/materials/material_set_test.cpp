#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include <unistd.h>

#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "pipeline/core/params.h"
#include "pipeline/materials/material_set.h"
#include "pipeline/materials/textures.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva::materials;

namespace {

// A path that does not exist yet: the tests check which calls create their folder.
fs::path temp_dir(const std::string& name) {
  static const fs::path parent = sylva::test::scratch_dir("materials");
  fs::path p = parent / name;
  fs::remove_all(p);
  return p;
}

sylva::MaterialParams small_params() {
  sylva::MaterialParams p;
  p.bark_size = 32, p.leaf_width = 32, p.leaf_height = 64, p.card_size = 32;
  p.ground_size = 32, p.twig_size = 16;
  for (const char* s : {"aspen", "oak", "pine"}) {
    sylva::MaterialSpeciesParams sp;
    sp.name = s;
    p.species.push_back(sp);
  }
  return p;
}

std::map<std::string, std::string> file_hashes(const fs::path& dir) {
  std::map<std::string, std::string> h;
  for (const auto& e : fs::directory_iterator(dir))
    h[e.path().filename().string()] = sylva::hash_file(e.path()).hex();
  return h;
}

}  // namespace

TEST(materials_set, generates_every_material_and_reads_back) {
  const fs::path dir = temp_dir("set");
  const MaterialSet set = generate_material_set(small_params(), 7, dir);
  const std::vector<std::string> expected = {"bark_aspen", "bark_oak", "bark_pine", "fallen_leaf",
                                             "fern1", "fern2", "grass", "leaf_aspen", "leaf_oak",
                                             "leaf_pine", "rock", "terrain", "twig"};
  ASSERT_EQ(set.materials.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) EXPECT_EQ(set.materials[i].name, expected[i]);
  const MaterialEntry* oak = set.find("bark_oak");
  ASSERT_NE(oak, nullptr);
  EXPECT_EQ(oak->style, "furrowed");
  EXPECT_TRUE(oak->tileable);
  EXPECT_EQ(set.find("bark_pine")->style, "plated");
  EXPECT_EQ(set.find("bark_aspen")->style, "smooth");
  const MaterialEntry* leaf = set.find("leaf_oak");
  EXPECT_EQ(leaf->style, "lobed");
  EXPECT_EQ(leaf->alpha_mode, "MASK");
  EXPECT_TRUE(leaf->double_sided);
  for (const char* k : {"albedo", "normal", "roughness", "translucency", "thickness", "hl2"})
    EXPECT_TRUE(leaf->maps.count(k)) << k;
  EXPECT_EQ(set.find("fallen_leaf")->maps.count("hl2"), 0u);
  for (const MaterialEntry& e : set.materials)
    for (const auto& [kind, file] : e.maps) {
      ASSERT_TRUE(fs::exists(dir / file)) << file;
      const Image img = read_image(dir / file);
      EXPECT_EQ(img.width, e.width);
      EXPECT_EQ(img.height, e.height);
    }
  // An RGBA leaf albedo whose alpha is the outline.
  const Image albedo = read_image(dir / leaf->maps.at("albedo"));
  EXPECT_EQ(albedo.channels, 4);
  EXPECT_EQ(albedo.at(0, 0, 3), 0.0f);
  // materials.json round-trips.
  const MaterialSet back = read_material_set(dir / kMaterialSetFile);
  EXPECT_EQ(material_set_json(back), material_set_json(set));
  EXPECT_EQ(sylva::read_file(dir / kMaterialSetFile), material_set_json(set));
  // No temporaries left behind.
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos);
}

TEST(materials_set, byte_identical_for_one_and_two_threads) {
  const fs::path a = temp_dir("t1"), b = temp_dir("t2");
  {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
    generate_material_set(small_params(), 3, a);
  }
  {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 2);
    generate_material_set(small_params(), 3, b);
  }
  const auto ha = file_hashes(a), hb = file_hashes(b);
  EXPECT_GT(ha.size(), 40u);
  EXPECT_EQ(ha, hb);
  const fs::path c = temp_dir("t3");
  generate_material_set(small_params(), 4, c);
  EXPECT_NE(file_hashes(c).at("bark_oak_albedo.png"), ha.at("bark_oak_albedo.png"));
}

TEST(materials_set, user_files_replace_generated_maps) {
  const fs::path user = temp_dir("user");
  fs::create_directories(user);
  Image mine(8, 8, 3, 0.5f);
  write_png(mine, user / "my_oak.png", Encoding::kSrgb);
  sylva::MaterialParams p = small_params();
  sylva::MaterialFiles f;
  f.name = "bark_oak";
  f.albedo = "my_oak.png";  // relative to the user directory
  p.files.push_back(f);
  const fs::path dir = temp_dir("userset");
  const MaterialSet set = generate_material_set(p, 1, dir, user);
  const MaterialEntry* oak = set.find("bark_oak");
  EXPECT_EQ(oak->maps.at("albedo"), "bark_oak_albedo.png");
  EXPECT_EQ(oak->user_maps, std::vector<std::string>{"albedo"});
  EXPECT_EQ(sylva::read_file(dir / "bark_oak_albedo.png"), sylva::read_file(user / "my_oak.png"));
  EXPECT_TRUE(fs::exists(dir / "bark_oak_normal.png"));  // the rest is still generated

  // An unknown material name is an input error and nothing is written.
  p.files[0].name = "bark_elm";
  const fs::path none = temp_dir("none");
  EXPECT_THROW(generate_material_set(p, 1, none, user), sylva::InputError);
  EXPECT_FALSE(fs::exists(none));
  // A missing user file is an I/O error.
  p.files[0].name = "bark_oak";
  p.files[0].albedo = "missing.png";
  const fs::path missing = temp_dir("missing");
  EXPECT_THROW(generate_material_set(p, 1, missing, user), sylva::IoError);
  EXPECT_FALSE(fs::exists(missing));  // checked before anything is written
}

TEST(materials_set, params_read_from_yaml_with_checks) {
  const YAML::Node ok = YAML::Load(
      "bark_size: 64\nspecies:\n  - {name: birch, bark: smooth, leaf: ovate}\n"
      "files:\n  - {name: grass, albedo: grass.png}\n");
  const auto p = sylva::params::read<sylva::MaterialParams>("r.yaml", ok, "materials");
  EXPECT_EQ(p.bark_size, 64);
  ASSERT_EQ(p.species.size(), 1u);
  EXPECT_EQ(p.species[0].bark, "smooth");
  EXPECT_EQ(p.files[0].albedo, "grass.png");
  const YAML::Node bad = YAML::Load("species:\n  - {name: birch, bark: scaly}\n");
  try {
    sylva::params::read<sylva::MaterialParams>("r.yaml", bad, "materials");
    FAIL() << "expected an InputError";
  } catch (const sylva::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("r.yaml:2"), std::string::npos) << e.what();
  }
}

TEST(materials_set, rejects_malformed_json_and_unknown_versions) {
  const fs::path dir = temp_dir("json");
  fs::create_directories(dir);
  sylva::write_file_atomic(dir / "a.json", "{\"sylva_materials\": 2, \"materials\": []}");
  EXPECT_THROW(read_material_set(dir / "a.json"), sylva::InputError);
  sylva::write_file_atomic(dir / "b.json", "{\"sylva_materials\": 1, \"materials\": [{}]}");
  EXPECT_THROW(read_material_set(dir / "b.json"), sylva::InputError);
  sylva::write_file_atomic(dir / "c.json", "{not json");
  EXPECT_THROW(read_material_set(dir / "c.json"), sylva::InputError);
  EXPECT_THROW(read_material_set(dir / "missing.json"), sylva::IoError);
  // a number beyond double is invalid input, not nlohmann's out_of_range escaping (soak)
  sylva::write_file_atomic(dir / "d.json", "{\"sylva_materials\": 1, \"materials\": [], \"x\": 1e500}");
  EXPECT_THROW(read_material_set(dir / "d.json"), sylva::InputError);
  // integers that are not: 1e300 was converted to int (UBSan, soak), 2.5 truncated, and
  // sizes outside 1..kMaxMapSide; the regression files of the soak name them
  const fs::path regressions = fs::path(SYLVA_SOURCE_DIR) / "tests/fuzz/regressions/fuzz_materials";
  for (const char* f : {"version_1e300.json", "width_1e300.json"}) {
    fs::copy_file(regressions / f, dir / f);
    try {
      read_material_set(dir / f);
      ADD_FAILURE() << f << " accepted";
    } catch (const sylva::InputError& e) {
      EXPECT_NE(std::string(e.what()).find("not an integer in"), std::string::npos) << e.what();
    }
  }
  for (const char* v : {"2.5", "0", "-3", "65537", "true"}) {
    std::string text = sylva::read_file(regressions / "width_1e300.json");
    text.replace(text.find("1e300"), 5, v);
    sylva::write_file_atomic(dir / "w.json", text);
    EXPECT_THROW(read_material_set(dir / "w.json"), sylva::InputError) << v;
  }
}

// Files a dataset names stay inside it (issue 15, defect 6): a map path that is absolute,
// climbs out of the folder of materials.json, or is a link leading out of it is invalid
// input naming materials.json and the entry; maps in subfolders are fine.
TEST(materials_set, map_paths_outside_the_set_folder_are_refused) {
  const fs::path dir = temp_dir("escape");
  const fs::path set_dir = dir / "dataset/materials";
  const MaterialSet set = generate_material_set(small_params(), 7, set_dir);
  const std::string good = sylva::read_file(set_dir / kMaterialSetFile);
  fs::create_directories(dir / "outside");
  sylva::write_file_atomic(dir / "outside/secret.png", "not yours");
  fs::create_symlink(dir / "outside/secret.png", set_dir / "link.png");
  fs::create_directories(set_dir / "sub");
  fs::copy_file(set_dir / "bark_oak_albedo.png", set_dir / "sub/bark.png");
  auto with_albedo = [&](const std::string& path) {
    std::string text = good;
    const std::string from = "\"bark_oak_albedo.png\"";
    text.replace(text.find(from), from.size(), nlohmann::json(path).dump());
    sylva::write_file_atomic(set_dir / kMaterialSetFile, text);
  };
  for (const std::string& evil : std::vector<std::string>{"../../../etc/passwd", "/etc/passwd", "../materials.json",
                                                          "sub/../../outside/secret.png", "link.png",
                                                          (dir / "outside/secret.png").string(), ""}) {
    with_albedo(evil);
    try {
      read_material_set(set_dir / kMaterialSetFile);
      ADD_FAILURE() << "'" << evil << "' was accepted";
    } catch (const sylva::InputError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("materials.json"), std::string::npos) << m;
      EXPECT_NE(m.find("'bark_oak'"), std::string::npos) << "the entry is named: " << m;
      EXPECT_NE(m.find("albedo"), std::string::npos) << m;
    }
  }
  with_albedo("sub/bark.png");
  EXPECT_EQ(read_material_set(set_dir / kMaterialSetFile).find("bark_oak")->maps.at("albedo"), "sub/bark.png");
}
