#pragma once
// 3D turtle interpretation of a module string into a tree skeleton (Prusinkiewicz &
// Lindenmayer 1990, "The Algorithmic Beauty of Plants" §1.5 and §2.2 tropism; the seed
// paper's supplement for F(d, n_l, m_i, a_r, a_l), `$` and sub-model injection).
// TURTLE.md is the reference of every module and convention.
//
// The skeleton is mesh-free: cross-sections (centre, orientation, radius) linked into
// strips, and sub-model instances (position + frame). Meshes of any LOD and the sizes
// table are derived from it without re-interpreting the string.
//
// Coordinates: model units (the species' `scale` converts to metres), y up, right-handed;
// the turtle starts at the origin heading (0, 1, 0) with up (0, 0, 1).
// Thread-safety: interpret() is a pure function of its arguments.

#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "pipeline/formats/module_string.h"

namespace sylva::mesh {

// One cross-section ring of a branch.
struct CrossSection {
  glm::dvec3 center{0};
  glm::dvec3 axis_a{0, 0, 1};  // ring plane axes; axis_a × axis_b = heading
  glm::dvec3 axis_b{1, 0, 0};
  glm::dvec3 heading{0, 1, 0};
  double radius = 0;           // 0 only for a `%` closing ring
  double length = 0;           // arc length from the strip's first ring (bark v)
  int32_t prev = -1;           // previous ring of the same strip; -1 = a strip starts here
  uint32_t depth = 0;          // bracket depth (0 = trunk axis)
};

// One placed sub-model (leaf, needle, cone ...).
struct SubModelInstance {
  glm::dvec3 position{0};
  glm::dvec3 heading{1, 0, 0};  // sub-model x axis
  glm::dvec3 up{0, 1, 0};       // sub-model y axis (the leaf normal)
  uint32_t model = 0;
  double length_scale = 1;      // LOD merges grow it
  double width_scale = 1;
};

struct Skeleton {
  std::vector<CrossSection> rings;
  std::vector<SubModelInstance> instances;
  size_t clamped_radii = 0;     // `!` values clamped up to the minimum radius
  // Segments of branch geometry (rings with prev >= 0) and how many end in a `%` tip.
  size_t segment_count() const;
  size_t closed_count() const;
};

struct TurtleOptions {
  double initial_radius = 0.5;     // model units
  double min_radius = 1e-4;        // model units; `!` below this is clamped
  uint32_t sub_model_count = 1;    // valid m_i are 0 .. count-1
  uint64_t jitter_key = 0;         // RandomStream key of the leaf jitter (stable item id)
  std::string source = "modules";  // name used in error messages
};

// Interprets `s`. Throws InputError naming the module and its index for a turtle symbol
// with a wrong parameter count, a non-finite parameter or an unknown sub-model; `]`
// without `[` is an error too. Unknown symbols are skipped.
Skeleton interpret(const ModuleString& s, const TurtleOptions& options);

}  // namespace sylva::mesh
