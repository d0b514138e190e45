#pragma once
// The recipe: one YAML file that describes a whole dataset.
//
//   sylva_recipe: 1          # format version of the recipe itself (required)
//   name: default            # dataset name: out/<name>/
//   seed: 1                  # every random stream derives from it
//   lsystem: {...}           # one section per stage, each a parameter table
//
// Each section is declared once (pipeline/recipe/*_params.h); YAML keys, `--set`
// overrides, defaults, help and the lock file all come from those declarations.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/core/params.h"
#include "pipeline/materials/material_params.h"
#include "pipeline/recipe/dataset_params.h"
#include "pipeline/recipe/ecosystem_params.h"
#include "pipeline/recipe/export_params.h"
#include "pipeline/recipe/lsystem_params.h"
#include "pipeline/recipe/quadtree_params.h"
#include "pipeline/recipe/render_params.h"
#include "pipeline/recipe/species.h"
#include "pipeline/recipe/terrain_params.h"

namespace sylva {

// Version 1: first release.
inline constexpr int kRecipeVersion1 = 1;
inline constexpr int kRecipeVersion = kRecipeVersion1;

struct Recipe {
  int sylva_recipe = 0;  // 0 = missing (an error)
  std::string name;
  uint64_t seed = 1;
  LsystemParams lsystem;
  TerrainParams terrain;
  EcosystemParams ecosystem;
  QuadtreeParams quadtree;
  RenderParams render;
  ExportParams exporter;  // YAML key `export`
  MaterialParams materials;  // read by sylva-materials; species without an entry get defaults
  DatasetParams dataset;     // read by sylva-dataset: the writers run after a shot's render
  std::vector<Species> species;  // loaded from `use:` files by load_recipe()
  // Twig grammars meshed for the ground cover (terrain.ground_cover.twigs), e.g.
  // `twig_species: [{use: species/twig.yaml}]`: growth stage 0, every variant.
  std::vector<Species> twig_species;

  template <class V> void visit(V& v) {
    v.field("sylva_recipe", sylva_recipe, "recipe format version (must be 1)",
            params::between(1, kRecipeVersion));
    v.field("name", name, "dataset name; outputs go to out/<name>/");
    v.field("seed", seed, "root random seed of every stream");
    v.section("lsystem", lsystem, "L-system expansion");
    v.section("terrain", terrain, "terrain heightmap, tiles and ground cover");
    v.section("ecosystem", ecosystem, "tree distribution by competition simulation");
    v.section("quadtree", quadtree, "scene quadtree and LOD");
    v.section("render", render, "headless renderer");
    v.section("export", exporter, "glTF export");
    v.section("materials", materials, "procedural textures (bark, leaves, cards, ground)");
    v.section("dataset", dataset, "dataset writers after rendering (COLMAP, nerfstudio, masks, COCO, flow)");
    // The species list is read by load_recipe() (it loads each `use:` file); every other
    // visitor (lock file, hashing, help) sees the resolved entries.
    if constexpr (std::is_same_v<V, params::Reader>) {
      v.skip("species");
      v.skip("twig_species");
      v.skip("include", "recipes merged under this one (resolved by load_recipe())");
    } else {
      v.list("species", species, "tree species: {use: species/<name>.yaml, overrides...}");
      v.list("twig_species", twig_species,
             "twig grammars for the ground cover: {use: species/twig.yaml, overrides...}");
    }
  }
};

struct LoadedRecipe {
  Recipe recipe;
  std::filesystem::path file;  // as given
  std::filesystem::path dir;   // paths inside the recipe resolve relative to this
  params::LocationMap locations;

  // Where key path `key` ("render.camera.height_max", "terrain.ground_cover.models[0]") was
  // written: its own location (a `--set` origin when overridden), else the first recorded
  // key inside it (a list item has no location of its own, its fields do), else the
  // nearest enclosing key that has one, else the recipe file.
  SourceLoc locate(const std::string& key) const;
};

// Loads, applies `--set` overrides and validates; throws InputError listing every problem
// with file:line:col, IoError when the file cannot be read (NotRegularFileError, exit code
// 3, for a FIFO, device or socket given as the recipe, an include or a species file),
// LimitError when what the recipe asks for is over a stage's limit.
//
// Validation covers, besides each parameter table's per-field constraints (types, ranges,
// choices, unknown keys with suggestions): duplicate keys, nesting and file size
// (load_yaml_file); the cross-field checks of validate.h (near < far, min <= max pairs, a
// camera file for camera.mode file, frame lists, names that become dataset paths, ...);
// and the limits estimated from the recipe (validate.h: ground-cover instances, initial
// plants, tile vertices), so that `sylva validate` and the first second of `sylva run`
// refuse what a stage would refuse later. Files the recipe names besides its includes and
// species files (sky map, camera file, models, textures) are checked by
// dataset::validate_recipe(), which resolves them as the stages do.
//
// Includes: `include: base.yaml` or `include: [a.yaml, b.yaml]` (paths relative to the
// including file) merges those recipes first, in order, then this file over them: mappings
// merge key by key, any other value (scalars, lists such as `species`) replaces the
// included one. Includes nest; a cycle is an error listing it. Every included file is
// checked on its own (unknown keys, types, species files) so that errors name the file
// they are in; an included file needs neither `sylva_recipe` nor `name`. Species `use:`
// paths of an included file stay relative to that file.
LoadedRecipe load_recipe(const std::filesystem::path& file,
                         const std::vector<std::string>& sets = {});

// The recipe of defaults named `name` with `--set` overrides applied and validated as
// load_recipe() does (for a tool run without --recipe); messages name "(defaults)".
LoadedRecipe default_recipe(const std::string& name, const std::vector<std::string>& sets = {});

// The resolved recipe as YAML (recipe.lock.yaml): rerunnable as a recipe. Species `use:`
// paths are rewritten relative to `lock_dir` (where the lock file will live), so no
// absolute path is written; `recipe_dir` is the directory they are relative to now.
std::string lock_yaml(Recipe& recipe, const std::filesystem::path& recipe_dir = {},
                      const std::filesystem::path& lock_dir = {});

}  // namespace sylva
