#include "stages/quadtree/quadtree_stage.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <glm/gtc/quaternion.hpp>
#include <nlohmann/json.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/formats/binary_io.h"
#include "pipeline/core/hash.h"
#include "pipeline/core/log.h"
#include "pipeline/core/text.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/formats/instance_list.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/formats/plants_csv.h"
#include "pipeline/recipe/recipe.h"
#include "pipeline/scene/paged.h"
#include "pipeline/terrain/ground_cover.h"
#include "pipeline/terrain/heightfield.h"
#include "pipeline/terrain/quadtree_grid.h"
#include "stages/quadtree/streamed.h"

namespace sylva::quadtree {

namespace fs = std::filesystem;
using scene::Aabb;

namespace {

Aabb mesh_bounds(const fs::path& file) {
  Mesh m = read_mesh_glb(file);
  Aabb b;
  for (const auto& p : m.primitives)
    for (const auto& v : p.positions) b.extend(glm::dvec3(v));
  return b;
}

// terrain.json's ground_cover.instances_stored (true when absent: a terrain folder from
// before the parameter, or no terrain.json, stores its lists).
bool cover_instances_stored(const fs::path& terrain_dir) {
  const fs::path file = terrain_dir / dataset::kTerrainInfoName;
  std::error_code ec;
  if (!fs::exists(file, ec)) return true;
  const auto j = nlohmann::json::parse(read_file(file), nullptr, false);
  if (!j.is_object() || !j.contains("ground_cover") || !j["ground_cover"].is_object()) return true;
  const auto& gc = j["ground_cover"];
  if (!gc.contains("instances_stored")) return true;
  if (!gc["instances_stored"].is_boolean())
    throw InputError(SourceLoc{file.generic_string()}, "'ground_cover.instances_stored' is not a boolean");
  return gc["instances_stored"].get<bool>();
}

std::string rel_to(const fs::path& file, const fs::path& base_dir) {
  std::error_code ec;
  fs::path a = fs::absolute(file, ec), b = fs::absolute(base_dir.empty() ? "." : base_dir, ec);
  return fs::relative(a, b, ec).generic_string();
}

}  // namespace

// ---- the parts of a scene both builders share ------------------------------------------

namespace {

// What both the in-memory build and the streamed write start from: the recipe, the
// heightmap, the node headers (terrain bounds and tiles), and the model pool's local bounds.
struct Head {
  LoadedRecipe lr;
  fs::path scene_dir;
  scene::Scene s;             // width, depth, nodes with their terrain bounds and tiles
  terrain::Heightfield hf;
  std::vector<Aabb> model_local;  // pool index -> local bounds (coarsest LOD)
  std::optional<terrain::CoverPlan> plan;  // set when the cover is regenerated, not stored
};

Head read_head(const Options& o) {
  if (o.out.empty()) throw InputError(SourceLoc{"-o"}, "missing the output scene file (-o FILE)");
  if (o.terrain.empty()) throw InputError(SourceLoc{"--terrain"}, "missing --terrain DIR");
  Head h{load_recipe(o.recipe, o.sets), o.out.parent_path(), {}, {}, {}, {}};
  const Recipe& r = h.lr.recipe;
  scene::Scene& s = h.s;
  s.width = r.terrain.width;
  s.depth = r.terrain.depth;
  if (s.depth > scene::kMaxSceneDepth)
    throw LimitError("terrain.depth " + std::to_string(s.depth) + " exceeds the scene's limit of " +
                     std::to_string(scene::kMaxSceneDepth));
  terrain::QuadtreeGrid grid(s.width, s.depth);
  s.nodes.resize(static_cast<size_t>(grid.node_count()));

  // ---- terrain: tiles and their height bounds
  h.hf = terrain::read_heightmap_exr(o.terrain / dataset::kHeightmapName);
  const terrain::Heightfield& hf = h.hf;
  if (std::abs(hf.width() - s.width) > 1e-9 * s.width)
    throw InputError(SourceLoc{(o.terrain / dataset::kHeightmapName).string()},
                     "heightmap width " + format_double(hf.width()) + " m differs from terrain.width " +
                         format_double(s.width) + " m (rerun sylva-terrain with this recipe)");
  double skirt = 0;
  {
    std::error_code ec;
    if (fs::exists(o.terrain / dataset::kTerrainInfoName, ec)) {
      auto j = nlohmann::json::parse(read_file(o.terrain / dataset::kTerrainInfoName), nullptr, false);
      // {"tiles": {"skirt_depth": metres, ...}, ...}
      if (j.is_object() && j.contains("tiles") && j["tiles"].is_object() &&
          j["tiles"].contains("skirt_depth") && j["tiles"]["skirt_depth"].is_number())
        skirt = j["tiles"]["skirt_depth"].get<double>();
    }
  }
  const int n = hf.resolution();
  const int64_t leaves_side = grid.side(s.depth);
  for (int j = 0; j < leaves_side; ++j)
    for (int i = 0; i < leaves_side; ++i) {
      int i0 = static_cast<int>(std::floor(double(i) * (n - 1) / leaves_side));
      int i1 = static_cast<int>(std::ceil(double(i + 1) * (n - 1) / leaves_side));
      int j0 = static_cast<int>(std::floor(double(j) * (n - 1) / leaves_side));
      int j1 = static_cast<int>(std::ceil(double(j + 1) * (n - 1) / leaves_side));
      double lo = INFINITY, hi = -INFINITY;
      for (int b = j0; b <= std::min(j1, n - 1); ++b)
        for (int a = i0; a <= std::min(i1, n - 1); ++a) {
          lo = std::min(lo, double(hf.sample(a, b)));
          hi = std::max(hi, double(hf.sample(a, b)));
        }
      terrain::Bounds2 b2 = grid.bounds({s.depth, i, j});
      Aabb& bb = s.nodes[static_cast<size_t>(grid.index({s.depth, i, j}))].bounds;
      bb.extend(glm::dvec3(b2.x0, lo - skirt, b2.z0));
      bb.extend(glm::dvec3(b2.x1, hi, b2.z1));
    }
  for (int64_t k = 0; k < grid.node_count(); ++k) {
    terrain::TileKey key = grid.key(k);
    fs::path tile = o.terrain / dataset::tile_mesh_name(key.name());
    std::error_code ec;
    if (!fs::exists(tile, ec))
      throw InputError(SourceLoc{tile.string()}, "missing terrain tile of node " + key.name() +
                                                     " (the terrain was built for another depth?)");
    s.nodes[static_cast<size_t>(k)].tile = rel_to(tile, h.scene_dir);
  }
  if (!cover_instances_stored(o.terrain)) h.plan.emplace(terrain::load_cover_plan(r.terrain, r.seed, o.terrain));
  return h;
}

// Appends a ground-cover model of an instance list to the pool (once per name); its index.
uint32_t pool_cover_model(Head& h, const Options& o, const InstanceList& list, const InstanceModel& im,
                          std::map<std::string, uint32_t>& cover_model, const fs::path& source) {
  auto it = cover_model.find(im.name);
  if (it != cover_model.end()) return it->second;
  scene::PooledModel pm;
  pm.kind = scene::ModelKind::kGroundCover;
  pm.name = im.name;
  pm.species = im.kind < list.kinds.size() ? list.kinds[im.kind] : "";
  for (const auto& l : im.lods) pm.lods.push_back(rel_to(o.terrain / l, h.scene_dir));
  if (pm.lods.empty())
    throw InputError(SourceLoc{source.string()}, "ground-cover model '" + im.name + "' has no mesh");
  h.model_local.resize(h.s.models.size() + 1);
  h.model_local[h.s.models.size()] = mesh_bounds(o.terrain / im.lods.back());
  it = cover_model.emplace(im.name, static_cast<uint32_t>(h.s.models.size())).first;
  h.s.models.push_back(std::move(pm));
  return it->second;
}

scene::CoverInstance cover_instance(const Instance& in, uint32_t model) {
  scene::CoverInstance c;
  c.model = model;
  c.id = in.id;
  c.position = in.position;
  c.rotation = in.rotation;
  c.scale = in.scale;
  return c;
}

Aabb cover_world_bounds(const std::vector<Aabb>& model_local, const scene::CoverInstance& c) {
  return world_bounds(model_local[c.model], c);
}

Aabb tree_world_bounds(const std::vector<Aabb>& model_local, const scene::TreeInstance& t) {
  return world_bounds(model_local[t.model], t);
}

// The plants as tree instances (pool entries appended per species, stage and variant).
void add_trees(Head& h, const Options& o) {
  if (o.plants.empty()) return;
  const Recipe& r = h.lr.recipe;
  scene::Scene& s = h.s;
  PlantsCheck check;
  check.terrain_width = r.terrain.width;
  check.species.emplace();
  for (const auto& sp : r.species) check.species->push_back(sp.name);
  std::vector<PlantRow> plants = read_plants_csv(o.plants, check);
  std::map<std::tuple<std::string, int, int>, uint32_t> tree_model;
  for (const auto& p : plants) {
    auto key = std::make_tuple(p.species, p.growth_stage, p.variant);
    auto it = tree_model.find(key);
    if (it == tree_model.end()) {
      scene::PooledModel pm;
      pm.kind = scene::ModelKind::kTree;
      pm.name = p.species + "/" + dataset::model_stem(p.growth_stage, p.variant);
      pm.species = p.species;
      pm.growth_stage = p.growth_stage;
      pm.variant = p.variant;
      fs::path last;
      for (int lod = 0; lod < dataset::kTreeLods; ++lod) {
        fs::path f = o.mesh / p.species / dataset::lod_mesh_name(p.growth_stage, p.variant, lod);
        std::error_code ec;
        if (!fs::exists(f, ec)) {
          if (lod == 0)
            throw InputError(SourceLoc{f.string()},
                             "missing mesh of " + p.species + " growth stage " +
                                 std::to_string(p.growth_stage) + " variant " +
                                 std::to_string(p.variant) + " (placed by plant " +
                                 std::to_string(p.id) + "; run sylva-mesh for it)");
          break;
        }
        pm.lods.push_back(rel_to(f, h.scene_dir));
        last = f;
      }
      h.model_local.resize(s.models.size() + 1);
      h.model_local[s.models.size()] = mesh_bounds(last);
      it = tree_model.emplace(key, static_cast<uint32_t>(s.models.size())).first;
      s.models.push_back(std::move(pm));
    }
    scene::TreeInstance t;
    t.model = it->second;
    t.plant_id = p.id;
    t.position = {p.x, p.y, p.z};
    t.rotation = glm::angleAxis(p.yaw, glm::dvec3(0, 1, 0));
    t.scale = p.scale;
    t.age = static_cast<float>(p.age);
    t.height = static_cast<float>(p.height);
    t.crown_radius = static_cast<float>(p.crown_radius);
    s.trees.push_back(t);
  }
}

void check_instance_limit(const Recipe& r, uint64_t trees, uint64_t cover) {
  const double total = static_cast<double>(trees + cover);
  if (total > r.quadtree.max_instances)
    throw LimitError("the scene has " + std::to_string(trees + cover) +
                     " instances, more than quadtree.max_instances = " +
                     format_double(r.quadtree.max_instances) +
                     "; raise it (--set quadtree.max_instances=N) or lower the densities");
}

// The cover of leaf (i, j) regenerated from the plan, as the pool's models (the plan's
// table is the pool's first entries, in order).
std::vector<scene::CoverInstance> regenerated_cover(const terrain::CoverPlan& plan, int depth, int i, int j) {
  const terrain::TileKey key{depth, i, j};
  std::vector<Instance> generated = terrain::generate_tile_cover(plan, key);
  std::vector<scene::CoverInstance> out;
  out.reserve(generated.size());
  for (const Instance& in : generated) out.push_back(cover_instance(in, in.model));
  return out;
}

}  // namespace

scene::Scene build(const Options& o) { return build(o, nullptr); }

scene::Scene build(const Options& o, scene::PagedSceneOptions* paged) {
  Head h = read_head(o);
  const Recipe& r = h.lr.recipe;
  scene::Scene& s = h.s;
  terrain::QuadtreeGrid grid(s.width, s.depth);
  const int64_t leaves_side = grid.side(s.depth);

  // ---- ground cover: the terrain's per-leaf instance lists, or, when it stored none
  //      (terrain.ground_cover.store_instances = false), each leaf regenerated on demand from
  //      the recipe: the same instances bit for bit (pipeline/terrain/ground_cover.h)
  std::map<std::string, uint32_t> cover_model;  // model name -> pool index
  for (int j = 0; j < leaves_side; ++j)
    for (int i = 0; i < leaves_side; ++i) {
      terrain::TileKey key{s.depth, i, j};
      fs::path file = o.terrain / dataset::tile_instances_name(key.name());
      InstanceList list;
      if (h.plan) {
        list = terrain::tile_instance_list(*h.plan, key, terrain::generate_tile_cover(*h.plan, key));
      } else {
        std::error_code ec;
        if (!fs::exists(file, ec)) continue;
        list = read_instance_file(file);
      }
      std::vector<uint32_t> remap(list.models.size());
      for (size_t m = 0; m < list.models.size(); ++m)
        remap[m] = pool_cover_model(h, o, list, list.models[m], cover_model, file);
      for (const Instance& in : list.instances) s.cover.push_back(cover_instance(in, remap[in.model]));
    }

  add_trees(h, o);
  check_instance_limit(r, s.trees.size(), s.cover.size());
  std::vector<Aabb> terrain_bounds(s.nodes.size());
  for (size_t k = 0; k < s.nodes.size(); ++k) terrain_bounds[k] = s.nodes[k].bounds;
  std::vector<Aabb> tree_bounds, cover_bounds;
  for (const auto& t : s.trees) tree_bounds.push_back(tree_world_bounds(h.model_local, t));
  for (const auto& c : s.cover) cover_bounds.push_back(cover_world_bounds(h.model_local, c));
  scene::build_index(s, tree_bounds, cover_bounds);
  // ---- cover quantised as the pages store it, then the bounds of what readers will see
  const int page_level = scene::page_level_for(s.width, s.depth, r.quadtree.page_width);
  scene::quantise_cover(s, page_level);
  tree_bounds.clear();
  for (const auto& t : s.trees) tree_bounds.push_back(tree_world_bounds(h.model_local, t));
  cover_bounds.clear();
  for (const auto& c : s.cover) cover_bounds.push_back(cover_world_bounds(h.model_local, c));
  scene::update_bounds(s, terrain_bounds, tree_bounds, cover_bounds);
  scene::validate(s, o.out.string());
  if (paged) {
    paged->page_width = r.quadtree.page_width;
    paged->ground = scene::ground_grid(h.hf);
    scene::stamp_files(s, h.scene_dir.empty() ? fs::path(".") : h.scene_dir, *paged, true);
  }
  return std::move(h.s);
}

namespace {

// The head of a streamed build: the cover models (the plan's table, first and in order, as
// the in-memory build pools them), the trees, the stamps of every file referenced.
struct StreamedHead {
  Head h;
  scene::PagedSceneOptions paged;
  int page_level = 0;
  uint64_t plan_key = 0;
};

StreamedHead streamed_head(const Options& o) {
  StreamedHead sh{read_head(o), {}, 0, 0};
  Head& h = sh.h;
  const Recipe& r = h.lr.recipe;
  const InstanceList table = terrain::tile_instance_list(*h.plan, {h.s.depth, 0, 0}, {});
  std::map<std::string, uint32_t> cover_model;
  for (size_t m = 0; m < table.models.size(); ++m)
    SYLVA_CHECK_EQ(pool_cover_model(h, o, table, table.models[m], cover_model, o.terrain), m);
  add_trees(h, o);
  check_instance_limit(r, h.s.trees.size(), static_cast<uint64_t>(h.plan->planned_total()));
  sh.paged.page_width = r.quadtree.page_width;
  sh.paged.ground = scene::ground_grid(h.hf);
  scene::stamp_files(h.s, h.scene_dir.empty() ? fs::path(".") : h.scene_dir, sh.paged, true);
  sh.page_level = scene::page_level_for(h.s.width, h.s.depth, r.quadtree.page_width);
  // The plan: the recipe's terrain section (its hash, which terrain.json carries), the seed
  // and the planned total.
  bin::Writer w;
  const Hash128 params = terrain::cover_params_hash(r.terrain);
  w.raw(&params, sizeof params);
  w.u64(h.plan->seed());
  w.u64(static_cast<uint64_t>(h.plan->planned_total()));
  sh.plan_key = hash64(w.take());
  return sh;
}

LeafCover regenerating(const terrain::CoverPlan& plan, int depth) {
  return [&plan, depth](int i, int j) { return regenerated_cover(plan, depth, i, j); };
}

void check_parts(const Options& o, int64_t page_side) {
  if (o.parts < 1 || o.parts > page_side)
    throw InputError(SourceLoc{"--part"}, "expected 1 to " + std::to_string(page_side) +
                                              " parts (the scene has " + std::to_string(page_side) +
                                              " page rows), found " + std::to_string(o.parts));
  if (o.parts_dir.empty()) throw InputError(SourceLoc{"--parts-dir"}, "missing the parts folder (--parts-dir DIR)");
}

// Part o.part of o.parts: its pages and record into <parts_dir>/part-K-of-N/, atomically.
void write_part(const Options& o) {
  StreamedHead sh = streamed_head(o);
  const int64_t P = int64_t{1} << sh.page_level;
  check_parts(o, P);
  if (o.part < 0 || o.part >= o.parts)
    throw InputError(SourceLoc{"--part"}, "part " + std::to_string(o.part) + " of " + std::to_string(o.parts) +
                                              ": expected 0 to " + std::to_string(o.parts - 1));
  PartRecord rec;
  rec.part = static_cast<uint32_t>(o.part), rec.parts = static_cast<uint32_t>(o.parts);
  part_rows(o.part, o.parts, P, rec.row0, rec.row1);
  const terrain::CoverPlan& plan = *sh.h.plan;
  const int depth = sh.h.s.depth;
  StreamedBuild b(std::move(sh.h.s), sh.h.model_local, sh.page_level, o.out.string());
  rec.key = part_key(b.head(), sh.paged, sh.page_level, sh.plan_key, o.parts);
  const fs::path final_dir = o.parts_dir / part_dir_name(o.part, o.parts);
  std::error_code ec;
  fs::create_directories(o.parts_dir, ec);
  // Written into <part>.tmp-<pid> (removed on failure), then renamed: a killed task leaves
  // no folder that looks like a part.
  struct TempFolder {
    fs::path path;
    ~TempFolder() {
      std::error_code e;
      if (!path.empty()) fs::remove_all(path, e);
    }
    const fs::path& temp() const { return path; }
  } temp{fs::path(final_dir.string() + ".tmp-" + std::to_string(::getpid()))};
  fs::remove_all(temp.temp(), ec);
  if (!fs::create_directory(temp.temp(), ec))
    throw IoError("cannot create '" + temp.temp().string() + "': " + ec.message());
  const uint32_t first = static_cast<uint32_t>(scene::Scene::node_count(sh.page_level - 1));
  rec.pages.resize(static_cast<size_t>((rec.row1 - rec.row0) * P));
  b.rows(rec.row0, rec.row1, regenerating(plan, depth),
         [&](size_t k, std::span<const scene::TreeInstance> t, std::span<const scene::CoverInstance> c) {
           const uint32_t node = first + static_cast<uint32_t>(k);
           const std::string bytes = scene::encode_page(node, t, c);
           scene::PageRef& ref = rec.pages[k - static_cast<size_t>(rec.row0 * P)];
           ref = {node, scene::page_file_name(node), bytes.size(), hash64(bytes)};
           write_file_atomic(temp.temp() / ref.file, bytes);
         });
  const int64_t R = int64_t{1} << (depth - sh.page_level), L = int64_t{1} << depth;
  rec.leaf_row0 = rec.row0 * R, rec.leaf_row1 = rec.row1 * R, rec.leaf_side = L;
  for (int64_t j = rec.leaf_row0; j < rec.leaf_row1; ++j)
    for (int64_t i = 0; i < L; ++i) {
      rec.counts.push_back(b.leaf_count(static_cast<int>(i), static_cast<int>(j)));
      rec.bounds.push_back(b.leaf_bounds(static_cast<int>(i), static_cast<int>(j)));
    }
  write_file_atomic(temp.temp() / kPartRecordName, encode_part_record(rec));
  // The folder replaces an earlier one whole (rename over a non-empty folder is not possible:
  // the old one is moved aside first).
  if (fs::exists(final_dir, ec)) {
    const fs::path aside = final_dir.string() + ".old.tmp-" + std::to_string(::getpid());
    fs::rename(final_dir, aside, ec);
    if (ec) throw IoError("cannot move '" + final_dir.string() + "' aside: " + ec.message());
    fs::remove_all(aside, ec);
  }
  fs::rename(temp.temp(), final_dir, ec);
  if (ec) throw IoError("cannot rename '" + temp.temp().string() + "' to '" + final_dir.string() + "': " + ec.message());
  temp.path.clear();
  log::info("wrote part ", o.part, " of ", o.parts, " (page rows ", rec.row0, "..", rec.row1 - 1, " of ", P, ", ",
            rec.pages.size(), " pages) into ", final_dir.string());
}

// The scene from every part's record and pages: the index and pages folder one process writes.
StreamedTotals merge_parts(const Options& o) {
  StreamedHead sh = streamed_head(o);
  const int64_t P = int64_t{1} << sh.page_level;
  check_parts(o, P);
  StreamedBuild b(std::move(sh.h.s), sh.h.model_local, sh.page_level, o.out.string());
  const uint64_t key = part_key(b.head(), sh.paged, sh.page_level, sh.plan_key, o.parts);
  scene::PagedSceneWriter writer(o.out, sh.page_level);
  for (int k = 0; k < o.parts; ++k) {
    const fs::path dir = o.parts_dir / part_dir_name(k, o.parts);
    const fs::path file = dir / kPartRecordName;
    std::error_code ec;
    if (!fs::is_regular_file(file, ec))
      throw IoError("scene part " + std::to_string(k) + " of " + std::to_string(o.parts) + " is missing ('" +
                    file.string() + "'); run its task again (sylva farm resume)");
    PartRecord rec;
    try {
      rec = decode_part_record(read_file(file), file.string());
    } catch (const InputError& e) {
      throw IoError(std::string("scene part record unreadable: ") + e.what() + "; run its task again");
    }
    int64_t row0 = 0, row1 = 0;
    part_rows(k, o.parts, P, row0, row1);
    if (rec.key != key || rec.part != static_cast<uint32_t>(k) || rec.parts != static_cast<uint32_t>(o.parts) ||
        rec.row0 != row0 || rec.row1 != row1)
      throw IoError("scene part '" + file.string() + "' was made from other inputs (recipe, terrain, plants or " +
                    "meshes changed since); run its task again");
    const int64_t L = int64_t{1} << b.head().depth;
    if (rec.leaf_side != L || rec.counts.size() != static_cast<size_t>((rec.leaf_row1 - rec.leaf_row0) * L) ||
        rec.pages.size() != static_cast<size_t>((row1 - row0) * P))
      throw IoError("scene part '" + file.string() + "' is inconsistent; run its task again");
    size_t at = 0;
    for (int64_t j = rec.leaf_row0; j < rec.leaf_row1; ++j)
      for (int64_t i = 0; i < L; ++i, ++at) {
        b.leaf_count(static_cast<int>(i), static_cast<int>(j)) = rec.counts[at];
        b.leaf_bounds(static_cast<int>(i), static_cast<int>(j)) = rec.bounds[at];
      }
    for (size_t p = 0; p < rec.pages.size(); ++p)
      writer.adopt_page(static_cast<size_t>(row0 * P) + p, dir / rec.pages[p].file, rec.pages[p]);
  }
  const uint64_t cover = b.finish_nodes();
  writer.finish(b.head(), b.head().trees.size(), cover, sh.paged);
  return {b.head().trees.size(), cover, static_cast<uint64_t>(P * P)};
}

}  // namespace

void run(const Options& o) {
  uint64_t trees = 0, cover = 0, models = 0, nodes = 0;
  if (o.part >= 0 || o.merge) {
    if (o.format != scene::SceneFormat::kBinary)
      throw InputError(SourceLoc{"--format"}, "scene parts are written in the binary (paged) form only");
    if (cover_instances_stored(o.terrain))
      throw InputError(SourceLoc{(o.terrain / dataset::kTerrainInfoName).string()},
                       "scene parts need the ground cover regenerated on demand "
                       "(terrain.ground_cover.store_instances: false); this terrain stores its lists");
  }
  if (o.part >= 0) {
    write_part(o);
    return;
  }
  if (o.format == scene::SceneFormat::kBinary) {
    if (o.merge || !cover_instances_stored(o.terrain)) {
      // Cover regenerated on demand: the scene is written page row by page row and never
      // held whole (a 100 km² region's cover does not fit in memory), in this process or
      // from the farm's parts.
      StreamedTotals t;
      if (o.merge) {
        t = merge_parts(o);
      } else {
        StreamedHead sh = streamed_head(o);
        models = sh.h.s.models.size(), nodes = sh.h.s.nodes.size();
        t = write_streamed(o.out, std::move(sh.h.s), sh.h.model_local, regenerating(*sh.h.plan, sh.h.s.depth), sh.paged);
      }
      trees = t.trees, cover = t.cover;
    } else {
      scene::PagedSceneOptions paged;
      scene::Scene s = build(o, &paged);
      scene::write_scene_file(o.out, s, o.format, paged);
      trees = s.trees.size(), cover = s.cover.size(), models = s.models.size(), nodes = s.nodes.size();
    }
  } else {
    scene::Scene s = build(o);
    scene::write_scene_file(o.out, s, o.format);
    trees = s.trees.size(), cover = s.cover.size(), models = s.models.size(), nodes = s.nodes.size();
  }
  std::error_code ec;
  uint64_t bytes = fs::file_size(o.out, ec);
  std::string pages;
  if (o.format == scene::SceneFormat::kBinary) {
    // Decoded only (no check_files_inside): a scene written outside a dataset stays valid output.
    const scene::SceneIndex x = scene::decode_scene_index(read_file(o.out), o.out.string());
    models = x.scene.models.size(), nodes = x.scene.nodes.size();
    uint64_t page_bytes = 0;
    for (const auto& p : x.pages) page_bytes += p.bytes;
    pages = ", " + std::to_string(x.pages.size()) + " pages (level " + std::to_string(x.page_level) + ") of " +
            std::to_string(page_bytes) + " bytes in " + x.pages_dir + "/";
  }
  log::info("wrote ", o.out.string(), ": ", nodes, " nodes, ", models, " pooled models, ", trees, " trees, ",
            cover, " ground-cover instances, ", bytes, " bytes", pages, o.merge ? " (from " + std::to_string(o.parts) + " parts)" : "");
}

}  // namespace sylva::quadtree
