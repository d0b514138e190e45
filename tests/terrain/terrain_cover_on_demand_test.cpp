// Ground cover on demand (pipeline/terrain/ground_cover.h): a tile's surface from the noise
// alone equals the whole heightmap bit for bit, and generate_tile_cover() gives exactly the
// instance lists sylva-terrain writes (every field bitwise, 1 and 2 threads) for the CI and
// default recipes and one with an external model and twigs; per-tile exclusion discs equal
// the stage's exclusion by every plant; ids; the id-space limit; store_instances.
#include <gtest/gtest.h>

#include <tbb/global_control.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <set>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/formats/instance_list.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/formats/plants_csv.h"
#include "pipeline/recipe/recipe.h"
#include "pipeline/terrain/ground_cover.h"
#include "stages/terrain/terrain_stage.h"
#include "stages/terrain/tiles.h"
#include "terrain_test_util.h"

using namespace sylva;
using namespace sylva::terrain;
using namespace sylva::terrain::testing;

namespace {

const fs::path kRecipes = fs::path(SYLVA_SOURCE_DIR) / "recipes";

uint64_t bits(double v) { return std::bit_cast<uint64_t>(v); }

// Points of a tile where a placement can land: the corners and edges as doubles and as
// floats rounded outwards, and random float positions inside.
std::vector<glm::dvec2> probe_points(const Bounds2& b, uint64_t key, int random) {
  std::vector<glm::dvec2> pts;
  for (double x : {b.x0, b.x1, b.centre_x()})
    for (double z : {b.z0, b.z1, b.centre_z()}) {
      pts.push_back({x, z});
      pts.push_back({std::nextafter(static_cast<float>(x), 1e9f), std::nextafter(static_cast<float>(z), -1e9f)});
      pts.push_back({std::nextafter(static_cast<float>(x), -1e9f), std::nextafter(static_cast<float>(z), 1e9f)});
    }
  RandomStream r(key);
  for (int k = 0; k < random; ++k)
    pts.push_back({static_cast<float>(r.uniform(b.x0, b.x1)), static_cast<float>(r.uniform(b.z0, b.z1))});
  return pts;
}

// The surface of every leaf from the noise alone equals the heightmap: samples, heights and
// normals, bit for bit.
void expect_surfaces_match(const TerrainParams& p, uint64_t seed) {
  const CoverPlan plan(p, seed, 0);
  const TerrainLayout layout = make_layout(p);
  const Heightfield hf = build_heightfield(layout, plan.noise());
  ASSERT_EQ(hf.resolution(), plan.resolution());
  const int steps = p.tiles.leaf_vertices - 1;
  for (int64_t l = 0; l < plan.leaf_count(); ++l) {
    const TileKey key = plan.leaf_key(l);
    const TileSurface from_noise(plan, key);
    const TileSurface from_hf(hf, plan.grid().bounds(key));
    for (int gj = std::max(0, key.j * steps - 2); gj <= std::min(hf.resolution() - 1, (key.j + 1) * steps + 2); ++gj)
      for (int gi = std::max(0, key.i * steps - 2); gi <= std::min(hf.resolution() - 1, (key.i + 1) * steps + 2); ++gi) {
        ASSERT_EQ(std::bit_cast<uint32_t>(from_noise.sample(gi, gj)), std::bit_cast<uint32_t>(hf.sample(gi, gj)))
            << key.name() << " sample " << gi << "," << gj;
        ASSERT_EQ(std::bit_cast<uint32_t>(from_hf.sample(gi, gj)), std::bit_cast<uint32_t>(hf.sample(gi, gj)));
      }
    for (const glm::dvec2& q : probe_points(plan.grid().bounds(key), static_cast<uint64_t>(l), 200)) {
      ASSERT_EQ(bits(from_noise.height(q.x, q.y)), bits(hf.height(q.x, q.y))) << key.name() << " " << q.x << "," << q.y;
      ASSERT_EQ(bits(from_hf.height(q.x, q.y)), bits(hf.height(q.x, q.y)));
      const glm::dvec3 a = from_noise.normal(q.x, q.y), b = hf.normal(q.x, q.y);
      ASSERT_TRUE(bits(a.x) == bits(b.x) && bits(a.y) == bits(b.y) && bits(a.z) == bits(b.z)) << key.name();
    }
  }
}

TerrainParams recipe_terrain(const std::string& file) { return load_recipe(kRecipes / file).recipe.terrain; }

// Runs the stage with 1 and 2 threads; every leaf's list must equal the generated one,
// byte for byte in the binary encoding (every field, every float bit).
void expect_stage_lists_generated(const fs::path& recipe, const std::vector<fs::path>& twigs,
                                  const fs::path& plants, const std::string& name) {
  const fs::path d = scratch("demand_" + name);
  const LoadedRecipe lr = load_recipe(recipe);
  TerrainOptions o;
  o.recipe = recipe;
  o.sets = {"terrain.ground_cover.store_instances=true"};  // the lists to compare against
  o.twig_models = twigs;
  o.plants = plants;
  for (int threads : {1, 2}) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
    o.out = d / ("out" + std::to_string(threads));
    const nlohmann::json summary = run(o);
    // A reader's plan: the recipe and seed, the twig count from terrain.json.
    const CoverPlan plan = load_cover_plan(lr.recipe.terrain, lr.recipe.seed, o.out);
    std::vector<PlantDisc> all;
    if (!plants.empty() && plan.trunk_exclusion() > 0) {
      PlantsCheck check;
      check.terrain_width = plan.width();
      for (const PlantRow& pr : read_plants_csv(plants, check)) all.push_back(trunk_disc(plan, pr.x, pr.z, pr.trunk_radius));
    }
    int64_t instances = 0;
    for (int64_t l = 0; l < plan.leaf_count(); ++l) {
      const TileKey key = plan.leaf_key(l);
      // The discs that touch this tile (what a scene reader has around it).
      const Bounds2 b = plan.grid().bounds(key);
      std::vector<PlantDisc> near;
      for (const PlantDisc& disc : all)
        if (disc.centre.x + disc.radius >= b.x0 && disc.centre.x - disc.radius <= b.x1 &&
            disc.centre.y + disc.radius >= b.z0 && disc.centre.y - disc.radius <= b.z1)
          near.push_back(disc);
      const std::vector<Instance> generated = generate_tile_cover(plan, key, near);
      const InstanceList stored = read_instance_file(o.out / dataset::tile_instances_name(key.name()));
      ASSERT_EQ(encode_instance_binary(stored), encode_instance_binary(tile_instance_list(plan, key, generated)))
          << name << " " << threads << " threads, tile " << key.name();
      instances += static_cast<int64_t>(generated.size());
    }
    EXPECT_EQ(instances, summary["ground_cover"]["instances"].get<int64_t>());
    EXPECT_GT(instances, 0);
  }
}

std::string external_and_twigs_recipe() {
  return small_recipe(
      "  ground_cover:\n"
      "    grass: {density: 2}\n"
      "    fern1: {density: 1}\n"
      "    fern2: {density: 1}\n"
      "    fallen_leaves: {density: 2}\n"
      "    twigs: {density: 20, types_per_tile: 2}\n"
      "    models:\n"
      "      - {name: rock1, path: rock.obj, density: 30}\n"
      "      - {name: log, path: rock.obj, density: 10, y_offset: 0.05}\n");
}

}  // namespace

TEST(terrain_cover_demand, tile_surface_from_the_noise_equals_the_heightmap_bitwise) {
  expect_surfaces_match(recipe_terrain("ci.yaml"), 5);
  expect_surfaces_match(recipe_terrain("default.yaml"), 1);
  TerrainParams odd;  // an awkward width and spacing, depth 3, 5 vertices per leaf
  odd.width = 37.3;
  odd.depth = 3;
  odd.tiles.leaf_vertices = 5;
  odd.noise.frequency = 0.2;
  odd.noise.vertical_scale = 9;
  expect_surfaces_match(odd, 99);
}

TEST(terrain_cover_demand, generated_tiles_equal_the_stage_lists_ci_recipe) {
  expect_stage_lists_generated(kRecipes / "ci.yaml", {}, {}, "ci");
}

TEST(terrain_cover_demand, generated_tiles_equal_the_stage_lists_default_recipe) {
  // The default recipe places the rock model; two twig meshes as the driver would pass.
  const fs::path d = scratch("demand_default_twigs");
  write_mesh_glb(d / "twig_a.glb", synth_twig());
  write_mesh_glb(d / "twig_b.glb", synth_twig());
  expect_stage_lists_generated(kRecipes / "default.yaml", {d / "twig_a.glb", d / "twig_b.glb"}, {}, "default");
}

TEST(terrain_cover_demand, generated_tiles_equal_the_stage_lists_external_models_twigs_and_exclusion) {
  const fs::path d = scratch("demand_models");
  write_rock_obj(d);
  write_mesh_glb(d / "twig_a.glb", synth_twig());
  write_mesh_glb(d / "twig_b.glb", synth_twig());
  write_mesh_glb(d / "twig_c.glb", synth_twig());
  write_text(d / "r.yaml", external_and_twigs_recipe());
  const std::vector<fs::path> twigs{d / "twig_a.glb", d / "twig_b.glb", d / "twig_c.glb"};
  expect_stage_lists_generated(d / "r.yaml", twigs, {}, "models_run");
  // With trunk exclusion: the stage excludes around every plant of --plants; a reader gives
  // each tile only the discs that touch it and gets the same lists.
  write_text(d / "rx.yaml", external_and_twigs_recipe() + "    trunk_exclusion: 0.3\n");
  std::vector<PlantRow> plants;
  RandomStream r(3);
  for (int k = 0; k < 12; ++k) {
    PlantRow p;
    p.id = k;
    p.species = "oak";
    p.x = r.uniform(-4, 4);
    p.z = r.uniform(-4, 4);
    p.trunk_radius = r.uniform(0.05, 0.6);
    plants.push_back(p);
  }
  plants[0].x = 0, plants[0].z = 0;  // on the corner of four tiles
  plants[1].x = -2, plants[1].z = 3.9;
  write_plants_csv(d / "plants.csv", plants);
  expect_stage_lists_generated(d / "rx.yaml", twigs, d / "plants.csv", "exclusion_run");
}

TEST(terrain_cover_demand, per_tile_discs_equal_one_map_of_every_plant) {
  TerrainParams p;
  p.width = 16;
  p.depth = 2;
  p.tiles.leaf_vertices = 9;
  p.ground_cover.trunk_exclusion = 0.4;
  const CoverPlan plan(p, 11, 0);
  std::vector<PlantDisc> all;
  RandomStream r(17);
  for (int k = 0; k < 40; ++k) all.push_back(trunk_disc(plan, r.uniform(-8, 8), r.uniform(-8, 8), r.uniform(0, 0.5)));
  const ExclusionMap global(all);
  int64_t dropped = 0;
  for (int64_t l = 0; l < plan.leaf_count(); ++l) {
    const TileKey key = plan.leaf_key(l);
    const TileSurface s(plan, key);
    CoverTileStats st_all, st_near;
    const auto a = generate_tile_cover(plan, s, key, global, &st_all);
    const Bounds2 b = plan.grid().bounds(key);
    std::vector<PlantDisc> near;
    for (const auto& d : all)
      if (d.centre.x + d.radius >= b.x0 && d.centre.x - d.radius <= b.x1 && d.centre.y + d.radius >= b.z0 &&
          d.centre.y - d.radius <= b.z1)
        near.push_back(d);
    const auto n = generate_tile_cover(plan, s, key, near, &st_near);
    ASSERT_EQ(encode_instance_binary(tile_instance_list(plan, key, a)),
              encode_instance_binary(tile_instance_list(plan, key, n)));
    EXPECT_EQ(st_all.placed, st_near.placed);
    EXPECT_EQ(st_all.excluded, st_near.excluded);
    for (size_t t = 0; t < plan.types().size(); ++t) {
      EXPECT_EQ(st_all.placed[t] + st_all.excluded[t], plan.count(l, t));
      dropped += st_all.excluded[t];
    }
    // Nothing inside a disc; exclusion only drops or moves instances, ids stay those of the plan.
    for (const Instance& in : a) {
      for (const auto& d : all) EXPECT_GE(std::hypot(in.position.x - d.centre.x, in.position.z - d.centre.y), d.radius - 1e-5);
      EXPECT_GE(in.id, plan.first_id(l, 0));
      EXPECT_LT(in.id, plan.first_id(l, 0) + plan.leaf_total(l));
    }
    // No discs at all = no exclusion, the same as an empty map.
    EXPECT_EQ(generate_tile_cover(plan, s, key), generate_tile_cover(plan, s, key, ExclusionMap()));
  }
  EXPECT_GE(dropped, 0);
}

TEST(terrain_cover_demand, ids_are_contiguous_tile_major_then_type_order) {
  TerrainParams p;
  p.width = 24;
  p.depth = 3;
  p.tiles.leaf_vertices = 5;
  p.ground_cover.models.push_back({"rock", "rock.obj", "rock", 2.0, 0.3, {0.75, 1.2}, -0.1, 0.1});
  const CoverPlan plan(p, 3, 2);
  ASSERT_EQ(plan.types().size(), 6u);  // grass, fern1, fern2, fallen_leaf, twig, model:rock
  EXPECT_EQ(plan.types()[4].name, "twig");
  EXPECT_EQ(plan.types()[5].name, "model:rock");
  ASSERT_EQ(plan.models().size(), 7u);  // grass, fern1, fern2, fallen_leaf, twig0, twig1, rock
  EXPECT_EQ(plan.models()[5].name, "twig1");
  EXPECT_EQ(plan.models()[6].lods, std::vector<std::string>{"ground_cover/rock_lod0.glb"});
  int64_t planned = 0;
  for (const auto& t : plan.types()) planned += t.total;
  EXPECT_EQ(plan.planned_total(), planned);
  uint32_t next = kGroundCoverIdBase;
  std::set<uint32_t> seen;
  for (int64_t l = 0; l < plan.leaf_count(); ++l) {
    EXPECT_EQ(plan.leaf_index(plan.leaf_key(l)), l);
    EXPECT_EQ(plan.grid().index(plan.leaf_key(l)), (plan.grid().level_count(3) - 1) / 3 + l);
    int64_t sum = 0;
    for (size_t t = 0; t < plan.types().size(); ++t) {
      EXPECT_EQ(plan.first_id(l, t), next + sum);
      sum += plan.count(l, t);
    }
    EXPECT_EQ(plan.leaf_total(l), sum);
    const auto cover = generate_tile_cover(plan, plan.leaf_key(l));
    ASSERT_EQ(static_cast<int64_t>(cover.size()), sum);
    for (size_t k = 0; k < cover.size(); ++k) {
      EXPECT_EQ(cover[k].id, next + k);  // no exclusion: every planned id, in order
      EXPECT_TRUE(seen.insert(cover[k].id).second);
    }
    next += static_cast<uint32_t>(sum);
  }
  EXPECT_EQ(next - kGroundCoverIdBase, planned);
}

TEST(terrain_cover_demand, recipes_beyond_the_id_space_are_refused_with_the_key) {
  const fs::path d = scratch("demand_ids");
  // w = 8 km: 1.08e9 ground-cover instances (grass 2.3·20·w²/3 alone 9.8e8), past the
  // 2^30 - 1 ids even with the instance limits raised.
  write_text(d / "r.yaml", "sylva_recipe: 1\nname: big\nterrain:\n  width: 8000\n  depth: 0\n"
                           "  tiles: {leaf_vertices: 2}\n"
                           "  ground_cover: {max_instances: 3e9}\n"
                           "quadtree: {max_instances: 4e9}\n");
  try {
    load_recipe(d / "r.yaml");
    FAIL() << "accepted";
  } catch (const LimitError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("ground-cover ids"), std::string::npos) << m;
    EXPECT_NE(m.find("terrain.width"), std::string::npos) << m;
    EXPECT_NE(m.find("r.yaml:4:10"), std::string::npos) << m;
  }
  // The plan refuses it too (a caller that skipped the recipe validation).
  TerrainParams p;
  p.width = 8000;
  p.depth = 0;
  p.tiles.leaf_vertices = 2;
  EXPECT_THROW(CoverPlan(p, 1, 0), LimitError);
  // Just inside: the last id is 2^31 - 2, which the renderer's 2^31 + id keeps below 2^32 - 1.
  EXPECT_EQ(static_cast<int64_t>(kGroundCoverIdBase) + kMaxGroundCoverInstances - 1, (int64_t{1} << 31) - 2);
}

TEST(terrain_cover_demand, load_cover_plan_refuses_a_foreign_terrain_folder) {
  const fs::path d = scratch("demand_foreign");
  write_text(d / "r.yaml", small_recipe("  ground_cover: {grass: {density: 1}}\n"));
  TerrainOptions o;
  o.recipe = d / "r.yaml";
  o.out = d / "out";
  run(o);
  const LoadedRecipe lr = load_recipe(o.recipe);
  EXPECT_EQ(twig_models_of_terrain_info(o.out / "terrain.json"), 0u);
  EXPECT_NO_THROW(load_cover_plan(lr.recipe.terrain, lr.recipe.seed, o.out));
  EXPECT_THROW(load_cover_plan(lr.recipe.terrain, lr.recipe.seed + 1, o.out), InputError);
  TerrainParams denser = lr.recipe.terrain;
  denser.ground_cover.grass.density = 2;
  EXPECT_THROW(load_cover_plan(denser, lr.recipe.seed, o.out), InputError);
  EXPECT_THROW(load_cover_plan(lr.recipe.terrain, lr.recipe.seed, d / "nowhere"), IoError);
}

TEST(terrain_cover_demand, store_instances_false_stores_no_lists_and_a_reader_regenerates_them) {
  const fs::path d = scratch("demand_nostore");
  const fs::path recipe = kRecipes / "ci.yaml";
  TerrainOptions o;
  o.recipe = recipe;
  o.out = d / "stored";
  const nlohmann::json with = run(o);
  o.out = d / "regenerated";
  o.sets = {"terrain.ground_cover.store_instances=false"};
  const nlohmann::json without = run(o);
  // Everything but the lists and the summary's two keys is the same bytes.
  auto a = tree(d / "stored"), b = tree(d / "regenerated");
  EXPECT_TRUE(std::erase_if(a, [](const auto& kv) { return kv.first.starts_with(std::string(dataset::kInstancesDir) + "/"); }) > 0);
  EXPECT_FALSE(fs::exists(d / "regenerated" / dataset::kInstancesDir));
  a.erase(dataset::kTerrainInfoName), b.erase(dataset::kTerrainInfoName);
  EXPECT_EQ(a, b);
  EXPECT_FALSE(without["ground_cover"]["instances_stored"].get<bool>());
  EXPECT_TRUE(without["ground_cover"]["folder"].is_null());
  EXPECT_EQ(without["ground_cover"]["types"], with["ground_cover"]["types"]);  // placed, excluded
  EXPECT_EQ(without["ground_cover"]["cover_params"], with["ground_cover"]["cover_params"]);
  // A reader of the folder without lists regenerates the other run's lists bit for bit.
  const LoadedRecipe lr = load_recipe(recipe);
  const CoverPlan plan = load_cover_plan(lr.recipe.terrain, lr.recipe.seed, d / "regenerated");
  int64_t n = 0;
  for (int64_t l = 0; l < plan.leaf_count(); ++l) {
    const TileKey key = plan.leaf_key(l);
    const std::vector<Instance> cover = generate_tile_cover(plan, key);
    EXPECT_EQ(encode_instance_binary(read_instance_file(d / "stored" / dataset::tile_instances_name(key.name()))),
              encode_instance_binary(tile_instance_list(plan, key, cover)));
    n += static_cast<int64_t>(cover.size());
  }
  EXPECT_EQ(n, with["ground_cover"]["instances"].get<int64_t>());
  // Rerunning without lists over a folder that has them removes them (terrain.json would
  // otherwise contradict the folder).
  o.out = d / "stored";
  run(o);
  EXPECT_FALSE(fs::exists(d / "stored" / dataset::kInstancesDir));
  EXPECT_EQ(tree(d / "stored"), tree(d / "regenerated"));
  // A reader whose terrain section differs from the run's is told so, naming terrain.json.
  TerrainParams other = lr.recipe.terrain;
  other.ground_cover.grass.scale *= 1.5;  // changes no count, only the instances
  try {
    load_cover_plan(other, lr.recipe.seed, d / "regenerated");
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(dataset::kTerrainInfoName), std::string::npos) << e.what();
  }
  // store_instances itself is not part of the generation's parameters.
  other = lr.recipe.terrain;
  other.ground_cover.store_instances = !other.ground_cover.store_instances;
  EXPECT_EQ(cover_params_hash(other), cover_params_hash(lr.recipe.terrain));
}

TEST(terrain_cover_demand, store_instances_false_with_trunk_exclusion_is_refused_at_its_key) {
  const fs::path d = scratch("demand_nostore_exclusion");
  write_text(d / "r.yaml", small_recipe("  ground_cover:\n    trunk_exclusion: 0.3\n    store_instances: false\n"));
  std::vector<PlantRow> plants(1);
  plants[0].id = 1, plants[0].species = "oak", plants[0].trunk_radius = 0.2;
  write_plants_csv(d / "plants.csv", plants);
  const RunResult r = run_tool("--recipe '" + (d / "r.yaml").string() + "' --plants '" + (d / "plants.csv").string() +
                                   "' -o '" + (d / "out").string() + "'",
                               d);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("r.yaml:11:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("store_instances"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out" / dataset::kTerrainInfoName));  // nothing written
  // Without --plants there is nothing to exclude: accepted.
  const RunResult ok = run_tool("--recipe '" + (d / "r.yaml").string() + "' -o '" + (d / "out").string() + "'", d);
  EXPECT_EQ(ok.code, 0) << ok.output;
}

// Farm parts of the tiles (stages/terrain/tile_parts.h): three part tasks (any order) and a
// run that takes its tiles from them give the one-process terrain folder byte for byte; a
// part task writes nothing into the terrain folder; a foreign or damaged part is refused.
TEST(terrain_tile_parts, parts_and_merge_give_the_one_process_terrain) {
  const fs::path d = scratch("tile_parts");
  TerrainOptions o;
  o.recipe = kRecipes / "ci.yaml";
  o.sets = {"terrain.ground_cover.store_instances=false"};
  o.out = d / "one";
  run(o);
  TerrainOptions part = o;
  part.out = d / "merged";
  part.parts_dir = d / "parts";
  part.parts = 3;
  for (int k : {2, 0, 1}) {
    part.part = k;
    run(part);
  }
  EXPECT_FALSE(fs::exists(d / "merged"));
  TerrainOptions merge = part;
  merge.part = -1;
  merge.merge = true;
  run(merge);
  EXPECT_EQ(tree(d / "merged"), tree(d / "one"));
  // More parts than tiles (21 at depth 2): refused.
  TerrainOptions many = part;
  many.parts = 22, many.part = 0;
  EXPECT_THROW(run(many), InputError);
  // A part made with another seed, then a damaged tile: refused, naming the part.
  const auto before = tree(d / "merged");
  TerrainOptions foreign = part;
  foreign.part = 1;
  foreign.seed = 99;
  run(foreign);
  try {
    run(merge);
    FAIL() << "took the tiles of a part made with another seed";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("other inputs"), std::string::npos) << e.what();
  }
  part.part = 1;
  run(part);
  fs::path some_tile;
  for (const auto& e : fs::directory_iterator(d / "parts/part-1-of-3"))
    if (e.path().extension() == ".glb") some_tile = e.path();
  ASSERT_FALSE(some_tile.empty());
  write_text(some_tile, "not a tile");
  EXPECT_THROW(run(merge), IoError);
  EXPECT_EQ(tree(d / "merged"), before);
}
