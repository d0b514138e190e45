#pragma once
// The in-memory scene that sylva-export writes: pooled models with LOD chains, instance
// groups placing them, terrain tiles and material definitions.
//
// Units are metres, y up, right-handed (glTF). Every mesh is lossless (float32), as read
// from the pipeline's intermediate .glb files (pipeline/formats/mesh_glb.h); only the
// exporter quantises and compresses, once.

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "pipeline/formats/mesh_glb.h"

namespace sylva::exporter {

// What a model is: decides the scene branch it goes to and whether it carries plant data.
enum class ModelKind { kTree, kGroundCover };

// One pooled model: LOD 0 is the most detailed. Encoded once, however many instances.
struct PooledModel {
  std::string name;  // e.g. "oak/stage3/v0"
  ModelKind kind = ModelKind::kTree;
  std::vector<Mesh> lods;  // at least one
};

// world_from_model = T * R * S (glTF node order).
struct InstanceTransform {
  glm::vec3 translation{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};  // unit quaternion (w, x, y, z in glm)
  glm::vec3 scale{1.0f};
};

// Per-tree facts carried into the glTF (species, age in years, growth stage index,
// height and crown radius in metres after scaling).
struct PlantInfo {
  uint32_t plant_id = 0;  // the id of plants.csv
  std::string species;
  float age = 0.0f;
  uint32_t growth_stage = 0;
  float height = 0.0f;
  float crown_radius = 0.0f;
};

// Instances of one model. `plants` is empty (ground cover) or has one entry per instance.
struct InstanceGroup {
  std::string name;  // e.g. "oak/stage3/v0@tile12"
  uint32_t model = 0;
  std::vector<InstanceTransform> instances;
  std::vector<PlantInfo> plants;
  // -1: the model's LOD chain (MSFT_lod); else only this LOD (a 3D Tiles tile, whose
  // refinement chooses the LOD)
  int lod = -1;
};

// A terrain tile: its mesh is in world coordinates.
struct TerrainTile {
  std::string name;
  Mesh mesh;
};

// Metallic-roughness PBR. Texture files are embedded (PNG or JPEG).
struct MaterialDef {
  glm::vec4 base_color{1.0f};
  float metallic = 0.0f;
  float roughness = 1.0f;
  std::filesystem::path base_color_texture;  // empty = none
  std::filesystem::path normal_texture;      // empty = none
  bool alpha_mask = false;  // alphaMode MASK (leaves, billboards)
  float alpha_cutoff = 0.5f;
  bool double_sided = false;
};

struct ExportScene {
  std::vector<PooledModel> models;
  std::vector<InstanceGroup> groups;
  std::vector<TerrainTile> terrain;
  // Material slot name (MeshPrimitive::material) → definition. A slot without a
  // definition gets a neutral default that keeps the primitive's mask/double-sided flags.
  std::map<std::string, MaterialDef> materials;
  std::string recipe_hash;  // provenance for asset.generator ("" = unknown)

  size_t instance_count() const;
  size_t plant_count() const;  // instances of tree models
  // Throws InputError naming the first inconsistencies (bad model index, plant list size,
  // empty LOD chain, non-finite transforms, indices out of range).
  void validate() const;
};

// Axis-aligned bounds of everything placed (terrain vertices and instance positions).
struct Bounds {
  glm::vec3 min{0.0f}, max{0.0f};
  bool empty = true;
  void add(const glm::vec3& p);
};
Bounds scene_bounds(const ExportScene& scene);

}  // namespace sylva::exporter
