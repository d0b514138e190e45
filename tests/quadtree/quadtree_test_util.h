#pragma once
// Helpers shared by the quadtree tests.
#include <glm/vec3.hpp>

#include "pipeline/formats/mesh_glb.h"

namespace sylva::quadtree_testing {

// Two triangles spanning the box corners lo..hi (bounds are what the scene builder reads).
inline Mesh box_mesh(glm::vec3 lo, glm::vec3 hi) {
  Mesh m;
  m.name = "box";
  MeshPrimitive p;
  p.material = "bark";
  p.positions = {lo, {hi.x, lo.y, lo.z}, {lo.x, hi.y, lo.z}, hi};
  p.indices = {0, 1, 2, 1, 3, 2};
  m.primitives.push_back(p);
  return m;
}

}  // namespace sylva::quadtree_testing
