// The bytes of a shot do not depend on where the dataset is (issue 15, defect 9): the same
// recipe, scene and sky in two datasets at different depths, each naming the sky by its own
// relative path (as a recipe.lock.yaml that the driver rebased), give identical EXR frames,
// previews and cameras.json; and no output holds an absolute path.
#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "render_helpers.h"
#include "tests/support/render_scenes.h"

using namespace render_test;
namespace fs = std::filesystem;

namespace {

void write_text(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

// A dataset folder `dir` with recipe.lock.yaml (the sky at `sky`, relative to it) and the
// trunk test scene; renders frames 1-2 of shot "s" there, from inside the folder.
void render_dataset(const fs::path& dir, const std::string& name, const std::string& sky) {
  sylva::test::write_scene_dataset(sylva::test::trunk_scene(), dir);
  write_text(dir / "recipe.lock.yaml",
             "sylva_recipe: 1\nname: " + name + "\nseed: 4\nrender:\n  hdri: " + sky +
                 "\n  width: 48\n  height: 27\n  quality: low\n  frames: 1-2\n  shot: s\n"
                 "  camera:\n    margin: 2\n    edge_distance: 0\n");
  const std::string cmd = "cd " + dir.string() + " && " + (bin_dir() / "sylva-render").string() +
                          " --recipe recipe.lock.yaml --scene quadtree/scene.sylvascene -o render/s >log.txt 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_bytes(dir / "log.txt");
}

}  // namespace

TEST(render_relocation, the_same_inputs_anywhere_give_the_same_bytes) {
  const fs::path root = fresh_dir("relocation");
  fs::create_directories(root / "skies");
  fs::copy_file(fs::path(SYLVA_SOURCE_DIR) / "recipes/hdri/forest.exr", root / "skies/forest.exr");
  const fs::path a = root / "ref", b = root / "b/c/X";
  render_dataset(a, "ref", "../skies/forest.exr");
  render_dataset(b, "X", "../../../skies/forest.exr");
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(a / "render/s")) names.insert(e.path().filename().string());
  for (const char* f : {"frame.0001.exr", "frame.0002.exr", "frame.0001.png", "cameras.json", "classes.json"})
    EXPECT_TRUE(names.count(f)) << f;
  for (const std::string& f : names) {
    ASSERT_TRUE(fs::exists(b / "render/s" / f)) << f;
    EXPECT_TRUE(read_bytes(a / "render/s" / f) == read_bytes(b / "render/s" / f)) << f << " depends on the dataset's place";
  }
  // no output names a folder of this machine (the datasets', the temp or the source folder)
  for (const fs::path& d : {a, b})
    for (const auto& e : fs::recursive_directory_iterator(d / "render")) {
      if (!e.is_regular_file()) continue;
      const std::string bytes = read_bytes(e.path());
      for (const std::string& abs : {root.string(), fs::temp_directory_path().string() + "/",
                                     std::string(SYLVA_SOURCE_DIR)})
        EXPECT_EQ(bytes.find(abs), std::string::npos) << e.path() << " holds " << abs;
    }
}
