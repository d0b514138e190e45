#include "stages/render/scene_adapter.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/scene/lod.h"
#include "pipeline/scene/scene.h"
#include "stages/render/terrain_apron.h"

namespace sylva::render {

namespace {

namespace fs = std::filesystem;

// Per frame: the quadtree's selected nodes → draw ranges, grouped by mesh.
class QuadtreeVisibility final : public Visibility {
 public:
  struct Placed {
    glm::mat4 world_from_object;
    uint32_t id;
    uint32_t model;  // index into model_lods
  };
  scene::Scene scene;
  scene::LodSettings lod;
  std::vector<std::vector<uint32_t>> model_lods;  // RenderScene mesh per model LOD
  std::vector<Placed> trees, cover;               // scene order (Z-order)
  std::vector<int64_t> tile_mesh;                 // per node: RenderScene mesh or -1
  int64_t apron_mesh = -1;                         // ground beyond the edge (terrain_apron.h)
  std::map<uint32_t, std::vector<InstanceRecord>> buckets;

  void add(uint32_t mesh, const glm::mat4& m, uint32_t id) {
    buckets[mesh].push_back({m, id, {0, 0, 0}});
  }
  void add_leaf_tiles(int level, int i, int j) {
    const int depth = scene.depth;
    const int span = 1 << (depth - level);
    for (int jj = j * span; jj < (j + 1) * span; ++jj)
      for (int ii = i * span; ii < (i + 1) * span; ++ii) {
        int64_t node = scene::Scene::index(depth, ii, jj);
        if (node >= 0 && node < static_cast<int64_t>(tile_mesh.size()) && tile_mesh[node] >= 0)
          add(static_cast<uint32_t>(tile_mesh[node]), glm::mat4(1), kTerrainIdBase + static_cast<uint32_t>(node));
      }
  }

  void select(const RenderScene&, const CameraView& view, const RenderSettings& s, DrawList& out) override {
    out.clear();
    for (auto& [mesh, list] : buckets) list.clear();
    // the scene library's frustum uses OpenGL clip conventions: give it a standard projection
    glm::dmat4 proj = glm::perspective(glm::radians(view.pose.fov), double(view.width) / view.height,
                                       view.near, view.far);
    scene::Frustum frustum = scene::Frustum::from_matrix(proj * view.camera_from_world);
    auto nodes = scene::select_nodes(scene, view.pose.position, lod, &frustum);
    for (const scene::SelectedNode& sn : nodes) {
      const scene::QuadNode& q = scene.nodes[sn.node];
      // Terrain LOD: the node's own tile, which the terrain stage meshes at the same vertex
      // count at every level (skirts hide the cracks between levels); leaf tiles only where
      // a node has none.
      if (sn.node < tile_mesh.size() && tile_mesh[sn.node] >= 0) {
        add(static_cast<uint32_t>(tile_mesh[sn.node]), glm::mat4(1), kTerrainIdBase + sn.node);
      } else {
        int level, i, j;
        scene::Scene::key(sn.node, level, i, j);
        add_leaf_tiles(level, i, j);
      }
      for (uint32_t k = q.first_tree; k < q.first_tree + q.tree_count; ++k) {
        const Placed& p = trees[k];
        const auto& lods = model_lods[p.model];
        // the node's LOD, at least LOD 1 beyond render.lod_distance and LOD 2 beyond
        // render.far_lod_distance (the quality preset)
        glm::dvec3 c(p.world_from_object[3]);
        size_t lod = static_cast<size_t>(sn.lod);
        const double dist = glm::length(c - view.pose.position);
        if (dist > s.lod_distance) lod = std::max<size_t>(lod, 1);
        if (dist > s.far_lod_distance) lod = std::max<size_t>(lod, 2);
        add(lods[std::min(lod, lods.size() - 1)], p.world_from_object, p.id);
      }
      for (uint32_t k = q.first_cover; k < q.first_cover + q.cover_count; ++k) {
        const Placed& p = cover[k];
        glm::dvec3 c(p.world_from_object[3]);
        const double dist = glm::length(c - view.pose.position);
        const float fade = cover_fade(dist, s.cover_distance);
        if (fade <= 0) continue;
        // billboards switch to their low LOD (two upright boards) beyond render.lod_distance,
        // as trees do (the low preset: everywhere); single-LOD kinds keep their one mesh
        const auto& lods = model_lods[p.model];
        const glm::mat4 placed = fade < 1 ? p.world_from_object * glm::scale(glm::mat4(1), glm::vec3(fade))
                                          : p.world_from_object;
        add(lods[std::min<size_t>(dist > s.lod_distance ? 1 : 0, lods.size() - 1)], placed, p.id);
      }
    }
    // Front to back: within a mesh by instance distance, meshes by their nearest instance,
    // so that near trees and cover fill the depth buffer first and the depth test rejects
    // what they hide before it is shaded (alpha-tested cards overdraw heavily on llvmpipe).
    // Ties keep the scene order: the same camera gives the same draws.
    const glm::vec3 eye(view.pose.position);
    auto dist2 = [&](const InstanceRecord& r) {
      glm::vec3 d = glm::vec3(r.world_from_object[3]) - eye;
      return glm::dot(d, d);
    };
    std::vector<std::pair<float, uint32_t>> order;
    for (auto& [mesh, list] : buckets) {
      if (list.empty()) continue;
      std::stable_sort(list.begin(), list.end(),
                       [&](const InstanceRecord& a, const InstanceRecord& b) { return dist2(a) < dist2(b); });
      order.emplace_back(dist2(list.front()), mesh);
    }
    std::stable_sort(order.begin(), order.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [d, mesh] : order) {
      const std::vector<InstanceRecord>& list = buckets[mesh];
      out.draws.push_back({mesh, static_cast<uint32_t>(out.instances.size()), static_cast<uint32_t>(list.size())});
      out.instances.insert(out.instances.end(), list.begin(), list.end());
    }
    // The apron last: it lies behind everything else, where the depth test rejects most of it.
    if (apron_mesh >= 0) {
      out.draws.push_back({static_cast<uint32_t>(apron_mesh), static_cast<uint32_t>(out.instances.size()), 1});
      out.instances.push_back({glm::mat4(1), kTerrainApronId, {0, 0, 0}});
    }
  }
};

uint32_t add_mesh(RenderScene& rs, std::map<std::string, uint32_t>& loaded, const fs::path& dir,
                  const std::string& rel) {
  auto it = loaded.find(rel);
  if (it != loaded.end()) return it->second;
  RenderMesh rm;
  rm.mesh = read_mesh_glb(dir / rel);
  rm.mesh.name = rel;
  rs.meshes.push_back(std::move(rm));
  uint32_t index = static_cast<uint32_t>(rs.meshes.size() - 1);
  loaded[rel] = index;
  return index;
}

}  // namespace

LoadedScene load_scene_file(const fs::path& file, const QuadtreeParams& quadtree, double apron) {
  auto vis = std::make_unique<QuadtreeVisibility>();
  vis->scene = scene::read_scene_file(file);
  scene::validate(vis->scene, file.string());
  vis->lod.threshold = quadtree.threshold;
  vis->lod.frustum_culling = quadtree.frustum_culling;
  const scene::Scene& sc = vis->scene;
  const fs::path dir = file.parent_path();
  LoadedScene out;
  RenderScene& rs = out.scene;
  rs.name = file.filename().string();
  std::map<std::string, uint32_t> loaded;
  // pooled models
  for (const scene::PooledModel& m : sc.models) {
    std::vector<uint32_t> lods;
    for (const std::string& l : m.lods) {
      lods.push_back(add_mesh(rs, loaded, dir, l));
      if (m.kind == scene::ModelKind::kTree) rs.meshes[lods.back()].species = m.species;
    }
    vis->model_lods.push_back(lods);
  }
  // terrain tiles (leaves)
  vis->tile_mesh.assign(sc.nodes.size(), -1);
  for (size_t n = 0; n < sc.nodes.size(); ++n) {
    if (sc.nodes[n].tile.empty()) continue;
    uint32_t mesh = add_mesh(rs, loaded, dir, sc.nodes[n].tile);
    vis->tile_mesh[n] = mesh;
    DrawBatch b;  // for bounds, hashing and the shadow map
    b.kind = BatchKind::kTerrain;
    // one level in the shadow map, not every level on top of each other: the one above the
    // leaves (a quarter of the leaves' triangles, still finer than a 4096² map's texels
    // over most terrains)
    int level, ti, tj;
    scene::Scene::key(static_cast<uint32_t>(n), level, ti, tj);
    b.casts_shadow = level == std::max(0, sc.depth - 1);
    b.lods = {mesh};
    b.world_from_object = {glm::mat4(1)};
    b.instance_ids = {kTerrainIdBase + static_cast<uint32_t>(n)};
    rs.batches.push_back(std::move(b));
  }
  // instances, also as one batch per model (bounds, hashing, the shadow map)
  std::vector<DrawBatch> per_model(sc.models.size());
  for (size_t m = 0; m < sc.models.size(); ++m) {
    per_model[m].kind = sc.models[m].kind == scene::ModelKind::kTree ? BatchKind::kTree : BatchKind::kCover;
    per_model[m].lods = vis->model_lods[m];
    per_model[m].casts_shadow = sc.models[m].kind == scene::ModelKind::kTree;
  }
  for (const scene::TreeInstance& t : sc.trees) {
    glm::dmat4 m = glm::translate(glm::dmat4(1), t.position) * glm::mat4_cast(t.rotation) *
                   glm::scale(glm::dmat4(1), glm::dvec3(t.scale));
    vis->trees.push_back({glm::mat4(m), t.plant_id, t.model});
    per_model[t.model].world_from_object.push_back(glm::mat4(m));
    per_model[t.model].instance_ids.push_back(t.plant_id);
    rs.trunks.push_back({glm::vec3(t.position), std::max(0.15f, 0.05f * t.height), t.height});
  }
  for (const scene::CoverInstance& c : sc.cover) {
    glm::quat q(c.rotation.w, c.rotation.x, c.rotation.y, c.rotation.z);
    glm::mat4 m = glm::translate(glm::mat4(1), c.position) * glm::mat4_cast(q) * glm::scale(glm::mat4(1), c.scale);
    uint32_t id = kCoverIdBase + std::min(c.id, kNoInstance - 1 - kCoverIdBase);
    vis->cover.push_back({m, id, c.model});
    per_model[c.model].world_from_object.push_back(m);
    per_model[c.model].instance_ids.push_back(id);
  }
  for (auto& b : per_model)
    if (!b.instance_ids.empty()) rs.batches.push_back(std::move(b));
  // ground heights for random cameras: the tiles' vertices binned on a grid
  const int n = 256;
  const double half = sc.width / 2, cell = sc.width / (n - 1);
  std::vector<double> sum(static_cast<size_t>(n) * n, 0);
  std::vector<int> count(sum.size(), 0);
  for (int64_t mesh : vis->tile_mesh) {
    if (mesh < 0) continue;
    for (const MeshPrimitive& p : rs.meshes[static_cast<size_t>(mesh)].mesh.primitives)
      for (const glm::vec3& v : p.positions) {
        int i = std::clamp(static_cast<int>(std::lround((v.x + half) / cell)), 0, n - 1);
        int k = std::clamp(static_cast<int>(std::lround((v.z + half) / cell)), 0, n - 1);
        sum[static_cast<size_t>(k) * n + i] += v.y, ++count[static_cast<size_t>(k) * n + i];
      }
  }
  bool any = std::any_of(count.begin(), count.end(), [](int c) { return c > 0; });
  if (any) {
    rs.ground.x0 = rs.ground.z0 = -half;
    rs.ground.dx = rs.ground.dz = cell;
    rs.ground.nx = rs.ground.nz = n;
    rs.ground.heights.assign(sum.size(), 0.0f);
    for (int pass = 0; pass < n; ++pass) {  // fill empty cells from their neighbours
      bool missing = false;
      for (int k = 0; k < n; ++k)
        for (int i = 0; i < n; ++i) {
          size_t c = static_cast<size_t>(k) * n + i;
          if (count[c] > 0) continue;
          missing = true;
          for (auto [di, dk] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
            int ii = i + di, kk = k + dk;
            if (ii < 0 || kk < 0 || ii >= n || kk >= n) continue;
            size_t d = static_cast<size_t>(kk) * n + ii;
            if (count[d] > 0) { sum[c] = sum[d] / count[d], count[c] = -1; break; }
          }
        }
      for (auto& c : count) c = c < 0 ? 1 : c;
      if (!missing) break;
    }
    for (size_t c = 0; c < sum.size(); ++c) rs.ground.heights[c] = static_cast<float>(count[c] ? sum[c] / count[c] : 0);
    if (apron > 0) {
      const int64_t a_tile = *std::max_element(vis->tile_mesh.begin(), vis->tile_mesh.end());
      const Mesh& tile = rs.meshes[static_cast<size_t>(a_tile)].mesh;
      RenderMesh rm;
      rm.mesh = make_terrain_apron(rs.ground, ground_uv_of(tile.primitives.at(0)), apron);
      rs.meshes.push_back(std::move(rm));
      vis->apron_mesh = static_cast<int64_t>(rs.meshes.size() - 1);
      DrawBatch b;  // hashing and instance capacity; the scene box stays the terrain's
      b.kind = BatchKind::kTerrain;
      b.lods = {static_cast<uint32_t>(vis->apron_mesh)};
      b.world_from_object = {glm::mat4(1)};
      b.instance_ids = {kTerrainApronId};
      b.casts_shadow = false;
      b.in_bounds = false;
      rs.batches.push_back(std::move(b));
    }
  }
  rs.finalize();
  log::info("scene ", file.string(), ": ", rs.meshes.size(), " meshes, ", sc.trees.size(), " trees, ",
            sc.cover.size(), " ground-cover instances, depth ", sc.depth);
  out.visibility = std::move(vis);
  return out;
}

}  // namespace sylva::render
