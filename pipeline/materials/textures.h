#pragma once
// Procedural material textures: bark, leaves, billboard cards, ground and rock.
//
// Every generator is a pure function of its options and a 64-bit stream key (use
// material_key(seed, name)); all noise is drawn from counter-based streams derived from that
// key (rng.h), and work is split over rows with TBB, so outputs are bitwise identical for any
// thread count. Images follow image.h: row 0 = top (v = 0), linear values; `albedo` holds
// linear RGB (+ alpha for cut-out materials) and is written as sRGB PNG; `normal` is a
// tangent-space map (rgb = n·0.5 + 0.5, +X right, +Y image-up, OpenGL/glTF convention);
// `roughness` is one channel in [0, 1] (glTF perceptual roughness).
//
// Tileable maps (bark, twig, terrain, rock) are periodic in both directions: texel x = -1 is
// texel x = width - 1, and so on. Bark: u runs around the branch, v along it (the mesh maps
// v = arc length / bark_texture_length), so vertical structures (furrows) run along v.

#include <cstdint>
#include <string>
#include <string_view>

#include <glm/vec3.hpp>

#include "pipeline/materials/image.h"

namespace sylva::materials {

// The key of a material's random streams: derive_key(derive_key(seed, "materials"), name).
uint64_t material_key(uint64_t seed, std::string_view material_name);

struct MaterialMaps {
  Image albedo;        // RGB or RGBA (alpha = coverage), linear
  Image normal;        // RGB tangent-space normal map
  Image roughness;     // 1 channel
  Image height;        // 1 channel, [0, 1]: the field the normal map was derived from
  // Leaves only:
  Image translucency;  // RGB, linear: colour of light transmitted through the leaf
  Image thickness;     // 1 channel, [0, 1] of the thickest part (midrib)
  Image hl2;           // RGB: transmittance along the HL2 basis directions H1, H2, H3 (below)
  bool tileable = false;
};

// ---- bark -------------------------------------------------------------------------------

enum class BarkStyle {
  kSmooth,    // aspen/birch: pale, smooth, dark horizontal lenticels and a few scars
  kFurrowed,  // oak: grey-brown, deep vertical ridges and furrows
  kPlated,    // pine: reddish-brown plates separated by dark cracks
  kGeneric,   // brown, fibrous vertical streaks
};
BarkStyle parse_bark_style(std::string_view name);  // smooth|furrowed|plated|generic; InputError
std::string_view to_string(BarkStyle s);

struct BarkOptions {
  BarkStyle style = BarkStyle::kGeneric;
  int width = 512, height = 512;       // texels; any size ≥ 8 (powers of two tile exactly)
  glm::dvec3 tint{1.0, 1.0, 1.0};      // multiplies the style's albedo (linear)
  double normal_strength = 6.0;        // height-to-normal gain
  // Texture-space position of texel (0, 0)'s corner. A tileable map is periodic with period
  // 1, so an offset of (a, b) gives the same map rolled by (a·width, b·height) texels (the
  // tiling tests rely on this; leave 0 otherwise).
  double offset_u = 0, offset_v = 0;
};
MaterialMaps make_bark(const BarkOptions& options, uint64_t key);

// ---- leaves -----------------------------------------------------------------------------

enum class LeafShape { kOvate, kElliptic, kLanceolate, kLobed, kNeedle };
LeafShape parse_leaf_shape(std::string_view name);  // ovate|elliptic|lanceolate|lobed|needle
std::string_view to_string(LeafShape s);

// Leaf texture layout: the leaf axis is vertical, the attachment (petiole, leaf-space x = 0)
// at the bottom row and the tip (x = 1) at the top; leaf-space z ∈ [-0.5, 0.5] maps to
// u = z + 0.5. So a leaf-space point (x, z) has texture coordinates (u, v) = (z + 0.5, 1 - x)
// with v = 0 at the top row (see leaf_uv()).
struct LeafOptions {
  LeafShape shape = LeafShape::kElliptic;
  int width = 256, height = 512;
  glm::dvec3 base_colour{0.10, 0.22, 0.04};  // linear RGB of the blade
  glm::dvec3 vein_colour{0.26, 0.36, 0.08};  // linear RGB of the veins
  double colour_variation = 0.25;            // relative amplitude of the blade's mottling
  int vein_pairs = 7;                        // secondary veins per side
  double petiole = 0.08;                     // fraction of the length taken by the stalk
  double spots = 0.0;                        // [0, 1]: dark spots (fallen, decaying leaves)
  double translucency_gain = 1.0;            // scales the translucency colour
  double normal_strength = 3.0;
};
MaterialMaps make_leaf(const LeafOptions& options, uint64_t key);

// Half-width of the blade (leaf-space z units, 0 .. 0.5) at position t ∈ [0, 1] along the
// blade (t = 0 at the base of the blade, 1 at the tip). Pure; exposed so that the mesh stage
// can fit leaf outlines to the texture.
double leaf_half_width(LeafShape shape, double t);

// ---- leaf translucency in the Half-Life 2 basis (Habel, Kusternig & Wimmer 2007) --------
//
// Tangent space of a leaf texel: T = +u (image right, the leaf's width axis), B = image up
// (towards the tip), N = the front normal. The basis vectors point into the BACK hemisphere
// (the light that reaches the viewer through the leaf comes from behind it):
//   H1 = (-1/√6, -1/√2, -1/√3), H2 = (-1/√6, +1/√2, -1/√3), H3 = (√(2/3), 0, -1/√3).
// A renderer evaluates τ = Σ_i hl2_i · max(0, l_TS · H_i) with l_TS the tangent-space
// direction towards the light (forestgenerator.md §7.7), and multiplies by the
// translucency colour.
inline constexpr double kHl2Basis[3][3] = {
    {-0.40824829046386302, -0.70710678118654752, -0.57735026918962576},
    {-0.40824829046386302, 0.70710678118654752, -0.57735026918962576},
    {0.81649658092772603, 0.0, -0.57735026918962576}};

struct Hl2Options {
  double extinction = 0.65;   // optical depth of the thickest part (thickness 1) at normal incidence
  double thickness_px = 1.5;  // physical thickness of the thickest part, in texels
  double diffusion_px = 2.0;  // σ of the Gaussian diffusion profile, in texels
  int march_steps = 6;        // samples along each refracted path
};
// Per-texel HL2 coefficients from a thickness map (1 channel, [0, 1]) and a coverage mask
// (1 channel, [0, 1]); see leaf.cpp for the derivation. RGB = (H1, H2, H3), in [0, 1].
Image hl2_from_thickness(const Image& thickness, const Image& coverage, const Hl2Options& o);
struct LeafUv { double u, v; };
inline LeafUv leaf_uv(double x, double z) { return {z + 0.5, 1.0 - x}; }

// ---- billboard cards and ground cover ---------------------------------------------------

struct CardOptions {
  int width = 512, height = 512;
  int variant = 1;  // fern: 1 or 2
};
// Grass tuft: many blades rooted along the bottom edge; RGBA with alpha.
MaterialMaps make_grass_card(const CardOptions& options, uint64_t key);
// Fern: pinnate fronds from the bottom centre. Variant 1: broad once-pinnate fronds;
// variant 2: narrower, twice-pinnate (divided) fronds.
MaterialMaps make_fern_card(const CardOptions& options, uint64_t key);

struct SurfaceOptions {
  int width = 512, height = 512;
  double offset_u = 0, offset_v = 0;  // as BarkOptions::offset_u/v
};
// Twig bark: small, grey-brown, fine grain; tileable.
MaterialMaps make_twig(const SurfaceOptions& options, uint64_t key);
// Forest floor: soil with leaf litter and needles; tileable.
MaterialMaps make_terrain(const SurfaceOptions& options, uint64_t key);
// Rock: grey, cracked, with lichen/moss patches; tileable.
MaterialMaps make_rock(const SurfaceOptions& options, uint64_t key);

}  // namespace sylva::materials
