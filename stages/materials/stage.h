#pragma once
// sylva-materials: the procedural material library (pipeline/materials) run as a stage.
//
//   sylva-materials --recipe R [--seed S] [--set materials.k=v]... -o materials
//
// Writes, under the output folder: materials.json (pipeline/materials/material_set.h, written
// last) and the PNG maps it names (<material>_<map>.png; user files keep their extension).
// The set holds bark_<species> and leaf_<species> for every species of the recipe (those
// the `materials.species` list does not mention get styles and colours chosen by name)
// plus grass, fern1, fern2, fallen_leaf, twig, terrain and rock. User texture files
// (`materials.files`) resolve against the recipe's folder; a species file's `textures:`
// (bark, leaf) against the species file, and become its bark_<name> / leaf_<name> maps
// unless `materials.files` names the same map of that material (the recipe wins, with a
// warning naming both keys). Maps of an earlier run that
// this run does not produce (a species removed) are removed. Nothing is written when the
// input is invalid.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/materials/material_set.h"
#include "pipeline/recipe/recipe.h"

namespace sylva::materials_stage {

struct MaterialsOptions {
  std::filesystem::path recipe;   // recipe or recipe.lock.yaml (required)
  std::vector<std::string> sets;  // --set overrides
  std::optional<uint64_t> seed;   // --seed (else the recipe's seed)
  std::filesystem::path out;      // -o: the material set's folder (required)
};

// The table the library is given: the recipe's `materials` section, then one default entry
// (styles by name) for every recipe species the section's `species` list does not mention,
// in recipe order. Checks what the parameter table cannot express, with recipe locations:
// entries without a name or listed twice, entries naming no species of the recipe, `files`
// entries naming an unknown material or listed twice, user files that cannot be read
// (a species file's at its `textures` key). The species' textures are merged into
// `files` (absolute paths; see above for the precedence).
// Throws InputError listing every problem.
MaterialParams effective_params(const LoadedRecipe& recipe);

// Loads the recipe (with --set), generates the set into `out` and returns it.
materials::MaterialSet run(const MaterialsOptions& options);

}  // namespace sylva::materials_stage
