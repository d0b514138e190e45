#pragma once
// sylva-export's commands, called by the thin main.cpp (and by tests).
//
//   export   --scene quadtree/scene.sylvascene [--recipe R] [--set export.k=v] -o forest.glb
//            --format 3dtiles -o DIR: a stand-alone 3D Tiles 1.1 tileset (tileset.h)
//   view     serves DATASET/export/forest.glb or a tileset (DATASET/export/tileset.json, or
//            DATASET/tileset.json) and the walk-through page on 127.0.0.1

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/recipe/export_params.h"
#include "stages/export/export.h"

namespace sylva::exporter {

struct RunOptions {
  std::filesystem::path recipe;  // recipe or recipe.lock.yaml; empty = defaults
  std::vector<std::string> sets;  // --set export.key=value
  std::filesystem::path scene;   // quadtree/scene.sylvascene of sylva-quadtree
  std::filesystem::path materials;  // materials.json for a quadtree scene (empty = look beside, "none" = neutral)
  std::filesystem::path out;     // forest.glb
  // Command-line shortcuts that win over the recipe:
  std::optional<std::string> compression;
  bool no_instancing = false;
  std::optional<int> tiles;
  std::optional<std::string> format;  // glb | 3dtiles (overrides export.format)
};

// Resolves the parameters (recipe → --set → shortcuts) and validates them.
ExportParams resolve_params(const RunOptions& options);
// The recipe's content hash (dataset::recipe_hash: the same wherever the recipe, its files
// and the dataset are; provenance in asset.generator), "" without a recipe.
std::string recipe_hash(const RunOptions& options);
// Reads the scene and the material set (options.materials, else the dataset's
// materials/materials.json beside the scene's folder when there is one, "none" = neutral).
ExportScene load_scene(const RunOptions& options);
// Only the models and materials of the scene (a tiled export reads instances page by page).
ExportScene load_models(const RunOptions& options);
ExportStats run(const RunOptions& options);

struct ViewOptions {
  std::filesystem::path dataset;     // serves DATASET/export/forest.glb or a tileset
  std::filesystem::path viewer_dir;  // index.html, viewer.js, node_modules/three
  int port = 8123;                   // 0 = any free port
  int max_requests = 0;              // stop after this many requests (0 = until interrupted)
};
// Listens on 127.0.0.1 only. Prints "serving http://127.0.0.1:PORT/" on stdout once ready.
void serve_viewer(const ViewOptions& options);

}  // namespace sylva::exporter
