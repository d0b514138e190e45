// sylva-export --format 3dtiles: hierarchy invariants, metadata round trip, determinism
// across --threads, kill-and-resume, bad input (ctest -R export_tiles).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <string>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/scene/scene.h"
#include "stages/export/far_lod.h"
#include "stages/export/tileset.h"
#include "tests/support/demo_forest.h"
#include "tests/support/scratch_dir.h"

namespace sylva::exporter {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

fs::path temp_dir(const std::string& name) {
  return sylva::test::scratch_dir("tiles_test_" + name);
}

std::string exe() {
  const char* bin = std::getenv("SYLVA_BIN_DIR");
  return std::string(bin ? bin : SYLVA_BINARY_DIR "/bin") + "/sylva-export";
}

// Exit status, or 128 + signal; `log` gets stdout + stderr.
int run(const std::string& args, std::string* log = nullptr, const std::string& env = "") {
  const std::string cmd = env + " " + exe() + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = ::pclose(p);
  if (log) *log = out;
  if (WIFEXITED(st)) return WEXITSTATUS(st);
  return WIFSIGNALED(st) ? 128 + WTERMSIG(st) : -1;
}

// A forest with a quadtree of depth 3 (8 × 8 terrain tiles), trees and grass.
test::DemoSpec spec() {
  test::DemoSpec s;
  s.species = 2, s.lods = 3, s.lod0_vertices = 1500, s.trees = 60, s.tiles_per_side = 8,
  s.tile_resolution = 4, s.grass = 3000, s.world_size = 100.0f;
  return s;
}

struct Dataset {
  fs::path dir, scene;
};
const Dataset& dataset() {
  static const Dataset d = [] {
    Dataset x;
    x.dir = temp_dir("dataset");
    x.scene = test::write_demo_dataset(spec(), x.dir);
    return x;
  }();
  return d;
}

struct Glb {
  json doc;
  std::string bin;
};
Glb read_glb(const fs::path& f) {
  const std::string b = read_file(f);
  uint32_t total, len;
  std::memcpy(&total, b.data() + 8, 4);
  std::memcpy(&len, b.data() + 12, 4);
  EXPECT_EQ(total, b.size()) << f;
  Glb g;
  g.doc = json::parse(b.substr(20, len));
  if (20 + len < b.size()) {
    uint32_t bl;
    std::memcpy(&bl, b.data() + 20 + len, 4);
    g.bin = b.substr(28 + len, bl);
  }
  return g;
}
template <class T> std::vector<T> column(const Glb& g, int view, size_t count) {
  const json& v = g.doc["bufferViews"][view];
  EXPECT_EQ(v["buffer"], 0);
  std::vector<T> out(count);
  std::memcpy(out.data(), g.bin.data() + v["byteOffset"].get<size_t>(), count * sizeof(T));
  return out;
}

// Every file below `dir` (relative name → bytes).
std::map<std::string, std::string> files_of(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out[e.path().lexically_relative(dir).generic_string()] = read_file(e.path());
  return out;
}

void for_each_tile(const json& t, int level, const std::function<void(const json&, int)>& f) {
  f(t, level);
  for (const json& c : t.value("children", json::array())) for_each_tile(c, level + 1, f);
}

// ---- formulas -----------------------------------------------------------------------------

TEST(export_tiles_rules, GeometricErrorAndLodFollowTheCoverageRule) {
  // e = 2 tan 30° · 16/1080 · w: a 1080 px, 60° client at 16 px refines within w of the box
  EXPECT_NEAR(tile_geometric_error(1000.0), 17.107, 1e-3);
  EXPECT_DOUBLE_EQ(tile_geometric_error(50.0) * 2, tile_geometric_error(100.0));
  const std::vector<double> c = lod_coverages({0.25, 0.08, 0.02}, 4);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_DOUBLE_EQ(c[3], 0.01);  // past the list: halving
  // leaves: LOD 0 whatever the size
  EXPECT_EQ(tile_lod(0.01, 0.0, c), 0);
  // cov = size / (2 tan 30° · w); w = 100 → 115.47 m of screen height
  const double h = 2 * kReferenceTanHalfFov * 100.0;
  EXPECT_EQ(tile_lod(0.30 * h, 100.0, c), 0);
  EXPECT_EQ(tile_lod(0.10 * h, 100.0, c), 1);
  EXPECT_EQ(tile_lod(0.03 * h, 100.0, c), 2);
  EXPECT_EQ(tile_lod(0.015 * h, 100.0, c), 3);
  EXPECT_EQ(tile_lod(0.003 * h, 100.0, c), 3);    // kept down to c_last / 4 = 0.0025
  EXPECT_EQ(tile_lod(0.002 * h, 100.0, c), -1);   // then left out
  // a tree with a far LOD (index 4 after the 4 mesh LODs): the mesh LODs down to c_last,
  // then the far LOD down to one pixel of 1080, where ground cover is long left out
  EXPECT_EQ(tree_tile_lod(0.01, 0.0, c), 0);
  EXPECT_EQ(tree_tile_lod(0.10 * h, 100.0, c), 1);
  EXPECT_EQ(tree_tile_lod(0.0101 * h, 100.0, c), 3);
  EXPECT_EQ(tree_tile_lod(0.0099 * h, 100.0, c), 4);
  EXPECT_EQ(tree_tile_lod(0.002 * h, 100.0, c), 4);
  EXPECT_EQ(tree_tile_lod(1.01 / 1080 * h, 100.0, c), 4);
  EXPECT_EQ(tree_tile_lod(0.99 / 1080 * h, 100.0, c), -1);
}

// A tile's impostors beyond the budget: the smallest trees, equal sizes keeping the earlier.
TEST(export_tiles_rules, TheImpostorBudgetKeepsTheLargestTrees) {
  EXPECT_TRUE(beyond_budget({1, 5, 3}, 3).empty());
  EXPECT_TRUE(beyond_budget({}, 0).empty());
  EXPECT_EQ(beyond_budget({1, 5, 3, 5, 2}, 2), (std::vector<size_t>{0, 2, 4}));
  EXPECT_EQ(beyond_budget({4, 4, 4, 4}, 1), (std::vector<size_t>{1, 2, 3}));
  EXPECT_EQ(beyond_budget({2, 9, 2}, 0), (std::vector<size_t>{0, 1, 2}));
  EXPECT_EQ(kMaxFarTreesPerTile * kFarLodMaxTriangles, size_t{5000000});
}

// ---- the tileset of a real dataset ----------------------------------------------------------

struct Export {
  fs::path dir;
  json tileset;
};
const Export& exported() {
  static const Export e = [] {
    Export x;
    x.dir = temp_dir("out") / "tiles";
    std::string log;
    EXPECT_EQ(run("--scene " + dataset().scene.string() + " --format 3dtiles --tiles 3 "
                  "--compression none --threads 2 -o " + x.dir.string(), &log), 0) << log;
    x.tileset = json::parse(read_file(x.dir / "tileset.json"));
    return x;
  }();
  return e;
}

TEST(export_tiles_hierarchy, BoxesNestErrorsDecreaseEveryInstanceInOneLeaf) {
  const Export& e = exported();
  const scene::Scene s = scene::read_scene_file(dataset().scene);
  ASSERT_EQ(s.depth, 3);
  EXPECT_EQ(e.tileset["asset"]["version"], "1.1");
  EXPECT_EQ(e.tileset["root"]["refine"], "REPLACE");
  EXPECT_TRUE(e.tileset["asset"]["extras"].contains("recipe_hash"));
  EXPECT_GT(e.tileset["geometricError"].get<double>(), e.tileset["root"]["geometricError"].get<double>());

  // boxes nest and errors decrease along every edge
  std::function<void(const json&, int)> walk = [&](const json& t, int level) {
    const auto& b = t["boundingVolume"]["box"];
    for (const json& c : t.value("children", json::array())) {
      const auto& cb = c["boundingVolume"]["box"];
      const int half[3] = {3, 7, 11};  // axis-aligned half sizes (x, y, z of the tileset)
      for (int a = 0; a < 3; ++a) {
        const double lo = b[a].get<double>() - b[half[a]].get<double>(),
                     hi = b[a].get<double>() + b[half[a]].get<double>();
        const double clo = cb[a].get<double>() - cb[half[a]].get<double>(),
                     chi = cb[a].get<double>() + cb[half[a]].get<double>();
        EXPECT_GE(clo, lo - 1e-6) << "level " << level + 1 << " axis " << a;
        EXPECT_LE(chi, hi + 1e-6) << "level " << level + 1 << " axis " << a;
      }
      EXPECT_LT(c["geometricError"].get<double>(), t["geometricError"].get<double>());
      walk(c, level + 1);
    }
  };
  walk(e.tileset["root"], 0);

  // every tile's content: the tree ids (plant_id) and cover counts per level
  std::map<int, std::multiset<uint32_t>> ids;  // level → plant ids
  std::map<int, size_t> instances;
  std::set<std::string> uris;
  int leaves = 0;
  for_each_tile(e.tileset["root"], 0, [&](const json& t, int level) {
    if (!t.contains("content")) return;
    const std::string uri = t["content"]["uri"];
    EXPECT_TRUE(uris.insert(uri).second) << "tile named twice: " << uri;
    EXPECT_EQ(uri.rfind("tiles/" + std::to_string(level) + "/", 0), 0u) << uri;
    if (!t.contains("children")) {
      EXPECT_EQ(level, 3);
      EXPECT_EQ(t["geometricError"].get<double>(), 0.0);
      ++leaves;
    }
    const Glb g = read_glb(e.dir / uri);
    // the shared mesh library as buffer 1, three folders up
    EXPECT_EQ(g.doc["buffers"][1]["uri"], "../../../meshes.bin");
    EXPECT_EQ(g.doc["buffers"][1]["byteLength"].get<size_t>(), fs::file_size(e.dir / "meshes.bin"));
    for (const json& n : g.doc["nodes"]) {
      if (!n.contains("extensions") || !n["extensions"].contains("EXT_mesh_gpu_instancing")) continue;
      EXPECT_FALSE(n["extensions"].contains("MSFT_lod")) << "a tile shows one LOD per group";
      const size_t count =
          g.doc["accessors"][n["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]["TRANSLATION"].get<int>()]["count"];
      instances[level] += count;
    }
    if (g.doc.contains("extensions") && g.doc["extensions"].contains("EXT_structural_metadata")) {
      const json& table = g.doc["extensions"]["EXT_structural_metadata"]["propertyTables"][0];
      const size_t n = table["count"];
      for (uint32_t id : column<uint32_t>(g, table["properties"]["plant_id"]["values"], n)) ids[level].insert(id);
    }
  });
  EXPECT_EQ(leaves, 64);
  std::multiset<uint32_t> want;
  for (const scene::TreeInstance& t : s.trees) want.insert(t.plant_id);
  EXPECT_EQ(ids[3], want) << "every tree in exactly one leaf";
  EXPECT_EQ(instances[3], s.trees.size() + s.cover.size()) << "every instance in exactly one leaf";
  for (int l = 0; l < 3; ++l) {
    EXPECT_EQ(std::set<uint32_t>(ids[l].begin(), ids[l].end()).size(), ids[l].size())
        << "a tree twice in level " << l;
    EXPECT_LE(instances[l], instances[l + 1]) << "coarser levels hold a subset";
  }
  EXPECT_GT(ids[0].size(), 0u) << "the biggest trees reach the root";
  EXPECT_LT(instances[0], instances[3]) << "the grass stays in the finer levels";
}

// Glb mesh → its triangles (plain accessors: --compression none).
size_t triangles(const Glb& g, int mesh) {
  size_t n = 0;
  for (const json& p : g.doc["meshes"][mesh]["primitives"])
    n += g.doc["accessors"][p["indices"].get<int>()]["count"].get<size_t>() / 3;
  return n;
}

TEST(export_tiles_far_lod, InnerTilesDrawSmallTreesAsCrownImpostorsLeavesNever) {
  // the same forest on 2 km: from the root's distance every tree covers less than c_last
  test::DemoSpec wide = spec();
  wide.world_size = 2000.0f, wide.grass = 300;
  const fs::path data = temp_dir("far_dataset");
  const fs::path scene = test::write_demo_dataset(wide, data);
  const fs::path root = temp_dir("far_out");
  std::string log;
  for (const char* t : {"1", "2"})
    ASSERT_EQ(run("--scene " + scene.string() + " --format 3dtiles --tiles 3 --compression none "
                  "--threads " + t + " -o " + (root / t).string(), &log), 0) << log;
  EXPECT_TRUE(files_of(root / "1") == files_of(root / "2")) << "the tileset depends on --threads";
  const fs::path dir = root / "1";
  const json tileset = json::parse(read_file(dir / "tileset.json"));
  EXPECT_NE(tileset["asset"]["extras"]["refine"].get<std::string>().find("far LOD"), std::string::npos);
  std::map<int, size_t> far, trees;  // level → tree instances at the far LOD, at any LOD
  for_each_tile(tileset["root"], 0, [&](const json& t, int level) {
    if (!t.contains("content")) return;
    const Glb g = read_glb(dir / t["content"]["uri"].get<std::string>());
    for (const json& n : g.doc["nodes"]) {
      if (!n.contains("extensions") || !n["extensions"].contains("EXT_mesh_gpu_instancing")) continue;
      const std::string name = n["name"];
      if (name.rfind("grass", 0) == 0) continue;
      const size_t count =
          g.doc["accessors"][n["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]["TRANSLATION"].get<int>()]["count"];
      trees[level] += count;
      if (name.size() < 4 || name.compare(name.size() - 4, 4, "#far") != 0) continue;
      far[level] += count;
      // the impostor: a mesh of the shared library (LOD 3, after the 3 mesh LODs), a few
      // hundred triangles, opaque and untextured
      const int mesh = n["mesh"];
      const std::string mesh_name = g.doc["meshes"][mesh]["name"];
      EXPECT_EQ(mesh_name.substr(mesh_name.size() - 5), "#lod3") << mesh_name;
      EXPECT_LE(triangles(g, mesh), kFarLodMaxTriangles) << mesh_name;
      EXPECT_GT(triangles(g, mesh), 20u) << mesh_name;
      for (const json& p : g.doc["meshes"][mesh]["primitives"]) {
        EXPECT_EQ(g.doc["bufferViews"][g.doc["accessors"][p["indices"].get<int>()]["bufferView"].get<int>()]["buffer"], 1);
        const json& m = g.doc["materials"][p["material"].get<int>()];
        EXPECT_FALSE(m.contains("alphaMode") || m["pbrMetallicRoughness"].contains("baseColorTexture")) << m;
      }
    }
  });
  // the trees (7–22 m) cover a pixel of the reference view from any tile's distance, so
  // every tile holds all of them; the last mesh LOD down to c_last / 4 (the rule before the
  // far LOD) left the root with the bigger ones only
  const scene::Scene sc = scene::read_scene_file(scene);
  const size_t all = sc.trees.size();
  std::vector<double> diameter;
  for (const scene::PooledModel& m : sc.models) {
    const Mesh lod0 = read_mesh_glb(scene.parent_path() / m.lods[0]);
    glm::dvec3 lo(1e30), hi(-1e30);
    for (const MeshPrimitive& p : lod0.primitives)
      for (const glm::vec3& v : p.positions) lo = glm::min(lo, glm::dvec3(v)), hi = glm::max(hi, glm::dvec3(v));
    double r = 0;
    for (const MeshPrimitive& p : lod0.primitives)
      for (const glm::vec3& v : p.positions) r = std::max(r, glm::length(glm::dvec3(v) - (lo + hi) * 0.5));
    diameter.push_back(2 * r);
  }
  size_t before = 0;
  for (const scene::TreeInstance& t : sc.trees)
    before += tile_lod(diameter[t.model] * t.scale, sc.node_width(0), {0.25, 0.08, 0.02}) >= 0;
  EXPECT_EQ(far[3], 0u) << "a leaf draws every tree at LOD 0";
  for (int l = 0; l <= 3; ++l) EXPECT_EQ(trees[l], all) << "level " << l;
  EXPECT_EQ(far[0], all) << "from the root's distance every tree is an impostor";
  EXPECT_GT(far[1], 0u);
  EXPECT_LT(before, all) << "the root holds more trees than before";
}

TEST(export_tiles_hierarchy, MetadataRoundTripAndTightLeafBoxes) {
  const Export& e = exported();
  const scene::Scene s = scene::read_scene_file(dataset().scene);
  std::map<uint32_t, const scene::TreeInstance*> by_id;
  for (const scene::TreeInstance& t : s.trees) by_id[t.plant_id] = &t;
  size_t checked = 0;
  for_each_tile(e.tileset["root"], 0, [&](const json& t, int) {
    if (!t.contains("content") || t.contains("children")) return;
    const Glb g = read_glb(e.dir / t["content"]["uri"].get<std::string>());
    if (!g.doc.contains("extensions")) return;
    const json& table = g.doc["extensions"]["EXT_structural_metadata"]["propertyTables"][0];
    const size_t n = table["count"];
    const json& p = table["properties"];
    const auto id = column<uint32_t>(g, p["plant_id"]["values"], n);
    const auto age = column<float>(g, p["age"]["values"], n);
    const auto height = column<float>(g, p["height"]["values"], n);
    const auto crown = column<float>(g, p["crown_radius"]["values"], n);
    const auto offsets = column<uint32_t>(g, p["species"]["stringOffsets"], n + 1);
    const json& sv = g.doc["bufferViews"][p["species"]["values"].get<int>()];
    const std::string species = g.bin.substr(sv["byteOffset"].get<size_t>(), offsets[n]);
    const auto& box = t["boundingVolume"]["box"];
    for (size_t k = 0; k < n; ++k) {
      ASSERT_TRUE(by_id.count(id[k]));
      const scene::TreeInstance& tree = *by_id[id[k]];
      EXPECT_EQ(age[k], tree.age);
      EXPECT_EQ(height[k], tree.height);
      EXPECT_EQ(crown[k], tree.crown_radius);
      EXPECT_EQ(species.substr(offsets[k], offsets[k + 1] - offsets[k]), s.models[tree.model].species);
      // the trunk base inside the leaf's box (z-up: x, −z, y)
      const double p3[3] = {tree.position.x, -tree.position.z, tree.position.y};
      const int half[3] = {3, 7, 11};
      for (int a = 0; a < 3; ++a)
        EXPECT_LE(std::abs(p3[a] - box[a].get<double>()), box[half[a]].get<double>() + 1e-3);
      ++checked;
    }
    // tight: a leaf's box is no wider than its node plus the instances' reach
    EXPECT_LT(box[3].get<double>(), 0.5 * 100.0 / 8 + 10.0);
  });
  EXPECT_EQ(checked, s.trees.size());
}

TEST(export_tiles_determinism, SameBytesForOneAndTwoThreadsAndDraco) {
  const fs::path root = temp_dir("threads");
  std::string log;
  for (const char* t : {"1", "2"})
    ASSERT_EQ(run("--scene " + dataset().scene.string() + " --format 3dtiles --tiles 2 --threads " + t +
                  " -o " + (root / t).string(), &log), 0) << log;
  const auto a = files_of(root / "1"), b = files_of(root / "2");
  EXPECT_EQ(a.size(), b.size());
  EXPECT_TRUE(a == b) << "the tileset depends on --threads";
  EXPECT_TRUE(a.count("tileset.json") && a.count("meshes.bin"));
  // draco: the meshes are views of meshes.bin, not copies in each tile
  size_t tiles_bytes = 0;
  for (const auto& [name, bytes] : a)
    if (name.rfind("tiles/", 0) == 0) {
      tiles_bytes += bytes.size();
      const Glb g = read_glb(root / "1" / name);
      for (const json& m : g.doc["meshes"])
        for (const json& p : m["primitives"])
          if (p.contains("extensions") && m["name"].get<std::string>().find("tile") == std::string::npos) {
            const int view = p["extensions"]["KHR_draco_mesh_compression"]["bufferView"];
            const bool terrain = g.doc["bufferViews"][view]["buffer"] == 0;
            if (!terrain) {
              EXPECT_EQ(g.doc["bufferViews"][view]["buffer"], 1);
            }
          }
    }
  EXPECT_GT(a.at("meshes.bin").size(), 0u);
}

TEST(export_tiles_resume, AKilledExportResumesToTheSameBytes) {
  const fs::path root = temp_dir("resume");
  const std::string args = "--scene " + dataset().scene.string() + " --format 3dtiles --tiles 3 -o ";
  std::string log;
  ASSERT_EQ(run(args + (root / "clean").string(), &log), 0) << log;
  // killed (SIGKILL, as a crash) after 5 tiles: tiles there, no tileset.json, no temporaries
  EXPECT_EQ(run(args + (root / "killed").string(), &log, "SYLVA_EXPORT_KILL_AFTER_TILES=5"), 128 + 9) << log;
  EXPECT_FALSE(fs::exists(root / "killed/tileset.json"));
  size_t present = 0;
  for (const auto& f : files_of(root / "killed")) {
    EXPECT_EQ(f.first.find(".tmp-"), std::string::npos) << f.first;
    present += f.first.rfind("tiles/", 0) == 0;
  }
  EXPECT_EQ(present, 5u);
  // rerun: the 5 tiles are kept, the rest written; every file the same as the clean run's
  ASSERT_EQ(run(args + (root / "killed").string(), &log), 0) << log;
  EXPECT_NE(log.find("(5 kept from an earlier run)"), std::string::npos) << log;
  EXPECT_TRUE(files_of(root / "clean") == files_of(root / "killed"));
  // a damaged tile (truncated: not what an atomic write leaves, but a disk can) is redone
  const fs::path some = root / "killed/tiles/3/0/0.glb";
  ASSERT_TRUE(fs::exists(some));
  const std::string good = read_file(some);
  write_file_atomic(some, good.substr(0, good.size() / 2));
  ASSERT_EQ(run(args + (root / "killed").string(), &log), 0) << log;
  EXPECT_EQ(read_file(some), good);
  // other parameters: nothing kept, a stale tile of a deeper run removed
  ASSERT_EQ(run("--scene " + dataset().scene.string() + " --format 3dtiles --set export.tiles=2 -o " +
                    (root / "killed").string(), &log), 0) << log;
  EXPECT_NE(log.find("(0 kept from an earlier run)"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(some)) << "a tile of the earlier tileset is left";
}

TEST(export_tiles_errors, BadInputExitsTwoAndWritesNoTileset) {
  const fs::path root = temp_dir("errors");
  const std::string scene = "--scene " + dataset().scene.string();
  std::string log;
  // leaves deeper than the scene's quadtree
  EXPECT_EQ(run(scene + " --format 3dtiles --tiles 5 -o " + (root / "a").string(), &log), 2);
  EXPECT_NE(log.find("deeper than the scene's quadtree (depth 3)"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(root / "a/tileset.json"));
  // expanded nodes cannot be a tile's content
  EXPECT_EQ(run(scene + " --format 3dtiles --no-instancing -o " + (root / "b").string(), &log), 2);
  EXPECT_NE(log.find("export.instancing"), std::string::npos) << log;
  // unknown format, and a file where the folder should be
  EXPECT_EQ(run(scene + " --format gltf -o " + (root / "c").string(), &log), 2);
  write_file_atomic(root / "file", "x");
  EXPECT_EQ(run(scene + " --format 3dtiles -o " + (root / "file").string(), &log), 2);
  EXPECT_NE(log.find("is a file"), std::string::npos) << log;
  // a missing page is an IoError (exit 3) naming it, and no tileset.json is written
  const fs::path copy = root / "dataset";
  fs::copy(dataset().dir, copy, fs::copy_options::recursive);
  for (const auto& e : fs::recursive_directory_iterator(copy / "quadtree"))
    if (e.path().extension() == ".sylvapage") {
      fs::remove(e.path());
      break;
    }
  EXPECT_EQ(run("--scene " + (copy / "quadtree/scene.sylvascene").string() +
                " --format 3dtiles -o " + (root / "d").string(), &log), 3) << log;
  EXPECT_NE(log.find(".sylvapage"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(root / "d/tileset.json"));
}


TEST(export_tiles_format_switch, ARerunRemovesTheOtherFormatsOutputs) {
  // glb → 3dtiles → glb in one folder (what the driver's export/ sees when export.format
  // changes): each run leaves only its own format's files, and never a file it did not write.
  const fs::path root = temp_dir("switch");
  const fs::path out = root / "export";
  fs::create_directories(out);
  write_file_atomic(out / "notes.txt", "mine");
  const std::string scene = "--scene " + dataset().scene.string() + " -q ";
  ASSERT_EQ(run(scene + "-o " + (out / "forest.glb").string()), 0);
  ASSERT_TRUE(fs::exists(out / "forest.glb"));

  ASSERT_EQ(run(scene + "--format 3dtiles --tiles 2 -o " + out.string()), 0);
  EXPECT_FALSE(fs::exists(out / "forest.glb"));
  EXPECT_TRUE(fs::exists(out / "tileset.json"));
  EXPECT_TRUE(fs::exists(out / "meshes.bin"));
  EXPECT_TRUE(fs::is_directory(out / "tiles"));

  ASSERT_EQ(run(scene + "-o " + (out / "forest.glb").string()), 0);
  EXPECT_TRUE(fs::exists(out / "forest.glb"));
  EXPECT_EQ(files_of(out).size(), 2u) << "left: forest.glb and notes.txt only";
  EXPECT_FALSE(fs::exists(out / "tiles"));
  EXPECT_EQ(read_file(out / "notes.txt"), "mine");

  // glb tiles of another level: the old level's files go with the old tileset
  ASSERT_EQ(run(scene + "--tiles 1 -o " + (out / "forest.glb").string()), 0);
  ASSERT_TRUE(fs::is_directory(out / "tiles/1"));
  ASSERT_EQ(run(scene + "--tiles 2 -o " + (out / "forest.glb").string()), 0);
  EXPECT_FALSE(fs::exists(out / "tiles/1"));
  EXPECT_TRUE(fs::is_directory(out / "tiles/2"));
  for (const auto& [name, bytes] : files_of(out))
    EXPECT_TRUE(name == "forest.glb" || name == "notes.txt" || name == "tileset.json" ||
                name.rfind("tiles/2/", 0) == 0) << name;

  // someone else's tileset and glTF files are not ours to remove
  const fs::path other = root / "other";
  fs::create_directories(other / "tiles");
  write_file_atomic(other / "tileset.json",
                    R"({"asset":{"version":"1.1","generator":"someone"},"geometricError":1,)"
                    R"("root":{"geometricError":0,"content":{"uri":"tiles/a.glb"}}})");
  write_file_atomic(other / "tiles/a.glb", "x");
  ASSERT_EQ(run(scene + "-o " + (other / "forest.glb").string()), 0);
  EXPECT_TRUE(fs::exists(other / "tileset.json"));
  EXPECT_TRUE(fs::exists(other / "tiles/a.glb"));
  const fs::path third = root / "third";
  fs::create_directories(third);
  write_file_atomic(third / "forest.glb", "not a glb");
  ASSERT_EQ(run(scene + "--format 3dtiles -o " + third.string()), 0);
  EXPECT_EQ(read_file(third / "forest.glb"), "not a glb");
}

}  // namespace
}  // namespace sylva::exporter
