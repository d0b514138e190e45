#pragma once
// The material set: every material the renderer and the exporter use, its map files and
// its PBR factors, described by `materials.json` beside the maps.
//
// materials.json (version 1):
//   {
//     "sylva_materials": 1,
//     "materials": [                       // sorted by name
//       { "name": "bark_oak",               // bark_<species> | leaf_<species> | grass | fern1 |
//                                           // fern2 | fallen_leaf | twig | terrain | rock
//         "kind": "bark",                   // bark | leaf | grass | fern | fallen_leaf | twig |
//                                           // terrain | rock
//         "style": "furrowed",              // bark style / leaf shape / fern variant ("" if none)
//         "width": 512, "height": 512,      // texels of the generated maps
//         "tileable": true,                 // repeats seamlessly in u and v
//         "maps": {                         // file names relative to materials.json, inside
//                                           // its folder (no absolute path, no escaping "..")
//           "albedo": "bark_oak_albedo.png",      // sRGB, RGB or RGBA (alpha = coverage)
//           "normal": "bark_oak_normal.png",      // linear, tangent space, +X right, +Y up (GL)
//           "roughness": "bark_oak_roughness.png" // linear grey
//           // leaves also: "translucency" (sRGB RGB), "thickness" (linear grey),
//           //              "hl2" (linear RGB = coefficients of H1, H2, H3; textures.h)
//         },
//         "user_maps": ["albedo"],          // maps copied from user files instead of generated
//         "base_color_factor": [1, 1, 1, 1], "metallic_factor": 0, "roughness_factor": 1,
//         "alpha_mode": "MASK",             // OPAQUE | MASK (glTF semantics)
//         "alpha_cutoff": 0.5,
//         "double_sided": true,
//         "specular": 0.04,                 // Blinn-Phong k_s of the reference lighting
//         "translucency_factor": 0.1 }      // β of the reference lighting (leaves, ferns, grass)
//     ]
//   }
// Texture coordinates: v = 0 at the top row (glTF). Leaves: (u, v) = (z + 0.5, 1 − x) for
// leaf-space (x, z) (textures.h leaf_uv). Bark: u around the branch, v along it.

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "pipeline/dataset/layout.h"
#include "pipeline/materials/material_params.h"

namespace sylva::materials {

inline constexpr int kMaterialSetVersion1 = 1;
inline constexpr int kMaterialSetVersion = kMaterialSetVersion1;
inline constexpr const char* kMaterialSetFile = dataset::kMaterialSetName;

// The largest width or height a material set may declare (texels; user maps included).
inline constexpr int kMaxMapSide = 1 << 16;

struct MaterialEntry {
  std::string name, kind, style;
  int width = 0, height = 0;
  bool tileable = false;
  std::map<std::string, std::string> maps;  // map kind → file name relative to the set
  std::vector<std::string> user_maps;
  double base_color_factor[4] = {1, 1, 1, 1};
  double metallic_factor = 0, roughness_factor = 1;
  std::string alpha_mode = "OPAQUE";
  double alpha_cutoff = 0.5;
  bool double_sided = false;
  double specular = 0.0, translucency_factor = 0.0;
};

struct MaterialSet {
  std::vector<MaterialEntry> materials;  // sorted by name
  const MaterialEntry* find(const std::string& name) const;
};

// Default bark style / leaf shape / leaf colour of a species by name (aspen, birch: smooth +
// ovate; oak: furrowed + lobed; pine, spruce, fir: plated + needle; poplar: furrowed + ovate;
// anything else generic + elliptic).
std::string default_bark_style(const std::string& species);
std::string default_leaf_shape(const std::string& species);
glm::dvec3 default_leaf_colour(const std::string& species);

// The material-set name a mesh primitive's material slot renders with: tree slots are
// species-specific ("bark" → bark_<species>; "leaf*" and "needle*" → leaf_<species>), the
// ground-cover and terrain slots name set entries directly ("grass", "fern1", "terrain",
// ...). `species` is empty for non-tree meshes. Returns "" when the set has no such entry
// (the consumer then falls back to its neutral material).
std::string set_material_for_slot(const MaterialSet& set, const std::string& slot,
                                  const std::string& species);

// The names of the materials a parameter table describes, sorted.
std::vector<std::string> material_names(const MaterialParams& params);

// Generates (or copies, for user files) every map into `out_dir` and writes
// `out_dir/materials.json`; all files atomically. User file paths resolve against
// `user_dir` (the recipe's directory). Deterministic: the same params and seed give
// byte-identical files for any thread count. Throws InputError for a `files` entry naming
// an unknown material or two species with the same name, IoError when a user file cannot be
// read or an output cannot be written; both input checks run before anything is written.
// materials.json is written last. Maps are generated in parallel (TBB), each row-parallel.
MaterialSet generate_material_set(const MaterialParams& params, uint64_t seed,
                                  const std::filesystem::path& out_dir,
                                  const std::filesystem::path& user_dir = {});

std::string material_set_json(const MaterialSet& set);
// Reads materials.json; throws IoError when unreadable, InputError (naming the file and the
// entry) when malformed, of an unknown version, or when a map path is absolute or leaves
// the folder of materials.json: the maps a dataset names stay inside it.
MaterialSet read_material_set(const std::filesystem::path& file);

}  // namespace sylva::materials
