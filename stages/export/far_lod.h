#pragma once
// The far LOD of a tree model for the inner tiles of a 3D Tiles export (tileset.h): the crown
// impostor of pipeline/scene/far_lod.h (its geometry, slots and bounds), where the last mesh
// LOD costs thousands of triangles and, thinned to a budget, leaves bare ground between the
// trees it keeps. What the export adds:
//
//   colour  one opaque, untextured material per source slot (far_lod_slot): the slot's
//           linear base colour factor × the mean texel of its base-colour texture, sRGB
//           decoded (for an alpha-masked material only the texels it draws, straight
//           alpha ≥ cutoff); the encoder's neutral grey for a slot without a definition.
// Crown primitives are the foliage: the slot's material is alpha-masked, or, for a slot
// without a definition, the primitive is, or the slot is the mesh stage's "leaf" (or
// "leaf_<species>"); every other primitive is bark.
//
// Deterministic: a function of the mesh and the materials only (no threads inside; models
// may be built concurrently).

#include <map>
#include <string>
#include <vector>

#include "pipeline/scene/far_lod.h"
#include "stages/export/export_scene.h"

namespace sylva::exporter {

using scene::far_lod_slot;
using scene::kCrownSubdivisions;
using scene::kFarLodMaxTriangles;
using scene::kTrunkSides;
// Whether `p` is crown (foliage) under `materials`.
bool is_crown_primitive(const MeshPrimitive& p, const std::map<std::string, MaterialDef>& materials);

// Linear RGBA the far LOD draws for `slot` (see above); reads the slot's base-colour texture
// (IoError when it cannot be read).
glm::vec4 far_lod_colour(const std::string& slot, const std::map<std::string, MaterialDef>& materials);

// The far LOD of a tree whose most detailed mesh is `lod0`: a crown and a trunk primitive
// (either absent when `lod0` has no crown or no bark primitive), materials far_lod_slot(…)
// of the first crown and bark slots. Empty (no primitives) when `lod0` has no triangles.
Mesh tree_far_lod(const Mesh& lod0, const std::map<std::string, MaterialDef>& materials);

// Appends tree_far_lod(lods[0]) to every tree model of `scene` that has a non-empty one,
// and the materials it uses; returns per model the index of its far LOD, −1 for none
// (ground cover, a tree without triangles). Models are built in parallel into their own
// slots: the result does not depend on the thread count.
std::vector<int> add_far_lods(ExportScene& scene);

}  // namespace sylva::exporter
