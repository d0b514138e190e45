#include "stages/export/export_scene.h"

#include <cmath>

#include "pipeline/core/error.h"

namespace sylva::exporter {
namespace {

bool finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

void check_mesh(const Mesh& mesh, const std::string& what, std::vector<Diagnostic>& out) {
  auto bad = [&](const std::string& m) { out.push_back({SourceLoc{what}, m}); };
  bool any = false;
  for (size_t i = 0; i < mesh.primitives.size(); ++i) {
    const MeshPrimitive& p = mesh.primitives[i];
    const std::string where = "primitive " + std::to_string(i) + " ('" + p.material + "'): ";
    const size_t n = p.positions.size();
    if (p.indices.size() % 3) bad(where + "index count " + std::to_string(p.indices.size()) +
                                  " is not a multiple of 3");
    for (uint32_t idx : p.indices)
      if (idx >= n) {
        bad(where + "index " + std::to_string(idx) + " out of range (" + std::to_string(n) +
            " vertices)");
        break;
      }
    if (!p.normals.empty() && p.normals.size() != n) bad(where + "normal count differs from vertex count");
    if (!p.tangents.empty() && p.tangents.size() != n) bad(where + "tangent count differs from vertex count");
    if (!p.uvs.empty() && p.uvs.size() != n) bad(where + "texcoord count differs from vertex count");
    for (const glm::vec3& v : p.positions)
      if (!finite(v)) {
        bad(where + "non-finite vertex position");
        break;
      }
    if (n > 0 && p.indices.size() >= 3) any = true;
  }
  if (!any) bad("no primitive with triangles");
}

}  // namespace

size_t ExportScene::instance_count() const {
  size_t n = 0;
  for (const InstanceGroup& g : groups) n += g.instances.size();
  return n;
}

size_t ExportScene::plant_count() const {
  size_t n = 0;
  for (const InstanceGroup& g : groups)
    if (g.model < models.size() && models[g.model].kind == ModelKind::kTree) n += g.instances.size();
  return n;
}

void ExportScene::validate() const {
  std::vector<Diagnostic> d;
  for (const PooledModel& m : models) {
    if (m.lods.empty()) d.push_back({SourceLoc{"model '" + m.name + "'"}, "has no LOD mesh"});
    for (size_t l = 0; l < m.lods.size(); ++l)
      check_mesh(m.lods[l], "model '" + m.name + "' LOD " + std::to_string(l), d);
  }
  for (const TerrainTile& t : terrain) check_mesh(t.mesh, "terrain tile '" + t.name + "'", d);
  for (const InstanceGroup& g : groups) {
    const SourceLoc loc{"instance group '" + g.name + "'"};
    if (g.model >= models.size()) {
      d.push_back({loc, "model index " + std::to_string(g.model) + " out of range (" +
                            std::to_string(models.size()) + " models)"});
      continue;
    }
    if (!g.plants.empty() && g.plants.size() != g.instances.size())
      d.push_back({loc, std::to_string(g.plants.size()) + " plant records for " +
                            std::to_string(g.instances.size()) + " instances"});
    for (const InstanceTransform& x : g.instances) {
      const float qn = std::sqrt(x.rotation.x * x.rotation.x + x.rotation.y * x.rotation.y +
                                 x.rotation.z * x.rotation.z + x.rotation.w * x.rotation.w);
      if (!finite(x.translation) || !finite(x.scale) || !(std::abs(qn - 1.0f) < 1e-3f)) {
        d.push_back({loc, "non-finite transform or rotation that is not a unit quaternion"});
        break;
      }
    }
  }
  if (!d.empty()) throw InputError(std::move(d));
}

void Bounds::add(const glm::vec3& p) {
  if (empty) {
    min = max = p;
    empty = false;
  } else {
    min = glm::min(min, p);
    max = glm::max(max, p);
  }
}

Bounds scene_bounds(const ExportScene& scene) {
  Bounds b;
  for (const TerrainTile& t : scene.terrain)
    for (const MeshPrimitive& p : t.mesh.primitives)
      for (const glm::vec3& v : p.positions) b.add(v);
  // Instances: the LOD-0 bounding sphere of the model, scaled, around the position.
  std::vector<float> radius(scene.models.size(), 0.0f);
  for (size_t m = 0; m < scene.models.size(); ++m)
    if (!scene.models[m].lods.empty())
      for (const MeshPrimitive& p : scene.models[m].lods[0].primitives)
        for (const glm::vec3& v : p.positions)
          radius[m] = std::max(radius[m], std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z));
  for (const InstanceGroup& g : scene.groups) {
    if (g.model >= radius.size()) continue;
    for (const InstanceTransform& x : g.instances) {
      const float r = radius[g.model] *
                      std::max({std::abs(x.scale.x), std::abs(x.scale.y), std::abs(x.scale.z)});
      b.add(x.translation);
      b.add(x.translation + glm::vec3(0.0f, r, 0.0f));
    }
  }
  return b;
}

}  // namespace sylva::exporter
