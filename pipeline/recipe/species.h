#pragma once
// Species files (`recipes/species/<name>.yaml`) and their use in recipes.
//
// A species file holds the L-system under `grammar:` (read by sylva-lsystem) and every
// other field flat at the top level (SpeciesParams). A recipe lists species as
//
//   species:
//     - use: species/oak.yaml      # relative to the recipe file
//       density: 0.8               # any SpeciesParams key overrides the file's value
//     - {use: species/pine.yaml, name: pine-tall, max_iterations: 16}
//
// `name` defaults to the file's stem and must be unique in a recipe.
//
// `textures:` (SpeciesTextures) names user texture files relative to the species file (an
// entry's override: relative to the recipe); they are stored absolute, with where each
// was written (texture_sources) for the errors of sylva-materials, which checks them.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "pipeline/core/error.h"
#include "pipeline/core/params.h"
#include "pipeline/recipe/species_params.h"

namespace sylva {

// Where a texture path of SpeciesTextures was written, and as what (it is stored absolute).
struct TextureSource {
  SourceLoc loc;         // the key's value in the species file, or in the recipe entry
  std::string text;      // the path as written
  std::string relative_to;  // "the species file" or "the recipe"
};

struct Species {
  std::string name;
  std::filesystem::path file;  // the species file as resolved (used to read the grammar)
  SpeciesParams params;
  // "bark.albedo", "leaf.normal", ... → where each non-empty params.textures path was
  // written. A value restated unchanged by the recipe entry (as the lock file does) keeps
  // the species file's location.
  std::map<std::string, TextureSource> texture_sources;

  // The recipe-level view: `use` (rewritten relative to the lock file when written), the
  // name, and every resolved parameter, so a lock file is self-contained.
  std::string use;
  template <class V> void visit(V& v) {
    v.field("use", use, "species file, relative to the recipe");
    v.field("name", name, "species name (default: the file's stem)");
    params.visit(v);
  }
};

// Reads a species file: every SpeciesParams key (unknown keys are errors with a
// suggestion), `grammar` skipped, optional `name` (a dataset path component: checked with
// component_problem()). Checks cross-field constraints (check_species()). A directory,
// FIFO or device is refused with NotRegularFileError (yaml.h).
Species load_species(const std::filesystem::path& file);

// Reads the recipe's `species:` list (`key`: "species" or "twig_species", used in
// messages and locations): loads each `use:` file (relative to `recipe_dir`) and applies
// the entry's overrides. Problems go to `sink` with recipe locations: a missing file, a
// directory ("'species[0].use': 'species/' is a directory, not a species file"), a name
// that cannot be a folder name (the entry's `name:`, or the file's stem when neither
// names it), a name used twice. A FIFO or device is an IoError naming the entry's
// location (exit code 3). Where each entry key was written is added to `locations`
// ("species[1].density") when given.
std::vector<Species> load_species_list(const std::string& recipe_name, const YAML::Node& list,
                                       const std::filesystem::path& recipe_dir,
                                       DiagnosticSink& sink,
                                       params::LocationMap* locations = nullptr,
                                       const std::string& key = "species");

// Cross-field checks shared by both paths: min_iterations <= max_iterations,
// min_scale_factor <= max_scale_factor, min_elevation <= max_elevation, at least one
// sub-model, each outline a convex polygon of at least 3 points with an area,
// low_lod_edges <= edges.
void check_species(const Species& s, const std::string& file, const YAML::Node& node,
                   DiagnosticSink& sink);

}  // namespace sylva
