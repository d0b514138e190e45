#pragma once
// Built-in textures for the material slots (render_scene.h BuiltinTexture), generated
// deterministically on the CPU at start-up: alpha masks for leaves, grass and ferns, and
// normal maps for bark and soil. They give alpha testing and TBN normal mapping something
// to work on until the procedural-texture issue replaces them with real material sets.

#include <cstdint>
#include <vector>

#include "stages/render/render_scene.h"

namespace sylva::render {

inline constexpr int kBuiltinTextureCount = 6;  // BuiltinTexture values 0..5

struct TextureImage {
  int size = 0;                // square
  std::vector<uint8_t> rgba;   // size × size × 4, row 0 = v = 0
};

// Albedo multiplier (rgb) and coverage (a) of a built-in texture.
TextureImage builtin_albedo(BuiltinTexture t, int size);
// Tangent-space normal map (rgb = n·0.5 + 0.5; flat (0.5, 0.5, 1) where there is none).
TextureImage builtin_normal(BuiltinTexture t, int size);
// The next mip level (box filter, half size). With `preserve_coverage`, alpha is rescaled
// so that the fraction of texels passing the 0.5 alpha test equals `coverage` (the level-0
// fraction): plain averaging thins alpha-tested grass and leaves until they vanish at a
// distance (Castaño 2010, "Computing alpha mipmaps").
TextureImage next_mip(const TextureImage& img, bool preserve_coverage, double coverage);
double alpha_coverage(const TextureImage& img, double scale = 1.0);

// Whether a built-in texture carries a non-flat normal map.
bool has_normal_map(BuiltinTexture t);

}  // namespace sylva::render
