// dataset::validate_recipe(): the files a recipe names, resolved as the stages resolve them,
// and the export limit, checked before any stage runs (issue 15, defects 7 and 11).
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>

#include "pipeline/core/atomic_file.h"
#include "pipeline/dataset/resolve.h"
#include "pipeline/dataset/validate.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

namespace {

fs::path scratch(const std::string& name) {
  fs::path d = sylva::test::scratch_dir("dv_" + name);
  fs::create_directories(d / "species");
  write_file_atomic(d / "species/oak.yaml", "grammar: {axiom: A}\ndensity: 0.5\n");
  return d;
}

std::string input_errors(const LoadedRecipe& lr, const std::vector<std::string>& stages = {}) {
  try {
    dataset::validate_recipe(lr, stages);
    return "";
  } catch (const InputError& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    return e.what();
  }
}

}  // namespace

TEST(dataset_validate, the_shipped_sky_map_and_a_recipe_without_files_pass) {
  fs::path d = scratch("ok");
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\n");
  const LoadedRecipe lr = load_recipe(d / "r.yaml");
  // render.hdri defaults to hdri/forest.exr: not beside the recipe, so the shipped one.
  EXPECT_EQ(dataset::sky_file(lr).filename(), "forest.exr");
  EXPECT_EQ(input_errors(lr), "");
}

TEST(dataset_validate, missing_and_unreadable_inputs_are_reported_together_at_their_keys) {
  fs::path d = scratch("missing");
  const std::string P = (d / "r.yaml").string();
  const std::string D = d.generic_string();
  write_file_atomic(d / "sky.exr", "this is not an EXR\n");
  write_file_atomic(d / "species/aspen.yaml",
                    "grammar: {axiom: A}\ntextures: {bark: {albedo: maps/bark.png}}\n");
  write_file_atomic(d / "r.yaml",
                    "sylva_recipe: 1\nname: d\n"
                    "render:\n  hdri: sky.exr\n  camera: {mode: file, file: cams/path.yaml}\n"
                    "terrain:\n  ground_cover:\n    models:\n      - {name: rock, path: models/rock.obj}\n"
                    "      - {name: log, path: models/log.obj, density: 0}\n"
                    "materials:\n  files: [{name: grass, albedo: textures/grass.png}]\n"
                    "species:\n  - use: species/aspen.yaml\n");
  const LoadedRecipe lr = load_recipe(d / "r.yaml");
  const std::string m = input_errors(lr);
  const std::string none = ": No such file or directory";
  EXPECT_EQ(m, P + ":4:9: 'render.hdri': 'sky.exr' (" + D +
                   "/sky.exr) is not an image the renderer reads (EXR, Radiance HDR, PNG, JPEG or TIFF)\n" +
                   P + ":5:30: 'render.camera.file': cannot read the camera file 'cams/path.yaml' (resolved "
                   "relative to the recipe: " + D + "/cams/path.yaml)" + none + "\n" +
                   P + ":9:28: 'terrain.ground_cover.models[0].path': cannot read the model file "
                   "'models/rock.obj' (resolved relative to the recipe: " + D + "/models/rock.obj)" + none + "\n" +
                   P + ":12:33: 'materials.files[0].albedo': cannot read the texture file 'textures/grass.png' "
                   "(resolved relative to the recipe: " + D + "/textures/grass.png)" + none + "\n" +
                   (d / "species/aspen.yaml").string() + ":2:27: 'textures.bark.albedo': cannot read the "
                   "texture file 'maps/bark.png' (resolved relative to the species file: " + D +
                   "/species/maps/bark.png)" + none);
  // Only the checks of the stages that run.
  EXPECT_EQ(input_errors(lr, {"lsystem", "mesh", "ecosystem"}), "");
  // A model that is not placed (density 0) is not read, so not checked; a readable camera
  // file still goes through the YAML checks.
  fs::create_directories(d / "cams");
  write_file_atomic(d / "cams/path.yaml", "frames: []\nfps: 30\nfps: 24\n");
  EXPECT_EQ(input_errors(lr, {"render"}).substr(input_errors(lr, {"render"}).find('\n') + 1),
            (d / "cams/path.yaml").string() + ":3:1: duplicate key 'fps' (first at " +
                (d / "cams/path.yaml").string() + ":2:1); a key may appear once in a mapping");
}

// Mode path follows a spline through the same keyframe file when one is given: a missing
// one is refused before anything runs, as in mode file.
TEST(dataset_validate, a_path_camera_file_is_checked_like_a_keyframe_file) {
  fs::path d = scratch("path_camera");
  const std::string P = (d / "r.yaml").string();
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\nrender:\n  camera: {mode: path, file: walk.yaml}\n");
  const LoadedRecipe lr = load_recipe(d / "r.yaml");
  EXPECT_EQ(input_errors(lr, {"render"}),
            P + ":4:30: 'render.camera.file': cannot read the camera file 'walk.yaml' (resolved relative "
                "to the recipe: " + d.generic_string() + "/walk.yaml): No such file or directory");
  // Without a file the camera walks: nothing to read.
  write_file_atomic(d / "walk_free.yaml", "sylva_recipe: 1\nname: d\nrender:\n  camera: {mode: path}\n");
  EXPECT_EQ(input_errors(load_recipe(d / "walk_free.yaml"), {"render"}), "");
}

// colmap and nerf read the previews: refused without them where the writers run, never for
// a renderer run on its own.
TEST(dataset_validate, writers_without_previews_are_refused_only_where_they_run) {
  fs::path d = scratch("previewless");
  const std::string P = (d / "r.yaml").string();
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\nrender:\n  preview: false\n");
  LoadedRecipe lr;
  ASSERT_NO_THROW(lr = load_recipe(d / "r.yaml"));  // what sylva-render loads
  EXPECT_EQ(input_errors(lr, {"render"}), "");
  EXPECT_EQ(input_errors(lr, {"render", "dataset"}),
            P + ":4:12: 'render.preview': dataset.formats lists colmap and nerf, whose images are the "
                "tone-mapped previews: set render.preview: true, or remove colmap and nerf from "
                "dataset.formats");
  write_file_atomic(d / "masks.yaml", "sylva_recipe: 1\nname: d\nrender:\n  preview: false\n"
                                      "dataset:\n  formats: [masks, coco, flow]\n");
  EXPECT_EQ(input_errors(load_recipe(d / "masks.yaml"), {"render", "dataset"}), "");
}

TEST(dataset_validate, a_fifo_input_is_an_io_error_without_blocking) {
  fs::path d = scratch("fifo");
  ASSERT_EQ(mkfifo((d / "sky.exr").c_str(), 0600), 0);
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\nrender: {hdri: sky.exr}\n");
  const LoadedRecipe lr = load_recipe(d / "r.yaml");
  try {
    dataset::validate_recipe(lr);
    FAIL() << "a FIFO sky map was accepted";
  } catch (const IoError& e) {
    EXPECT_EQ(e.code(), ExitCode::kIo);
    EXPECT_EQ(std::string(e.what()), (d / "r.yaml").string() + ":3:16: 'render.hdri': 'sky.exr' (resolved relative to "
                                     "the recipe, then the sky maps shipped in recipes/: " +
                                         d.generic_string() + "/sky.exr) is a FIFO (named pipe), not a regular "
                                         "file (inputs are read from regular files only)");
  }
}

TEST(dataset_validate, the_export_limit_applies_when_the_export_runs) {
  fs::path d = scratch("export");
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\nterrain: {width: 1000}\n");
  const LoadedRecipe lr = load_recipe(d / "r.yaml");
  EXPECT_THROW(dataset::validate_recipe(lr), LimitError);
  EXPECT_THROW(dataset::validate_recipe(lr, {"terrain", "export"}), LimitError);
  EXPECT_NO_THROW(dataset::validate_recipe(lr, {"terrain", "quadtree", "render"}));
}
