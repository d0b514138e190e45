#pragma once
// sylva-quadtree: assembles the scene (pipeline/scene/scene.h) from the terrain stage's
// tiles and ground-cover instance lists, the ecosystem's plant list and the mesh pool.
//
// Inputs (paths as given; the driver runs in the dataset folder):
//   --terrain DIR   heightmap.exr, tiles/L<d>_<i>_<j>.glb, instances/L<D>_<i>_<j>.inst,
//                   ground_cover/*.glb, terrain.json (skirt depth). When terrain.json says
//                   ground_cover.instances_stored = false (terrain.ground_cover.store_instances),
//                   there are no .inst files: each leaf's cover is regenerated from the recipe's
//                   terrain section and seed (sylva::ground_cover, generate_tile_cover), the
//                   same instances bit for bit.
//   --plants FILE   ecosystem/plants.csv (id, species, x, y, z, age, growth_stage, variant,
//                   scale, yaw, height, crown_radius, ...)
//   --mesh DIR      <species>/s<g>_v<v>_lod{0,1,2}.glb for every placed model
// Output: the scene (pipeline/scene/paged.h): the index file -o and, beside it, its pages
// folder pages-<hash>/ (one page per node of the level nearest to quadtree.page_width);
// every path inside is relative to the index's folder. `--format text` writes the
// single-file text twin instead. The ground cover is quantised to the pages' compact
// encoding (scene::quantise_cover) before the node bounds are taken, so the scene in
// memory, its bounds and what readers load are the same.
//
// Node bounds: the heightmap samples under the node (minus the tile skirt) ∪ the world
// bounds of every instance below it, each computed from its model's coarsest LOD mesh.
// A tree's world_from_model = translate(x, y, z) · rotate_y(yaw) · scale (the meshes are in
// metres with the species scale applied, so `scale` is the plant's scale factor).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "pipeline/scene/scene.h"

namespace sylva::quadtree {

struct Options {
  std::filesystem::path recipe;        // --recipe (terrain.width/depth, quadtree.*, species)
  std::vector<std::string> sets;       // --set
  std::filesystem::path terrain;       // --terrain DIR
  std::filesystem::path plants;        // --plants FILE (optional: no trees)
  std::filesystem::path mesh;          // --mesh DIR
  std::filesystem::path out;           // -o scene file
  scene::SceneFormat format = scene::SceneFormat::kBinary;
  // Farm parts (stages/quadtree/streamed.h; cover regenerated on demand only): with part ≥ 0
  // write part `part` of `parts` into parts_dir; with merge, write the scene from all of them.
  int part = -1, parts = 0;
  bool merge = false;
  std::filesystem::path parts_dir;
};

// Builds the scene in memory (no output written). InputError / IoError / LimitError.
scene::Scene build(const Options& options);
// The same, also filling what the paged file needs besides the scene (page width, the
// ground grid from the heightmap, the stamps of every LOD file and tile referenced).
scene::Scene build(const Options& options, scene::PagedSceneOptions* paged);
// Writes the scene: when the cover is regenerated on demand (terrain.json says
// instances_stored: false) page row by page row with write_streamed, so memory holds the
// trees, the nodes and a few rows of pages but never the whole cover; otherwise build() +
// write_scene_file. The same files either way (a test compares them). Logs the summary.
void run(const Options& options);

// The streamed writer's core (exposed for tests). `head`: width, depth, the model pool, the
// nodes with their terrain tile bounds and tiles, and the trees in any order; no cover.
// `leaf_cover(i, j)` gives leaf (i, j)'s ground cover in the order the in-memory build
// concatenates it (leaves row-major, j then i); it is called once per leaf, concurrently for
// the leaves of one row. `model_local[m]`: local bounds of model m (coarsest LOD). Writes
// the version-2 scene at `index_file` exactly as write_scene_file(build()) would: cover
// binned by the leaf its position falls in (at most one leaf from the one that made it),
// Z-ordered, quantised per page, node ranges and bounds as build_index + update_bounds.
using LeafCover = std::function<std::vector<scene::CoverInstance>(int i, int j)>;
struct StreamedTotals {
  uint64_t trees = 0, cover = 0, pages = 0;
};
StreamedTotals write_streamed(const std::filesystem::path& index_file, scene::Scene head,
                              const std::vector<scene::Aabb>& model_local, const LeafCover& leaf_cover,
                              const scene::PagedSceneOptions& options);

}  // namespace sylva::quadtree
