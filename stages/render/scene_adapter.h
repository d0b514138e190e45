#pragma once
// Adapter from the assembled scene of sylva-quadtree (pipeline/scene/scene.h) to the
// renderer's RenderScene, with LOD selection and frustum culling per frame through the
// scene library (pipeline/scene/lod.h: select_nodes).
//
// Meshes: every LOD file of every pooled model, and every leaf's terrain tile, read once
// (paths relative to the scene file's folder). Instance ids: trees carry their plant id;
// terrain tiles kTerrainIdBase + node index; ground cover kCoverIdBase + the terrain
// stage's id. Trees: world_from_model = translate · rotation · uniform scale. Ground cover
// scale is applied as given (normals assume uniform scale, see geometry.vert).

#include <filesystem>
#include <memory>

#include "pipeline/recipe/quadtree_params.h"
#include "stages/render/renderer.h"

namespace sylva::render {

struct LoadedScene {
  RenderScene scene;
  std::unique_ptr<Visibility> visibility;  // quadtree node selection
};

// IoError when a file cannot be read, InputError when the scene or a mesh is malformed.
// `apron`: metres of ground drawn beyond the terrain's edge (terrain_apron.h); 0 = none.
LoadedScene load_scene_file(const std::filesystem::path& file, const QuadtreeParams& quadtree,
                            double apron);

}  // namespace sylva::render
