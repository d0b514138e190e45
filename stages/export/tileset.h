#pragma once
// sylva-export --format 3dtiles: the forest as a stand-alone OGC 3D Tiles 1.1 tileset, for
// any forest size (FORMATS.md "3D Tiles export").
//
//   DIR/tileset.json              written last (its presence means the export is complete)
//   DIR/meshes.bin                the mesh library: every model LOD and texture, encoded once
//                                 (Draco / meshopt / plain), shared by every tile
//   DIR/tiles/<l>/<i>/<j>.glb     one glTF 2.0 binary per non-empty quadtree node (l, i, j)
//
// Hierarchy: one tile per node of the scene's quadtree, from the root (level 0) down to the
// leaf level L (export.tiles, 0 = the scene's page level, at most the scene's depth); a
// tile's box is its node's bounds (terrain tile ∪ every instance below, so every child's box
// lies inside its parent's), z-up: glTF (x, y, z) → tileset (x, −z, y).
//
// Refinement REPLACE: each tile is a whole representation of its square at its error.
//   leaves (level L)    every instance below, at LOD 0, and the full-resolution terrain
//                       (the scene's depth-D tiles below the node)
//   inner tile (l < L)  the node's own (coarser) terrain tile, and every instance below it
//                       whose screen coverage can reach its cull while the tile is shown:
//                       a tree at the coarsest mesh LOD that the single file's MSFT_lod
//                       rule would draw while its coverage reaches the last listed c, below
//                       that at its far LOD (far_lod.h: a crown impostor of at most
//                       kFarLodMaxTriangles, the model's last LOD in meshes.bin) down to one
//                       pixel of the reference view; ground cover at its mesh LOD down to
//                       c_cull
// Geometric error (metres) of a tile of width w = W/2^l:
//   e(l) = 2·tan(30°)·(16/1080)·w ≈ 0.0171·w  (l < L),  e(L) = 0,  tileset: 2·e(0)
// so that a reference client (60° vertical field of view, 1080 px, maximum screen-space error
// 16 px) refines a tile when the camera comes within w of its box. Shown, the tile is at
// least w away, so an instance of size s (bounding-sphere diameter × scale) covers at most
//   cov(l) = s / (2·tan(30°)·w)
// of the screen height; its LOD there is the first i with cov(l) ≥ c_i
// (export.lod_screen_coverage, halving past the end of the list). Ground cover (and a tree
// model without a far LOD: export.lods false) takes the last LOD down to c_cull = c_last / 4
// and is left out below; a tree takes its far LOD for kFarLodCullCoverage ≤ cov(l) < c_last
// and is left out below, so that a far tile shows every tree that can cover a pixel, each
// for at most 100 triangles, up to kMaxFarTreesPerTile impostors per tile (the largest). Every instance is in exactly one leaf, and in at most one
// tile per level.
//
// Content: EXT_mesh_gpu_instancing (one node per model and LOD), the recipe's compression,
// per-tree EXT_instance_features + EXT_structural_metadata (plant_id, species, age,
// growth_stage, height, crown_radius), asset.extras.tile_key; model meshes are views of
// meshes.bin (an external buffer), so a tile holds only its instances and terrain.
//
// Memory: the scene index and the models stay in memory; instances are read one page at a
// time (pipeline/scene/paged.h) while the quadtree is walked depth first, and only the
// instances an ancestor tile still needs are carried up. No global instance limit.
//
// Atomicity and resume: every file is written atomically; tileset.json last. A tile whose
// file already holds the same asset.extras.tile_key (a hash of the generator, the
// parameters, the scene index, the mesh library, the materials and the tile's address) is
// kept, not encoded again, so a killed export rerun finishes with byte-identical files.
// The bytes depend only on the scene and the parameters, not on --threads.

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/recipe/export_params.h"
#include "stages/export/export_scene.h"

namespace sylva::exporter {

// The reference view of the geometric errors (see above).
inline constexpr double kReferenceTanHalfFov = 0.57735026918962576;  // tan 30°
inline constexpr double kReferenceScreenError = 16.0 / 1080.0;       // of the screen height

// e(w) of a non-leaf tile of width w (m).
double tile_geometric_error(double node_width);
// Screen coverage per LOD (export.lod_screen_coverage extended by halving) for `lods` LODs.
std::vector<double> lod_coverages(const std::vector<double>& list, size_t lods);
// LOD of an instance of size `size` (m) in a tile of width `node_width` (0 = a leaf: LOD 0);
// -1 when the instance is left out of that tile.
int tile_lod(double size, double node_width, const std::vector<double>& coverage);
// A tree is kept in a tile while it can cover one pixel of the reference view's 1080.
inline constexpr double kFarLodCullCoverage = 1.0 / 1080.0;
// Impostors one tile draws at most (5 M triangles), the largest trees kept: from 10 km a
// region's root would hold every tree of 11 m or more (~10^5-10^6).
inline constexpr size_t kMaxFarTreesPerTile = 50000;
// Of candidates of the given sizes (in scene order), the indices (ascending) beyond the
// `budget` largest; equal sizes keep the earlier. Empty when they fit.
std::vector<size_t> beyond_budget(const std::vector<double>& sizes, size_t budget);
// LOD of a tree whose model has a far LOD, at index coverage.size() (after its mesh LODs):
// tile_lod's while cov ≥ c_last, else the far LOD while cov ≥ kFarLodCullCoverage, else -1.
int tree_tile_lod(double size, double node_width, const std::vector<double>& coverage);

struct TilesetStats {
  size_t tiles = 0;         // tiles with content (.glb files)
  size_t tiles_reused = 0;  // of those, kept from an earlier (killed) run
  int leaf_level = 0;
  std::vector<size_t> tiles_per_level, instances_per_level;
  std::vector<size_t> far_trees_per_level;  // trees drawn at their far LOD
  size_t far_trees_over_budget = 0;  // impostors left out of inner tiles by kMaxFarTreesPerTile
  size_t instances = 0;     // in the leaves (= the scene's)
  size_t plants = 0;        // trees in the leaves
  size_t bytes = 0;         // every file: tiles + meshes.bin + tileset.json
  size_t library_bytes = 0;
  size_t largest_tile_bytes = 0;
  double seconds = 0;
};

// Writes the tileset of the scene `scene_file` (quadtree/scene.sylvascene) into `out_dir`.
// `models`: the scene's models and materials (models_of_quadtree_scene), recipe_hash for
// provenance; taken by value because the export adds each tree model's far LOD and its
// materials (with export.lods), so a caller done with them passes them with std::move.
// InputError on bad parameters (export.tiles deeper than the scene), IoError when a file
// cannot be read or written.
// Test hook: with SYLVA_EXPORT_KILL_AFTER_TILES=N in the environment the process kills
// itself (SIGKILL) after writing N tiles, as a crash would.
TilesetStats write_tileset(const std::filesystem::path& scene_file, ExportScene models,
                           const ExportParams& params, const std::filesystem::path& out_dir);

}  // namespace sylva::exporter
