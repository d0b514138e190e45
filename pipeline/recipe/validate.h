#pragma once
// Recipe validation beyond one parameter's constraint (load_recipe() runs it): what a
// parameter table cannot say because it involves two fields, a list, or a limit of a
// stage estimated from the recipe. Before these checks were here the stages made them,
// after the stages upstream of them had run, without the recipe's locations; a stage may
// still repeat a check as an internal guard.

#include "pipeline/core/error.h"
#include "pipeline/recipe/recipe.h"

namespace sylva {

// Cross-field checks. Each problem goes to `sink` at the recipe location of the key to
// change (lr.locate(); a `--set` origin for an overridden key):
//  - names that become dataset path components (core/path_names.h component_problem):
//    `name`, `render.shot`, `terrain.ground_cover.models[i].name` (species names are
//    checked by load_species_list());
//  - render: near < far, a non-zero sun direction, camera height_min <= height_max and
//    pitch_min <= pitch_max, camera.mode file with a camera.file (mode path: optional, a spline when given), a valid render.frames;
//  - terrain: every scale_factor [min, max] with 0 < min <= max; the external models'
//    names (unique, not a built-in type's, not twig*), paths and materials; the per-level
//    tiles.vertices (D+1 entries, each n-1 dividing its level's heightmap steps);
//  - export: lod_screen_coverage in (0, 1] and decreasing;
//  - materials.species: one entry per recipe species, with a name;
//  - twig species names distinct from tree species names.
void check_recipe(const LoadedRecipe& lr, DiagnosticSink& sink);

// The limits of the stages every dataset runs, against what the recipe asks for (the
// formulas of estimates.h, as the stages compute them). Throws LimitError (exit code 4)
// naming the estimate, the limit and the keys to change, with the recipe location:
//  - terrain.tiles.max_vertices: every tile's vertices;
//  - terrain.ground_cover.max_instances: n_I = d0·density·w²/n_T of every type;
//  - ecosystem.max_plants (and the 2^30 plant-id space): the initial population;
//  - quadtree.max_instances: the ground cover (the trees come on top of it).
// Runs after check_recipe() found nothing (the estimates assume valid values).
void check_recipe_limits(const LoadedRecipe& lr);

// export.max_instances against the ground cover (forest.glb holds every instance of the
// scene, trees on top). Not part of load_recipe(): the limit cannot be raised past 2^24, and
// a recipe too large to export may still be rendered; dataset::validate_recipe() applies it
// when the export runs. Throws LimitError.
void check_export_limit(const LoadedRecipe& lr);

}  // namespace sylva
