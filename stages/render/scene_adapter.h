#pragma once
// Adapter from the assembled scene of sylva-quadtree (pipeline/scene: a paged scene index,
// FORMATS.md "Scene") to the renderer, streaming: a frame loads what it draws and what casts
// shadows into it, and releases what no frame has needed for longest.
//
// The index (bounds, LOD chains, terrain tile paths, page table) stays in memory. Per frame,
// LOD selection and frustum culling run on the index's quadtree (pipeline/scene/lod.h:
// select_nodes); the pages holding the selected nodes' instances are read when first needed
// (trees always, ground cover only for nodes within render.cover_distance of the camera), and
// meshes per (model, LOD) or terrain tile only when a draw uses them (Visibility::mesh; the
// renderer keeps the GPU copy and the CPU data is dropped after the frame). Shadow casters
// come from the nodes intersecting each shadow cascade's light volume. Because what a frame
// draws depends only on the index and the camera, never on what happens to be resident, a
// streamed frame is the image of the whole scene at the same settings.
//
// Limits: render.max_resident_pages pages and a quarter of render.memory_budget_mb of page
// data (the renderer gives the rest to GPU meshes); beyond them the least recently used page
// is released (never one the current frame uses: a frame's own needs may exceed the limits).
//
// Instance ids: trees carry their plant id; terrain tiles kTerrainIdBase + node index;
// ground cover kCoverIdBase + the terrain stage's id. Trees: world_from_model = translate ·
// rotation · uniform scale. Ground cover scale is applied as given (normals assume uniform
// scale, see geometry.vert). A version-1 scene (one file) is one page holding everything.
//
// Errors: a page the index names that is missing, truncated or corrupt is an IoError naming
// the page (exit code 3), raised before the frame that needs it writes anything.

#include <filesystem>
#include <memory>

#include "pipeline/recipe/quadtree_params.h"
#include "stages/render/renderer.h"

namespace sylva::render {

struct LoadedScene {
  RenderScene scene;                       // streamed: mesh slots, loaded on demand
  std::unique_ptr<Visibility> visibility;  // the streaming quadtree selection
};

struct StreamLimits {
  int max_resident_pages = 4096;  // render.max_resident_pages
};

// IoError when a file cannot be read, InputError when the scene or a mesh is malformed.
// `apron`: metres of ground drawn beyond the terrain's edge (terrain_apron.h); 0 = none.
LoadedScene load_scene_file(const std::filesystem::path& file, const QuadtreeParams& quadtree,
                            double apron, const StreamLimits& limits = {});

// Counters of a streaming visibility (for tests and benchmarks).
struct StreamStats {
  uint64_t pages_resident = 0, pages_loaded = 0, pages_evicted = 0;
  uint64_t pages_used_last_frame = 0;  // pages the last frame's draws and shadows needed
  uint64_t meshes_loaded = 0;
  uint64_t resident_bytes = 0;
};
// The counters of `visibility` if it is the scene adapter's, else all zero.
StreamStats stream_stats(const Visibility* visibility);

}  // namespace sylva::render
