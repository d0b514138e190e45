#pragma once
// A species: the non-grammar fields of `recipes/species/<name>.yaml` (the grammar block
// `grammar:` is read by sylva-lsystem). Units: metres, degrees, simulation steps.
//
// The ecology fields are read by sylva-ecosystem; the geometry fields by sylva-mesh.
// Values mirror the reference implementation (forestgenerator.md §2.4).

#include <string>
#include <vector>

#include "pipeline/core/params.h"
#include "pipeline/materials/material_params.h"

namespace sylva {

struct SpeciesEcology {
  double density = 0.5;                 // ρ: relative abundance (initial count ∝ 0.02·ρ·w²/n_species)
  int max_age = 200;                    // a_M in simulation steps
  double seed_radius_multiplier = 2.0;  // seeding ring outer radius = canopy radius × this
  // Terrain preferences (sylva-ecosystem with --heightmap); the defaults accept everything.
  double max_slope = 90.0;              // degrees: no plant where the ground is steeper
  double min_elevation = -1e6;          // m: no plant below this terrain height
  double max_elevation = 1e6;           // m: no plant above this terrain height

  template <class V> void visit(V& v) {
    v.field("density", density, "relative abundance ρ; initial plants = ⌊0.02·ρ·w²/n_species⌋",
            params::at_least(0));
    v.field("max_age", max_age, "a_M: age (simulation steps) at which a plant dies",
            params::at_least(1));
    v.field("seed_radius_multiplier", seed_radius_multiplier,
            "outer radius of the seeding ring as a multiple of the canopy radius",
            params::at_least(0));
    v.field("max_slope", max_slope,
            "terrain preference: steepest ground (degrees from horizontal) a plant grows on; "
            "90 = any",
            params::between(0, 90));
    v.field("min_elevation", min_elevation,
            "terrain preference: lowest terrain height (m) a plant grows at", params::any());
    v.field("max_elevation", max_elevation,
            "terrain preference: highest terrain height (m) a plant grows at", params::any());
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

// A sub-model placed by the turtle (`~(m)` and the leaf spiral of `F(d, n, m, a_r, a_l)`):
// a small flat mesh given by its outline in leaf space. Leaf space: x along the leaf from
// the attachment point (x = 0) to the tip (x = 1), z across it (−0.5 .. 0.5), the normal
// is +y; the turtle aligns x with its heading and y with its up vector.
struct SubModelShape {
  std::string name = "leaf";
  std::string material = "leaf";     // material slot (one glTF primitive per material)
  double length = 0.1;               // metres along x (reference: leafYScale)
  double width = 0.1;                // metres along z (reference: leafXScale)
  // Convex outline, counter-clockwise seen from +y: x0, z0, x1, z1, ... (fan-triangulated).
  std::vector<double> outline = {0, -0.5, 1, -0.5, 1, 0.5, 0, 0.5};

  template <class V> void visit(V& v) {
    v.field("name", name, "sub-model name (index = position in the list)");
    v.field("material", material, "material slot of this sub-model");
    v.field("length", length, "length along the turtle heading, metres", params::greater_than(0));
    v.field("width", width, "width across, metres", params::greater_than(0));
    v.field("outline", outline,
            "convex outline in leaf space as x, z pairs (x 0..1 from the attachment, z -0.5..0.5)");
  }
};

// What sylva-mesh needs beyond the grammar: cross-sections, sub-models, LODs, bark UVs.
struct SpeciesGeometry {
  int edges = 6;                 // N: edges of a branch cross-section at LOD 0 (reference numSides)
  int low_lod_edges = 2;         // LOD 1 cross-section edges (2 = flat double-sided ribbon)
  int low_lod_leaf_merges = 1;   // LOD 1: times adjacent leaf pairs are merged
  double far_lod_vertex_ratio = 0.08;  // LOD 2 vertex budget as a fraction of LOD 0
  double bark_texture_length = 1.0;    // metres of bark per texture repeat along a branch
  double bark_texture_repeats = 2.0;   // texture repeats around a cross-section
  double initial_radius = 0.5;   // turtle radius before the first `!`, model units
  double min_radius = 0.0005;    // metres: `!` values below are clamped (only `%` closes)
  double ground_rotation = 0;    // degrees about x applied to the model (twig ground cover: 90)
  std::vector<SubModelShape> sub_models = {SubModelShape{}};

  template <class V> void visit(V& v) {
    v.field("edges", edges, "N: edges of a branch cross-section at LOD 0", params::between(3, 64));
    v.field("low_lod_edges", low_lod_edges,
            "cross-section edges at LOD 1 (2 = a flat double-sided ribbon, as the paper)",
            params::between(2, 64));
    v.field("low_lod_leaf_merges", low_lod_leaf_merges,
            "LOD 1: how many times adjacent leaf pairs are merged (each: 2x width, +10% length)",
            params::between(0, 4));
    v.field("far_lod_vertex_ratio", far_lod_vertex_ratio,
            "LOD 2 vertex budget as a fraction of LOD 0's vertices",
            params::between(0.001, 0.1));
    v.field("bark_texture_length", bark_texture_length,
            "metres of bark per texture repeat along a branch (v coordinate)",
            params::greater_than(0));
    v.field("bark_texture_repeats", bark_texture_repeats,
            "bark texture repeats around a cross-section (u coordinate)", params::greater_than(0));
    v.field("initial_radius", initial_radius,
            "turtle radius before the first '!', in model units", params::greater_than(0));
    v.field("min_radius", min_radius,
            "smallest branch radius in metres; smaller '!' values are clamped (only '%' closes)",
            params::greater_than(0));
    v.field("ground_rotation", ground_rotation,
            "rotation about x in degrees applied to the model (90 lays ground-cover twigs flat)",
            params::between(-180, 180));
    v.list("sub_models", sub_models,
           "sub-models the turtle places (index 0 = the leaf of F(d, n, 0, a_r, a_l) and ~(0))");
  }
};

// The species' own texture files, used by sylva-materials for its bark_<name> and
// leaf_<name> materials instead of the generated maps (the maps not named are still
// generated). Paths in a species file are relative to that file; in a recipe's species
// entry (an override), relative to the recipe. Once loaded they are absolute
// (load_species), so that the lock file and the dataset's copy of the species file name
// the same files. A recipe `materials.files` entry for the same material wins, map by map.
struct SpeciesTextures {
  UserMaps bark;  // bark_<name>: albedo, normal, roughness
  UserMaps leaf;  // leaf_<name>: albedo, normal, roughness, translucency, thickness, hl2

  template <class V> void visit(V& v) {
    v.section("bark", bark, "user texture files of the bark_<species> material");
    v.section("leaf", leaf, "user texture files of the leaf_<species> material");
  }
};

// Every non-grammar field of a species file, flat at its top level.
struct SpeciesParams {
  SpeciesEcology ecology;
  SpeciesGrowth growth;
  SpeciesGeometry geometry;
  SpeciesTextures textures;  // read by sylva-materials only

  template <class V> void visit(V& v) {
    ecology.visit(v);
    growth.visit(v);
    geometry.visit(v);
    v.section("textures", textures,
              "user texture files for bark_<species> and leaf_<species> (relative to the species file)");
  }
};


}  // namespace sylva
