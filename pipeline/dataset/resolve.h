#pragma once
// Paths a recipe names: the one resolver of recipe-relative files (DESIGN.md "Paths inside
// a recipe resolve relative to the recipe file"), used by the driver (input hashes), the
// recipe validation and the stages that read the files, so that all of them read the same
// file; and the recipe's content hash, which does not depend on where anything lives.
//
// A relative path resolves against the folder of the file that wrote it (`base_dir`: the
// recipe's folder, or an included recipe's, already rebased by load_recipe); an absolute
// path is taken as it is. Sky maps (render.hdri) may also come from the sky maps shipped in
// the source tree's recipes/ folder, tried second.

#include <filesystem>
#include <string>
#include <string_view>

#include "pipeline/recipe/recipe.h"

namespace sylva::dataset {

namespace fs = std::filesystem;

enum class InputKind {
  kSpecies,     // species[i].use, twig_species[i].use
  kSky,         // render.hdri (falls back to the shipped recipes/)
  kCameraPath,  // render.camera.file
  kModel,       // terrain.ground_cover.models[i].path
  kTexture,     // materials.files[i].<map>, species textures
};

// The file `path` (as written in a file whose folder is `base_dir`) names. For kSky, when
// it is not found beside the recipe, the shipped sky map of that name if there is one.
// Never fails: whether the file exists and is readable is for the caller to check.
fs::path resolve_input(const fs::path& base_dir, std::string_view path, InputKind kind);

// resolve_input() of the recipe's render.hdri.
fs::path sky_file(const LoadedRecipe& recipe);
// resolve_input() of render.camera.file ("" when none is set).
fs::path camera_file(const LoadedRecipe& recipe);

// Content hash (hex) of the recipe: every resolved parameter, with each file it names
// (species files, sky map, camera file, models, textures) replaced by the hash of the
// file's bytes. The same recipe and files give the same hash wherever the recipe, its
// files and the dataset are, and through recipe.lock.yaml (which rebases paths).
std::string recipe_hash(const LoadedRecipe& recipe);

}  // namespace sylva::dataset
