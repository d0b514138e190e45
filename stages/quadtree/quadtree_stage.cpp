#include "stages/quadtree/quadtree_stage.h"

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

// World bounds of a local box under translate(t) · rotate(q) · scale(s).
Aabb transform_bounds(const Aabb& local, const glm::dvec3& t, const glm::dquat& q,
                      const glm::dvec3& s) {
  Aabb out;
  if (local.empty()) {
    out.extend(t);
    return out;
  }
  for (int k = 0; k < 8; ++k) {
    glm::dvec3 c((k & 1) ? local.max.x : local.min.x, (k & 2) ? local.max.y : local.min.y,
                 (k & 4) ? local.max.z : local.min.z);
    out.extend(t + q * (s * c));
  }
  return out;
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
  glm::dquat q(c.rotation.w, c.rotation.x, c.rotation.y, c.rotation.z);
  return transform_bounds(model_local[c.model], glm::dvec3(c.position), q, glm::dvec3(c.scale));
}

Aabb tree_world_bounds(const std::vector<Aabb>& model_local, const scene::TreeInstance& t) {
  return transform_bounds(model_local[t.model], t.position, t.rotation, glm::dvec3(t.scale));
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

// ---- the streamed write ----------------------------------------------------------------

StreamedTotals write_streamed(const fs::path& index_file, scene::Scene head,
                              const std::vector<Aabb>& model_local, const LeafCover& leaf_cover,
                              const scene::PagedSceneOptions& options) {
  scene::Scene& s = head;
  const int D = s.depth;
  const int page_level = scene::page_level_for(s.width, D, options.page_width);
  const terrain::QuadtreeGrid grid(s.width, D);
  const int64_t L = grid.side(D);                       // leaves per side
  const int64_t P = grid.side(page_level);              // pages per side
  const int shift = D - page_level;                     // leaf -> page: >> shift
  SYLVA_CHECK(s.cover.empty());
  for (const auto& t : s.trees)
    if (t.model >= s.models.size() || s.models[t.model].kind != scene::ModelKind::kTree)
      throw InputError(SourceLoc{index_file.string()}, "invalid scene: a tree refers to model " +
                                                           std::to_string(t.model) + ", which is not a tree model");

  // ---- trees: few enough to sort whole (Z-order, node ranges), as build_index does
  std::vector<Aabb> base(s.nodes.size());
  for (size_t n = 0; n < s.nodes.size(); ++n) base[n] = s.nodes[n].bounds;
  {
    std::vector<Aabb> tb;
    for (const auto& t : s.trees) tb.push_back(tree_world_bounds(model_local, t));
    scene::build_index(s, tb, {});
  }

  // ---- cover, page row by page row. Leaf rows are generated in order (row-major, as the
  //      in-memory build concatenates them) and each instance goes to the page of the leaf
  //      its position falls in: a float position can land on the next leaf's edge (or, below
  //      a leaf's first edge, on the previous leaf), one leaf away at most, so page row J is
  //      complete once leaf row (J + 1)·R has been generated. In memory: about R + 1 leaf rows.
  const int64_t R = int64_t{1} << shift;
  const int64_t leaves = L * L;
  std::vector<uint64_t> leaf_count(static_cast<size_t>(leaves), 0);  // by Morton code
  std::vector<Aabb> leaf_bounds(static_cast<size_t>(leaves));        // by Morton code
  std::map<int64_t, std::vector<std::vector<scene::CoverInstance>>> rows;  // page row -> P buckets
  scene::PagedSceneWriter writer(index_file, page_level);
  const uint32_t first_page_node = static_cast<uint32_t>(scene::Scene::node_count(page_level - 1));
  auto bucket_row = [&](int64_t J) -> std::vector<std::vector<scene::CoverInstance>>& {
    auto it = rows.find(J);
    if (it == rows.end()) it = rows.emplace(J, std::vector<std::vector<scene::CoverInstance>>(static_cast<size_t>(P))).first;
    return it->second;
  };
  auto finish_row = [&](int64_t J) {
    auto& buckets = bucket_row(J);
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, P, 1), [&](const tbb::blocked_range<int64_t>& rg) {
      for (int64_t I = rg.begin(); I < rg.end(); ++I) {
        std::vector<scene::CoverInstance>& c = buckets[static_cast<size_t>(I)];
        // Z-order of the leaf each falls in, stable (build_index's order, restricted to the page)
        std::vector<uint64_t> code(c.size());
        for (size_t k = 0; k < c.size(); ++k) {
          const terrain::TileKey leaf = grid.leaf_at(c[k].position.x, c[k].position.z);
          code[k] = scene::morton(static_cast<uint32_t>(leaf.i), static_cast<uint32_t>(leaf.j));
        }
        std::vector<uint32_t> order(c.size());
        for (size_t k = 0; k < order.size(); ++k) order[k] = static_cast<uint32_t>(k);
        std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return code[a] < code[b]; });
        std::vector<scene::CoverInstance> sorted(c.size());
        for (size_t k = 0; k < order.size(); ++k) sorted[k] = c[order[k]];
        std::vector<scene::CoverInstance>().swap(c);
        scene::quantise_page_cover(sorted);
        for (size_t k = 0; k < sorted.size(); ++k) {
          const uint64_t m = code[order[k]];
          ++leaf_count[m];
          leaf_bounds[m].extend(cover_world_bounds(model_local, sorted[k]));
        }
        const scene::QuadNode& pn = s.nodes[first_page_node + static_cast<size_t>(J * P + I)];
        writer.write_page(static_cast<size_t>(J * P + I),
                          std::span<const scene::TreeInstance>(s.trees.data() + pn.first_tree, pn.tree_count),
                          sorted);
      }
    });
    rows.erase(J);
  };
  std::vector<std::vector<scene::CoverInstance>> generated(static_cast<size_t>(L));
  int64_t next_row = 0;  // the first page row not yet written
  for (int64_t r = 0; r < L; ++r) {
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, L, 1), [&](const tbb::blocked_range<int64_t>& rg) {
      for (int64_t i = rg.begin(); i < rg.end(); ++i)
        generated[static_cast<size_t>(i)] = leaf_cover(static_cast<int>(i), static_cast<int>(r));
    });
    for (int64_t i = 0; i < L; ++i) {
      for (const scene::CoverInstance& c : generated[static_cast<size_t>(i)]) {
        if (c.model >= s.models.size() || s.models[c.model].kind != scene::ModelKind::kGroundCover)
          throw InputError(SourceLoc{index_file.string()}, "invalid scene: a cover instance refers to model " +
                                                               std::to_string(c.model) +
                                                               ", which is not a ground-cover model");
        const terrain::TileKey leaf = grid.leaf_at(c.position.x, c.position.z);
        if (std::abs(leaf.j - r) > 1 || std::abs(leaf.i - i) > 1)
          throw InternalError("ground-cover instance " + std::to_string(c.id) + " of leaf (" + std::to_string(i) +
                              ", " + std::to_string(r) + ") lies in leaf (" + std::to_string(leaf.i) + ", " +
                              std::to_string(leaf.j) + "), more than one leaf away");
        SYLVA_CHECK_GE(leaf.j >> shift, next_row);
        bucket_row(leaf.j >> shift)[static_cast<size_t>(leaf.i >> shift)].push_back(c);
      }
      std::vector<scene::CoverInstance>().swap(generated[static_cast<size_t>(i)]);
    }
    // Page row J takes instances from leaf rows J·R − 1 .. (J + 1)·R only.
    for (; next_row < P && ((next_row + 1) * R <= r || r == L - 1); ++next_row) finish_row(next_row);
  }
  SYLVA_CHECK_EQ(next_row, P);

  // ---- cover ranges (Z-order prefix sums) and bounds (terrain ∪ instances, bottom-up)
  std::vector<uint64_t> first_by_code(static_cast<size_t>(leaves) + 1, 0);
  for (int64_t m = 0; m < leaves; ++m) first_by_code[static_cast<size_t>(m) + 1] = first_by_code[static_cast<size_t>(m)] + leaf_count[static_cast<size_t>(m)];
  const uint64_t cover_total = first_by_code.back();
  if (cover_total > UINT32_MAX)
    throw LimitError("the scene has " + std::to_string(cover_total) + " ground-cover instances, more than the " +
                     "scene's 32-bit ranges hold; lower the densities");
  std::vector<Aabb> tree_bounds;
  tree_bounds.reserve(s.trees.size());
  for (const auto& t : s.trees) tree_bounds.push_back(tree_world_bounds(model_local, t));
  for (int64_t n = 0; n < static_cast<int64_t>(s.nodes.size()); ++n) {
    const terrain::TileKey k = grid.key(n);
    const int sh = 2 * (D - k.level);
    const uint64_t lo = scene::morton(static_cast<uint32_t>(k.i), static_cast<uint32_t>(k.j)) << sh;
    const uint64_t hi = lo + (uint64_t{1} << sh);
    scene::QuadNode& q = s.nodes[static_cast<size_t>(n)];
    q.first_cover = static_cast<uint32_t>(first_by_code[lo]);
    q.cover_count = static_cast<uint32_t>(first_by_code[hi] - first_by_code[lo]);
    q.bounds = base[static_cast<size_t>(n)];
    if (k.level == D) {
      for (uint32_t t = q.first_tree; t < q.first_tree + q.tree_count; ++t) q.bounds.extend(tree_bounds[t]);
      q.bounds.extend(leaf_bounds[lo]);
    }
  }
  for (int level = D - 1; level >= 0; --level)
    for (int j = 0; j < grid.side(level); ++j)
      for (int i = 0; i < grid.side(level); ++i) {
        scene::QuadNode& q = s.nodes[static_cast<size_t>(grid.index({level, i, j}))];
        for (int b = 0; b < 2; ++b)
          for (int a = 0; a < 2; ++a)
            q.bounds.extend(s.nodes[static_cast<size_t>(grid.index({level + 1, 2 * i + a, 2 * j + b}))].bounds);
      }
  const uint64_t trees_total = s.trees.size();
  writer.finish(s, trees_total, cover_total, options);
  return {trees_total, cover_total, static_cast<uint64_t>(P * P)};
}

void run(const Options& o) {
  uint64_t trees = 0, cover = 0, models = 0, nodes = 0;
  if (o.format == scene::SceneFormat::kBinary) {
    Head h = read_head(o);
    if (h.plan) {
      // Cover regenerated on demand: the scene is written page row by page row and never
      // held whole (a 100 km² region's cover does not fit in memory).
      const Recipe& r = h.lr.recipe;
      const InstanceList table = terrain::tile_instance_list(*h.plan, {h.s.depth, 0, 0}, {});
      std::map<std::string, uint32_t> cover_model;
      for (size_t m = 0; m < table.models.size(); ++m)
        SYLVA_CHECK_EQ(pool_cover_model(h, o, table, table.models[m], cover_model, o.terrain), m);
      add_trees(h, o);
      check_instance_limit(r, h.s.trees.size(), static_cast<uint64_t>(h.plan->planned_total()));
      scene::PagedSceneOptions paged;
      paged.page_width = r.quadtree.page_width;
      paged.ground = scene::ground_grid(h.hf);
      scene::stamp_files(h.s, h.scene_dir.empty() ? fs::path(".") : h.scene_dir, paged, true);
      models = h.s.models.size(), nodes = h.s.nodes.size();
      const terrain::CoverPlan& plan = *h.plan;
      const int depth = h.s.depth;
      const StreamedTotals t = write_streamed(
          o.out, std::move(h.s), h.model_local,
          [&](int i, int j) { return regenerated_cover(plan, depth, i, j); }, paged);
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
    uint64_t page_bytes = 0;
    for (const auto& p : x.pages) page_bytes += p.bytes;
    pages = ", " + std::to_string(x.pages.size()) + " pages (level " + std::to_string(x.page_level) + ") of " +
            std::to_string(page_bytes) + " bytes in " + x.pages_dir + "/";
  }
  log::info("wrote ", o.out.string(), ": ", nodes, " nodes, ", models, " pooled models, ", trees, " trees, ",
            cover, " ground-cover instances, ", bytes, " bytes", pages);
}

}  // namespace sylva::quadtree
