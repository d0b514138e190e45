#pragma once
// The procedural (or user) materials of a material set (`materials.json`, written by
// sylva-materials from pipeline/materials) attached to a render scene: each material a
// mesh primitive uses becomes a MaterialLayer whose maps replace the built-in texture.
//
// Slot → material: tree slots are species-specific ("bark" → bark_<species>, "leaf*" /
// "needle*" → leaf_<species>, RenderMesh::species), every other slot names its set entry
// ("terrain", "grass", "fern1", "fallen_leaf", "twig", "rock", ...). A slot the set does not
// cover keeps its built-in texture. Maps are resampled (area average, in linear space) to
// kMaterialLayerSize² and re-encoded for the GPU; only materials the scene uses are read.

#include <filesystem>

#include "stages/render/render_scene.h"

namespace sylva::render {

// Reads the set, fills scene.layers and every RenderMesh::layers, and re-finalizes the
// scene (so the content hash, and with it every frame fingerprint, covers the maps).
// Throws IoError when the set or a map cannot be read, InputError when it is malformed.
void attach_material_set(RenderScene& scene, const std::filesystem::path& materials_json);

}  // namespace sylva::render
