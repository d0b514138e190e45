#pragma once
// Validation of the files a recipe names besides its includes and species files (which
// load_recipe() reads itself): the sky map, the camera file, the ground-cover models, the
// user texture files. Each is resolved with resolve_input(), as the stage that reads it
// resolves it, so that the file checked is the file read. With load_recipe()'s checks this
// is everything `sylva validate` and the start of `sylva run` can know before a stage runs.
//
// (This lives in sylva::dataset rather than in load_recipe() because the resolver is here,
// and sylva::dataset links sylva::recipe.)

#include <string>
#include <vector>

#include "pipeline/recipe/recipe.h"

namespace sylva::dataset {

// Checks, for the stages in `stages` (driver stage names; empty = every stage):
//  - render: render.hdri names a readable regular file that starts like an image (EXR,
//    Radiance HDR, PNG, JPEG, TIFF); with render.camera.mode file, render.camera.file names
//    a readable YAML file (load_yaml_file's checks);
//  - terrain: every external ground-cover model with density > 0 names a readable file;
//  - materials: every user texture file (materials.files[i].<map>, and the species files'
//    textures a materials.files entry does not replace) is readable;
//  - export: check_export_limit() (recipe/validate.h);
//  - dataset (the writers): check_dataset() (recipe/dataset_params.h: colmap and nerf need
//    render.preview).
// A missing, unreadable or directory path is an InputError at the key's recipe location,
// all of them together; a FIFO, device or socket an IoError (exit code 3) naming them; the
// export limit a LimitError.
void validate_recipe(const LoadedRecipe& recipe, const std::vector<std::string>& stages = {});

}  // namespace sylva::dataset
