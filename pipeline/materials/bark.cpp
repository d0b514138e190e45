// Procedural bark (and twig) textures: periodic noise composed per style.
//
// Each style is a height field h(u, v) built from periodic gradient and cellular noise
// (noise.h), from which colour, roughness and the normal map follow; everything is periodic
// over the unit square, so the texture wraps around a branch and repeats along it without
// seams. Visual references: aspen (Populus tremula) smooth pale bark with lenticels, oak
// (Quercus robur) deeply furrowed bark, Scots pine (Pinus sylvestris) plated bark.

#include <algorithm>
#include <cmath>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"
#include "pipeline/materials/noise.h"
#include "pipeline/materials/textures.h"
#include "pipeline/materials/texture_util.h"

namespace sylva::materials {

uint64_t material_key(uint64_t seed, std::string_view material_name) {
  return derive_key(derive_key(seed, "materials"), material_name);
}

BarkStyle parse_bark_style(std::string_view name) {
  if (name == "smooth") return BarkStyle::kSmooth;
  if (name == "furrowed") return BarkStyle::kFurrowed;
  if (name == "plated") return BarkStyle::kPlated;
  if (name == "generic") return BarkStyle::kGeneric;
  throw InputError(SourceLoc{}, "unknown bark style '" + std::string(name) +
                                    "' (expected smooth, furrowed, plated or generic)");
}

std::string_view to_string(BarkStyle s) {
  switch (s) {
    case BarkStyle::kSmooth: return "smooth";
    case BarkStyle::kFurrowed: return "furrowed";
    case BarkStyle::kPlated: return "plated";
    case BarkStyle::kGeneric: return "generic";
  }
  return "generic";
}

namespace {

struct BarkTexel {
  glm::dvec3 colour;
  double height;
  double roughness;
};

// Aspen: pale grey-green, soft mottling, dark horizontal lenticels, a few dark scars.
BarkTexel smooth_texel(uint64_t key, double u, double v) {
  const double mottle = fbm(subkey(key, 1), u, v, 3, 3, 5);
  const double green = fbm(subkey(key, 2), u, v, 2, 4, 3);
  glm::dvec3 c = glm::dvec3(0.50, 0.50, 0.42) * (1.0 + 0.25 * mottle);
  c = mix(c, glm::dvec3(0.36, 0.40, 0.27), smoothstep(0.1, 0.6, green) * 0.6);
  double h = 0.55 + 0.05 * mottle;
  double rough = 0.55;
  // Lenticels: short horizontal dashes on a jittered grid (half the cells have one).
  const CellSample cell = cellular(subkey(key, 3), u, v, 9, 30, 0.8);
  const double present = hash01(key, 3, cell.id);
  if (present < 0.55) {
    const double sx = 0.22 + 0.25 * hash01(key, 4, cell.id), sy = 0.10 + 0.04 * present;
    const double d = std::sqrt(sq(cell.dx / sx) + sq(cell.dy / sy));
    const double m = 1.0 - smoothstep(0.7, 1.0, d);
    c = mix(c, glm::dvec3(0.07, 0.06, 0.05), m * 0.9);
    h -= 0.25 * m;
    rough = std::max(rough, 0.55 + 0.4 * m);
  }
  // Branch scars: rare, larger dark marks ("eyes") with a rough rim.
  const CellSample scar = cellular(subkey(key, 5), u, v, 3, 4, 0.7);
  if (hash01(key, 5, scar.id) < 0.35) {
    const double d = std::sqrt(sq(scar.dx / 0.30) + sq(scar.dy / 0.13));
    const double noise = 0.15 * fbm(subkey(key, 6), u, v, 16, 16, 2);
    const double m = 1.0 - smoothstep(0.75, 1.0, d + noise);
    c = mix(c, glm::dvec3(0.05, 0.045, 0.04), m * 0.95);
    h -= 0.35 * m;
    rough = std::max(rough, 0.55 + 0.4 * m);
  }
  return {c, std::clamp(h, 0.0, 1.0), rough};
}

// Oak: broad, vertically interlaced ridges separated by deep, narrow, dark furrows (the
// zero set of strongly anisotropic noise), the ridges broken by short horizontal fissures.
BarkTexel furrowed_texel(uint64_t key, double u, double v) {
  // Distance (texture units) to the zero set of a noise field, |n| / |∇n|: furrows of
  // even width instead of smudges where the noise lingers near zero.
  auto zero_distance = [&](uint64_t k, int px, int py, int oct, double warp_amp) {
    auto n = [&](double uu, double vv) {
      const double w = fbm(subkey(key, 1), uu, vv, 3, 2, 3);
      return fbm(subkey(key, k), wrap01(uu + warp_amp * w), vv, px, py, oct, 0.45);
    };
    const double e = 1.0 / 2048;
    const double gu = (n(u + e, v) - n(u - e, v)) / (2 * e), gv = (n(u, v + e) - n(u, v - e)) / (2 * e);
    return std::fabs(n(u, v)) / std::max(std::sqrt(gu * gu + gv * gv), 1e-6);
  };
  const double width = 0.028 + 0.018 * fbm(subkey(key, 11), u, v, 4, 4, 2);
  const double d1 = zero_distance(2, 7, 1, 3, 0.04) / width;
  const double d2 = zero_distance(9, 15, 2, 2, 0.03) / (0.4 * width);
  // A flat furrow floor, then the ridge shoulder rises smoothly.
  const double furrow = std::max(1.0 - smoothstep(0.15, 1.0, d1),
                                 0.45 * (1.0 - smoothstep(0.0, 1.0, d2)));
  // Fissures: the zero set of horizontally stretched noise, kept where a mask allows.
  const double fn = fbm(subkey(key, 3), u, v, 4, 20, 2);
  const double mask = smoothstep(0.1, 0.35, fbm(subkey(key, 8), u, v, 6, 8, 2));
  const double fissure = (1.0 - smoothstep(0.0, 0.12, std::fabs(fn))) * mask;
  const double fibres = ridged_fbm(subkey(key, 4), u, v, 40, 3, 3);
  const double grain = fbm(subkey(key, 5), u, v, 16, 16, 4);
  const double ridge = (1.0 - furrow) * (1.0 - 0.75 * fissure);
  double h = 0.05 + 0.7 * std::pow(ridge, 0.7) + 0.15 * (fibres - 0.6) * ridge + 0.06 * grain;
  const double patch = fbm(subkey(key, 10), u, v, 5, 3, 3);
  glm::dvec3 top = mix(glm::dvec3(0.13, 0.11, 0.085), glm::dvec3(0.20, 0.19, 0.17),
                       smoothstep(-0.3, 0.3, patch)) *
                   (1.0 + 0.3 * grain + 0.4 * (fibres - 0.6));
  glm::dvec3 furrow_colour(0.03, 0.024, 0.018);
  glm::dvec3 c = mix(furrow_colour, top, smoothstep(0.05, 0.8, h));
  // Greenish algae and pale lichen on parts of the ridges.
  const double algae = smoothstep(0.2, 0.6, fbm(subkey(key, 6), u, v, 2, 3, 4));
  c = mix(c, glm::dvec3(0.07, 0.09, 0.035), 0.5 * algae * ridge);
  const double lichen = smoothstep(0.35, 0.5, fbm(subkey(key, 7), u, v, 6, 6, 3));
  c = mix(c, glm::dvec3(0.30, 0.31, 0.26), 0.6 * lichen * ridge);
  return {c, std::clamp(h, 0.0, 1.0), 0.80 + 0.15 * (1.0 - ridge)};
}

// Pine: large, vertically elongated, irregular plates separated by dark cracks; each plate
// shows exfoliating layers (terraces of noise), orange-red where freshly flaked and
// grey-brown where weathered.
BarkTexel plated_texel(uint64_t key, double u, double v) {
  const double wu = u + 0.05 * fbm(subkey(key, 1), u, v, 3, 3, 3);
  const double wv = v + 0.05 * fbm(subkey(key, 2), u, v, 3, 3, 3);
  const CellSample cell = cellular(subkey(key, 3), wrap01(wu), wrap01(wv), 6, 3, 0.9);
  const double edge_noise = 0.04 * fbm(subkey(key, 8), u, v, 24, 24, 2);
  const double plate = smoothstep(0.015, 0.07, cell.f2 - cell.f1 + edge_noise);
  // Exfoliating layers: terraces of noise; a thin dark line at each step.
  const double layer_field = 3.5 * (fbm(subkey(key, 4), u, v, 6, 4, 4) + 1.0) +
                             1.3 * hash01(key, 3, cell.id);
  const double level = std::floor(layer_field);
  const double frac = layer_field - level;
  const double step_line = 1.0 - smoothstep(0.0, 0.12, frac);
  const double level_tone = hash01(key, 4, static_cast<uint64_t>(level + 100) ^ cell.id);
  const double layers = fbm(subkey(key, 5), u, v, 8, 12, 4);
  const double tone = hash01(key, 3, cell.id);
  glm::dvec3 fresh = mix(glm::dvec3(0.32, 0.11, 0.05), glm::dvec3(0.46, 0.21, 0.09), tone);
  glm::dvec3 weathered(0.21, 0.16, 0.13);
  glm::dvec3 plate_colour = mix(fresh, weathered, 0.8 * smoothstep(0.45, 0.85, level_tone));
  plate_colour *= (1.0 + 0.2 * layers) * (1.0 - 0.5 * step_line);
  glm::dvec3 crack(0.025, 0.015, 0.010);
  glm::dvec3 c = mix(crack, plate_colour, plate);
  double h = 0.05 + plate * (0.55 + 0.08 * (level - 3.5) * 0.5 + 0.06 * frac + 0.05 * layers);
  return {c, std::clamp(h, 0.0, 1.0), 0.75 + 0.2 * (1.0 - plate)};
}

// Generic: brown bark with fibrous vertical streaks and shallow grooves.
BarkTexel generic_texel(uint64_t key, double u, double v) {
  const double streaks = fbm(subkey(key, 1), u, v, 24, 2, 4);
  const double grooves = ridged_fbm(subkey(key, 2), u, v, 12, 2, 3);
  const double blotch = fbm(subkey(key, 3), u, v, 3, 3, 4);
  double h = 0.5 + 0.3 * streaks + 0.3 * (grooves - 0.6);
  glm::dvec3 c = glm::dvec3(0.16, 0.11, 0.07) * (1.0 + 0.5 * streaks + 0.2 * blotch);
  c = mix(glm::dvec3(0.03, 0.022, 0.015), c, smoothstep(0.2, 0.6, h));
  return {c, std::clamp(h, 0.0, 1.0), 0.85};
}

}  // namespace

MaterialMaps make_bark(const BarkOptions& o, uint64_t key) {
  SYLVA_CHECK(o.width >= 8 && o.height >= 8);
  MaterialMaps m;
  m.tileable = true;
  m.albedo = Image(o.width, o.height, 3);
  m.height = Image(o.width, o.height, 1);
  m.roughness = Image(o.width, o.height, 1);
  const uint64_t style_key = derive_key(key, {static_cast<uint64_t>(o.style)});
  parallel_rows(o.height, [&](int y) {
    const double v = (y + 0.5) / o.height + o.offset_v;
    for (int x = 0; x < o.width; ++x) {
      const double u = (x + 0.5) / o.width + o.offset_u;
      BarkTexel t;
      switch (o.style) {
        case BarkStyle::kSmooth: t = smooth_texel(style_key, u, v); break;
        case BarkStyle::kFurrowed: t = furrowed_texel(style_key, u, v); break;
        case BarkStyle::kPlated: t = plated_texel(style_key, u, v); break;
        default: t = generic_texel(style_key, u, v); break;
      }
      set_rgb(m.albedo, x, y, clamp01(t.colour * o.tint));
      m.height.at(x, y, 0) = static_cast<float>(t.height);
      m.roughness.at(x, y, 0) = static_cast<float>(std::clamp(t.roughness, 0.0, 1.0));
    }
  });
  m.normal = normal_from_height(m.height, o.normal_strength * o.width / 64.0, /*wrap=*/true);
  return m;
}

MaterialMaps make_twig(const SurfaceOptions& o, uint64_t key) {
  BarkOptions b;
  b.style = BarkStyle::kGeneric;
  b.width = o.width, b.height = o.height;
  b.tint = glm::dvec3(1.15, 1.1, 1.05);
  b.normal_strength = 4.0;
  b.offset_u = o.offset_u, b.offset_v = o.offset_v;
  return make_bark(b, key);
}

}  // namespace sylva::materials
