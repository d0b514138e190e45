#pragma once
// Parameter table of the procedural materials (the `materials` recipe section when the
// recipe owner adds it; also usable on its own). Sizes in texels; colours linear RGB.
//
// Users may supply their own texture files instead of generated ones: each `files` entry
// names a material (bark_<species>, leaf_<species>, grass, fern1, fern2, fallen_leaf, twig,
// terrain, rock) and any of its maps; a named map is copied into the material set instead of
// being generated (paths relative to the recipe; the other maps are still generated).
// A species file may name the files of its own bark_<species> and leaf_<species> under
// `textures:` (pipeline/recipe/species_params.h); an entry here wins over them map by map.

#include <string>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "pipeline/core/params.h"

namespace sylva {

struct MaterialSpeciesParams {
  std::string name;                         // species name: materials bark_<name>, leaf_<name>
  std::string bark;                         // smooth|furrowed|plated|generic; "" = by name
  std::string leaf;                         // ovate|elliptic|lanceolate|lobed|needle; "" = by name
  glm::dvec3 bark_tint{1, 1, 1};            // multiplies the bark albedo
  glm::dvec3 leaf_colour{-1, -1, -1};       // blade colour; negative = by name
  double leaf_colour_variation = 0.25;      // relative mottling amplitude
  int vein_pairs = 7;                       // secondary veins per side

  template <class V> void visit(V& v) {
    v.field("name", name, "species name (materials bark_<name> and leaf_<name>)");
    v.field("bark", bark, "bark style: smooth | furrowed | plated | generic; empty = by species name",
            params::one_of({"", "smooth", "furrowed", "plated", "generic"}));
    v.field("leaf", leaf, "leaf shape: ovate | elliptic | lanceolate | lobed | needle; empty = by name",
            params::one_of({"", "ovate", "elliptic", "lanceolate", "lobed", "needle"}));
    v.field("bark_tint", bark_tint, "multiplier on the bark albedo (linear RGB)");
    v.field("leaf_colour", leaf_colour, "leaf blade colour (linear RGB); negative = by species name");
    v.field("leaf_colour_variation", leaf_colour_variation, "relative amplitude of leaf mottling",
            params::between(0, 1));
    v.field("vein_pairs", vein_pairs, "secondary leaf veins per side", params::between(1, 30));
  }
};

// The user texture files of one material, by map kind ("" = generated). Shared by the
// recipe's `materials.files` entries and a species file's `textures.bark` / `textures.leaf`.
struct UserMaps {
  std::string albedo;        // colour (+ alpha) map, sRGB
  std::string normal;        // tangent-space normal map (OpenGL/glTF: +Y up)
  std::string roughness;     // roughness map (grey)
  std::string translucency;  // leaves: translucency colour map
  std::string thickness;     // leaves: thickness map
  std::string hl2;           // leaves: HL2 basis coefficients (RGB)

  // (map kind, file) in declaration order, for code that treats every map alike.
  std::vector<std::pair<const char*, std::string*>> kinds() {
    return {{"albedo", &albedo},         {"normal", &normal},       {"roughness", &roughness},
            {"translucency", &translucency}, {"thickness", &thickness}, {"hl2", &hl2}};
  }
  std::vector<std::pair<const char*, const std::string*>> kinds() const {
    return {{"albedo", &albedo},         {"normal", &normal},       {"roughness", &roughness},
            {"translucency", &translucency}, {"thickness", &thickness}, {"hl2", &hl2}};
  }
  bool empty() const {
    for (const auto& [kind, file] : kinds())
      if (!file->empty()) return false;
    return true;
  }

  template <class V> void visit(V& v) {
    v.field("albedo", albedo, "user albedo file (replaces the generated one)");
    v.field("normal", normal, "user normal map file");
    v.field("roughness", roughness, "user roughness map file");
    v.field("translucency", translucency, "user translucency colour map (leaves)");
    v.field("thickness", thickness, "user thickness map (leaves)");
    v.field("hl2", hl2, "user HL2 basis coefficient map (leaves)");
  }
};

struct MaterialFiles : UserMaps {
  std::string name;          // material name

  template <class V> void visit(V& v) {
    v.field("name", name, "material name (bark_<species>, leaf_<species>, grass, fern1, ...)");
    UserMaps::visit(v);
  }
};

struct MaterialParams {
  int bark_size = 512;      // bark textures: bark_size × bark_size
  int leaf_width = 256;     // leaf textures: leaf_width × leaf_height
  int leaf_height = 512;
  int card_size = 512;      // grass and fern billboard cards
  int ground_size = 512;    // terrain and rock
  int twig_size = 256;      // twig bark
  std::vector<MaterialSpeciesParams> species;
  std::vector<MaterialFiles> files;

  template <class V> void visit(V& v) {
    v.field("bark_size", bark_size, "bark texture side (texels)", params::between(8, 8192));
    v.field("leaf_width", leaf_width, "leaf texture width (texels)", params::between(8, 8192));
    v.field("leaf_height", leaf_height, "leaf texture height (texels)", params::between(8, 8192));
    v.field("card_size", card_size, "grass/fern card side (texels)", params::between(8, 8192));
    v.field("ground_size", ground_size, "terrain and rock texture side (texels)",
            params::between(8, 8192));
    v.field("twig_size", twig_size, "twig bark texture side (texels)", params::between(8, 8192));
    v.list("species", species, "per-species bark style, leaf shape and colours");
    v.list("files", files, "user texture files used instead of generated maps");
  }
};

}  // namespace sylva
