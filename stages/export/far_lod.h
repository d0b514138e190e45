#pragma once
// The far LOD of a tree model for the inner tiles of a 3D Tiles export (tileset.h): a crown
// impostor of a few hundred triangles that still reads as a tree when it covers a few
// pixels, where the last mesh LOD costs thousands of triangles and, thinned to a budget,
// leaves bare ground between the trees it keeps.
//
//   crown   the star-shaped envelope of the leaf cloud seen from its centre (the centre of
//           the leaves' bounding box): an icosphere of kCrownSubdivisions whose vertex in
//           direction d lies at r(d), the kCrownPercentile-th percentile of the distances
//           of the leaf vertices nearest to d (a Voronoi cell of the icosphere), directions
//           without enough leaves filled from their neighbours, pits filled once (a radius
//           below the mean of itself and its neighbours' is raised to it) and cut at the
//           leaves' bounding box. The radius-per-direction crown envelope of forestry
//           models (Cescatti 1997, "Modelling the radiative transfer in discontinuous
//           canopies of asymmetric crowns").
//   trunk   a tapered kTrunkSides-sided prism with both caps, from the bark's lowest point
//           (radius: the median distance of the bark vertices there from their centre) to
//           the crown centre (half that radius), where the crown hides its top.
//   colour  one opaque, untextured material per source slot (far_lod_slot): the slot's
//           linear base colour factor × the mean texel of its base-colour texture, sRGB
//           decoded (for an alpha-masked material only the texels it draws, straight
//           alpha ≥ cutoff); the encoder's neutral grey for a slot without a definition.
// Crown primitives are the foliage: the slot's material is alpha-masked, or, for a slot
// without a definition, the primitive is, or the slot is the mesh stage's "leaf" (or
// "leaf_<species>"); every other primitive is bark.
//
// Each part is closed (every edge in exactly two triangles), wound counter-clockwise from
// outside with outward unit normals, no uvs or tangents; positions in the model's frame
// (metres, y up), inside the LOD-0 mesh's bounding box. Deterministic: a function of the
// mesh and the materials only (no threads inside; models may be built concurrently).

#include <map>
#include <string>
#include <vector>

#include "stages/export/export_scene.h"

namespace sylva::exporter {

inline constexpr int kCrownSubdivisions = 1;  // icosphere: 20·4^s triangles (s = 1: 80)
inline constexpr int kTrunkSides = 6;         // 4·sides − 4 triangles (20)
inline constexpr double kCrownPercentile = 0.9;
// Upper bound of a far LOD's triangles.
inline constexpr size_t kFarLodMaxTriangles =
    20 * (size_t(1) << (2 * kCrownSubdivisions)) + 4 * kTrunkSides - 4;

// The slot of the far LOD's material for the source slot `slot`.
std::string far_lod_slot(const std::string& slot);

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
