// Recipe validation (issue 15): duplicate keys and deep nesting through load_recipe,
// directories and FIFOs named by `use:`/`include:`, names that become dataset paths,
// cross-field checks that the stages used to make, and the limits estimated from the
// recipe. Every expected message is the exact diagnostic, with file:line:col.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>

#include "pipeline/core/atomic_file.h"
#include "pipeline/recipe/estimates.h"
#include "pipeline/recipe/recipe.h"
#include "pipeline/recipe/validate.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

namespace {

fs::path scratch(const std::string& name) {
  fs::path d = sylva::test::scratch_dir("rv_" + name);
  fs::create_directories(d / "species");
  write_file_atomic(d / "species/oak.yaml", "grammar: {axiom: A}\ndensity: 0.5\n");
  return d;
}

// load_recipe()'s InputError message ("" when the recipe loads).
std::string input_errors(const fs::path& recipe, const std::vector<std::string>& sets = {}) {
  try {
    load_recipe(recipe, sets);
    return "";
  } catch (const InputError& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    return e.what();
  }
}

// load_recipe()'s LimitError message ("" when the recipe loads).
std::string limit_error(const fs::path& recipe, const std::vector<std::string>& sets = {}) {
  try {
    load_recipe(recipe, sets);
    return "";
  } catch (const LimitError& e) {
    EXPECT_EQ(e.code(), ExitCode::kLimit);
    return e.what();
  }
}

// The lines of `text` that are exactly `line`.
bool has_line(const std::string& text, const std::string& line) {
  size_t at = 0;
  while (at <= text.size()) {
    size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    if (text.compare(at, end - at, line) == 0) return true;
    at = end + 1;
  }
  return false;
}

size_t lines(const std::string& text) {
  return text.empty() ? 0 : static_cast<size_t>(std::count(text.begin(), text.end(), '\n')) + 1;
}

const std::string kNameRule = " (use letters, digits, '-', '_' and '.', not starting with '.' or '-')";

}  // namespace

// ---- defect 10: duplicate keys ------------------------------------------------------------

TEST(recipe_validation, duplicate_keys_name_both_locations) {
  fs::path d = scratch("dup");
  const std::string P = (d / "r.yaml").string();
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\nseed: 5\nseed: 6\nterrain: {width: 10}\nterrain:\n  depth: 2\n");
  EXPECT_EQ(input_errors(d / "r.yaml"),
            P + ":4:1: duplicate key 'seed' (first at " + P + ":3:1); a key may appear once in a mapping\n" +
                P + ":6:1: duplicate key 'terrain' (first at " + P + ":5:1); a key may appear once in a mapping");
}

TEST(recipe_validation, duplicate_keys_in_species_files_and_includes) {
  fs::path d = scratch("dup_files");
  const std::string S = (d / "species/oak.yaml").string();
  write_file_atomic(d / "species/oak.yaml", "grammar: {axiom: A}\ndensity: 0.5\nmax_age: 3\ndensity: 0.6\n");
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\nspecies:\n  - use: species/oak.yaml\n");
  EXPECT_EQ(input_errors(d / "r.yaml"),
            S + ":4:1: duplicate key 'density' (first at " + S + ":2:1); a key may appear once in a mapping");
  const std::string B = (d / "base.yaml").string();
  write_file_atomic(d / "base.yaml", "lsystem:\n  format: text\n  format: binary\n");
  write_file_atomic(d / "top.yaml", "sylva_recipe: 1\nname: d\ninclude: base.yaml\n");
  EXPECT_EQ(input_errors(d / "top.yaml"),
            B + ":3:3: duplicate key 'format' in 'lsystem' (first at " + B + ":2:3); a key may appear once in a mapping");
}

// ---- defect 4: deep nesting -------------------------------------------------------------

TEST(recipe_validation, deep_nesting_is_an_input_error_not_a_crash) {
  fs::path d = scratch("deep");
  const std::string P = (d / "r.yaml").string();
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\nterrain: " + std::string(100000, '[') +
                                      std::string(100000, ']') + "\n");
  EXPECT_EQ(input_errors(d / "r.yaml"),
            P + ":3:73: YAML nesting deeper than 64 levels (kMaxYamlDepth): mappings and lists nest at most 64 deep");
  std::string nested = "sylva_recipe: 1\nname: d\n";
  for (int i = 0; i < 5000; ++i) nested += std::string(static_cast<size_t>(i), ' ') + "k" + std::to_string(i) + ":\n";
  write_file_atomic(d / "r.yaml", nested);
  EXPECT_EQ(input_errors(d / "r.yaml"),
            P + ":67:65: YAML nesting deeper than 64 levels (kMaxYamlDepth): mappings and lists nest at most 64 deep");
}

// ---- defect 15 (second part) and defect 7: directories and FIFOs --------------------------

TEST(recipe_validation, a_directory_named_by_use_or_include_has_the_recipe_location) {
  fs::path d = scratch("dir");
  const std::string P = (d / "r.yaml").string();
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\nspecies:\n  - use: species/\n");
  EXPECT_EQ(input_errors(d / "r.yaml"), P + ":4:10: 'species[0].use': 'species/' is a directory, not a species file");
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\ntwig_species:\n  - use: species\n");
  EXPECT_EQ(input_errors(d / "r.yaml"), P + ":4:10: 'twig_species[0].use': 'species' is a directory, not a species file");
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\ninclude: species/\n");
  EXPECT_EQ(input_errors(d / "r.yaml"),
            P + ":3:10: 'include': 'species/' (resolved relative to the including file: " +
                (d / "species/").lexically_normal().generic_string() + ") is a directory, not a recipe file");
}

TEST(recipe_validation, a_fifo_named_by_use_include_or_as_the_recipe_is_an_io_error_without_blocking) {
  fs::path d = scratch("fifo");
  const std::string P = (d / "r.yaml").string();
  ASSERT_EQ(mkfifo((d / "fifo.yaml").c_str(), 0600), 0);  // nobody ever writes to it
  auto io_error = [](const fs::path& p) -> std::string {
    try {
      load_recipe(p);
      return "loaded";
    } catch (const IoError& e) {
      EXPECT_EQ(e.code(), ExitCode::kIo);
      return e.what();
    }
  };
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\nspecies:\n  - use: fifo.yaml\n");
  EXPECT_EQ(io_error(d / "r.yaml"),
            P + ":4:10: 'species[0].use': 'fifo.yaml' (resolved relative to the recipe: " +
                (d / "fifo.yaml").string() + ") is a FIFO (named pipe), not a regular file (inputs are read from regular files only)");
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\ninclude: [fifo.yaml]\n");
  EXPECT_EQ(io_error(d / "r.yaml"),
            P + ":3:11: 'include': 'fifo.yaml' (resolved relative to the including file: " +
                (d / "fifo.yaml").generic_string() +
                ") is a FIFO (named pipe), not a regular file (inputs are read from regular files only)");
  EXPECT_EQ(io_error(d / "fifo.yaml"),
            "cannot read '" + (d / "fifo.yaml").string() +
                "': it is a FIFO (named pipe), not a regular file (inputs are read from regular files only)");
}

// ---- defect 6: names that become dataset paths ----------------------------------------------

TEST(recipe_validation, names_that_become_paths_are_single_components) {
  fs::path d = scratch("names");
  const std::string P = (d / "r.yaml").string();
  write_file_atomic(d / "species/pine.yaml", "grammar: {axiom: A}\nname: ../pine\n");
  write_file_atomic(d / "species/-x.yaml", "grammar: {axiom: A}\n");
  write_file_atomic(d / "r.yaml",
                    "sylva_recipe: 1\nname: .hidden\n"
                    "render: {shot: ../../escape}\n"
                    "terrain:\n  ground_cover:\n    models: [{name: ../rock, path: rock.obj}]\n"
                    "species:\n"
                    "  - use: species/oak.yaml\n    name: a/b\n"
                    "  - use: species/pine.yaml\n"
                    "  - use: species/-x.yaml\n"
                    "twig_species:\n  - {use: species/oak.yaml, name: /abs}\n");
  const std::string m = input_errors(d / "r.yaml");
  const std::string S = (d / "species/pine.yaml").string();
  const std::string slash = "contains '/' (it names one folder or file, not a path)";
  EXPECT_TRUE(has_line(m, P + ":2:7: 'name': '.hidden' starts with '.' (hidden or relative name); the "
                              "dataset name becomes the folder out/<name>/" + kNameRule)) << m;
  EXPECT_TRUE(has_line(m, P + ":3:16: 'render.shot': '../../escape' " + slash +
                              "; the shot name becomes the folder render/<shot>/" + kNameRule)) << m;
  EXPECT_TRUE(has_line(m, P + ":6:21: 'terrain.ground_cover.models[0].name': '../rock' " + slash +
                              "; it names the file ground_cover/<name>_lod0.glb" + kNameRule)) << m;
  EXPECT_TRUE(has_line(m, P + ":9:11: 'species[0].name': species name 'a/b' " + slash +
                              "; it becomes the folders lsystem/<name>/ and mesh/<name>/")) << m;
  EXPECT_TRUE(has_line(m, S + ":2:7: 'name': species name '../pine' " + slash +
                              "; it becomes the folders lsystem/<name>/ and mesh/<name>/")) << m;
  EXPECT_TRUE(has_line(m, P + ":11:10: 'species[2].use': the species is named after the file, '-x', which "
                              "starts with '-' (it would read as an option); it becomes the folders "
                              "lsystem/<name>/ and mesh/<name>/: rename the file or give the entry a 'name:'")) << m;
  EXPECT_TRUE(has_line(m, P + ":13:35: 'twig_species[0].name': species name '/abs' " + slash +
                              "; it becomes the folders lsystem/<name>/ and mesh/<name>/")) << m;
  EXPECT_EQ(lines(m), 7u) << m;
}

TEST(recipe_validation, a_set_override_of_a_name_is_reported_at_the_command_line) {
  fs::path d = scratch("set_shot");
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\n");
  EXPECT_EQ(input_errors(d / "r.yaml", {"render.shot=.."}),
            "--set render.shot=..: 'render.shot': '..' is '..'; the shot name becomes the folder "
            "render/<shot>/" + kNameRule);
  EXPECT_EQ(input_errors(d / "r.yaml", {"render.shot=main-2"}), "");
}

// ---- defect 11: checks the stages made, now at validation ------------------------------------

TEST(recipe_validation, cross_field_checks_run_at_load_with_the_recipe_location) {
  fs::path d = scratch("cross");
  const std::string P = (d / "r.yaml").string();
  const std::string S = (d / "species/odd.yaml").string();
  write_file_atomic(d / "species/odd.yaml",
                    "grammar: {axiom: A}\nmin_elevation: 5\nmax_elevation: 1\nedges: 3\nlow_lod_edges: 4\n"
                    "sub_models:\n  - {name: leaf, outline: [0, 0, 1, 0, 0.2, 0.2, 1, 1]}\n");
  write_file_atomic(d / "r.yaml",
                    "sylva_recipe: 1\nname: d\n"
                    "render:\n"
                    "  near: 10\n  far: 5\n"
                    "  frames: 1-x\n"
                    "  sun_direction: [0, 0, 0]\n"
                    "  camera:\n    mode: file\n    height_max: 0.1\n    pitch_min: 20\n    pitch_max: 10\n"
                    "terrain:\n  depth: 2\n  tiles: {vertices: [3, 5]}\n"
                    "  ground_cover:\n    grass: {scale_factor: [2, 1]}\n"
                    "export: {lod_screen_coverage: [0.1, 0.2]}\n"
                    "materials:\n  species: [{name: oka}]\n"
                    "species:\n  - use: species/oak.yaml\n");
  const std::string m = input_errors(d / "r.yaml");
  EXPECT_TRUE(has_line(m, P + ":4:9: 'render.near' (10) must be less than 'render.far' (5)")) << m;
  EXPECT_TRUE(has_line(m, P + ":7:18: 'render.sun_direction' must not be zero")) << m;
  EXPECT_TRUE(has_line(m, P + ":10:17: 'render.camera.height_min' (0.15) must not exceed "
                              "'render.camera.height_max' (0.1)")) << m;
  EXPECT_TRUE(has_line(m, P + ":11:16: 'render.camera.pitch_min' (20) must not exceed "
                              "'render.camera.pitch_max' (10)")) << m;
  EXPECT_TRUE(has_line(m, P + ":9:11: 'render.camera.mode' is 'file' but 'render.camera.file' names no "
                              "camera file; give one (relative to the recipe) or choose the mode random or fixed")) << m;
  EXPECT_TRUE(has_line(m, P + ":6:11: 'render.frames': 'x' is not a frame number in frame spec '1-x' "
                              "(expected e.g. 7, 1-100, 1-100:5 or 1-10,20)")) << m;
  EXPECT_TRUE(has_line(m, P + ":15:21: 'terrain.tiles.vertices': expected 3 entries (levels 0..2), found 2")) << m;
  EXPECT_TRUE(has_line(m, P + ":17:27: 'terrain.ground_cover.grass.scale_factor': expected [min, max] with "
                              "0 < min <= max, found [2, 1]")) << m;
  EXPECT_TRUE(has_line(m, P + ":18:31: 'export.lod_screen_coverage': values must decrease (highest detail "
                              "first), found 0.1 then 0.2")) << m;
  EXPECT_TRUE(has_line(m, P + ":20:20: 'materials.species[0].name': 'oka' is not a species of this recipe "
                              "(did you mean 'oak'?); species: oak")) << m;
  EXPECT_EQ(lines(m), 10u) << m;
  // The species file's own cross-field checks, at the species file.
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\nspecies:\n  - use: species/odd.yaml\n");
  const std::string s = input_errors(d / "r.yaml");
  EXPECT_TRUE(has_line(s, S + ":2:16: species 'odd': min_elevation (5) is above max_elevation (1)")) << s;
  EXPECT_TRUE(has_line(s, S + ":7:27: species 'odd': 'sub_models[0].outline': the outline must be convex "
                              "(it is fan-triangulated)")) << s;
  EXPECT_TRUE(has_line(s, S + ":5:16: species 'odd': 'low_lod_edges' (4) must not exceed 'edges' (3)")) << s;
  EXPECT_EQ(lines(s), 3u) << s;
}

TEST(recipe_validation, a_value_from_an_included_file_is_reported_in_that_file) {
  fs::path d = scratch("include_loc");
  write_file_atomic(d / "base.yaml", "render:\n  camera: {height_min: 2, pitch_max: 5}\n");
  write_file_atomic(d / "top.yaml", "sylva_recipe: 1\nname: t\ninclude: base.yaml\nrender:\n  camera:\n"
                                    "    pitch_min: 10\n    height_max: 1\n");
  const std::string B = (d / "base.yaml").string(), T = (d / "top.yaml").string();
  EXPECT_EQ(input_errors(d / "top.yaml"),
            B + ":2:24: 'render.camera.height_min' (2) must not exceed 'render.camera.height_max' (1)\n" +
                T + ":6:16: 'render.camera.pitch_min' (10) must not exceed 'render.camera.pitch_max' (5)");
}

TEST(recipe_validation, renderer_maxima_are_in_the_parameter_table) {
  fs::path d = scratch("maxima");
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\n");
  EXPECT_EQ(input_errors(d / "r.yaml", {"render.ssao.kernel_size=129", "render.scattering.samples=2000"}),
            "--set render.ssao.kernel_size=129: 'render.ssao.kernel_size': expected a value in [0, 128], found '129'\n"
            "--set render.scattering.samples=2000: 'render.scattering.samples': expected a value in [0, 1024], found '2000'");
  EXPECT_EQ(input_errors(d / "r.yaml", {"render.ssao.kernel_size=128"}), "");
}

TEST(recipe_validation, defaults_of_a_tool_without_recipe_are_validated) {
  EXPECT_EQ(default_recipe("adhoc").recipe.name, "adhoc");
  try {
    default_recipe("adhoc", {"render.camera.mode=file"});
    FAIL() << "camera.mode file without a file was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "--set render.camera.mode=file: 'render.camera.mode' is 'file' but 'render.camera.file' names "
              "no camera file; give one (relative to the recipe) or choose the mode random or fixed");
  }
}

// ---- defect 11: limits estimated from the recipe ----------------------------------------------

TEST(recipe_validation, estimates_follow_the_seed_papers_formula) {
  TerrainParams t;  // width 100: grass 20, ferns 0.2 (n_T = 3), fallen leaves 1, twigs 1
  const auto cover = estimate_ground_cover(t, /*twigs=*/true);
  ASSERT_EQ(cover.size(), 5u);
  EXPECT_EQ(cover[0].name, "grass");
  EXPECT_EQ(cover[0].total, 153333);  // ⌊2.30·20·100²/3⌋
  EXPECT_EQ(cover[1].total, 1533);    // ⌊2.30·0.2·100²/3⌋
  EXPECT_EQ(cover[3].total, 13000);   // 1.30·1·100²
  EXPECT_EQ(cover[4].total, 400);     // 0.04·1·100²
  EXPECT_EQ(total_instances(cover), 153333 + 2 * 1533 + 13000 + 400);
  EXPECT_EQ(estimate_ground_cover(t, false).size(), 4u);  // no twig models, no twigs
  EXPECT_EQ(cover_instance_count(kModelBaseDensity, 1.0, 100, 2), 100.0);
  EcosystemParams e;  // d0 0.02
  EXPECT_EQ(estimate_initial_plants(e, 100, {0.5, 1.0}), (std::vector<int64_t>{50, 100}));
  t.depth = 1;
  t.tiles.leaf_vertices = 3;
  EXPECT_EQ(estimate_tile_vertices(t), (9 + 12) + 4 * (9 + 12));
}

TEST(recipe_validation, limits_are_refused_at_load_naming_the_estimate_and_the_key) {
  fs::path d = scratch("limits");
  const std::string P = (d / "r.yaml").string();
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\nterrain:\n  width: 1000\nspecies:\n  - use: species/oak.yaml\n");
  EXPECT_EQ(limit_error(d / "r.yaml", {"terrain.ground_cover.max_instances=1e6"}),
            P + ":4:10: limit terrain.ground_cover.max_instances (1000000) exceeded: the densities ask for "
                "16939999 ground-cover instances on a terrain of 1000 m (n_I = d0·density·w²/n_T: grass "
                "15333333, fallen_leaf 1300000, fern1 153333, fern2 153333); lower terrain.width or the "
                "densities, or raise it with --set terrain.ground_cover.max_instances=N");
  write_file_atomic(d / "species/oak.yaml", "grammar: {axiom: A}\ndensity: 1000\n");
  EXPECT_EQ(limit_error(d / "r.yaml"),
            P + ":4:10: the initial population would be 20000000 plants (w²·d0·density/n_species on a "
                "terrain of 1000 m: oak 20000000), more than ecosystem.max_plants = 16000000; lower "
                "terrain.width, ecosystem.base_density or the species densities, or raise it with "
                "--set ecosystem.max_plants=N");
  write_file_atomic(d / "species/oak.yaml", "grammar: {axiom: A}\ndensity: 0.5\n");
  EXPECT_EQ(limit_error(d / "r.yaml", {"quadtree.max_instances=1e7"}),
            P + ":4:10: the ground cover alone puts 16939999 instances into the scene (grass 15333333, "
                "fallen_leaf 1300000, fern1 153333, fern2 153333), more than quadtree.max_instances = "
                "10000000; lower terrain.width or the ground-cover densities, or raise it with --set "
                "quadtree.max_instances=N");
  EXPECT_EQ(limit_error(d / "r.yaml", {"terrain.depth=10"}),
            "--set terrain.depth=10: limit terrain.tiles.max_vertices (50000000) exceeded: depth 10 with these "
            "vertex counts makes 6270482985 tile vertices; lower terrain.depth or terrain.tiles.leaf_vertices, "
            "or raise it with --set terrain.tiles.max_vertices=N");
  // Within every limit it loads.
  EXPECT_EQ(limit_error(d / "r.yaml"), "");
}

TEST(recipe_validation, a_square_kilometre_default_recipe_is_refused_for_the_export_before_any_stage) {
  const fs::path recipe = fs::path(SYLVA_SOURCE_DIR) / "recipes/default.yaml";
  // The command: --set terrain.width=1000 --set terrain.depth=6.
  const LoadedRecipe lr = load_recipe(recipe, {"terrain.width=1000", "terrain.depth=6"});
  try {
    check_export_limit(lr);
    FAIL() << "17 M instances passed export.max_instances";
  } catch (const LimitError& e) {
    EXPECT_EQ(std::string(e.what()),
              "--set terrain.width=1000: the ground cover alone puts 16999999 instances into "
              "export/forest.glb on a terrain of 1000 m (grass 15333333, fallen_leaf 1300000, fern1 153333, "
              "fern2 153333, twig 40000, model:rock 20000), more than export.max_instances = 16000000; lower "
              "terrain.width or the ground-cover densities, or raise it with --set export.max_instances=N "
              "(at most 16777216: instance ids are exact in float32 up to 2^24)");
  }
  // The shipped default itself is well inside.
  EXPECT_NO_THROW(check_export_limit(load_recipe(recipe)));
  // A tileset has no global limit: the same square kilometre, and the 100 km² region, pass.
  EXPECT_NO_THROW(check_export_limit(load_recipe(recipe, {"terrain.width=1000", "terrain.depth=6",
                                                          "export.format=3dtiles"})));
  EXPECT_NO_THROW(check_export_limit(load_recipe(fs::path(SYLVA_SOURCE_DIR) / "recipes/region.yaml")));
}

TEST(recipe_validation, iterations_beyond_the_lsystem_limit_are_refused_at_load) {
  fs::path d = scratch("iterations");
  const std::string P = (d / "r.yaml").string();
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: d\nspecies:\n  - use: species/oak.yaml\n"
                                  "    max_iterations: 40\n");
  EXPECT_EQ(limit_error(d / "r.yaml", {"lsystem.max_iterations=30"}),
            P + ":5:21: species 'oak' asks for 40 iterations (max_iterations), more than the limit "
                "lsystem.max_iterations = 30; lower max_iterations or raise it with --set "
                "lsystem.max_iterations=N");
  EXPECT_EQ(limit_error(d / "r.yaml", {"lsystem.max_iterations=40"}), "");
  // a species file's own value is reported in the species file
  write_file_atomic(d / "species/deep.yaml", "grammar: {axiom: A}\nmax_iterations: 50\n");
  write_file_atomic(d / "s.yaml", "sylva_recipe: 1\nname: d\nspecies:\n  - use: species/deep.yaml\n");
  std::string msg = limit_error(d / "s.yaml", {"lsystem.max_iterations=45"});
  EXPECT_EQ(msg.rfind((d / "species/deep.yaml").string() + ": species 'deep' asks for 50 iterations", 0), 0u)
      << msg;
}

// Found by the soak (tests/fuzz/regressions/fuzz_recipe/stray_comma.yaml): yaml-cpp returns
// empty documents forever for a lone ','; the checking pass stops at the second.
TEST(recipe_validation, a_lone_comma_is_a_syntax_error_not_a_hang) {
  fs::path d = scratch("comma");
  write_file_atomic(d / "r.yaml", ",");
  EXPECT_EQ(input_errors(d / "r.yaml"), (d / "r.yaml").string() + ":1:1: YAML syntax error: unexpected character ','");
  write_file_atomic(d / "r.yaml", "sylva_recipe: 1\nname: a\n,\n");
  EXPECT_NE(input_errors(d / "r.yaml"), "");
}
