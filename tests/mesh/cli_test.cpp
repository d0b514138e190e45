// The sylva-mesh executable: outputs of a node, the sizes command, exit codes, nothing
// written on invalid input, identical bytes for --threads 1 and 2.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "mesh_test_util.h"
#include "stages/mesh/mesh_stage.h"

using namespace sylva;
using namespace sylva::mesh::test;

namespace {
std::string mesh_exe() { return (bin_dir() / "sylva-mesh").string(); }
}  // namespace

TEST(mesh_cli, node_outputs_sizes_and_exit_codes) {
  auto dir = scratch("cli");
  auto sp = species_file("aspen").string();
  ModuleString m6 = expand_species("aspen", 6, 1, dir);
  ModuleString m7 = expand_species("aspen", 7, 1, dir);
  auto f6 = dir / "aspen_n6_v1.mods", f7 = dir / "aspen_n7_v1.mods";

  for (int threads : {1, 2}) {
    auto out = dir / ("out" + std::to_string(threads));
    std::string cmd = mesh_exe() + " " + sp + " --modules " + f6.string() +
                      " --growth-stage 0 --variant 1 --seed 5 -q --threads " +
                      std::to_string(threads) + " -o " + out.string();
    ASSERT_EQ(run_command(cmd), 0) << cmd;
  }
  for (int l = 0; l < 3; ++l) {
    std::string name = "s0_v1_lod" + std::to_string(l) + ".glb";
    std::string a = read_file(dir / "out1" / name), b = read_file(dir / "out2" / name);
    EXPECT_EQ(a, b) << name;
    Mesh m = decode_mesh_glb(a, name);
    EXPECT_EQ(m.extras["species"], "aspen");
    EXPECT_EQ(m.extras["growth_stage"], 0);
    EXPECT_EQ(m.extras["variant"], 1);
    EXPECT_EQ(m.extras["lod"], l);
    EXPECT_EQ(m.extras["iterations"], 6);
    EXPECT_EQ(m.extras["vertices"].get<size_t>(), m.vertex_count());
  }
  auto counts = nlohmann::json::parse(read_file(dir / "out1" / "s0_v1.json"));
  EXPECT_EQ(counts["lods"].size(), 3u);
  EXPECT_EQ(counts["lods"][2]["file"], "s0_v1_lod2.glb");

  // sizes: two stages, the second taller.
  auto csv = dir / "sizes.csv";
  ASSERT_EQ(run_command(mesh_exe() + " sizes " + sp + " --modules 0=" + f6.string() + " --modules 1=" +
                        f7.string() + " -q -o " + csv.string()),
            0);
  SizesTable t = read_sizes_csv(csv, "aspen");
  ASSERT_EQ(t.stages.size(), 2u);
  EXPECT_EQ(t.stages[1].iterations, 7);
  EXPECT_GT(t.stages[1].height, t.stages[0].height);

  // Invalid input: exit 2 and nothing written.
  auto bad = dir / "bad.txt";
  write_file_atomic(bad, "F(1)F(1,2)");
  auto out3 = dir / "out3";
  EXPECT_EQ(run_command(mesh_exe() + " " + sp + " --modules " + bad.string() +
                        " --growth-stage 0 --variant 0 -q -o " + out3.string() + " 2>/dev/null"),
            2);
  EXPECT_FALSE(std::filesystem::exists(out3));
  EXPECT_EQ(run_command(mesh_exe() + " " + sp + " --modules " + f6.string() +
                        " --growth-stage 9 --variant 0 -q -o " + out3.string() + " 2>/dev/null"),
            2);
  EXPECT_EQ(run_command(mesh_exe() + " " + sp + " --modules " + (dir / "missing.mods").string() +
                        " --growth-stage 0 --variant 0 -q -o " + out3.string() + " 2>/dev/null"),
            3);
  EXPECT_FALSE(std::filesystem::exists(out3));
}
