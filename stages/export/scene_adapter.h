#pragma once
// The adapter from the assembled scene of sylva-quadtree (pipeline/scene/scene.h) and the
// material set (pipeline/materials/material_set.h) to the ExportScene that the exporter
// writes.
//
//   models     one per scene PooledModel, every LOD read from its lossless .glb
//   terrain    the leaf tiles of the quadtree (inner nodes hold coarser copies)
//   trees      one instance group per tree model, in the scene's Z-order
//   cover      one group per (cover model, leaf node), in Z-order
//   materials  from materials.json: a tree's generic "bark"/"leaf" slots become
//              "bark_<species>"/"leaf_<species>" when the set has them
//
// Paths in the scene are relative to the scene file's folder.

#include <filesystem>
#include <string>

#include "pipeline/scene/scene.h"
#include "stages/export/export_scene.h"

namespace sylva::exporter {

// `materials_json` may be empty (neutral default materials).
ExportScene from_quadtree_scene(const scene::Scene& s, const std::filesystem::path& scene_dir,
                                const std::filesystem::path& materials_json);

// Only the pooled models (every LOD read) and the materials of `s`: what a tiled export
// keeps in memory while it reads the instances page by page.
ExportScene models_of_quadtree_scene(const scene::Scene& s, const std::filesystem::path& scene_dir,
                                     const std::filesystem::path& materials_json);

// True when `file` is a scene of sylva-quadtree (binary or text twin).
bool is_quadtree_scene(const std::filesystem::path& file);

}  // namespace sylva::exporter
