#include "stages/render/render_scene.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <glm/geometric.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/text.h"
#include "pipeline/scene/far_lod.h"
#include "stages/render/materials.h"

namespace sylva::render {

const char* class_name(SemanticClass c) {
  switch (c) {
    case SemanticClass::kSky: return "sky";
    case SemanticClass::kTerrain: return "terrain";
    case SemanticClass::kBark: return "bark";
    case SemanticClass::kLeaves: return "leaves";
    case SemanticClass::kGrass: return "grass";
    case SemanticClass::kFern: return "fern";
    case SemanticClass::kFallenLeaf: return "fallen_leaf";
    case SemanticClass::kTwig: return "twig";
    case SemanticClass::kRock: return "rock";
  }
  return "unknown";
}

Material material_for_slot(const MeshPrimitive& p, const std::string& mesh_name) {
  Material m;
  // Slots are matched by prefix: the mesh and terrain stages name them "leaf", "leaf_oak",
  // "needle", "fern1", "fern2", "rock", ...
  auto starts = [&](const char* prefix) { return p.material.rfind(prefix, 0) == 0; };
  std::string s = p.material;
  for (const char* base : {"fallen_leaf", "leaf", "leaves", "grass", "fern", "bark", "twig", "rock", "model", "terrain", "ground"})
    if (starts(base)) { s = base; break; }
  if (starts("needle")) s = "leaf";
  if (starts("stone")) s = "rock";
  if (s == "terrain" || s == "ground") {
    m = {SemanticClass::kTerrain, {0.32f, 0.25f, 0.17f}, 0.02f, BuiltinTexture::kGround};
  } else if (s == "bark") {
    m = {SemanticClass::kBark, {0.30f, 0.22f, 0.16f}, 0.05f, BuiltinTexture::kBark};
  } else if (s == "leaf" || s == "leaves") {
    m = {SemanticClass::kLeaves, {0.16f, 0.32f, 0.07f}, 0.04f, BuiltinTexture::kLeaf, true, true};
  } else if (s == "grass") {
    m = {SemanticClass::kGrass, {0.20f, 0.36f, 0.08f}, 0.0f, BuiltinTexture::kGrass, true, true};
  } else if (s == "fern") {
    m = {SemanticClass::kFern, {0.12f, 0.30f, 0.06f}, 0.0f, BuiltinTexture::kFern, true, true};
  } else if (s == "fallen_leaf") {
    m = {SemanticClass::kFallenLeaf, {0.45f, 0.25f, 0.08f}, 0.02f, BuiltinTexture::kLeaf, true, true};
  } else if (s == "twig") {
    m = {SemanticClass::kTwig, {0.28f, 0.20f, 0.14f}, 0.03f, BuiltinTexture::kBark};
  } else if (s == "rock" || s == "model") {
    m = {SemanticClass::kRock, {0.38f, 0.37f, 0.35f}, 0.08f, BuiltinTexture::kGround};
  } else if (s == "plain") {  // untextured (analytic test scenes)
    m = {SemanticClass::kTerrain, {0.5f, 0.5f, 0.5f}, 0.0f, BuiltinTexture::kNone};
  } else {
    static const std::vector<std::string> known = {"terrain", "ground", "bark", "leaf", "leaves",
                                                   "grass", "fern", "fallen_leaf", "twig", "rock",
                                                   "model", "plain"};
    throw InputError(SourceLoc{mesh_name, 0, 0},
                     "mesh '" + mesh_name + "': unknown material slot '" + s + "'" +
                         did_you_mean(s, known));
  }
  m.double_sided = m.double_sided || p.double_sided;
  m.alpha_mask = m.alpha_mask || p.alpha_mask;
  return m;
}

float MeshBounds::radius() const { return 0.5f * glm::length(max - min); }

double Heightfield::at(double x, double z) const {
  if (nx < 2 || nz < 2 || heights.size() != static_cast<size_t>(nx) * static_cast<size_t>(nz))
    return 0;
  double fx = std::clamp((x - x0) / dx, 0.0, nx - 1.0);
  double fz = std::clamp((z - z0) / dz, 0.0, nz - 1.0);
  int ix = std::min(static_cast<int>(fx), nx - 2), iz = std::min(static_cast<int>(fz), nz - 2);
  double tx = fx - ix, tz = fz - iz;
  auto h = [&](int i, int k) { return double(heights[static_cast<size_t>(k) * nx + i]); };
  return (1 - tz) * ((1 - tx) * h(ix, iz) + tx * h(ix + 1, iz)) +
         tz * ((1 - tx) * h(ix, iz + 1) + tx * h(ix + 1, iz + 1));
}

size_t RenderScene::instance_count() const {
  size_t n = 0;
  for (const DrawBatch& b : batches) n += b.instance_ids.size();
  return n;
}

template <class T> static void add_vec(Hasher& h, const std::vector<T>& v) {
  h.add(std::string_view(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T)));
}

void RenderScene::resolve_mesh(RenderMesh& rm, Hasher* hp) const {
  rm.materials.clear();
  if (layer_of_slot && rm.layers.empty()) {
    rm.layers.assign(rm.mesh.primitives.size(), -1);
    for (size_t pi = 0; pi < rm.mesh.primitives.size(); ++pi)
      rm.layers[pi] = layer_of_slot(scene::far_lod_source_slot(rm.mesh.primitives[pi].material), rm.species);
  }
  Hasher scratch;
  Hasher& h = hp ? *hp : scratch;
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  h.add(rm.mesh.name);
  for (size_t pi = 0; pi < rm.mesh.primitives.size(); ++pi) {
    const MeshPrimitive& p = rm.mesh.primitives[pi];
    // a crown impostor's slot ("leaf#far") is drawn as its source slot's class in one colour
    const bool far = scene::is_far_lod_slot(p.material);
    MeshPrimitive source_slot;
    source_slot.material = scene::far_lod_source_slot(p.material);
    Material m = material_for_slot(far ? source_slot : p, rm.mesh.name);
    m.normal_map = has_normal_map(m.texture);
    m.translucent = m.cls == SemanticClass::kLeaves;
    const int32_t layer = pi < rm.layers.size() ? rm.layers[pi] : -1;
    if (layer >= 0) {
      if (static_cast<size_t>(layer) >= layers.size())
        throw InputError(SourceLoc{rm.mesh.name, 0, 0}, "mesh '" + rm.mesh.name + "': material layer " +
                                                            std::to_string(layer) + " past the layer count");
      const MaterialLayer& l = layers[static_cast<size_t>(layer)];
      // the set's map carries the colour: the factor replaces the slot's constant albedo
      m.layer = layer;
      m.albedo = l.base_colour;
      m.specular = l.specular;
      m.alpha_mask = m.alpha_mask || l.alpha_mask;
      m.double_sided = m.double_sided || l.double_sided;
      m.normal_map = l.has_normal;
      m.translucent = m.translucent || l.has_translucency;
      h.add(l.name);
      h.add(l.hash);
    }
    if (far) {
      // Opaque and untextured, one-sided: the envelope is closed and wound outwards. Its
      // colour is the mean of what the source's texture draws (the cards' covered texels),
      // so that the far forest keeps the near one's hue.
      const glm::vec3 mean = m.layer >= 0 ? layers[static_cast<size_t>(m.layer)].mean_albedo
                                          : builtin_mean_albedo(m.texture);
      // ... darkened by the shade inside a crown, which the cards' gaps show and an
      // opaque envelope cannot (0.6: far LOD 2 crowns beside their impostors, 1 km² frames)
      m.albedo *= mean * (m.cls == SemanticClass::kLeaves ? 0.6f : 1.0f);
      m.layer = -1;
      m.texture = BuiltinTexture::kNone;
      m.alpha_mask = m.double_sided = m.normal_map = false;
    }
    rm.materials.push_back(m);
    if (!p.normals.empty() && p.normals.size() != p.positions.size())
      throw InputError(SourceLoc{rm.mesh.name, 0, 0}, "mesh '" + rm.mesh.name +
                                                          "': normal count differs from position count");
    for (uint32_t i : p.indices)
      if (i >= p.positions.size())
        throw InputError(SourceLoc{rm.mesh.name, 0, 0},
                         "mesh '" + rm.mesh.name + "': index " + std::to_string(i) +
                             " past the vertex count " + std::to_string(p.positions.size()));
    for (const glm::vec3& v : p.positions) lo = glm::min(lo, v), hi = glm::max(hi, v);
    if (hp) {
      h.add(p.material);
      h.add(p.double_sided ? "2" : "1");
      h.add(p.alpha_mask ? "m" : "o");
      add_vec(h, p.positions);
      add_vec(h, p.normals);
      add_vec(h, p.tangents);
      add_vec(h, p.uvs);
      add_vec(h, p.indices);
    }
  }
  if (lo.x > hi.x) lo = hi = glm::vec3(0);
  rm.bounds = {lo, hi};
}

void RenderScene::finalize() {
  Hasher h;
  h.add("sylva-render-scene-1");
  if (streamed) {
    // the index hashes every mesh and page file; the layers are hashed here
    h.add(source_hash);
    for (const MaterialLayer& l : layers) h.add(l.name), h.add(l.hash);
  }
  for (RenderMesh& rm : meshes) {
    if (streamed && rm.mesh.primitives.empty()) continue;  // not loaded yet
    resolve_mesh(rm, streamed ? nullptr : &h);
  }
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (size_t bi = 0; bi < batches.size(); ++bi) {
    const DrawBatch& b = batches[bi];
    std::string where = "batch " + std::to_string(bi);
    if (b.lods.empty()) throw InputError(SourceLoc{where, 0, 0}, where + " has no LOD mesh");
    for (uint32_t m : b.lods)
      if (m >= meshes.size())
        throw InputError(SourceLoc{where, 0, 0}, where + ": mesh index " + std::to_string(m) +
                                                     " past the mesh pool size " +
                                                     std::to_string(meshes.size()));
    if (b.world_from_object.size() != b.instance_ids.size())
      throw InputError(SourceLoc{where, 0, 0}, where + ": transform and id counts differ");
    const MeshBounds& mb = meshes[b.lods[0]].bounds;
    for (const glm::mat4& m : b.world_from_object) {
      if (!b.in_bounds) break;
      for (int c = 0; c < 8; ++c) {
        glm::vec3 p((c & 1) ? mb.max.x : mb.min.x, (c & 2) ? mb.max.y : mb.min.y,
                    (c & 4) ? mb.max.z : mb.min.z);
        glm::vec3 w(m * glm::vec4(p, 1));
        lo = glm::min(lo, w), hi = glm::max(hi, w);
      }
    }
    uint32_t kind = static_cast<uint32_t>(b.kind);
    h.add(std::string_view(reinterpret_cast<const char*>(&kind), sizeof kind));
    h.add(b.casts_shadow ? "s" : "n");
    if (!b.in_bounds) h.add("o");
    add_vec(h, b.lods);
    add_vec(h, b.world_from_object);
    add_vec(h, b.instance_ids);
  }
  if (lo.x > hi.x) lo = hi = glm::vec3(0);
  // a streamed scene's box is the index's root bounds, set by its adapter
  if (!streamed) bounds_min = lo, bounds_max = hi;
  content_hash = h.finish();
}

}  // namespace sylva::render
