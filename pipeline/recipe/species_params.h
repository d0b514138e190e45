#pragma once
// A species: the non-grammar fields of `recipes/species/<name>.yaml` (the grammar block
// `grammar:` is read by sylva-lsystem). Units: metres, degrees, simulation steps.
//
// The ecology fields are read by sylva-ecosystem; the geometry fields by sylva-mesh.
// Values mirror the reference implementation (forestgenerator.md §2.4).

#include <string>

#include "pipeline/core/params.h"

namespace sylva {

struct SpeciesEcology {
  double density = 0.5;                 // ρ: relative abundance (initial count ∝ 0.02·ρ·w²/n_species)
  int max_age = 200;                    // a_M in simulation steps
  double seed_radius_multiplier = 2.0;  // seeding ring outer radius = canopy radius × this

  template <class V> void visit(V& v) {
    v.field("density", density, "relative abundance ρ; initial plants = ⌊0.02·ρ·w²/n_species⌋",
            params::at_least(0));
    v.field("max_age", max_age, "a_M: age (simulation steps) at which a plant dies",
            params::at_least(1));
    v.field("seed_radius_multiplier", seed_radius_multiplier,
            "outer radius of the seeding ring as a multiple of the canopy radius",
            params::at_least(0));
  }
};

struct SpeciesGrowth {
  int min_iterations = 5;       // i_min: L-system iterations of the youngest growth stage
  int max_iterations = 9;       // i_max: of the oldest (inclusive)
  double scale = 1.0;           // model units → metres
  double min_scale_factor = 0.7;  // s_min
  double max_scale_factor = 1.1;  // s_max
  int variants = 3;             // distinct models per growth stage (object pool)

  template <class V> void visit(V& v) {
    v.field("min_iterations", min_iterations, "i_min: iterations of the youngest growth stage",
            params::between(0, 64));
    v.field("max_iterations", max_iterations,
            "i_max: iterations of the oldest growth stage (inclusive)", params::between(0, 64));
    v.field("scale", scale, "model units to metres", params::greater_than(0));
    v.field("min_scale_factor", min_scale_factor, "s_min: instance scale at a stage's start",
            params::greater_than(0));
    v.field("max_scale_factor", max_scale_factor, "s_max: instance scale at a stage's end",
            params::greater_than(0));
    v.field("variants", variants, "distinct models per growth stage", params::between(1, 64));
  }
};

// Geometry fields read by sylva-mesh (filled in by the meshing stage).
struct SpeciesGeometry {
  template <class V> void visit(V& /*v*/) {}
};

// Every non-grammar field of a species file, flat at its top level.
struct SpeciesParams {
  SpeciesEcology ecology;
  SpeciesGrowth growth;
  SpeciesGeometry geometry;

  template <class V> void visit(V& v) {
    ecology.visit(v);
    growth.visit(v);
    geometry.visit(v);
  }
};

}  // namespace sylva
