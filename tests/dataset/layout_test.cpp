// The dataset layout: every name as the contract (README "Dataset layout") spells it, and
// the checks on names and paths that must stay inside the dataset.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "pipeline/dataset/layout.h"
#include "tests/support/scratch_dir.h"

using namespace sylva;
namespace fs = std::filesystem;

TEST(dataset_layout, paths_are_the_documented_ones) {
  EXPECT_EQ(dataset::module_string_path("oak", 2, 1), "lsystem/oak/s2_v1.mods");
  EXPECT_EQ(dataset::species_copy_path("oak"), "lsystem/oak/species.yaml");
  EXPECT_EQ(dataset::lod_mesh_path("pine", 10, 0, 2), "mesh/pine/s10_v0_lod2.glb");
  EXPECT_EQ(dataset::lod_mesh_name(3, 4, 1), "s3_v4_lod1.glb");
  EXPECT_EQ(dataset::model_counts_path("oak", 0, 0), "mesh/oak/s0_v0.json");
  EXPECT_EQ(dataset::sizes_path("oak"), "mesh/oak/sizes.csv");
  EXPECT_EQ(dataset::heightmap_path(), "terrain/heightmap.exr");
  EXPECT_EQ(dataset::tile_mesh_name("L2_1_3"), "tiles/L2_1_3.glb");
  EXPECT_EQ(dataset::tile_instances_name("L2_1_3"), "instances/L2_1_3.inst");
  EXPECT_EQ(dataset::cover_mesh_name("grass", 1), "ground_cover/grass_lod1.glb");
  EXPECT_EQ(dataset::plants_path(), "ecosystem/plants.csv");
  EXPECT_EQ(dataset::scene_path(), "quadtree/scene.sylvascene");
  EXPECT_EQ(dataset::material_set_path(), "materials/materials.json");
  EXPECT_EQ(dataset::forest_path(), "export/forest.glb");
  EXPECT_EQ(dataset::frame_exr_path("main", 7), "render/main/frame.0007.exr");
  EXPECT_EQ(dataset::frame_preview_path("main", 12345), "render/main/frame.12345.png");
  EXPECT_EQ(dataset::frame_exr_name(1), "frame.0001.exr");
  EXPECT_EQ(dataset::checkpoint_name(3), "checkpoints/frame.0003.yaml");
  EXPECT_EQ(dataset::cameras_path("main"), "render/main/cameras.json");
  EXPECT_EQ(dataset::manifest_path("render"), "render/_stage.json");
  EXPECT_EQ(dataset::log_path("mesh/oak/s2/v0"), "logs/mesh.oak.s2.v0.log");
  EXPECT_EQ(dataset::report_path(dataset::kDriverReport), "reports/sylva.json");
  EXPECT_EQ(dataset::lock_file_path(), "logs/.lock");
  EXPECT_EQ(dataset::farm_jobs_path(), "farm/jobs.json");
  EXPECT_EQ(dataset::farm_render_script(), "farm/render.sbatch");
  EXPECT_EQ(dataset::export_tile_name(2, 1, 3), "tiles/2/1/3.glb");
  EXPECT_EQ(dataset::material_map_name("bark_oak", "albedo"), "bark_oak_albedo.png");
  EXPECT_EQ(dataset::material_map_name("rock", "normal", ".jpg"), "rock_normal.jpg");
}

TEST(dataset_layout, frame_file_names_parse_back_to_their_frame) {
  for (int f : {1, 7, 999, 1000, 9999, 10000, 1234567}) {
    EXPECT_EQ(dataset::frame_of_file(dataset::frame_exr_name(f)), f);
    EXPECT_EQ(dataset::frame_of_file(dataset::frame_preview_name(f)), f);
  }
  for (const char* other : {"frame.001.exr", "frame.00012.exr", "frame.0000.exr", "frame.0001.tmp-12-0.exr",
                            "frame.0001.exr.bak", "cameras.json", "frame.0001.yaml", "frame.abcd.exr",
                            "xframe.0001.exr", ""})
    EXPECT_EQ(dataset::frame_of_file(other), -1) << other;
}

TEST(dataset_layout, names_that_become_path_components_are_checked) {
  for (const char* ok : {"oak", "pine-tall", "shot_2", "v1.2", "A"})
    EXPECT_EQ(dataset::component_problem(ok), "") << ok;
  struct Case {
    const char* name;
    const char* why;  // a word of the message
  };
  for (const Case& c : {Case{"", "empty"}, Case{"..", "'..'"}, Case{".", "'.'"},
                        Case{"../../escape", "'/'"}, Case{"/etc", "'/'"}, Case{"a/b", "'/'"},
                        Case{"a\\b", "'\\'"}, Case{".hidden", "starts with '.'"},
                        Case{"-rf", "starts with '-'"}, Case{"caf\xC3\xA9", "character"},
                        Case{"a b", "character"}}) {
    std::string why = dataset::component_problem(c.name);
    EXPECT_NE(why.find(c.why), std::string::npos) << "'" << c.name << "': " << why;
  }
  EXPECT_NE(dataset::component_problem(std::string(129, 'a')), "");
  EXPECT_EQ(dataset::component_problem(std::string(128, 'a')), "");
}

TEST(dataset_layout, paths_that_leave_the_dataset_are_detected) {
  fs::path root = sylva::test::scratch_dir("inside");
  fs::create_directories(root / "materials");
  fs::path outside = sylva::test::scratch_dir("outside");
  EXPECT_TRUE(dataset::is_inside(root, "materials/bark.png"));
  EXPECT_TRUE(dataset::is_inside(root, "materials/../materials/x.png"));
  EXPECT_TRUE(dataset::is_inside(root, root / "a/b"));
  EXPECT_TRUE(dataset::is_inside(root, "."));
  EXPECT_FALSE(dataset::is_inside(root, ".."));
  EXPECT_FALSE(dataset::is_inside(root, "../../../etc/passwd"));
  EXPECT_FALSE(dataset::is_inside(root, "materials/../../x"));
  EXPECT_FALSE(dataset::is_inside(root, "/etc/passwd"));
  EXPECT_FALSE(dataset::is_inside(root / "materials", "../recipe.lock.yaml"));
  // a symbolic link inside that points outside does not count as inside
  fs::create_directory_symlink(outside, root / "link");
  EXPECT_FALSE(dataset::is_inside(root, "link/file"));
  // a file that is a link out, and ".." after a link (resolved after the link, as the OS does)
  { std::ofstream(outside / "secret") << "x"; }
  fs::create_symlink(outside / "secret", root / "materials" / "secret.png");
  EXPECT_FALSE(dataset::is_inside(root, "materials/secret.png"));
  EXPECT_FALSE(dataset::is_inside(root, "link/../x"));
  // InsideCheck (one resolution per folder) gives is_inside's answers, in any order and twice
  sylva::InsideCheck inside(root);
  for (int pass = 0; pass < 2; ++pass)
    for (const char* p : {"materials/bark.png", "materials/../materials/x.png", ".", "..",
                          "../../../etc/passwd", "materials/../../x", "/etc/passwd", "link/file",
                          "link/../x", "materials/secret.png", "materials/other.png", "materials",
                          "materials/", "link", "a/b/c"})
      EXPECT_EQ(inside(p), dataset::is_inside(root, p)) << p << " (pass " << pass << ")";
  EXPECT_TRUE(inside(root / "a/b"));
  sylva::InsideCheck in_materials(root / "materials");
  EXPECT_FALSE(in_materials("../recipe.lock.yaml"));
  EXPECT_FALSE(in_materials("secret.png"));
  EXPECT_TRUE(in_materials("bark.png"));
}
