#pragma once
// Test scenes in the real scene format: what sylva-quadtree writes (pipeline/scene/scene.h),
// with the meshes as lossless .glb files (pipeline/formats/mesh_glb.h) where the stages put
// them (pipeline/dataset/layout.h). Tests, benchmarks and gallery scripts build a TestScene
// in code, write it into a temporary dataset folder and run the stages on it, so that they
// exercise the same reader and adapter code as a real dataset.
//
// Frame and units are those of the scene: metres, y up, the square [-w/2, w/2]² in (x, z).

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "pipeline/formats/mesh_glb.h"
#include "pipeline/scene/scene.h"

namespace sylva::test {

// A pooled model of the scene with its meshes (LOD 0, the finest, first).
struct TestModel {
  scene::ModelKind kind = scene::ModelKind::kTree;
  std::string name;          // "synthetic/s0/v1", "grass"
  std::string species;       // trees: the species ("" = none: generic material slots)
  int growth_stage = 0;      // trees; ignored for ground cover
  int variant = 0;           // trees; ignored for ground cover
  std::vector<Mesh> lods;
};

struct TestScene {
  double width = 100;        // terrain side (m)
  int depth = 0;             // quadtree depth
  std::vector<TestModel> models;
  std::map<int64_t, Mesh> tiles;             // node index → terrain mesh (world coordinates)
  std::vector<scene::TreeInstance> trees;    // any order (sorted into Z-order on writing)
  std::vector<scene::CoverInstance> cover;
};

// Writes `dir`/quadtree/scene.sylvascene and every mesh it names:
//   terrain tiles   terrain/tiles/L<d>_<i>_<j>.glb
//   tree models     mesh/<species, or the model name>/s<g>_v<v>_lod<l>.glb
//   ground cover    terrain/ground_cover/<name>_lod<l>.glb
// Node and instance bounds are those of the meshes; the scene is paged (FORMATS.md "Scene",
// version 2) with pages of the level nearest `page_width` metres. Returns the scene file.
std::filesystem::path write_scene_dataset(const TestScene& scene, const std::filesystem::path& dir,
                                          double page_width = 64);

// The scene's tile mesh file of a node, relative to the dataset folder.
std::string tile_path(const TestScene& scene, int64_t node);

}  // namespace sylva::test
