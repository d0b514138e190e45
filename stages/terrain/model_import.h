#pragma once
// External ground-cover models (rocks, logs) imported with Assimp (OBJ, glTF, FBX, PLY, …)
// and converted to Sylva's lossless mesh: positions, unit normals (generated when missing),
// tangents (Assimp's aiProcess_CalcTangentSpace when the model has texture coordinates),
// uvs (glTF orientation: v = 0 at the image top), one primitive per material.
//
// Textures referenced by the model are not copied here (nothing is written while inputs
// are checked); the import lists them, and copy_textures() writes them next to the mesh
// under textures/<model name>/ with relative paths recorded in the mesh extras:
//   extras.textures = {"<material>": {"diffuse": "textures/rock1/rock.png", ...}}

#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/formats/mesh_glb.h"

namespace sylva::terrain {

struct TextureCopy {
  std::filesystem::path source;  // empty for embedded data
  std::string embedded;          // compressed bytes of an embedded texture
  std::string relative;          // destination relative to the mesh's folder
};

struct ImportedModel {
  Mesh mesh;
  std::vector<TextureCopy> textures;
};

// Throws InputError naming `path` and Assimp's reason when the file is missing or cannot be
// imported, or holds no triangles. `material` names the primitives ("rock"; with several
// source materials "rock.<source material>").
ImportedModel import_model(const std::filesystem::path& path, const std::string& name,
                           const std::string& material);

// Writes the listed textures atomically under `mesh_dir`.
void copy_textures(const ImportedModel& model, const std::filesystem::path& mesh_dir);

}  // namespace sylva::terrain
