// End-to-end tests of the sylva-ecosystem executable: files, exit codes, heightmap,
// byte-identical outputs for --threads 1 and 2.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>

#include <OpenImageIO/imageio.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/text.h"
#include "pipeline/formats/plants_csv.h"
#include "pipeline/formats/sizes_table.h"
#include "pipeline/terrain/heightfield.h"
#include "tests/ecosystem/synthetic_species.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;
using namespace sylva::ecosystem::testing;

namespace {

fs::path work_dir() {
  static const fs::path d = sylva::test::scratch_dir("ecosystem_cli");
  return d;
}

std::string exe() {
  const char* bin = std::getenv("SYLVA_BIN_DIR");
  return (fs::path(bin ? bin : SYLVA_BINARY_DIR "/bin") / "sylva-ecosystem").string();
}

int run(const std::string& args) {
  std::string cmd = exe() + " " + args + " -q --log-level error 2>" +
                    (work_dir() / "stderr.txt").string();
  int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string stderr_text() { return read_file(work_dir() / "stderr.txt"); }

// A recipe with two species files and their sizes tables under mesh/<name>/sizes.csv.
fs::path make_recipe(const std::string& extra = "") {
  fs::path d = work_dir();
  fs::create_directories(d / "species");
  const char* grammar = "grammar:\n  axiom: A\n  rules: []\n";
  write_file_atomic(d / "species/broadleaf.yaml",
                    std::string(grammar) + "min_iterations: 5\nmax_iterations: 9\n");
  write_file_atomic(d / "species/conifer.yaml",
                    std::string(grammar) + "min_iterations: 6\nmax_iterations: 12\n");
  for (const auto& s : {broadleaf(), conifer()}) {
    fs::create_directories(d / "mesh" / s.name);
    write_sizes_csv(d / "mesh" / s.name / "sizes.csv", s.sizes);
  }
  write_file_atomic(d / "recipe.yaml",
                    "sylva_recipe: 1\nname: eco\nseed: 5\nterrain:\n  width: 60\n"
                    "ecosystem:\n  steps: 80\n  map_size: 192\n" + extra +
                    "species:\n  - use: species/broadleaf.yaml\n  - use: species/conifer.yaml\n");
  return d / "recipe.yaml";
}

}  // namespace

TEST(ecosystem_cli, writes_every_output_and_identical_bytes_for_1_and_2_threads) {
  fs::path recipe = make_recipe();
  fs::path d = work_dir();
  for (int t : {1, 2}) {
    fs::path out = d / ("out" + std::to_string(t));
    ASSERT_EQ(run("--recipe " + recipe.string() + " --mesh-dir " + (d / "mesh").string() +
                  " --threads " + std::to_string(t) + " -o " + out.string()),
              0)
        << stderr_text();
    for (const char* f : {"plants.csv", "map.png", "map_initial.png", "stats.json"})
      ASSERT_TRUE(fs::exists(out / f)) << f;
  }
  for (const char* f : {"plants.csv", "map.png", "map_initial.png", "stats.json"})
    EXPECT_EQ(read_file(d / "out1" / f), read_file(d / "out2" / f)) << f;
  // The map is a 192² RGB PNG.
  auto in = OIIO::ImageInput::open((d / "out1/map.png").string());
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().width, 192);
  EXPECT_EQ(in->spec().nchannels, 3);
  in->close();
  std::string csv = read_file(d / "out1/plants.csv");
  EXPECT_EQ(csv.rfind("# sylva plants.csv 1\nid,species,x,y,z,age,growth_stage,iterations,variant,scale,yaw,", 0), 0u);
  // it passes every check of the plant list's reader, for this recipe's species and terrain
  PlantsCheck check;
  check.terrain_width = 60;
  check.species = std::vector<std::string>{"broadleaf", "conifer"};
  std::set<std::string> species;
  for (const PlantRow& p : parse_plants_csv(csv, "plants.csv", check)) species.insert(p.species);
  EXPECT_EQ(species, (std::set<std::string>{"broadleaf", "conifer"}));
  // --seed changes the forest; --set reaches the ecosystem section.
  ASSERT_EQ(run("--recipe " + recipe.string() + " --mesh-dir " + (d / "mesh").string() +
                " --seed 99 --set ecosystem.steps=0 -o " + (d / "out3").string()),
            0)
      << stderr_text();
  EXPECT_NE(read_file(d / "out3/plants.csv"), csv);
  EXPECT_NE(read_file(d / "out3/stats.json").find("\"steps\": 0"), std::string::npos);
}

TEST(ecosystem_cli, invalid_input_exits_2_and_writes_nothing) {
  fs::path recipe = make_recipe();
  fs::path d = work_dir();
  // A misspelt species in --sizes, and no sizes for the other.
  EXPECT_EQ(run("--recipe " + recipe.string() + " --sizes brodleaf=" +
                (d / "mesh/broadleaf/sizes.csv").string() + " -o " + (d / "bad1").string()),
            2);
  EXPECT_NE(stderr_text().find("did you mean 'broadleaf'"), std::string::npos) << stderr_text();
  EXPECT_NE(stderr_text().find("no sizes table for species 'conifer'"), std::string::npos);
  EXPECT_FALSE(fs::exists(d / "bad1"));
  // A sizes table whose growth stages do not match the species' iterations.
  fs::create_directories(d / "badmesh/broadleaf");
  SizesTable t = conifer().sizes;  // 7 stages, broadleaf needs 5
  write_sizes_csv(d / "badmesh/broadleaf/sizes.csv", t);
  EXPECT_EQ(run("--recipe " + recipe.string() + " --mesh-dir " + (d / "mesh").string() +
                " --sizes broadleaf=" + (d / "badmesh/broadleaf/sizes.csv").string() + " -o " +
                (d / "bad2").string()),
            2);
  EXPECT_NE(stderr_text().find("expected 5 growth stages"), std::string::npos) << stderr_text();
  EXPECT_FALSE(fs::exists(d / "bad2"));
  // A bad recipe value, with its location.
  EXPECT_EQ(run("--recipe " + recipe.string() + " --mesh-dir " + (d / "mesh").string() +
                " --set ecosystem.age_threshold=1.5 -o " + (d / "bad3").string()),
            2);
  EXPECT_NE(stderr_text().find("ecosystem.age_threshold"), std::string::npos) << stderr_text();
  // The population limit: exit code 4, named, nothing written.
  EXPECT_EQ(run("--recipe " + recipe.string() + " --mesh-dir " + (d / "mesh").string() +
                " --set ecosystem.max_plants=10 -o " + (d / "bad4").string()),
            4);
  EXPECT_NE(stderr_text().find("ecosystem.max_plants"), std::string::npos) << stderr_text();
  EXPECT_FALSE(fs::exists(d / "bad4/plants.csv"));
}

TEST(ecosystem_cli, heightmap_gives_plant_heights) {
  fs::path recipe = make_recipe();
  fs::path d = work_dir();
  terrain::Heightfield hf(60.0, 61);
  for (int j = 0; j < 61; ++j)
    for (int i = 0; i < 61; ++i)
      hf.at(i, j) = static_cast<float>(0.1 * hf.grid_coord(i) + 2.0 * std::sin(0.1 * hf.grid_coord(j)));
  write_heightmap_exr(d / "heightmap.exr", hf);
  ASSERT_EQ(run("--recipe " + recipe.string() + " --mesh-dir " + (d / "mesh").string() +
                " --heightmap " + (d / "heightmap.exr").string() + " -o " + (d / "hm").string()),
            0)
      << stderr_text();
  terrain::Heightfield back = terrain::read_heightmap_exr(d / "heightmap.exr");
  int checked = 0;
  for (const PlantRow& p : read_plants_csv(d / "hm/plants.csv")) {
    EXPECT_DOUBLE_EQ(p.y, back.height(p.x, p.z));
    ++checked;
  }
  EXPECT_GT(checked, 20);
  // A heightmap of another width is refused.
  EXPECT_EQ(run("--recipe " + recipe.string() + " --mesh-dir " + (d / "mesh").string() +
                " --heightmap " + (d / "heightmap.exr").string() + " --width 80 -o " +
                (d / "hm2").string()),
            2);
  EXPECT_NE(stderr_text().find("terrain.width"), std::string::npos) << stderr_text();
}
