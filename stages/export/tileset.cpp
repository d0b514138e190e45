#include "stages/export/tileset.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>

#include <nlohmann/json.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "pipeline/core/log.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/scene/paged.h"
#include "sylva/version.h"
#include "stages/export/export.h"
#include "stages/export/far_lod.h"

namespace sylva::exporter {

double tile_geometric_error(double node_width) {
  return 2.0 * kReferenceTanHalfFov * kReferenceScreenError * node_width;
}

std::vector<double> lod_coverages(const std::vector<double>& list, size_t lods) {
  // the single file's MSFT_screencoverage: LODs past the end of the list halve the last value
  std::vector<double> c;
  double last = 0.25;
  for (size_t i = 0; i < lods; ++i) {
    last = i < list.size() ? list[i] : last / 2;
    c.push_back(last);
  }
  return c;
}

int tile_lod(double size, double node_width, const std::vector<double>& coverage) {
  if (node_width <= 0 || coverage.empty()) return 0;
  const double cov = size / (2.0 * kReferenceTanHalfFov * node_width);
  for (size_t i = 0; i < coverage.size(); ++i)
    if (cov >= coverage[i]) return static_cast<int>(i);
  return cov >= coverage.back() / 4 ? static_cast<int>(coverage.size() - 1) : -1;
}

int tree_tile_lod(double size, double node_width, const std::vector<double>& coverage) {
  if (node_width <= 0 || coverage.empty()) return 0;
  const double cov = size / (2.0 * kReferenceTanHalfFov * node_width);
  if (cov >= coverage.back()) return tile_lod(size, node_width, coverage);
  return cov >= kFarLodCullCoverage ? static_cast<int>(coverage.size()) : -1;
}

std::vector<size_t> beyond_budget(const std::vector<double>& sizes, size_t budget) {
  if (sizes.size() <= budget) return {};
  std::vector<size_t> order(sizes.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return sizes[a] > sizes[b]; });
  std::vector<size_t> out(order.begin() + static_cast<ptrdiff_t>(budget), order.end());
  std::sort(out.begin(), out.end());
  return out;
}

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Diameter of the bounding sphere of a mesh (box centre, farthest vertex: three.js's).
double sphere_diameter(const Mesh& m) {
  Bounds b;
  for (const MeshPrimitive& p : m.primitives)
    for (const glm::vec3& v : p.positions) b.add(v);
  if (b.empty) return 0;
  const glm::dvec3 c = (glm::dvec3(b.min) + glm::dvec3(b.max)) * 0.5;
  double r2 = 0;
  for (const MeshPrimitive& p : m.primitives)
    for (const glm::vec3& v : p.positions) {
      const glm::dvec3 d = glm::dvec3(v) - c;
      r2 = std::max(r2, d.x * d.x + d.y * d.y + d.z * d.z);
    }
  return 2.0 * std::sqrt(r2);
}

// The asset.extras.tile_key of a finished tile file, "" when the file is missing,
// truncated or not ours (a killed run never leaves a partial file: writes are atomic).
std::string existing_tile_key(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return "";
  char head[20];
  if (!in.read(head, sizeof head) || std::memcmp(head, "glTF", 4) != 0) return "";
  uint32_t total = 0, json_len = 0;
  std::memcpy(&total, head + 8, 4);
  std::memcpy(&json_len, head + 12, 4);
  std::error_code ec;
  if (fs::file_size(file, ec) != total || ec || json_len > total) return "";
  std::string text(json_len, '\0');
  if (!in.read(text.data(), json_len)) return "";
  const json doc = json::parse(text, nullptr, false);
  if (doc.is_discarded()) return "";
  const json* k = nullptr;
  if (doc.contains("asset") && doc["asset"].contains("extras") &&
      doc["asset"]["extras"].contains("tile_key"))
    k = &doc["asset"]["extras"]["tile_key"];
  return k && k->is_string() ? k->get<std::string>() : "";
}

std::string materials_text(const ExportScene& s) {
  std::string t;
  for (const auto& [name, m] : s.materials)
    t += name + "|" + std::to_string(m.base_color.r) + "," + std::to_string(m.base_color.g) + "," +
         std::to_string(m.base_color.b) + "," + std::to_string(m.base_color.a) + "|" +
         std::to_string(m.metallic) + "|" + std::to_string(m.roughness) + "|" +
         m.base_color_texture.string() + "|" + m.normal_texture.string() + "|" +
         std::to_string(m.alpha_mask) + std::to_string(m.double_sided) + "|" +
         std::to_string(m.alpha_cutoff) + "\n";
  return t;
}

// The depth-first walk over the quadtree, one node's pages at a time.
class TilesetWriter {
 public:
  TilesetWriter(const fs::path& scene_file, ExportScene models, const ExportParams& params,
                const fs::path& out_dir)
      : scene_file_(scene_file), scene_dir_(scene_file.parent_path()), models_(std::move(models)),
        params_(params), out_(out_dir), index_(scene::read_scene_index(scene_file)) {}

  TilesetStats run();

 private:
  struct Carried {  // instances a tile passes up to its parent, in Z-order
    std::vector<scene::TreeInstance> trees;
    std::vector<scene::CoverInstance> cover;
  };
  struct Result {
    json tile;  // null: nothing here
    Carried up;
  };

  Result visit(int level, int i, int j);
  void node_instances(int64_t node, int level, Carried& out);
  const scene::Page& page(size_t k);
  json write_tile(int level, int i, int j, const Carried& inst, const std::vector<int>& tree_lod,
                  const std::vector<int>& cover_lod, const std::vector<int64_t>& terrain_nodes);
  double width(int level) const { return index_.scene.node_width(level); }
  // LOD of tree `t` in a tile of width w (0: a leaf), -1: left out
  int lod_of_tree(const scene::TreeInstance& t, double w) const;

  fs::path scene_file_, scene_dir_;
  ExportScene models_;  // the scene's, and each tree model's far LOD after its mesh LODs
  ExportParams params_;
  fs::path out_;
  scene::SceneIndex index_;
  std::optional<TileEncoder> encoder_;
  int leaf_ = 0;
  std::vector<double> model_size_;                // bounding-sphere diameter of LOD 0, m
  std::vector<std::vector<double>> coverage_;     // per model, of its mesh LODs
  std::vector<int> far_lod_;                      // per model, -1: none
  std::string run_key_;
  std::optional<size_t> cached_page_;
  scene::Page page_;
  std::set<std::string> written_;  // tile names of this run
  size_t kill_after_ = 0, fresh_tiles_ = 0;
  TilesetStats stats_;
};

const scene::Page& TilesetWriter::page(size_t k) {
  if (cached_page_ != k) {
    page_ = scene::read_page(index_, scene_file_, k);
    cached_page_ = k;
  }
  return page_;
}

// The node's instances (its ranges), from the page holding it or the pages below it.
void TilesetWriter::node_instances(int64_t node, int level, Carried& out) {
  const scene::QuadNode& q = index_.scene.nodes[static_cast<size_t>(node)];
  for (uint32_t k : index_.pages_of_node(static_cast<uint32_t>(node))) {
    const uint32_t pnode = index_.pages[k].node;
    int pl = 0, pi = 0, pj = 0;
    scene::Scene::key(pnode, pl, pi, pj);
    const scene::Page& p = page(k);
    if (pl <= level) {  // the page holds this node: its sub-range
      const scene::QuadNode& pq = index_.scene.nodes[pnode];
      const size_t t0 = q.first_tree - pq.first_tree, c0 = q.first_cover - pq.first_cover;
      SYLVA_CHECK(t0 + q.tree_count <= p.trees.size());
      SYLVA_CHECK(c0 + q.cover_count <= p.cover.size());
      out.trees.insert(out.trees.end(), p.trees.begin() + static_cast<ptrdiff_t>(t0),
                       p.trees.begin() + static_cast<ptrdiff_t>(t0 + q.tree_count));
      out.cover.insert(out.cover.end(), p.cover.begin() + static_cast<ptrdiff_t>(c0),
                       p.cover.begin() + static_cast<ptrdiff_t>(c0 + q.cover_count));
    } else {  // a page below this node: all of it
      out.trees.insert(out.trees.end(), p.trees.begin(), p.trees.end());
      out.cover.insert(out.cover.end(), p.cover.begin(), p.cover.end());
    }
  }
}

json TilesetWriter::write_tile(int level, int i, int j, const Carried& inst,
                               const std::vector<int>& tree_lod, const std::vector<int>& cover_lod,
                               const std::vector<int64_t>& terrain_nodes) {
  const std::string name = dataset::export_tile_name(level, i, j);
  const fs::path file = out_ / name;
  // ---- content: one group per (model, LOD), instances in Z-order
  ExportScene content;
  std::map<std::pair<uint32_t, int>, size_t> group_of;
  auto group = [&](uint32_t model, int lod) -> InstanceGroup& {
    auto [it, fresh] = group_of.emplace(std::make_pair(model, lod), 0);
    if (fresh) {
      it->second = content.groups.size();
      InstanceGroup g;
      g.name = models_.models[model].name +
               (lod == far_lod_[model] ? "#far" : lod > 0 ? "#lod" + std::to_string(lod) : "");
      g.model = model;
      g.lod = lod;
      content.groups.push_back(std::move(g));
    }
    return content.groups[it->second];
  };
  size_t instances = 0, plants = 0, far = 0;
  for (size_t k = 0; k < inst.trees.size(); ++k) {
    if (tree_lod[k] < 0) continue;
    const scene::TreeInstance& t = inst.trees[k];
    const scene::PooledModel& pm = index_.scene.models[t.model];
    InstanceGroup& g = group(t.model, tree_lod[k]);
    far += tree_lod[k] == far_lod_[t.model];
    g.instances.push_back({glm::vec3(t.position), glm::quat(t.rotation),
                           glm::vec3(static_cast<float>(t.scale))});
    g.plants.push_back({t.plant_id, pm.species, t.age,
                        static_cast<uint32_t>(std::max(pm.growth_stage, 0)), t.height,
                        t.crown_radius});
    ++instances, ++plants;
  }
  for (size_t k = 0; k < inst.cover.size(); ++k) {
    if (cover_lod[k] < 0) continue;
    const scene::CoverInstance& c = inst.cover[k];
    group(c.model, cover_lod[k])
        .instances.push_back({c.position, glm::quat(c.rotation.w, c.rotation.x, c.rotation.y,
                                                    c.rotation.z),
                              c.scale});
    ++instances;
  }
  // groups in (model, LOD) order, so that the file does not depend on visiting order
  std::vector<InstanceGroup> sorted;
  for (const auto& [key, g] : group_of) sorted.push_back(std::move(content.groups[g]));
  content.groups = std::move(sorted);
  if (instances == 0 && terrain_nodes.empty()) return nullptr;

  const std::string key =
      Hasher().add(run_key_).add(name).finish().hex();
  ++stats_.tiles;
  if (static_cast<size_t>(level) < stats_.tiles_per_level.size()) {
    ++stats_.tiles_per_level[static_cast<size_t>(level)];
    stats_.instances_per_level[static_cast<size_t>(level)] += instances;
    stats_.far_trees_per_level[static_cast<size_t>(level)] += far;
  }
  if (level == leaf_) stats_.instances += instances, stats_.plants += plants;
  written_.insert(name);
  if (existing_tile_key(file) == key) {
    ++stats_.tiles_reused;
    const size_t bytes = fs::file_size(file);
    stats_.bytes += bytes;
    stats_.largest_tile_bytes = std::max(stats_.largest_tile_bytes, bytes);
    return json{{"uri", name}};
  }
  for (int64_t n : terrain_nodes) {
    const std::string& tile = index_.scene.nodes[static_cast<size_t>(n)].tile;
    content.terrain.push_back({fs::path(tile).stem().string(), read_mesh_glb(scene_dir_ / tile)});
  }
  // meshes.bin relative to the tile's folder
  std::string up;
  for (char ch : name)
    if (ch == '/') up += "../";
  ExportStats st;
  const std::string bytes =
      encoder_->encode(content, up + dataset::kMeshLibraryName,
                       {{"tile_key", key}, {"tile", name}}, &st);
  fs::create_directories(file.parent_path());
  write_file_atomic(file, bytes);
  stats_.bytes += bytes.size();
  stats_.largest_tile_bytes = std::max(stats_.largest_tile_bytes, bytes.size());
  ++fresh_tiles_;
  log::debug("tile ", name, ": ", instances, " instances, ", terrain_nodes.size(),
             " terrain tiles, ", bytes.size(), " bytes");
  if (kill_after_ > 0 && fresh_tiles_ >= kill_after_) {
    log::warn("SYLVA_EXPORT_KILL_AFTER_TILES: killing the export after ", fresh_tiles_, " tiles");
    std::raise(SIGKILL);
  }
  return json{{"uri", name}};
}

int TilesetWriter::lod_of_tree(const scene::TreeInstance& t, double w) const {
  const double size = model_size_[t.model] * t.scale;
  return far_lod_[t.model] >= 0 ? tree_tile_lod(size, w, coverage_[t.model])
                                 : tile_lod(size, w, coverage_[t.model]);
}

TilesetWriter::Result TilesetWriter::visit(int level, int i, int j) {
  const int64_t node = scene::Scene::index(level, i, j);
  const scene::QuadNode& q = index_.scene.nodes[static_cast<size_t>(node)];
  Result r;
  Carried here;
  std::vector<int64_t> terrain;
  json children = json::array();
  const double w = level == leaf_ ? 0.0 : width(level);
  if (level == leaf_) {
    node_instances(node, level, here);
    // full-resolution terrain: the depth-D tiles below the node
    const int d = index_.scene.depth, span = 1 << (d - level);
    for (int jj = j * span; jj < (j + 1) * span; ++jj)
      for (int ii = i * span; ii < (i + 1) * span; ++ii) {
        const int64_t n = scene::Scene::index(d, ii, jj);
        if (!index_.scene.nodes[static_cast<size_t>(n)].tile.empty()) terrain.push_back(n);
      }
  } else {
    // children in Z-order ((i, j) bits interleaved, i first), so the carried instances stay
    // in the scene's order
    for (int dj = 0; dj < 2; ++dj)
      for (int di = 0; di < 2; ++di) {
        Result c = visit(level + 1, 2 * i + di, 2 * j + dj);
        if (!c.tile.is_null()) children.push_back(std::move(c.tile));
        here.trees.insert(here.trees.end(), c.up.trees.begin(), c.up.trees.end());
        here.cover.insert(here.cover.end(), c.up.cover.begin(), c.up.cover.end());
      }
    if (!q.tile.empty()) terrain.push_back(node);
  }
  // LOD of every instance here, and whether the parent still needs it
  const double wp = level > 0 ? width(level - 1) : 0.0;
  std::vector<int> tree_lod(here.trees.size()), cover_lod(here.cover.size());
  for (size_t k = 0; k < here.trees.size(); ++k) {
    const scene::TreeInstance& t = here.trees[k];
    tree_lod[k] = lod_of_tree(t, w);
    if (level > 0 && lod_of_tree(t, wp) >= 0) r.up.trees.push_back(t);
  }
  // At most kMaxFarTreesPerTile impostors per tile, the largest trees first (ties in scene
  // order): a region's root would otherwise hold every tree that covers a pixel from 10 km.
  std::vector<size_t> far;
  std::vector<double> far_size;
  for (size_t k = 0; k < here.trees.size(); ++k)
    if (tree_lod[k] >= 0 && tree_lod[k] == far_lod_[here.trees[k].model]) {
      far.push_back(k);
      far_size.push_back(model_size_[here.trees[k].model] * here.trees[k].scale);
    }
  for (size_t n : beyond_budget(far_size, kMaxFarTreesPerTile)) tree_lod[far[n]] = -1, ++stats_.far_trees_over_budget;
  for (size_t k = 0; k < here.cover.size(); ++k) {
    const scene::CoverInstance& c = here.cover[k];
    const double size =
        model_size_[c.model] * std::max({std::abs(c.scale.x), std::abs(c.scale.y), std::abs(c.scale.z)});
    cover_lod[k] = tile_lod(size, w, coverage_[c.model]);
    if (level > 0 && tile_lod(size, wp, coverage_[c.model]) >= 0) r.up.cover.push_back(c);
  }
  json content = write_tile(level, i, j, here, tree_lod, cover_lod, terrain);
  if (content.is_null() && children.empty()) return r;
  // ---- the tile: the node's bounds (⊇ its children's), glTF y-up → tileset z-up
  const scene::Aabb& b = q.bounds;
  glm::dvec3 c(0), h(0.01);
  if (!b.empty()) {
    c = (b.min + b.max) * 0.5;
    h = glm::max((b.max - b.min) * 0.5, glm::dvec3(0.01));
  }
  r.tile = {{"boundingVolume", {{"box", {c.x, -c.z, c.y, h.x, 0, 0, 0, h.z, 0, 0, 0, h.y}}}},
            {"geometricError", level == leaf_ ? 0.0 : tile_geometric_error(width(level))}};
  if (!content.is_null()) r.tile["content"] = std::move(content);
  if (!children.empty()) r.tile["children"] = std::move(children);
  return r;
}

TilesetStats TilesetWriter::run() {
  const auto t0 = std::chrono::steady_clock::now();
  const scene::Scene& s = index_.scene;
  SYLVA_CHECK_EQ(models_.models.size(), s.models.size());
  const int page_level =
      index_.paged ? index_.page_level : scene::page_level_for(s.width, s.depth, 64.0);
  if (params_.tiles > s.depth)
    throw InputError(SourceLoc{"export.tiles"},
                     "leaf level " + std::to_string(params_.tiles) +
                         " is deeper than the scene's quadtree (depth " + std::to_string(s.depth) +
                         "); choose 1.." + std::to_string(s.depth) +
                         ", or 0 for the scene's page level (" + std::to_string(page_level) + ")");
  leaf_ = params_.tiles > 0 ? params_.tiles : page_level;
  stats_.leaf_level = leaf_;
  stats_.tiles_per_level.assign(static_cast<size_t>(leaf_ + 1), 0);
  stats_.instances_per_level.assign(static_cast<size_t>(leaf_ + 1), 0);
  stats_.far_trees_per_level.assign(static_cast<size_t>(leaf_ + 1), 0);
  for (const PooledModel& m : models_.models) {
    model_size_.push_back(m.lods.empty() ? 0.0 : sphere_diameter(m.lods[0]));
    coverage_.push_back(
        lod_coverages(params_.lod_screen_coverage, params_.lods ? m.lods.size() : 1));
  }
  // without LODs every tile draws LOD 0 (the library holds nothing else)
  far_lod_ = params_.lods ? add_far_lods(models_) : std::vector<int>(models_.models.size(), -1);
  for (size_t m = 0; m < far_lod_.size(); ++m)
    if (far_lod_[m] >= 0) SYLVA_CHECK_EQ(static_cast<size_t>(far_lod_[m]), coverage_[m].size());
  if (const char* k = std::getenv("SYLVA_EXPORT_KILL_AFTER_TILES"))
    kill_after_ = static_cast<size_t>(std::strtoull(k, nullptr, 10));

  // ---- the mesh library, then the run's key
  encoder_.emplace(models_, params_);
  const std::string& library = encoder_->library();
  ExportParams p = params_;  // its canonical text: what decides the bytes
  run_key_ = Hasher()
                 .add(kGenerator)
                 .add(params::canonical_text(p, "export"))
                 .add(std::to_string(index_.checksum))
                 .add(hash_text(library))
                 .add(materials_text(models_))
                 .add(models_.recipe_hash)
                 .finish()
                 .hex();
  fs::create_directories(out_);
  const fs::path tileset_file = out_ / dataset::kTilesetName;
  // A finished tileset of other parameters is no longer complete once its tiles change.
  if (fs::exists(tileset_file)) {
    const json old = json::parse(read_file(tileset_file), nullptr, false);
    const bool same = !old.is_discarded() && old.contains("asset") &&
                      old["asset"].value("extras", json::object()).value("run_key", "") == run_key_;
    if (!same) fs::remove(tileset_file);
  }
  const fs::path library_file = out_ / dataset::kMeshLibraryName;
  std::error_code ec;
  if (!(fs::file_size(library_file, ec) == library.size() && !ec &&
        hash_file(library_file) == hash_text(library)))
    write_file_atomic(library_file, library);
  stats_.library_bytes = library.size();
  stats_.bytes += library.size();

  // ---- the tiles, depth first
  Result root = visit(0, 0, 0);
  if (root.tile.is_null())
    root.tile = {{"boundingVolume", {{"box", {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}}}},
                 {"geometricError", 0.0}};
  root.tile["refine"] = "REPLACE";
  json tileset = {{"asset", {{"version", "1.1"}, {"generator", std::string(kGenerator) + " sylva-export"}}},
                  {"geometricError", 2.0 * tile_geometric_error(s.width)},
                  {"root", std::move(root.tile)}};
  tileset["asset"]["extras"] = {
      {"recipe_hash", models_.recipe_hash},
      {"run_key", run_key_},
      {"leaf_level", leaf_},
      {"refine",
       "REPLACE: leaves hold every instance at LOD 0; inner tiles a coarser subset: trees at "
       "their mesh LOD while their screen coverage reaches the last export.lod_screen_coverage, "
       "below it at their far LOD (the tree model's last LOD in the mesh library, a crown "
       "impostor) while they can cover one pixel of 1080, at most " +
           std::to_string(kMaxFarTreesPerTile) + " impostors per tile (the largest trees); ground "
           "cover at its mesh LOD down to a quarter of the last coverage"},
      {"far_lod", "crown impostor: star-shaped hull of the leaf cloud (" +
                      std::to_string(20 << (2 * kCrownSubdivisions)) +
                      " triangles) on a tapered " + std::to_string(kTrunkSides) +
                      "-sided trunk, opaque, the leaf and bark materials' mean colours"},
      {"geometric_error", "2*tan(30deg)*(16/1080)*node_width (leaves 0)"},
      {"mesh_library", dataset::kMeshLibraryName},
      {"compression", params_.compression},
      {"units", "metres; tiles z-up, glTF content y-up"}};
  const std::string text = tileset.dump(1) + "\n";
  write_file_atomic(tileset_file, text);
  stats_.bytes += text.size();

  // ---- stale tiles of earlier runs (no longer in the tileset)
  const fs::path tiles_dir = out_ / dataset::kTilesDir;
  if (fs::is_directory(tiles_dir)) {
    std::vector<fs::path> stale;
    for (const auto& e : fs::recursive_directory_iterator(tiles_dir))
      if (e.is_regular_file() &&
          !written_.count(e.path().lexically_relative(out_).generic_string()))
        stale.push_back(e.path());
    for (const fs::path& f : stale) fs::remove(f);
  }
  stats_.seconds = seconds_since(t0);
  return stats_;
}

}  // namespace

TilesetStats write_tileset(const fs::path& scene_file, ExportScene models,
                           const ExportParams& params, const fs::path& out_dir) {
  if (params.format != "3dtiles")
    throw InputError(SourceLoc{"export.format"}, "write_tileset needs export.format 3dtiles");
  params.validate();
  TilesetWriter w(scene_file, std::move(models), params, out_dir);
  return w.run();
}

}  // namespace sylva::exporter
