#pragma once
// The values stored in the golden files of tests/data/ (tests/data/README.md): one tiny
// object per format, built here in code so that the test that reads a golden file compares
// it with exactly what was written. make_golden writes the files from these values once;
// golden_test reads them with the current readers. Never change a value here for an existing
// file: a format change adds a new file (and, where the new writer differs, new values).
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "pipeline/formats/instance_list.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/formats/module_string.h"
#include "pipeline/formats/plants_csv.h"
#include "pipeline/formats/sizes_table.h"
#include "pipeline/materials/material_set.h"
#include "pipeline/scene/paged.h"
#include "pipeline/scene/scene.h"
#include "pipeline/terrain/heightfield.h"

namespace sylva::golden {

// B(0)[+(22.5)F(0.30000000000000004,-1e-300)]A(2,1)%: every arity 0..2, brackets, a
// shortest-round-trip double and a subnormal-adjacent one.
inline ModuleString module_string_v1() {
  ModuleString s;
  s.push('B', {0});
  s.push('[');
  s.push('+', {22.5});
  s.push('F', {0.1 + 0.2, -1e-300});
  s.push(']');
  s.push('A', {2, 1});
  s.push('%');
  return s;
}

// Ground cover of leaf tile (2, 1, 3): two kinds, two models (one with two LODs), one
// attribute, three instances.
inline InstanceList instance_list_v1() {
  InstanceList l;
  l.tile_level = 2, l.tile_i = 1, l.tile_j = 3;
  l.kinds = {"billboard", "model"};
  l.models = {{0, "grass", {"ground_cover/grass_lod0.glb", "ground_cover/grass_lod1.glb"}},
              {1, "rock1", {"ground_cover/rock1_lod0.glb"}}};
  l.attribute_names = {"age"};
  Instance a;
  a.kind = 0, a.model = 0, a.id = (1u << 30) + 0;
  a.position = {-4.5f, 0.25f, 2.75f};
  a.rotation = {0.0f, 0.6f, 0.0f, 0.8f};
  a.scale = {0.7f, 0.7f, 0.7f};
  Instance b = a;
  b.id = (1u << 30) + 7;
  b.position = {-3.1f, 0.3f, 4.9f};  // not exactly representable: shortest round trip
  b.rotation = {0, 0, 0, 1};
  b.scale = {1.25f, 1.0f, 0.5f};
  Instance c;
  c.kind = 1, c.model = 1, c.id = (1u << 30) + 9;
  c.position = {-2.0f, -0.125f, 3.5f};
  c.rotation = {0.5f, 0.5f, 0.5f, 0.5f};
  c.scale = {2, 2, 2};
  l.instances = {a, b, c};
  l.attributes = {3, 0.5f, 12};
  return l;
}

// Depth-1 quadtree over a 20 m square: two trees (leaves (0,0) and (1,1)), one cover
// instance (leaf (1,0)), one leaf with empty bounds and no tile. Written out by hand (not
// by build_index) so that the expected value does not move with the indexing code.
inline scene::Scene scene_v1() {
  using namespace scene;
  Scene s;
  s.width = 20;
  s.depth = 1;
  s.models = {{ModelKind::kTree, "oak/s0/v0", "oak", 0, 0,
               {"../mesh/oak/s0_v0_lod0.glb", "../mesh/oak/s0_v0_lod1.glb"}},
              {ModelKind::kGroundCover, "grass", "billboard", -1, -1,
               {"../terrain/ground_cover/grass_lod0.glb"}}};
  auto box = [](glm::dvec3 lo, glm::dvec3 hi) { Aabb b; b.min = lo, b.max = hi; return b; };
  s.nodes.resize(5);
  s.nodes[0] = {box({-10, -1.5, -10}, {10, 9.75, 10}), "../terrain/tiles/L0_0_0.glb", 0, 2, 0, 1};
  s.nodes[1] = {box({-10, -1.5, -10}, {0, 9.75, 0}), "../terrain/tiles/L1_0_0.glb", 0, 1, 0, 0};
  s.nodes[2] = {box({0, -0.5, -10}, {10, 0.5, 0}), "../terrain/tiles/L1_1_0.glb", 1, 0, 0, 1};
  s.nodes[3] = {Aabb{}, "", 1, 0, 1, 0};
  s.nodes[4] = {box({0, 0.1, 0}, {10, 7.5, 10}), "../terrain/tiles/L1_1_1.glb", 1, 1, 1, 0};
  TreeInstance t0;
  t0.model = 0, t0.plant_id = 3;
  t0.position = {-4.25, 0.1, -6.5};
  t0.rotation = glm::dquat(std::cos(0.35), 0, std::sin(0.35), 0);
  t0.scale = 1.05, t0.age = 40, t0.height = 9.5f, t0.crown_radius = 2.25f;
  TreeInstance t1 = t0;
  t1.plant_id = 12;
  t1.position = {5.5, 0.2, 7.125};
  t1.rotation = glm::dquat(1, 0, 0, 0);
  t1.scale = 0.8, t1.age = 17, t1.height = 6.0f, t1.crown_radius = 1.5f;
  s.trees = {t0, t1};
  CoverInstance c;
  c.model = 1, c.id = (1u << 30) + 4;
  c.position = {3.5f, 0.0f, -2.25f};
  c.rotation = {0, 0.6f, 0, 0.8f};
  c.scale = {0.5f, 0.75f, 0.5f};
  s.cover = {c};
  return s;
}

// Version 2 (the paged scene, tests/data/scene/v2/quadtree/): scene_v1 with its cover
// quantised for page level 1 (10 m pages: 4 pages, one of them empty), explicit stamps (the
// meshes do not exist) and a 3 × 3 ground grid.
inline scene::PagedSceneOptions scene_v2_options() {
  scene::PagedSceneOptions o;
  o.page_width = 10;
  o.ground.side = 3;
  o.ground.heights = {-1.5f, -0.5f, 0.25f, 0.0f, 0.1f, 0.2f, 1.0f, 2.5f, 3.75f};
  o.lods = {{{1234, 0x0123456789abcdefull}, {567, 0xfedcba9876543210ull}}, {{89, 42}}};
  o.tiles = {{100, 1}, {101, 2}, {102, 3}, {0, 0}, {104, 5}};
  return o;
}
inline scene::Scene scene_v2() {
  scene::Scene s = scene_v1();
  scene::quantise_cover(s, 1);
  return s;
}

// A bark primitive (every attribute, one triangle) and an alpha-masked two-sided leaf card
// (no tangents, two triangles); extras as sylva-mesh writes them.
inline Mesh mesh_v1() {
  Mesh m;
  m.name = "oak_s0_v0_lod0";
  MeshPrimitive bark;
  bark.material = "bark";
  bark.positions = {{0, 0, 0}, {0.1f, 0, 0}, {0, 1.5f, 0.05f}};
  bark.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0.6f, 0.8f}};
  bark.tangents = {{1, 0, 0, 1}, {1, 0, 0, 1}, {1, 0, 0, -1}};
  bark.uvs = {{0, 0}, {0.25f, 0}, {0, 1.0f / 3}};
  bark.indices = {0, 1, 2};
  MeshPrimitive leaf;
  leaf.material = "leaf";
  leaf.double_sided = true;
  leaf.alpha_mask = true;
  leaf.positions = {{0, 1, 0}, {0.5f, 1, 0}, {0.5f, 1.5f, 0}, {0, 1.5f, 0}};
  leaf.normals.assign(4, {0, 0, -1});
  leaf.uvs = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
  leaf.indices = {0, 1, 2, 0, 2, 3};
  m.primitives = {bark, leaf};
  m.extras = {{"species", "oak"}, {"growth_stage", 0}, {"iterations", 5}, {"variant", 0},
              {"lod", 0}, {"units", "metres"}, {"species_scale", 0.01}};
  return m;
}

// Mesh version 2 (quantised, FORMATS.md "Tree meshes"): every value on the grid the writer
// picks for it, so that the file reads back exactly: positions multiples of 2^-11 m (the
// finest position grid), axis-aligned normals (exact in octahedral form), uvs multiples of
// their grids (2^-12, the finest uv grid). The bark's tangents are what the reader derives from
// them; the leaf has none. An extra beyond 32 bits (version 1 truncated such integers).
inline Mesh mesh_v2() {
  Mesh m;
  m.name = "oak_s1_v2_lod0";
  MeshPrimitive bark;
  bark.material = "bark";
  bark.positions = {{0, 0, 0}, {0.5f, 0, 0}, {0, 1.5f, 0.0625f}};
  bark.normals.assign(3, {0, 0, 1});
  bark.tangents.assign(3, {1, 0, 0, 1});
  bark.uvs = {{0, 0}, {0.25f, 0}, {0, 0.75f}};
  bark.indices = {0, 1, 2};
  MeshPrimitive leaf;
  leaf.material = "leaf";
  leaf.double_sided = true;
  leaf.alpha_mask = true;
  leaf.positions = {{0, 1, 0}, {0.5f, 1, 0}, {0.5f, 1.5f, 0}, {0, 1.5f, 0}};
  leaf.normals.assign(4, {0, 0, -1});
  leaf.uvs = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
  leaf.indices = {0, 1, 2, 0, 2, 3};
  m.primitives = {bark, leaf};
  m.extras = {{"species", "oak"}, {"growth_stage", 1}, {"iterations", 6}, {"variant", 2},
              {"lod", 0}, {"units", "metres"}, {"species_scale", 0.01},
              {"counts", {{"vertices", 7}, {"beyond_32_bits", 5000000000LL}}}};
  return m;
}

inline SizesTable sizes_table_v1() {
  return SizesTable{"oak",
                    {{0, 5, 0.05, 0.75, 0.6, 0.75, 2.5, 2.6},
                     {1, 6, 0.1, 1.2, 1.1000000000000001, 1.2, 4.0, 4.25}}};
}

// 3 × 3 samples over a 10 m square (one leaf tile of two cells).
inline terrain::Heightfield heightmap_v1() {
  terrain::Heightfield hf(10, 3);
  const float h[9] = {0.0f, 0.5f, 1.0f, -0.25f, 2.0f, 1.5f, 3.0f, 0.125f, -1.0f};
  for (int k = 0; k < 9; ++k) hf.samples()[k] = h[k];
  hf.noise_description = "octaves = 4\nscale = 100";
  hf.seed = "7";
  return hf;
}

// Three plants of two species (ids ascending, not contiguous) inside a 20 m terrain.
inline std::vector<PlantRow> plants_v1() {
  PlantRow a;
  a.id = 0, a.species = "oak", a.x = -4.25, a.y = 0.1, a.z = -6.5;
  a.age = 40, a.growth_stage = 3, a.iterations = 8, a.variant = 1;
  a.scale = 1.05, a.yaw = 0.7, a.viability = 0.8125;
  a.height = 9.5, a.crown_radius = 2.25, a.crown_bottom = 3.0, a.crown_top = 9.5, a.trunk_radius = 0.2;
  PlantRow b = a;
  b.id = 3, b.species = "pine", b.x = 5.5, b.y = 0.2, b.z = 7.125;
  b.age = 17, b.growth_stage = 0, b.iterations = 3, b.variant = 0;
  b.scale = 0.8, b.yaw = 6.25, b.viability = 1;
  b.height = 6, b.crown_radius = 1.5, b.crown_bottom = 0.5, b.crown_top = 6, b.trunk_radius = 0.1;
  PlantRow c = a;
  c.id = 1073741823;  // the last id below 2^30
  c.x = 10, c.z = -10, c.y = -1.5, c.yaw = 0, c.viability = 0, c.scale = 0.30000000000000004;
  return {a, b, c};
}

// Two entries of materials.json: a bark (opaque, generated maps) and a leaf (alpha-masked,
// two-sided, a user map, every leaf map).
inline materials::MaterialSet material_set_v1() {
  materials::MaterialEntry bark;
  bark.name = "bark_oak", bark.kind = "bark", bark.style = "furrowed";
  bark.width = 64, bark.height = 128, bark.tileable = true;
  bark.maps = {{"albedo", "bark_oak_albedo.png"}, {"normal", "bark_oak_normal.png"},
               {"roughness", "bark_oak_roughness.png"}};
  bark.roughness_factor = 0.9, bark.specular = 0.04;
  materials::MaterialEntry leaf;
  leaf.name = "leaf_oak", leaf.kind = "leaf", leaf.style = "lobed";
  leaf.width = 32, leaf.height = 64, leaf.tileable = false;
  leaf.maps = {{"albedo", "leaf_oak_albedo.png"}, {"normal", "leaf_oak_normal.png"},
               {"roughness", "leaf_oak_roughness.png"}, {"translucency", "leaf_oak_translucency.png"},
               {"thickness", "leaf_oak_thickness.png"}, {"hl2", "leaf_oak_hl2.png"}};
  leaf.user_maps = {"albedo"};
  leaf.base_color_factor[0] = 0.5, leaf.base_color_factor[1] = 0.75, leaf.base_color_factor[2] = 0.25;
  leaf.roughness_factor = 0.6, leaf.alpha_mode = "MASK", leaf.alpha_cutoff = 0.5;
  leaf.double_sided = true, leaf.specular = 0.02, leaf.translucency_factor = 0.1;
  materials::MaterialSet set;
  set.materials = {bark, leaf};
  return set;
}

}  // namespace sylva::golden
