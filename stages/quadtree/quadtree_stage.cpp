#include "stages/quadtree/quadtree_stage.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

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

scene::Scene build(const Options& o) { return build(o, nullptr); }

scene::Scene build(const Options& o, scene::PagedSceneOptions* paged) {
  if (o.out.empty()) throw InputError(SourceLoc{"-o"}, "missing the output scene file (-o FILE)");
  if (o.terrain.empty()) throw InputError(SourceLoc{"--terrain"}, "missing --terrain DIR");
  LoadedRecipe lr = load_recipe(o.recipe, o.sets);
  const Recipe& r = lr.recipe;
  const fs::path scene_dir = o.out.parent_path();
  scene::Scene s;
  s.width = r.terrain.width;
  s.depth = r.terrain.depth;
  if (s.depth > scene::kMaxSceneDepth)
    throw LimitError("terrain.depth " + std::to_string(s.depth) + " exceeds the scene's limit of " +
                     std::to_string(scene::kMaxSceneDepth));
  terrain::QuadtreeGrid grid(s.width, s.depth);
  s.nodes.resize(static_cast<size_t>(grid.node_count()));

  // ---- terrain: tiles and their height bounds
  terrain::Heightfield hf = terrain::read_heightmap_exr(o.terrain / dataset::kHeightmapName);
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
    s.nodes[static_cast<size_t>(k)].tile = rel_to(tile, scene_dir);
  }

  // ---- ground cover: the terrain's per-leaf instance lists, or, when it stored none
  //      (terrain.ground_cover.store_instances = false), each leaf regenerated on demand from
  //      the recipe: the same instances bit for bit (pipeline/terrain/ground_cover.h)
  std::vector<Aabb> cover_bounds;
  std::map<std::string, uint32_t> cover_model;  // model name -> pool index
  std::vector<Aabb> model_local;                // pool index -> local bounds (coarsest LOD)
  std::optional<terrain::CoverPlan> plan;
  if (!cover_instances_stored(o.terrain)) plan.emplace(terrain::load_cover_plan(r.terrain, r.seed, o.terrain));
  for (int j = 0; j < leaves_side; ++j)
    for (int i = 0; i < leaves_side; ++i) {
      terrain::TileKey key{s.depth, i, j};
      fs::path file = o.terrain / dataset::tile_instances_name(key.name());
      InstanceList list;
      if (plan) {
        list = terrain::tile_instance_list(*plan, key, terrain::generate_tile_cover(*plan, key));
      } else {
        std::error_code ec;
        if (!fs::exists(file, ec)) continue;
        list = read_instance_file(file);
      }
      std::vector<uint32_t> remap(list.models.size());
      for (size_t m = 0; m < list.models.size(); ++m) {
        const InstanceModel& im = list.models[m];
        auto it = cover_model.find(im.name);
        if (it == cover_model.end()) {
          scene::PooledModel pm;
          pm.kind = scene::ModelKind::kGroundCover;
          pm.name = im.name;
          pm.species = im.kind < list.kinds.size() ? list.kinds[im.kind] : "";
          for (const auto& l : im.lods) pm.lods.push_back(rel_to(o.terrain / l, scene_dir));
          if (pm.lods.empty())
            throw InputError(SourceLoc{file.string()}, "ground-cover model '" + im.name + "' has no mesh");
          model_local.resize(s.models.size() + 1);
          model_local[s.models.size()] = mesh_bounds(o.terrain / im.lods.back());
          it = cover_model.emplace(im.name, static_cast<uint32_t>(s.models.size())).first;
          s.models.push_back(std::move(pm));
        }
        remap[m] = it->second;
      }
      for (const Instance& in : list.instances) {
        scene::CoverInstance c;
        c.model = remap[in.model];
        c.id = in.id;
        c.position = in.position;
        c.rotation = in.rotation;
        c.scale = in.scale;
        // Bin by the leaf the terrain stage put it in (its position may sit on an edge).
        glm::dquat q(in.rotation.w, in.rotation.x, in.rotation.y, in.rotation.z);
        cover_bounds.push_back(transform_bounds(model_local[c.model], glm::dvec3(in.position), q,
                                                glm::dvec3(in.scale)));
        s.cover.push_back(c);
      }
    }

  // ---- trees
  std::vector<Aabb> tree_bounds;
  if (!o.plants.empty()) {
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
          pm.lods.push_back(rel_to(f, scene_dir));
          last = f;
        }
        model_local.resize(s.models.size() + 1);
        model_local[s.models.size()] = mesh_bounds(last);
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
      tree_bounds.push_back(transform_bounds(model_local[t.model], t.position, t.rotation,
                                             glm::dvec3(t.scale)));
      s.trees.push_back(t);
    }
  }
  double total = static_cast<double>(s.trees.size() + s.cover.size());
  if (total > r.quadtree.max_instances)
    throw LimitError("the scene has " + std::to_string(s.trees.size() + s.cover.size()) +
                     " instances, more than quadtree.max_instances = " +
                     format_double(r.quadtree.max_instances) +
                     "; raise it (--set quadtree.max_instances=N) or lower the densities");
  std::vector<Aabb> terrain_bounds(s.nodes.size());
  for (size_t k = 0; k < s.nodes.size(); ++k) terrain_bounds[k] = s.nodes[k].bounds;
  scene::build_index(s, tree_bounds, cover_bounds);
  // ---- cover quantised as the pages store it, then the bounds of what readers will see
  const int page_level = scene::page_level_for(s.width, s.depth, r.quadtree.page_width);
  scene::quantise_cover(s, page_level);
  tree_bounds.clear();
  for (const auto& t : s.trees)
    tree_bounds.push_back(transform_bounds(model_local[t.model], t.position, t.rotation, glm::dvec3(t.scale)));
  cover_bounds.clear();
  for (const auto& c : s.cover) {
    glm::dquat q(c.rotation.w, c.rotation.x, c.rotation.y, c.rotation.z);
    cover_bounds.push_back(transform_bounds(model_local[c.model], glm::dvec3(c.position), q, glm::dvec3(c.scale)));
  }
  scene::update_bounds(s, terrain_bounds, tree_bounds, cover_bounds);
  scene::validate(s, o.out.string());
  if (paged) {
    paged->page_width = r.quadtree.page_width;
    paged->ground = scene::ground_grid(hf);
    scene::stamp_files(s, scene_dir.empty() ? fs::path(".") : scene_dir, *paged, true);
  }
  return s;
}

void run(const Options& o) {
  scene::PagedSceneOptions paged;
  scene::Scene s = build(o, &paged);
  scene::write_scene_file(o.out, s, o.format, paged);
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
  log::info("wrote ", o.out.string(), ": ", s.nodes.size(), " nodes, ", s.models.size(),
            " pooled models, ", s.trees.size(), " trees, ", s.cover.size(),
            " ground-cover instances, ", bytes, " bytes", pages);
}

}  // namespace sylva::quadtree
