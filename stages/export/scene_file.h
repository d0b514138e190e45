#pragma once
// The export scene on disk (FORMATS.md "Export scene"): the seam between the scene stage
// and sylva-export until sylva-export reads pipeline/scene directly.
//
//   scene.yaml        sylva_export_scene: 1, recipe_hash, materials, models (LOD .glb files),
//                     terrain (.glb files), groups (model + instance CSV)
//   *.glb             lossless meshes (pipeline/formats/mesh_glb.h)
//   groups/<k>.csv    one instance per line: tx,ty,tz,qx,qy,qz,qw,sx,sy,sz and, for trees,
//                     plant_id,species,age,growth_stage,height,crown_radius
//
// Paths in scene.yaml are relative to its folder. Floats are written shortest-round-trip.

#include <filesystem>

#include "stages/export/export_scene.h"

namespace sylva::exporter {

inline constexpr int kExportSceneVersion1 = 1;
inline constexpr int kExportSceneVersion = kExportSceneVersion1;

// Throws InputError (file:line:col) for malformed content, IoError when unreadable.
ExportScene read_scene_file(const std::filesystem::path& file);
// Writes scene.yaml plus meshes/, terrain/ and groups/ beside it (atomically, file by file).
void write_scene_file(const ExportScene& scene, const std::filesystem::path& file);

}  // namespace sylva::exporter
