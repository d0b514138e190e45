#pragma once
// The far LOD of a tree model: a crown impostor of at most kFarLodMaxTriangles triangles that
// still reads as a tree when it covers a few dozen pixels, where the coarsest mesh LOD (merged
// leaf cards) costs up to 50 k. sylva-render draws it beyond render.impostor_distance;
// sylva-export's 3D Tiles put it in the inner tiles.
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
// Each part is closed (every edge in exactly two triangles), wound counter-clockwise from
// outside with outward unit normals, no uvs or tangents; positions in the model's frame
// (metres, y up), inside the source mesh's bounding box. The crown's material slot is
// far_lod_slot() of the first foliage primitive's slot, the trunk's of the first other one:
// readers draw it in one opaque colour of the source material (the mean of what its texture
// draws). Deterministic: a function of the mesh and the foliage test only.

#include <functional>
#include <string>
#include <string_view>

#include "pipeline/formats/mesh_glb.h"

namespace sylva::scene {

inline constexpr int kCrownSubdivisions = 1;  // icosphere: 20·4^s triangles (s = 1: 80)
inline constexpr int kTrunkSides = 6;         // 4·sides − 4 triangles (20)
inline constexpr double kCrownPercentile = 0.9;
// Upper bound of a far LOD's triangles (100).
inline constexpr size_t kFarLodMaxTriangles =
    20 * (size_t(1) << (2 * kCrownSubdivisions)) + 4 * kTrunkSides - 4;

// Material slots of a far LOD: the source slot with this suffix ("leaf" → "leaf#far").
inline constexpr std::string_view kFarLodSuffix = "#far";
inline std::string far_lod_slot(const std::string& slot) { return slot + std::string(kFarLodSuffix); }
inline bool is_far_lod_slot(std::string_view slot) {
  return slot.size() > kFarLodSuffix.size() && slot.substr(slot.size() - kFarLodSuffix.size()) == kFarLodSuffix;
}
// The source slot of a far LOD's slot; any other slot unchanged.
inline std::string far_lod_source_slot(const std::string& slot) {
  return is_far_lod_slot(slot) ? slot.substr(0, slot.size() - kFarLodSuffix.size()) : slot;
}

// The far LOD of a tree whose mesh is `mesh` (any of its LODs: the leaf cloud of the coarsest
// is the same envelope): a crown and a trunk primitive, either absent when `mesh` has no
// foliage (is_crown) or no other primitive with triangles. Named mesh.name + kFarLodSuffix;
// empty (no primitives) when `mesh` has no triangles.
Mesh tree_far_lod(const Mesh& mesh, const std::function<bool(const MeshPrimitive&)>& is_crown);

}  // namespace sylva::scene
