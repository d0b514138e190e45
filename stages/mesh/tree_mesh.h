#pragma once
// Tree meshes from a skeleton (turtle.h): branch tubes, sub-model primitives and the three
// levels of detail.
//
//   LOD 0  the paper's high LOD: N-edge cross-sections, every sub-model with its shape.
//   LOD 1  the paper's low LOD: low_lod_edges cross-sections (2 = a double-sided ribbon,
//          turned 90° at every ring so that it never vanishes edge-on) for every branch
//          but the trunk axis, which keeps LOD 0's edges; adjacent leaf pairs merged (2× width, 1.1× length, averaged position
//          and frame) low_lod_leaf_merges times, leaves drawn as quads.
//   LOD 2  far LOD, at most far_lod_vertex_ratio × LOD 0's vertices: the skeleton's most
//          important strips (start radius × length) as ribbons keeping every 3rd ring,
//          within the branch budget, and leaves clustered k:1 into √k-larger quads.
//
// Branch tubes share each ring's N+1 vertices (the seam vertex is duplicated for UVs)
// between the two segments that meet there; the normal at a shared vertex is the frustum
// normal with the slope dr/ds averaged over both segments (continuous across seams and
// joints, never inward), the tangent is the ring direction (u). No faces at interior rings; a `%` ring closes the
// tube into a cone tip. Bark UV: u = repeats · k/N around, v = arc length in metres /
// bark_texture_length along (no stretching with segment length).
//
// Output positions are metres (species scale applied), y up. Thread-safety: pure functions.

#include <array>
#include <cstddef>

#include "pipeline/formats/mesh_glb.h"
#include "pipeline/recipe/species_params.h"
#include "stages/mesh/turtle.h"

namespace sylva::mesh {

inline constexpr int kLodCount = 3;

struct LodCounts {
  size_t branch_vertices = 0, branch_triangles = 0;
  size_t canopy_vertices = 0, canopy_triangles = 0;  // every sub-model primitive
};

// Bark primitive of `skel` with `edges` edges per cross-section (2 = ribbon).
MeshPrimitive build_bark(const Skeleton& skel, int edges, double scale,
                         const SpeciesGeometry& g);

// LOD 1 bark: the trunk axis (bracket depth 0) with `trunk_edges`, every other branch with
// `edges` (2 = ribbons turning 90° at each ring, so that none vanishes edge-on).
MeshPrimitive build_low_bark(const Skeleton& skel, int trunk_edges, int edges, double scale,
                             const SpeciesGeometry& g);

// One primitive per sub-model material; `quads` draws every instance as its bounding quad.
std::vector<MeshPrimitive> build_sub_models(const std::vector<SubModelInstance>& instances,
                                            double scale, const SpeciesGeometry& g, bool quads);

// LOD 1 leaf reduction: consecutive instances of the same sub-model merged pairwise.
std::vector<SubModelInstance> merge_leaf_pairs(const std::vector<SubModelInstance>& in);
// LOD 2 leaf clustering: k consecutive instances of the same sub-model → one of √k size.
std::vector<SubModelInstance> cluster_leaves(const std::vector<SubModelInstance>& in, size_t k);

// Builds the three LODs (index = LOD) and their counts. Throws InputError when the
// skeleton draws nothing or has non-finite geometry.
std::array<Mesh, kLodCount> build_lods(const Skeleton& skel, const SpeciesGeometry& g,
                                       double scale, std::array<LodCounts, kLodCount>* counts);

LodCounts count(const Mesh& m);

// Rotation of the finished model about x by `degrees` (ground-cover twigs lie flat).
void rotate_about_x(Mesh& mesh, double degrees);

}  // namespace sylva::mesh
