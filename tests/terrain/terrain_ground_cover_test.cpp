// Ground cover: counts, placement on the surface, meshes, Assimp import, and the stage run
// (determinism across threads, bad input, exit codes).
#include <gtest/gtest.h>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
#include <tbb/global_control.h>

#include <cmath>
#include <numeric>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"
#include "pipeline/formats/instance_list.h"
#include "pipeline/formats/plants_csv.h"
#include "pipeline/recipe/estimates.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/terrain/heightfield.h"
#include "stages/terrain/ground_cover.h"
#include "stages/terrain/model_import.h"
#include "stages/terrain/terrain_stage.h"
#include "terrain_test_util.h"

using namespace sylva;
using namespace sylva::terrain;
using namespace sylva::terrain::testing;

TEST(terrain_cover, density_formula_and_exact_distribution) {
  // n_I = d0·ρ·w²/n_T: the reference's default scene (w 100): grass 153 333, ferns 1 533.
  EXPECT_EQ(std::floor(cover_instance_count(kBillboardBaseDensity, 20.0, 100, 3)), 153333);
  EXPECT_EQ(std::floor(cover_instance_count(kBillboardBaseDensity, 0.2, 100, 3)), 1533);
  EXPECT_EQ(std::floor(cover_instance_count(kFallenLeafBaseDensity, 1.0, 100, 1)), 13000);
  EXPECT_EQ(std::floor(cover_instance_count(kTwigBaseDensity, 1.0, 100, 1)), 400);
  EXPECT_EQ(std::floor(cover_instance_count(kModelBaseDensity, 1.0, 100, 1)), 200);
  for (int64_t total : {0, 1, 255, 256, 257, 1533, 153333}) {
    auto c = distribute_counts(total, 256, 99);
    EXPECT_EQ(std::accumulate(c.begin(), c.end(), int64_t{0}), total);
    auto [lo, hi] = std::minmax_element(c.begin(), c.end());
    EXPECT_LE(*hi - *lo, 1);
  }
  // The remainder goes to different tiles for different types.
  EXPECT_NE(distribute_counts(100, 256, 1), distribute_counts(100, 256, 2));
}

TEST(terrain_cover, instances_lie_on_the_surface_inside_their_tile) {
  Heightfield hf(8.0, 33);
  for (int j = 0; j < 33; ++j)
    for (int i = 0; i < 33; ++i) hf.at(i, j) = static_cast<float>(std::sin(i * 0.4) + 0.3 * j);
  QuadtreeGrid g(8.0, 2);
  CoverType t;
  t.name = "grass";
  t.models = {0};
  t.placement = {0.7, 0.75, 1.2, 0.25, 0.1};
  const TileKey key{2, 1, 3};
  const Bounds2 b = g.bounds(key);
  TilePlacement tp = place_in_tile(t, key, b, 500, 77, TileSurface(hf, b), ExclusionMap(), 5);
  ASSERT_EQ(tp.instances.size(), 500u);
  for (size_t k = 0; k < tp.instances.size(); ++k) {
    const Instance& in = tp.instances[k];
    EXPECT_EQ(in.id, 77 + k);
    EXPECT_GE(in.position.x, b.x0);
    EXPECT_LE(in.position.x, b.x1);
    EXPECT_GE(in.position.z, b.z0);
    EXPECT_LE(in.position.z, b.z1);
    EXPECT_NEAR(in.position.y - 0.25, hf.height(in.position.x, in.position.z), 1e-5);
    EXPECT_GE(in.scale.x, 0.7f * 0.75f - 1e-6f);
    EXPECT_LT(in.scale.x, 0.7f * 1.2f + 1e-6f);
    EXPECT_NEAR(glm::length(in.rotation), 1.0f, 1e-6f);
    // Tilt ≤ π·0.1: the rotated up vector stays within 18° of +y.
    glm::quat q(in.rotation.w, in.rotation.x, in.rotation.y, in.rotation.z);
    EXPECT_GE((q * glm::vec3(0, 1, 0)).y, std::cos(0.1 * kPi) - 1e-5);
  }
}

TEST(terrain_cover, trunk_exclusion_keeps_discs_free) {
  Heightfield hf(8.0, 9);
  QuadtreeGrid g(8.0, 0);
  CoverType t;
  t.name = "leaf";
  t.models = {0};
  std::vector<PlantDisc> discs{{{0, 0}, 1.5}, {{2.5, -2}, 0.8}};
  ExclusionMap ex(discs);
  TilePlacement tp = place_in_tile(t, {0, 0, 0}, g.bounds({0, 0, 0}), 2000, 0, TileSurface(hf, g.bounds({0, 0, 0})), ex, 1);
  EXPECT_EQ(tp.instances.size() + static_cast<size_t>(tp.excluded), 2000u);
  EXPECT_GT(tp.instances.size(), 1990u);  // 32 retries almost always find a free spot
  for (const auto& in : tp.instances)
    for (const auto& d : discs)
      EXPECT_GE(std::hypot(in.position.x - d.centre.x, in.position.z - d.centre.y), d.radius - 1e-5);
}

TEST(terrain_cover, crossed_billboards_tilted_and_turned) {
  BillboardParams b;  // grass: 4 boards, 1 × 0.35
  Mesh hi = build_billboard_mesh("grass", b, 0, 123);
  Mesh lo = build_billboard_mesh("grass", b, 1, 123);
  ASSERT_EQ(hi.primitives[0].positions.size(), 16u);
  ASSERT_EQ(lo.primitives[0].positions.size(), 8u);
  EXPECT_TRUE(hi.primitives[0].double_sided);
  EXPECT_EQ(hi.primitives[0].material, "grass");
  for (int k = 0; k < 4; ++k) {
    const auto& p = hi.primitives[0].positions;
    // Board up = top-left minus bottom-left corner; its angle to +y is the tilt φ.
    glm::vec3 up = glm::normalize(p[static_cast<size_t>(4 * k + 3)] - p[static_cast<size_t>(4 * k)]);
    const double phi = std::acos(up.y);
    EXPECT_GE(phi, 4 * kPi / 24 - 1e-5);
    EXPECT_LT(phi, 10 * kPi / 24 + 1e-5);
    EXPECT_NEAR(glm::length(p[static_cast<size_t>(4 * k + 3)] - p[static_cast<size_t>(4 * k)]), 0.35f, 1e-5f);
  }
  // Low LOD: two upright perpendicular boards.
  const auto& n = lo.primitives[0].normals;
  EXPECT_NEAR(glm::dot(n[0], n[4]), 0.0f, 1e-6f);
  EXPECT_NEAR(n[0].y, 0.0f, 1e-6f);
  EXPECT_NEAR(n[4].y, 0.0f, 1e-6f);
  // Deterministic for the key, different for another.
  EXPECT_EQ(encode_mesh_glb(hi), encode_mesh_glb(build_billboard_mesh("grass", b, 0, 123)));
  EXPECT_NE(encode_mesh_glb(hi), encode_mesh_glb(build_billboard_mesh("grass", b, 0, 124)));
}

TEST(terrain_cover, twigs_lie_flat_and_leaves_are_flat_quads) {
  // An upright twig in model units: laid flat, scaled to metres, resting on y = 0.
  Mesh t = prepare_twig(synth_twig(), "twig0_lod0", 0.5, "auto");
  glm::vec3 lo(1e9f), hi(-1e9f);
  for (const auto& v : t.primitives[0].positions) lo = glm::min(lo, v), hi = glm::max(hi, v);
  EXPECT_FLOAT_EQ(lo.y, 0.0f);
  EXPECT_NEAR(hi.y, 0.2f, 1e-6f);  // 2 × radius 0.2 × 0.5
  EXPECT_NEAR(hi.z, 3.0f, 1e-6f);  // the growth axis (6 model units) now runs along +z
  EXPECT_EQ(t.primitives[0].material, "twig");
  EXPECT_EQ(t.extras["units"], "metres");
  for (const auto& n : t.primitives[0].normals) EXPECT_NEAR(n.z, 0.0f, 1e-6f);  // radial normals stay ⊥ to the axis
  // sylva-mesh output is already flat and in metres: kept as it is (apart from resting on 0).
  Mesh flat = t;
  flat.extras = {{"units", "metres"}, {"species", "twig"}};
  Mesh again = prepare_twig(flat, "twig1_lod0", 0.5, "auto");
  EXPECT_EQ(again.primitives[0].positions, t.primitives[0].positions);
  EXPECT_EQ(again.extras["source_extras"]["species"], "twig");
  Mesh forced = prepare_twig(flat, "twig1_lod0", 0.5, "always");
  EXPECT_NE(forced.primitives[0].positions, t.primitives[0].positions);
  Mesh leaf = build_fallen_leaf_mesh(FallenLeafParams{});
  for (const auto& v : leaf.primitives[0].positions) EXPECT_FLOAT_EQ(v.y, 0.01f);
  const auto& ix = leaf.primitives[0].indices;
  const auto& lp = leaf.primitives[0].positions;
  EXPECT_GT(glm::cross(lp[ix[1]] - lp[ix[0]], lp[ix[2]] - lp[ix[0]]).y, 0);
}

TEST(terrain_cover, assimp_imports_an_obj_with_its_texture) {
  fs::path d = scratch("obj");
  write_rock_obj(d);
  ImportedModel m = import_model(d / "rock.obj", "rock1", "rock");
  ASSERT_EQ(m.mesh.primitives.size(), 1u);
  const auto& p = m.mesh.primitives[0];
  EXPECT_EQ(p.material, "rock");
  EXPECT_EQ(p.indices.size(), 36u);  // 6 quads → 12 triangles
  ASSERT_EQ(p.normals.size(), p.positions.size());
  ASSERT_EQ(p.tangents.size(), p.positions.size());
  ASSERT_EQ(p.uvs.size(), p.positions.size());
  for (size_t v = 0; v < p.positions.size(); ++v) {
    EXPECT_NEAR(glm::length(p.normals[v]), 1.0f, 1e-5f);
    EXPECT_NEAR(glm::length(glm::vec3(p.tangents[v])), 1.0f, 1e-5f);
    EXPECT_NEAR(glm::dot(glm::vec3(p.tangents[v]), p.normals[v]), 0.0f, 1e-5f);
  }
  float ymax = 0;
  for (const auto& v : p.positions) ymax = std::max(ymax, v.y);
  EXPECT_FLOAT_EQ(ymax, 2.0f);
  ASSERT_EQ(m.textures.size(), 1u);
  EXPECT_EQ(m.textures[0].relative, "textures/rock1/stone.png");
  EXPECT_EQ(m.mesh.extras["textures"]["rock"]["diffuse"], "textures/rock1/stone.png");
  EXPECT_EQ(m.mesh.extras["source"], "rock.obj");  // never an absolute path
  fs::path outdir = d / "out";
  copy_textures(m, outdir);
  EXPECT_EQ(slurp(outdir / "textures/rock1/stone.png"), slurp(d / "textures/stone.png"));

  // Missing and unreadable models: the path and Assimp's reason.
  try {
    import_model(d / "nope.obj", "x", "rock");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nope.obj"), std::string::npos);
  }
  write_text(d / "bad.ply", "ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n");
  try {
    import_model(d / "bad.ply", "x", "rock");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.ply"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cannot import"), std::string::npos) << e.what();
  }
}

// ---- the whole stage ------------------------------------------------------------------

namespace {
std::string full_recipe() {
  return small_recipe(
      "  ground_cover:\n"
      "    grass: {density: 2}\n"
      "    fern1: {density: 1}\n"
      "    fern2: {density: 1}\n"
      "    fallen_leaves: {density: 2}\n"
      "    twigs: {density: 20}\n"
      "    models:\n"
      "      - {name: rock1, path: rock.obj, density: 30}\n");
}
}  // namespace

TEST(terrain_stage, all_kinds_counts_and_byte_identical_for_1_and_2_threads) {
  fs::path d = scratch("stage");
  write_rock_obj(d);
  write_mesh_glb(d / "twig_a.glb", synth_twig());
  write_mesh_glb(d / "twig_b.glb", synth_twig());
  write_text(d / "r.yaml", full_recipe());
  TerrainOptions o;
  o.recipe = d / "r.yaml";
  o.twig_models = {d / "twig_a.glb", d / "twig_b.glb"};
  nlohmann::json s1, s2;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    o.out = d / "out1";
    s1 = run(o);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    o.out = d / "out2";
    s2 = run(o);
  }
  auto a = tree(d / "out1"), b = tree(d / "out2");
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [k, v] : a) EXPECT_TRUE(b.count(k) && b[k] == v) << k << " differs";
  EXPECT_TRUE(a.count("heightmap.exr"));
  EXPECT_EQ(a.count("tiles/L0_0_0.glb") + a.count("tiles/L2_3_3.glb"), 2u);
  for (const char* f : {"ground_cover/grass_lod0.glb", "ground_cover/grass_lod1.glb", "ground_cover/fern2_lod1.glb",
                        "ground_cover/fallen_leaf_lod0.glb", "ground_cover/twig1_lod0.glb",
                        "ground_cover/rock1_lod0.glb", "ground_cover/textures/rock1/stone.png"})
    EXPECT_TRUE(a.count(f)) << f;
  for (const auto& [k, v] : a) EXPECT_EQ(v.find(d.string()), std::string::npos) << k << " holds an absolute path";

  // Counts equal the formula, summed over the per-tile lists.
  const double w2 = 64;
  std::map<std::string, int64_t> expect{{"grass", static_cast<int64_t>(2.30 * 2 * w2 / 3)},
                                        {"fern1", static_cast<int64_t>(2.30 * 1 * w2 / 3)},
                                        {"fallen_leaf", static_cast<int64_t>(1.30 * 2 * w2)},
                                        {"twig", static_cast<int64_t>(0.04 * 20 * w2)},
                                        {"model:rock1", static_cast<int64_t>(0.02 * 30 * w2)}};
  for (const auto& [name, n] : expect) EXPECT_EQ(s1["ground_cover"]["types"][name]["placed"], n) << name;
  std::map<std::string, int64_t> counted;
  std::set<uint32_t> ids;
  Heightfield hf = read_heightmap_exr(d / "out1" / "heightmap.exr");
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) {
      InstanceList l = read_instance_file(d / "out1" / "instances" / ("L2_" + std::to_string(i) + "_" + std::to_string(j) + ".inst"));
      EXPECT_EQ(l.tile_level, 2);
      for (const auto& in : l.instances) {
        const std::string& model = l.models[in.model].name;
        counted[model.rfind("twig", 0) == 0 ? "twig" : model == "rock1" ? "model:rock1" : model]++;
        EXPECT_TRUE(ids.insert(in.id).second);
        const double off = model == "rock1" ? -0.1 : 0.0;
        EXPECT_NEAR(in.position.y - off, hf.height(in.position.x, in.position.z), 1e-5) << model;
        // Binned in the leaf tile that contains it.
        EXPECT_GE(in.position.x, -4 + i * 2.0f);
        EXPECT_LE(in.position.x, -4 + (i + 1) * 2.0f);
      }
    }
  for (const auto& [name, n] : expect) EXPECT_EQ(counted[name], n) << name;
}

TEST(terrain_stage, bad_input_exits_with_a_clear_error_and_writes_nothing) {
  fs::path d = scratch("bad");
  auto expect_fail = [&](const std::string& recipe, int code, const std::string& needle,
                         const std::string& extra = "") {
    write_text(d / "r.yaml", recipe);
    fs::remove_all(d / "out");
    RunResult r = run_tool("--recipe '" + (d / "r.yaml").string() + "' -o '" + (d / "out").string() + "' " + extra, d);
    EXPECT_EQ(r.code, code) << r.output;
    EXPECT_NE(r.output.find(needle), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(d / "out")) << "something was written for: " << needle;
  };
  const std::string head = "sylva_recipe: 1\nname: t\nterrain:\n";
  expect_fail(head + "  width: 0\n", 2, "r.yaml:4:10: 'terrain.width'");
  expect_fail(head + "  width: -5\n", 2, "'terrain.width'");
  expect_fail(head + "  depth: 11\n", 2, "'terrain.depth': expected a value in [0, 10]");
  expect_fail(head + "  tiles: {leaf_vertices: 9, vertices: [3, 4, 9]}\n  depth: 2\n", 2,
              "terrain.tiles.vertices[1]");
  expect_fail(head + "  tiles: {leaf_vertices: 5000}\n", 2, "'terrain.tiles.leaf_vertices'");
  expect_fail(head + "  ground_cover: {grass: {density: 1e6}}\n", 4,
              "terrain.ground_cover.max_instances");
  expect_fail(head + "  depth: 9\n", 4, "terrain.tiles.max_vertices");
  expect_fail(head + "  ground_cover:\n    models: [{name: log, path: missing/log.fbx}]\n", 2, "missing/log.fbx");
  write_text(d / "broken.obj", "v 1 2\nf 1 2 9\nnonsense\n");
  expect_fail(head + "  ground_cover:\n    models: [{name: rock, path: broken.obj}]\n", 2, "broken.obj");
  expect_fail(head + "  ground_cover: {twigs: {required: true}}\n", 2, "--twig-model");
  expect_fail(head + "  depth: 1\n", 3, "twig.glb", "--twig-model '" + (d / "twig.glb").string() + "'");
}

TEST(terrain_stage, executable_writes_text_twin_and_cat_prints_it) {
  fs::path d = scratch("exe");
  write_text(d / "r.yaml", small_recipe("  ground_cover: {grass: {density: 1}}\n"));
  RunResult r = run_tool("--recipe '" + (d / "r.yaml").string() + "' -o '" + (d / "bin").string() + "' -j 2", d);
  ASSERT_EQ(r.code, 0) << r.output;
  r = run_tool("--recipe '" + (d / "r.yaml").string() + "' -o '" + (d / "txt").string() + "' --format text", d);
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string text = slurp(d / "txt/instances/L2_1_2.inst");
  EXPECT_EQ(text.rfind("sylva-instances 1\n", 0), 0u);
  EXPECT_EQ(read_instance_file(d / "bin/instances/L2_1_2.inst"), parse_instance_text(text, "t"));
  r = run_tool("cat '" + (d / "bin/instances/L2_1_2.inst").string() + "'", d);
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.output, text);
  // A rerun with a smaller depth leaves no stale tiles of the old one.
  r = run_tool("--recipe '" + (d / "r.yaml").string() + "' -o '" + (d / "bin").string() + "' --set terrain.depth=1", d);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_FALSE(fs::exists(d / "bin/tiles/L2_0_0.glb"));
  EXPECT_FALSE(fs::exists(d / "bin/instances/L2_0_0.inst"));
  EXPECT_TRUE(fs::exists(d / "bin/instances/L1_1_1.inst"));
}

TEST(terrain_stage, plants_csv_excludes_ground_cover_around_trunks) {
  fs::path d = scratch("plants");
  write_text(d / "r.yaml", small_recipe("  ground_cover:\n    trunk_exclusion: 0.5\n    twigs: {density: 0}\n"));
  std::vector<PlantRow> plants(2);
  plants[0].id = 0, plants[0].species = "oak", plants[0].x = 0.5, plants[0].z = 0.5, plants[0].trunk_radius = 0.3;
  plants[1].id = 1, plants[1].species = "pine", plants[1].x = -2.5, plants[1].z = 1.5, plants[1].trunk_radius = 0.2;
  write_plants_csv(d / "plants.csv", plants);
  TerrainOptions o;
  o.recipe = d / "r.yaml";
  o.plants = d / "plants.csv";
  o.out = d / "out";
  nlohmann::json s = run(o);
  int64_t checked = 0;
  for (const auto& e : fs::directory_iterator(d / "out" / "instances"))
    for (const auto& in : read_instance_file(e.path()).instances) {
      EXPECT_GE(std::hypot(in.position.x - 0.5, in.position.z - 0.5), 0.8 - 1e-5);
      EXPECT_GE(std::hypot(in.position.x + 2.5, in.position.z - 1.5), 0.7 - 1e-5);
      ++checked;
    }
  EXPECT_EQ(checked, s["ground_cover"]["instances"].get<int64_t>());
  EXPECT_GT(checked, 900);
  // A bad row names the file, line and column; a stem outside the terrain is bad input.
  std::string text = format_plants_csv(plants);
  write_text(d / "plants.csv", text.substr(0, text.rfind("1,pine,-2.5")) + "1,pine,abc" +
                                   text.substr(text.rfind("1,pine,-2.5") + 11));
  o.out = d / "out2";
  try {
    run(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("plants.csv:4:8: column 'x': 'abc' is not a finite number"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(d / "out2"));
  plants[1].x = 1e3;
  write_plants_csv(d / "plants.csv", plants);
  try {
    run(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("column 'x': 1000 is outside the terrain"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(d / "out2"));
}
