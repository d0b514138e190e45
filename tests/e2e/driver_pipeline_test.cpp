// `sylva run` on recipes/ci.yaml with the real stage executables: incremental reruns
// asserted from the manifests, SIGKILL at several points then resume, thread/job counts
// that do not change a byte, failure isolation, status.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <set>
#include <thread>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/hash.h"
#include "pipeline/driver/engine.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/driver/pipeline.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

namespace {

fs::path bin_dir() {
  const char* b = std::getenv("SYLVA_BIN_DIR");
  return b ? fs::path(b) : fs::path(SYLVA_BINARY_DIR "/bin");
}

const fs::path kCi = fs::path(SYLVA_SOURCE_DIR) / "recipes/ci.yaml";

// Skips unless every stage of the graph is built.
#define REQUIRE_STAGES()                                                                     \
  do {                                                                                       \
    for (const auto& s : driver::stage_table())                                              \
      if (!driver::stage_available(bin_dir(), s))                                            \
        GTEST_SKIP() << s.program << " is not built in " << bin_dir();                       \
  } while (0)

fs::path root() {
  static const fs::path r = sylva::test::scratch_dir("pipeline");
  return r;
}

pid_t spawn(const std::vector<std::string>& args, const fs::path& log, const fs::path& cwd = {},
            const std::string& path_env = {}) {
  std::vector<std::string> argv = {(bin_dir() / "sylva").string()};
  argv.insert(argv.end(), args.begin(), args.end());
  pid_t pid = fork();
  if (pid == 0) {
    if (!cwd.empty() && chdir(cwd.c_str()) != 0) _exit(126);
    if (!path_env.empty()) setenv("PATH", path_env.c_str(), 1);
    FILE* f = std::fopen(log.c_str(), "w");
    if (f) {
      dup2(fileno(f), 1);
      dup2(fileno(f), 2);
    }
    std::vector<char*> a;
    for (auto& s : argv) a.push_back(s.data());
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  return pid;
}

int wait_for(pid_t pid) {
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

struct Result {
  int code;
  std::string output;
  double seconds;
};

Result run_sylva(const std::vector<std::string>& args, const fs::path& cwd = {},
                 const std::string& path_env = {}) {
  fs::path log = root() / ("log_" + std::to_string(std::rand()) + ".txt");
  auto t0 = std::chrono::steady_clock::now();
  int rc = wait_for(spawn(args, log, cwd, path_env));
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return {rc, read_file(log), s};
}

// Node ids whose manifest record was written by the run `run_id`.
std::set<std::string> ran(const fs::path& ds) {
  auto rep = nlohmann::json::parse(read_file(ds / "reports/sylva.json"));
  std::string id = rep["run"];
  std::set<std::string> out;
  for (const auto& st : driver::stage_table()) {
    auto m = driver::read_manifest(ds, st.name);
    if (!m.contains("nodes")) continue;
    for (auto& [node, rec] : m["nodes"].items())
      if (rec.value("run", "") == id) out.insert(node);
  }
  return out;
}

// Every dataset file except bookkeeping (manifests, logs, reports) → content hash.
std::map<std::string, std::string> contents(const fs::path& ds) {
  std::map<std::string, std::string> out;
  for (auto& e : fs::recursive_directory_iterator(ds)) {
    if (!e.is_regular_file()) continue;
    std::string rel = fs::relative(e.path(), ds).generic_string();
    if (rel.rfind("logs/", 0) == 0 || rel.rfind("reports/", 0) == 0 ||
        e.path().filename() == dataset::kManifestName || e.path().filename() == dataset::kManifestLockName ||
        e.path().filename() == dataset::kWritersManifestName ||
        e.path().filename() == dataset::kWritersManifestLockName)
      continue;
    out[rel] = hash_file(e.path()).hex();
  }
  return out;
}

// A reference dataset built once with the defaults.
const fs::path& reference() {
  static fs::path ds = [] {
    fs::path d = root() / "ref";
    Result r = run_sylva({"run", kCi.string(), "-o", d.string(), "--progress", "plain"});
    EXPECT_EQ(r.code, 0) << r.output;
    return d;
  }();
  return ds;
}

bool starts_with(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

}  // namespace

// A bin folder of stand-in executables (the graph only checks that they exist), without
// the programs named in `leave_out`.
fs::path fake_bin(const std::string& name, const std::set<std::string>& leave_out = {}) {
  fs::path d = root() / name;
  fs::create_directories(d);
  for (const auto& s : driver::stage_table()) {
    if (leave_out.count(s.program)) continue;
    write_file_atomic(d / s.program, "#!/bin/sh\nexit 0\n");
    fs::permissions(d / s.program, fs::perms::owner_all);
  }
  return d;
}

const driver::Node* find_node(const std::vector<driver::Node>& nodes, const std::string& id) {
  for (const auto& n : nodes)
    if (n.id == id) return &n;
  return nullptr;
}

bool has(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

// The export node and every render node.
std::vector<const driver::Node*> consumers(const std::vector<driver::Node>& nodes) {
  std::vector<const driver::Node*> out;
  for (const auto& n : nodes)
    if (n.stage == "export" || n.stage == "render") out.push_back(&n);
  return out;
}

TEST(e2e_graph, materials_node_feeds_export_and_render) {
  const LoadedRecipe lr = load_recipe(kCi);
  std::vector<std::string> missing;
  const auto nodes = driver::build_graph(lr, root() / "g", fake_bin("bin_all"), &missing);
  EXPECT_TRUE(missing.empty());
  const driver::Node* m = find_node(nodes, "materials");
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->stage, "materials");
  EXPECT_EQ(fs::path(m->argv[0]).filename(), "sylva-materials");
  EXPECT_TRUE(has(m->argv, "recipe.lock.yaml"));
  EXPECT_EQ(m->outputs, std::vector<std::string>{"materials"});
  EXPECT_TRUE(m->deps.empty());  // reads only the recipe
  for (const char* sp : {"branching", "pine"})
    EXPECT_NE(m->params.find(std::string("species = ") + sp + "\n"), std::string::npos) << m->params;
  EXPECT_NE(m->params.find("materials.bark_size = "), std::string::npos) << m->params;
  EXPECT_NE(m->params.find("seed = 5\n"), std::string::npos) << m->params;
  auto cs = consumers(nodes);
  ASSERT_GE(cs.size(), 2u);  // export + at least one render chunk
  for (const driver::Node* n : cs) {
    EXPECT_TRUE(has(n->deps, "materials")) << n->id;
    EXPECT_TRUE(has(n->inputs, "materials")) << n->id;
    auto it = std::find(n->argv.begin(), n->argv.end(), "--materials");
    ASSERT_NE(it, n->argv.end()) << n->id;
    ASSERT_NE(it + 1, n->argv.end());
    EXPECT_EQ(*(it + 1), "materials/materials.json") << n->id;
  }
  // A materials parameter changes only the materials node's parameters.
  const LoadedRecipe big = load_recipe(kCi, {"materials.bark_size=128"});
  const auto nodes2 = driver::build_graph(big, root() / "g", fake_bin("bin_all"), nullptr);
  ASSERT_EQ(nodes2.size(), nodes.size());
  for (size_t i = 0; i < nodes.size(); ++i) {
    EXPECT_EQ(nodes2[i].id, nodes[i].id);
    if (nodes[i].id == "materials") { EXPECT_NE(nodes2[i].params, nodes[i].params); }
    else { EXPECT_EQ(nodes2[i].params, nodes[i].params) << nodes[i].id; }
  }
}

TEST(e2e_graph, without_materials_export_and_render_run_without_the_set) {
  const LoadedRecipe lr = load_recipe(kCi);
  driver::GraphOptions skip;
  skip.skip = {"materials"};
  std::vector<std::string> missing;
  const auto skipped = driver::build_graph(lr, root() / "g", fake_bin("bin_all"), &missing, skip);
  EXPECT_TRUE(missing.empty());
  const auto absent = driver::build_graph(lr, root() / "g", fake_bin("bin_no_mat", {"sylva-materials"}),
                                          &missing);
  EXPECT_EQ(missing, std::vector<std::string>{"materials"});
  for (const auto* graph : {&skipped, &absent}) {
    EXPECT_EQ(find_node(*graph, "materials"), nullptr);
    auto cs = consumers(*graph);
    ASSERT_GE(cs.size(), 2u);  // export and render are still there
    for (const driver::Node* n : cs) {
      EXPECT_FALSE(has(n->deps, "materials")) << n->id;
      EXPECT_FALSE(has(n->inputs, "materials")) << n->id;
      EXPECT_FALSE(has(n->argv, "materials/materials.json")) << n->id;
      // the exporter is told not to pick up a set a former run left beside the scene
      if (n->stage == "export")
        EXPECT_TRUE(has(n->argv, "none")) << n->id;
      else
        EXPECT_FALSE(has(n->argv, "--materials")) << n->id;
    }
  }
}

TEST(e2e_graph, user_texture_files_are_inputs_by_content_not_by_path_text) {
  fs::path d = root() / "user_tex";
  fs::create_directories(d / "tex");
  write_file_atomic(d / "tex/bark.png", "png");
  write_file_atomic(d / "recipe.yaml", "sylva_recipe: 1\nname: u\ninclude: " + kCi.string() +
                                           "\nmaterials:\n  files:\n    - {name: bark_pine, albedo: tex/bark.png}\n");
  LoadedRecipe lr = load_recipe(d / "recipe.yaml");
  const auto nodes = driver::build_graph(lr, d / "out", fake_bin("bin_all"), nullptr);
  const driver::Node* m = find_node(nodes, "materials");
  ASSERT_NE(m, nullptr);
  // An input outside the dataset, recorded by where the recipe names it (never its path).
  EXPECT_TRUE(m->inputs.empty());
  ASSERT_EQ(m->external_inputs.size(), 1u);
  EXPECT_EQ(m->external_inputs[0].key, "recipe:materials.files[0].albedo");
  EXPECT_TRUE(fs::equivalent(m->external_inputs[0].file, d / "tex/bark.png")) << m->external_inputs[0].file;
  EXPECT_TRUE(m->external_inputs[0].file.is_absolute());
  EXPECT_EQ(m->params.find("tex/bark.png"), std::string::npos) << m->params;
  // The lock file, written into the dataset, names the same file and gives the same node.
  fs::create_directories(d / "out");
  write_file_atomic(d / "out/recipe.lock.yaml", lock_yaml(lr.recipe, lr.dir, d / "out"));
  const LoadedRecipe locked = load_recipe(d / "out/recipe.lock.yaml");
  const auto again = driver::build_graph(locked, d / "out", fake_bin("bin_all"), nullptr);
  const driver::Node* m2 = find_node(again, "materials");
  ASSERT_NE(m2, nullptr);
  ASSERT_EQ(m2->external_inputs.size(), 1u);
  EXPECT_EQ(m2->external_inputs[0].key, m->external_inputs[0].key);
  EXPECT_TRUE(fs::equivalent(m2->external_inputs[0].file, m->external_inputs[0].file));
  EXPECT_EQ(m2->params, m->params);
}

TEST(e2e_pipeline, cold_run_builds_the_scene_and_a_rerun_does_nothing) {
  REQUIRE_STAGES();
  const fs::path& ds = reference();
  EXPECT_TRUE(fs::exists(ds / "recipe.lock.yaml"));
  EXPECT_TRUE(fs::exists(ds / "quadtree/scene.sylvascene"));
  EXPECT_TRUE(fs::exists(ds / "ecosystem/plants.csv"));
  EXPECT_TRUE(fs::exists(ds / "terrain/heightmap.exr"));
  EXPECT_TRUE(fs::exists(ds / "materials/materials.json"));
  Result r = run_sylva({"run", kCi.string(), "-o", ds.string(), "--progress", "plain"});
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(ran(ds).empty()) << r.output;
  EXPECT_NE(r.output.find("total"), std::string::npos) << r.output;  // the summary table
  // Only placed (species, stage, variant) meshes were built: one .json per mesh node.
  auto plants = read_file(ds / "ecosystem/plants.csv");
  std::set<std::string> placed;
  size_t meshes = 0;
  for (auto& e : fs::recursive_directory_iterator(ds / "mesh"))
    if (e.path().extension() == ".json" && e.path().filename() != "_stage.json") ++meshes;
  auto m = driver::read_manifest(ds, "mesh");
  size_t mesh_nodes = 0;
  for (auto& [id, rec] : m["nodes"].items())
    if (id.find("/sizes") == std::string::npos) ++mesh_nodes;
  EXPECT_EQ(meshes, mesh_nodes);
  EXPECT_GT(mesh_nodes, 0u);
  Result st = run_sylva({"status", kCi.string(), "-o", ds.string()});
  EXPECT_EQ(st.code, 0);
  EXPECT_EQ(st.output.find("stale  "), std::string::npos) << st.output;
}

TEST(e2e_pipeline, parameter_changes_rerun_exactly_what_reads_them) {
  REQUIRE_STAGES();
  fs::path ds = root() / "incremental";
  fs::copy(reference(), ds, fs::copy_options::recursive);
  // Render-only parameter: exactly the render nodes rerun (every chunk of the shot), nothing
  // else, and their frames change.
  std::string frame1 = read_file(ds / "render/ci/frame.0001.exr");
  Result r = run_sylva({"run", kCi.string(), "-o", ds.string(), "--set", "render.exposure=0.9"});
  ASSERT_EQ(r.code, 0) << r.output;
  std::set<std::string> render_nodes;
  nlohmann::json render_manifest = driver::read_manifest(ds, "render");
  for (auto& [id, rec] : render_manifest["nodes"].items()) render_nodes.insert(id);
  EXPECT_EQ(render_nodes, (std::set<std::string>{"render/ci/1-4"}));
  // The dataset writers read the frames: they follow.
  std::set<std::string> render_and_writers = render_nodes;
  render_and_writers.insert("dataset/ci");
  EXPECT_EQ(ran(ds), render_and_writers) << r.output;
  EXPECT_NE(read_file(ds / "render/ci/frame.0001.exr"), frame1);
  // A writers-only parameter: only the writers.
  std::string coco = read_file(ds / "render/ci/coco.json");
  r = run_sylva({"run", kCi.string(), "-o", ds.string(), "--set", "render.exposure=0.9", "--set",
                 "dataset.formats=[colmap, coco]"});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(ran(ds), (std::set<std::string>{"dataset/ci"})) << r.output;
  EXPECT_EQ(read_file(ds / "render/ci/coco.json"), coco);
  // Materials-only parameter: the materials node and its consumers (export, render).
  r = run_sylva({"run", kCi.string(), "-o", ds.string(), "--set", "render.exposure=0.9", "--set",
                 "materials.bark_size=32"});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(ran(ds), (std::set<std::string>{"materials", "export", "render/ci/1-4", "dataset/ci"})) << r.output;
  // Ecosystem-only parameter: the ecosystem and what depends on it; never the L-systems of
  // variant 0, the sizes tables or the terrain.
  Result st = run_sylva({"status", kCi.string(), "-o", ds.string(), "--set", "ecosystem.steps=20"});
  EXPECT_NE(st.output.find("stale  ecosystem"), std::string::npos) << st.output;
  EXPECT_EQ(st.output.find("stale  terrain"), std::string::npos) << st.output;
  r = run_sylva({"run", kCi.string(), "-o", ds.string(), "--set", "ecosystem.steps=20"});
  ASSERT_EQ(r.code, 0) << r.output;
  std::set<std::string> eco = ran(ds);
  EXPECT_TRUE(eco.count("ecosystem")) << r.output;
  for (const auto& id : eco) {
    EXPECT_FALSE(id == "terrain" || id.find("/sizes") != std::string::npos) << id;
    if (starts_with(id, "lsystem/")) { EXPECT_EQ(id.find("/v0"), std::string::npos) << id; }
  }
  // One species changed (a geometry parameter of pine): only pine's nodes and downstream.
  fs::path recipe = root() / "ci_pine.yaml";
  std::string sp = std::string(SYLVA_SOURCE_DIR) + "/recipes/species/";
  write_file_atomic(recipe, "sylva_recipe: 1\ninclude: " + kCi.string() + "\nspecies:\n"
                            "  - {use: " + sp + "branching.yaml, min_iterations: 2, max_iterations: 3, variants: 2, density: 2.0}\n"
                            "  - {use: " + sp + "pine.yaml, min_iterations: 3, max_iterations: 4, variants: 2, density: 2.0, edges: 5}\n");
  r = run_sylva({"run", recipe.string(), "-o", ds.string(), "--set", "ecosystem.steps=20"});
  ASSERT_EQ(r.code, 0) << r.output;
  std::set<std::string> pine = ran(ds);
  EXPECT_FALSE(pine.empty());
  for (const auto& id : pine) {
    EXPECT_EQ(id.find("branching"), std::string::npos) << id;
    EXPECT_NE(id, "terrain");
    if (starts_with(id, "lsystem/")) { ADD_FAILURE() << "a geometry change reran " << id; }
  }
  EXPECT_TRUE(pine.count("mesh/pine/sizes"));
}

TEST(e2e_pipeline, sigkill_at_several_points_then_rerun_gives_identical_outputs) {
  REQUIRE_STAGES();
  auto ref = contents(reference());
  // Measure a cold run once to place the kill points.
  fs::path probe = root() / "probe";
  Result cold = run_sylva({"run", kCi.string(), "-o", probe.string(), "-q"});
  ASSERT_EQ(cold.code, 0) << cold.output;
  EXPECT_EQ(contents(probe), ref);
  fs::path ds = root() / "killed";
  for (double f : {0.1, 0.35, 0.6, 0.85}) {
    pid_t pid = spawn({"run", kCi.string(), "-o", ds.string(), "-q"}, root() / "killed.log");
    std::this_thread::sleep_for(std::chrono::duration<double>(f * cold.seconds));
    kill(pid, SIGKILL);
    wait_for(pid);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // children die with the driver
  Result r = run_sylva({"run", kCi.string(), "-o", ds.string(), "-q"});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(contents(ds), ref);
  // SIGTERM: children stopped, exit 143, and the next run completes identically.
  fs::path t = root() / "terminated";
  pid_t pid = spawn({"run", kCi.string(), "-o", t.string(), "-q"}, root() / "term.log");
  std::this_thread::sleep_for(std::chrono::duration<double>(0.4 * cold.seconds));
  kill(pid, SIGTERM);
  int rc = wait_for(pid);
  if (rc != 0) { EXPECT_EQ(rc, 143) << read_file(root() / "term.log"); }
  r = run_sylva({"run", kCi.string(), "-o", t.string(), "-q"});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(contents(t), ref);
}

TEST(e2e_pipeline, one_thread_one_job_gives_the_same_bytes) {
  REQUIRE_STAGES();
  fs::path ds = root() / "serial";
  Result r = run_sylva({"run", kCi.string(), "-o", ds.string(), "--threads", "1", "--jobs", "1", "-q"});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(contents(ds), contents(reference()));
}

TEST(e2e_pipeline, a_failing_node_shows_its_log_and_blocks_only_its_dependents) {
  REQUIRE_STAGES();
  fs::path ds = root() / "failing";
  // Far too few modules allowed: every L-system fails with exit code 4.
  Result r = run_sylva({"run", kCi.string(), "-o", ds.string(), "--set", "lsystem.max_modules=3",
                    "--progress", "plain"});
  EXPECT_EQ(r.code, 4) << r.output;
  EXPECT_NE(r.output.find("rerun by hand: (cd "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("sylva-lsystem"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("  | "), std::string::npos) << r.output;  // the stderr tail
  // The terrain branch finished; nothing downstream of the L-systems ran.
  auto rep = nlohmann::json::parse(read_file(ds / "reports/sylva.json"));
  for (const auto& n : rep["nodes"]) {
    std::string id = n["id"], outcome = n["outcome"];
    if (id == "terrain") { EXPECT_EQ(outcome, "ran"); }
    if (id == "ecosystem" || id == "quadtree" || id.find("/sizes") != std::string::npos) {
      EXPECT_EQ(outcome, "blocked") << id;
    }
  }
  EXPECT_FALSE(fs::exists(ds / "ecosystem/plants.csv"));
}

TEST(e2e_pipeline, only_and_from_select_stages) {
  REQUIRE_STAGES();
  fs::path ds = root() / "select";
  fs::copy(reference(), ds, fs::copy_options::recursive);
  Result r = run_sylva({"run", kCi.string(), "-o", ds.string(), "--from", "ecosystem", "-q"});
  ASSERT_EQ(r.code, 0) << r.output;
  std::set<std::string> from = ran(ds);
  EXPECT_TRUE(from.count("ecosystem"));
  EXPECT_TRUE(from.count("quadtree"));
  EXPECT_FALSE(from.count("terrain"));
  r = run_sylva({"run", kCi.string(), "-o", ds.string(), "--only", "terrain", "--set",
             "terrain.noise.octaves=3", "-q"});
  // terrain reruns; its stale dependents are excluded (reported, not an error).
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(ran(ds), (std::set<std::string>{"terrain"}));
}

// export.format 3dtiles: the export node writes the stand-alone tileset (tileset.json last,
// meshes.bin, tiles/) into export/, records those outputs, and a rerun skips it; removing a
// tile makes it stale.
TEST(e2e_pipeline, a_3d_tiles_export_is_a_node_with_its_tileset_outputs) {
  REQUIRE_STAGES();
  fs::path ds = root() / "tiles3d";
  fs::copy(reference(), ds, fs::copy_options::recursive);
  fs::remove(ds / "export/forest.glb");
  Result r = run_sylva({"run", kCi.string(), "-o", ds.string(), "--only", "export", "--set",
                        "export.format=3dtiles", "-q"});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(ran(ds), (std::set<std::string>{"export"}));
  EXPECT_TRUE(fs::is_regular_file(ds / "export/tileset.json"));
  EXPECT_TRUE(fs::is_regular_file(ds / "export/meshes.bin"));
  EXPECT_FALSE(fs::exists(ds / "export/forest.glb"));
  size_t tiles = 0;
  for (auto& e : fs::recursive_directory_iterator(ds / "export/tiles"))
    if (e.is_regular_file() && e.path().extension() == ".glb") ++tiles;
  EXPECT_GT(tiles, 0u);
  auto rec = driver::read_manifest(ds, "export")["nodes"]["export"]["outputs"];
  EXPECT_TRUE(rec.contains("export/tileset.json")) << rec.dump();
  EXPECT_TRUE(rec.contains("export/meshes.bin")) << rec.dump();
  r = run_sylva({"run", kCi.string(), "-o", ds.string(), "--only", "export", "--set", "export.format=3dtiles", "-q"});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(ran(ds).empty());
}

// The farm's two commands, run from inside the dataset on its own recipe.lock.yaml.
TEST(e2e_pipeline, lock_file_runs_skip_render_and_render_frames_in_the_dataset) {
  REQUIRE_STAGES();
  fs::path ds = root() / "farmish";
  fs::copy(reference(), ds, fs::copy_options::recursive);
  // The lock names the same HDRI (rebased) and the same render section: up to date.
  Result r = run_sylva({"run", "recipe.lock.yaml", "-o", ".", "--only", "render", "-q"}, ds);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(ran(ds).empty()) << r.output;
  fs::remove_all(ds / "render");
  r = run_sylva({"run", "recipe.lock.yaml", "-o", ".", "--skip", "render", "-q"}, ds);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(ran(ds).empty()) << r.output;  // the lock reproduces every fingerprint
  auto rep = nlohmann::json::parse(read_file(ds / "reports/sylva.json"));
  for (const auto& n : rep["nodes"]) EXPECT_NE(n["stage"], "render") << n.dump();
  EXPECT_FALSE(fs::exists(ds / "render"));
  r = run_sylva({"run", "recipe.lock.yaml", "-o", ".", "--only", "render", "--frames", "2-3", "-q"}, ds);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(ran(ds), (std::set<std::string>{"render/ci/2-3"}));
  for (const char* f : {"frame.0002.exr", "frame.0003.exr", "frame.0002.png"})
    EXPECT_EQ(hash_file(ds / "render/ci" / f), hash_file(reference() / "render/ci" / f)) << f;
  EXPECT_FALSE(fs::exists(ds / "render/ci/frame.0001.exr"));
  EXPECT_FALSE(fs::exists(ds / "render/ci/frame.0004.exr"));
  // Frames outside the shot are bad input.
  r = run_sylva({"run", "recipe.lock.yaml", "-o", ".", "--only", "render", "--frames", "9", "-q"}, ds);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("not in the shot"), std::string::npos) << r.output;
  r = run_sylva({"run", "recipe.lock.yaml", "-o", ".", "--skip", "rendr"}, ds);
  EXPECT_EQ(r.code, 2) << r.output;
}

TEST(e2e_pipeline, farm_submit_dry_run_writes_the_jobs_and_status_counts_frames) {
  REQUIRE_STAGES();
  fs::path ds = root() / "farm_dry";
  Result r = run_sylva({"farm", "submit", kCi.string(), "--scheduler", "slurm", "--chunk", "3",
                        "--dry-run", "-o", ds.string()});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("sbatch --parsable"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--array=0-1"), std::string::npos) << r.output;
  EXPECT_EQ(read_file(ds / "farm/chunks.txt"), "0 1-3\n1 4\n");
  EXPECT_TRUE(fs::exists(ds / "recipe.lock.yaml"));
  EXPECT_TRUE(fs::exists(ds / "farm/bin/sylva"));
  EXPECT_TRUE(fs::exists(ds / "farm/bin/sylva-render"));
  std::string script = read_file(ds / "farm/render.sbatch");
  EXPECT_NE(script.find("--only render"), std::string::npos) << script;
  EXPECT_EQ(std::system(("bash -n " + (ds / "farm/render.sbatch").string() + " && bash -n " +
                         (ds / "farm/generate.sbatch").string()).c_str()), 0);
  // Two frames "rendered": status counts them.
  fs::create_directories(ds / "render/ci");
  fs::copy_file(reference() / "render/ci/frame.0001.exr", ds / "render/ci/frame.0001.exr");
  fs::copy_file(reference() / "render/ci/frame.0004.exr", ds / "render/ci/frame.0004.exr");
  r = run_sylva({"farm", "status", kCi.string(), "-o", ds.string()});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("done        2  1,4"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("missing     2  2-3"), std::string::npos) << r.output;
  // Bad scheduler: 2; no sbatch on PATH: 3.
  r = run_sylva({"farm", "submit", kCi.string(), "--scheduler", "pbs", "-o", ds.string()});
  EXPECT_EQ(r.code, 2) << r.output;
  fs::create_directories(root() / "empty_path");
  r = run_sylva({"farm", "submit", kCi.string(), "--scheduler", "slurm", "-o", ds.string()}, {},
                (root() / "empty_path").string());
  EXPECT_EQ(r.code, 3) << r.output;
}
