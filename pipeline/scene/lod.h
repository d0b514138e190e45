#pragma once
// LOD selection and view-frustum culling over a scene's quadtree, shared by sylva-render
// and sylva-export (seed paper §"Level of detail"; forestgenerator.md §6.3).
//
// Selection recurses from the root. A node is culled (with everything below it) when both
// of its bounding spheres lie outside one of the six frustum planes. Otherwise recursion
// stops at the node, which is then drawn as a whole, when it is a leaf (depth D) or when
// it is far from the camera relative to its width:
//     |camera − centre(node)| > τ_d · width(node)
// (3D distance to the centre of the node's bounds). The reference implementation tests
// |Δx| > τ·w AND |Δz| > τ·w instead, which subdivides a cross-shaped band along the
// camera's axes and, with its defaults, never reaches the low LOD; a distance test
// subdivides a disc around the camera and does.
//
// LOD by depth (the paper's "deepest two levels at high detail"): a node at level l of a
// depth-D tree draws its trees at LOD 0 when l ≥ D − 1, LOD 1 when l = D − 2, and LOD 2
// (the far LOD) above; a model with fewer LODs uses its coarsest.
//
// The two bounding spheres of a node split its bounds (terrain tile ∪ instances) into a
// lower and an upper half along y, each enclosed by one sphere, so culling never drops a
// node that intersects the frustum.
//
// Frustum planes are extracted from the projection·view matrix (Gribb & Hartmann 2001,
// "Fast extraction of viewing frustum planes from the world-view-projection matrix"),
// OpenGL clip conventions (−w ≤ x, y, z ≤ w), normals pointing inwards, normalised.
// Thread-safety: pure functions.

#include <array>
#include <cstdint>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "pipeline/scene/scene.h"

namespace sylva::scene {

struct Sphere {
  glm::dvec3 centre{0.0};
  double radius = 0;
};

struct Frustum {
  // left, right, bottom, top, near, far: (n, d) with n·p + d ≥ 0 inside, |n| = 1.
  std::array<glm::dvec4, 6> planes{};
  static Frustum from_matrix(const glm::dmat4& projection_from_world);
  // True when the sphere lies entirely outside one plane.
  bool outside(const Sphere& s) const;
  bool contains(const glm::dvec3& p) const;
};

struct LodSettings {
  double threshold = 1.5;        // τ_d (QuadtreeParams::threshold)
  bool frustum_culling = true;   // QuadtreeParams::frustum_culling
};

struct SelectedNode {
  uint32_t node = 0;   // index into Scene::nodes
  int level = 0;
  int lod = 0;         // 0 finest
};

// LOD index for a node at `level` of a depth-`depth` tree (see above).
int lod_for_level(int level, int depth);
// The node's two bounding spheres (lower and upper half of its bounds). For empty bounds,
// spheres around the node's square at y = 0.
std::array<Sphere, 2> node_spheres(const Scene& scene, uint32_t node);
// The centre of the node's bounds (y = 0 when empty).
glm::dvec3 node_centre(const Scene& scene, uint32_t node);

// Nodes to draw, in depth-first Z-order. `frustum` may be null (no culling; also when
// settings.frustum_culling is false).
std::vector<SelectedNode> select_nodes(const Scene& scene, const glm::dvec3& camera,
                                       const LodSettings& settings, const Frustum* frustum);

}  // namespace sylva::scene
