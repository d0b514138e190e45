#include "tests/support/scene_writer.h"

#include <algorithm>
#include <limits>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "pipeline/core/error.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/terrain/quadtree_grid.h"

namespace sylva::test {

namespace fs = std::filesystem;

namespace {

scene::Aabb mesh_bounds(const Mesh& m) {
  scene::Aabb b;
  for (const MeshPrimitive& p : m.primitives)
    for (const glm::vec3& v : p.positions) b.extend(glm::dvec3(v));
  return b;
}

scene::Aabb transformed(const scene::Aabb& local, const glm::dmat4& m) {
  scene::Aabb out;
  if (local.empty()) {
    out.extend(glm::dvec3(m[3]));
    return out;
  }
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 p((c & 1) ? local.max.x : local.min.x, (c & 2) ? local.max.y : local.min.y,
                       (c & 4) ? local.max.z : local.min.z);
    out.extend(glm::dvec3(m * glm::dvec4(p, 1)));
  }
  return out;
}

std::string model_path(const TestModel& m, int lod) {
  if (m.kind == scene::ModelKind::kGroundCover)
    return std::string(dataset::kTerrainDir) + "/" + dataset::cover_mesh_name(m.name, lod);
  std::string folder = m.species.empty() ? m.name : m.species;
  std::replace(folder.begin(), folder.end(), '/', '_');
  return dataset::mesh_species_dir(folder) + "/" + dataset::lod_mesh_name(m.growth_stage, m.variant, lod);
}

}  // namespace

std::string tile_path(const TestScene& s, int64_t node) {
  const terrain::QuadtreeGrid grid(s.width, s.depth);
  return std::string(dataset::kTerrainDir) + "/" + dataset::tile_mesh_name(grid.key(node).name());
}

fs::path write_scene_dataset(const TestScene& ts, const fs::path& dir, double page_width) {
  // The scene names its meshes relative to its own folder (quadtree/).
  const std::string up = "../";
  scene::Scene s;
  s.width = ts.width;
  s.depth = ts.depth;
  s.nodes.resize(static_cast<size_t>(scene::Scene::node_count(ts.depth)));
  for (const auto& [node, mesh] : ts.tiles) {
    SYLVA_CHECK(node >= 0 && node < static_cast<int64_t>(s.nodes.size()));
    const std::string rel = tile_path(ts, node);
    write_mesh_glb(dir / rel, mesh);
    s.nodes[static_cast<size_t>(node)].tile = up + rel;
    s.nodes[static_cast<size_t>(node)].bounds = mesh_bounds(mesh);
  }
  std::vector<scene::Aabb> local;  // per model: every LOD's bounds
  for (const TestModel& m : ts.models) {
    scene::PooledModel pm;
    pm.kind = m.kind;
    pm.name = m.name;
    pm.species = m.species;
    pm.growth_stage = m.kind == scene::ModelKind::kTree ? m.growth_stage : -1;
    pm.variant = m.kind == scene::ModelKind::kTree ? m.variant : -1;
    scene::Aabb b;
    for (size_t l = 0; l < m.lods.size(); ++l) {
      const std::string rel = model_path(m, static_cast<int>(l));
      write_mesh_glb(dir / rel, m.lods[l]);
      pm.lods.push_back(up + rel);
      b.extend(mesh_bounds(m.lods[l]));
    }
    s.models.push_back(std::move(pm));
    local.push_back(b);
  }
  s.trees = ts.trees;
  s.cover = ts.cover;
  std::vector<scene::Aabb> tree_bounds, cover_bounds;
  for (const scene::TreeInstance& t : s.trees) {
    SYLVA_CHECK_LT(t.model, local.size());
    const glm::dmat4 m = glm::translate(glm::dmat4(1), t.position) * glm::mat4_cast(t.rotation) *
                         glm::scale(glm::dmat4(1), glm::dvec3(t.scale));
    tree_bounds.push_back(transformed(local[t.model], m));
  }
  for (const scene::CoverInstance& c : s.cover) {
    SYLVA_CHECK_LT(c.model, local.size());
    const glm::dquat q(c.rotation.w, c.rotation.x, c.rotation.y, c.rotation.z);
    const glm::dmat4 m = glm::translate(glm::dmat4(1), glm::dvec3(c.position)) * glm::mat4_cast(q) *
                         glm::scale(glm::dmat4(1), glm::dvec3(c.scale));
    cover_bounds.push_back(transformed(local[c.model], m));
  }
  scene::build_index(s, tree_bounds, cover_bounds);
  const fs::path file = dir / dataset::scene_path();
  scene::PagedSceneOptions paged;
  paged.page_width = page_width;
  scene::write_scene_file(file, s, scene::SceneFormat::kBinary, paged);
  return file;
}

}  // namespace sylva::test
