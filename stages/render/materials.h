#pragma once
// Built-in textures for the material slots (render_scene.h BuiltinTexture), generated
// deterministically on the CPU at start-up: alpha masks for leaves, grass and ferns, and
// normal maps for bark and soil. They are what a scene without a material set (built-in
// test scenes, `sylva-render` without --materials) is drawn with; attach_material_set()
// adds the procedural materials of pipeline/materials as further layers.

#include <cstdint>
#include <vector>

#include "stages/render/render_scene.h"

namespace sylva::render {

inline constexpr int kBuiltinTextureCount = 6;  // BuiltinTexture values 0..5

// Albedo multiplier (rgb, sRGB-encoded like the material-set maps sharing its texture
// array) and coverage (a) of a built-in texture.
TextureImage builtin_albedo(BuiltinTexture t, int size);
// Tangent-space normal map (rgb = n·0.5 + 0.5; flat (0.5, 0.5, 1) where there is none).
TextureImage builtin_normal(BuiltinTexture t, int size);
// The next mip level (box filter, half size). With `preserve_coverage`, alpha is rescaled
// so that the fraction of texels passing the 0.5 alpha test equals `coverage` (the level-0
// fraction): plain averaging thins alpha-tested grass and leaves until they vanish at a
// distance (Castaño 2010, "Computing alpha mipmaps").
TextureImage next_mip(const TextureImage& img, bool preserve_coverage, double coverage);
double alpha_coverage(const TextureImage& img, double scale = 1.0);

// Mean linear rgb of the texels an alpha test at 0.5 keeps (all texels when none passes) of
// an sRGB-encoded albedo map: the one colour a crown impostor (pipeline/scene/far_lod.h) is
// drawn with for the leaf material it stands for.
glm::vec3 mean_covered_albedo(const TextureImage& img);

// mean_covered_albedo of a built-in texture (64², computed once per texture).
glm::vec3 builtin_mean_albedo(BuiltinTexture t);

// A size² texture of one RGBA value (flat normals, the constant HL2 basis value, ...).
TextureImage constant_texture(int size, uint8_t r, uint8_t g, uint8_t b, uint8_t a = 255);

// Whether a built-in texture carries a non-flat normal map.
bool has_normal_map(BuiltinTexture t);

}  // namespace sylva::render
