#include "stages/export/scene_adapter.h"

#include <cstring>
#include <exception>
#include <fstream>
#include <map>

#include <tbb/parallel_for.h>

#include "pipeline/core/error.h"
#include "pipeline/materials/material_set.h"

namespace sylva::exporter {
namespace {
namespace fs = std::filesystem;

MaterialDef material_def(const materials::MaterialEntry& e, const fs::path& dir) {
  MaterialDef m;
  m.base_color = glm::vec4(static_cast<float>(e.base_color_factor[0]), static_cast<float>(e.base_color_factor[1]),
                           static_cast<float>(e.base_color_factor[2]), static_cast<float>(e.base_color_factor[3]));
  m.metallic = static_cast<float>(e.metallic_factor);
  m.roughness = static_cast<float>(e.roughness_factor);
  m.alpha_mask = e.alpha_mode == "MASK";
  m.alpha_cutoff = static_cast<float>(e.alpha_cutoff);
  m.double_sided = e.double_sided;
  if (auto it = e.maps.find("albedo"); it != e.maps.end()) m.base_color_texture = dir / it->second;
  if (auto it = e.maps.find("normal"); it != e.maps.end()) m.normal_texture = dir / it->second;
  return m;
}

// Reads every file of `files` into its slot, in parallel (the mesh files are independent and
// decoding them is most of an export's load time); the first failure in list order is
// rethrown, so the error does not depend on scheduling.
std::vector<Mesh> read_meshes(const std::vector<fs::path>& files) {
  std::vector<Mesh> out(files.size());
  std::vector<std::exception_ptr> errors(files.size());
  tbb::parallel_for(size_t(0), files.size(), [&](size_t i) {
    try {
      out[i] = read_mesh_glb(files[i]);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  });
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

}  // namespace

bool is_quadtree_scene(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  char head[11] = {};
  in.read(head, sizeof head);
  return std::memcmp(head, scene::kSceneMagic, 8) == 0 ||
         std::memcmp(head, scene::kSceneTextTag, std::strlen(scene::kSceneTextTag)) == 0;
}

ExportScene models_of_quadtree_scene(const scene::Scene& s, const fs::path& scene_dir,
                                     const fs::path& materials_json) {
  ExportScene out;
  materials::MaterialSet set;
  if (!materials_json.empty()) {
    set = materials::read_material_set(materials_json);
    for (const materials::MaterialEntry& e : set.materials)
      out.materials[e.name] = material_def(e, materials_json.parent_path());
  }
  // ---- pooled models
  std::vector<fs::path> files;
  for (const scene::PooledModel& pm : s.models)
    for (const std::string& lod : pm.lods) files.push_back(scene_dir / lod);
  std::vector<Mesh> meshes = read_meshes(files);
  size_t next = 0;
  for (const scene::PooledModel& pm : s.models) {
    PooledModel m;
    m.name = pm.name;
    m.kind = pm.kind == scene::ModelKind::kTree ? ModelKind::kTree : ModelKind::kGroundCover;
    for (size_t l = 0; l < pm.lods.size(); ++l) {
      Mesh mesh = std::move(meshes[next++]);
      if (m.kind == ModelKind::kTree)
        for (MeshPrimitive& p : mesh.primitives) {
          const std::string specific = materials::set_material_for_slot(set, p.material, pm.species);
          if (!specific.empty()) p.material = specific;
        }
      m.lods.push_back(std::move(mesh));
    }
    out.models.push_back(std::move(m));
  }
  return out;
}

ExportScene from_quadtree_scene(const scene::Scene& s, const fs::path& scene_dir,
                                const fs::path& materials_json) {
  scene::validate(s, "scene");
  ExportScene out = models_of_quadtree_scene(s, scene_dir, materials_json);
  // ---- terrain: leaf tiles
  const int64_t first_leaf = scene::Scene::node_count(s.depth - 1);
  std::vector<fs::path> tiles;
  for (int64_t k = std::max<int64_t>(first_leaf, 0); k < static_cast<int64_t>(s.nodes.size()); ++k) {
    const scene::QuadNode& n = s.nodes[static_cast<size_t>(k)];
    if (!n.tile.empty()) tiles.push_back(scene_dir / n.tile);
  }
  std::vector<Mesh> tile_meshes = read_meshes(tiles);
  for (size_t t = 0; t < tiles.size(); ++t)
    out.terrain.push_back({tiles[t].stem().string(), std::move(tile_meshes[t])});
  // ---- trees: one group per model (Z-order kept)
  std::map<uint32_t, size_t> tree_group;
  for (const scene::TreeInstance& t : s.trees) {
    auto [it, fresh] = tree_group.emplace(t.model, out.groups.size());
    if (fresh) out.groups.push_back({s.models[t.model].name, t.model, {}, {}});
    InstanceGroup& g = out.groups[it->second];
    g.instances.push_back({glm::vec3(t.position), glm::quat(t.rotation), glm::vec3(static_cast<float>(t.scale))});
    const scene::PooledModel& pm = s.models[t.model];
    g.plants.push_back({t.plant_id, pm.species, t.age, static_cast<uint32_t>(std::max(pm.growth_stage, 0)),
                        t.height, t.crown_radius});
  }
  // ---- ground cover: one group per (model, leaf)
  for (int64_t k = std::max<int64_t>(first_leaf, 0); k < static_cast<int64_t>(s.nodes.size()); ++k) {
    const scene::QuadNode& n = s.nodes[static_cast<size_t>(k)];
    std::map<uint32_t, size_t> cover_group;
    for (uint32_t c = n.first_cover; c < n.first_cover + n.cover_count; ++c) {
      const scene::CoverInstance& ci = s.cover[c];
      auto [it, fresh] = cover_group.emplace(ci.model, out.groups.size());
      if (fresh)
        out.groups.push_back({s.models[ci.model].name + "@" + std::to_string(k), ci.model, {}, {}});
      out.groups[it->second].instances.push_back(
          {ci.position, glm::quat(ci.rotation.w, ci.rotation.x, ci.rotation.y, ci.rotation.z), ci.scale});
    }
  }
  out.validate();
  return out;
}

}  // namespace sylva::exporter
