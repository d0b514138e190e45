// Procedural leaves: outline as alpha, veins, colour variation, thickness, translucency and
// the Half-Life 2 (HL2) translucency basis maps.
//
// Translucency follows Habel, Kusternig & Wimmer 2007, "Physically Based Real-Time
// Translucency for Leaves" (EGSR 2007). Habel et al. model the leaf as a slab whose local
// thickness is given by a thickness map; light entering the back face is attenuated on its
// way through the lamina and spread by multiple scattering, which they write as an image
// convolution of the transmitted irradiance with a diffusion profile (derived from the
// multipole model) in texture space, evaluated for the three HL2 directions and stored as
// three "half-life" coefficients per texel; at run time the shader only needs
// τ = Σ hl_i · (l_TS · H_i).
//
// What we implement (hl2_from_thickness), per basis direction H_i:
//   1. Attenuation along the path. A ray that leaves the front surface at texel p travelled
//      inside the leaf along −H_i, so it entered laterally displaced by H_i,xy · (d / |H_i,z|)
//      for local thickness d. We march `march_steps` samples of the thickness field along
//      that lateral footprint and take the mean thickness t̄ (so a vein next to p shadows the
//      texels it lies in front of in that direction), then Beer–Lambert:
//      T_i = exp(−κ · t̄ / |H_i,z|), κ = extinction of the thickest part at normal incidence.
//   2. Diffusion. The transmitted light is convolved with a Gaussian of σ = diffusion_px
//      texels — a normalised (coverage-weighted) convolution, so the background does not
//      darken the margin. A Gaussian is the usual fit of the dipole/multipole profile at the
//      millimetre scale of a texel, and keeps the computation separable and fast.
// Why not the full multipole: for a 256×512 texture of a ~10 cm leaf a texel is ~0.3 mm,
// about the mean free path in leaf tissue, so the profile spans only a few texels and its
// exact shape is not visible; the thickness-driven attenuation (veins darker, thin blade
// brighter, directional offsets at veins) is what the HL2 maps must carry. The paper's
// √(3/(2π)) normalisation is left to the shader (the reference omits it, §7.7).

#include <algorithm>
#include <cmath>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"
#include "pipeline/materials/noise.h"
#include "pipeline/materials/texture_util.h"
#include "pipeline/materials/textures.h"

namespace sylva::materials {

LeafShape parse_leaf_shape(std::string_view name) {
  if (name == "ovate") return LeafShape::kOvate;
  if (name == "elliptic") return LeafShape::kElliptic;
  if (name == "lanceolate") return LeafShape::kLanceolate;
  if (name == "lobed") return LeafShape::kLobed;
  if (name == "needle") return LeafShape::kNeedle;
  throw InputError(SourceLoc{}, "unknown leaf shape '" + std::string(name) +
                                    "' (expected ovate, elliptic, lanceolate, lobed or needle)");
}

std::string_view to_string(LeafShape s) {
  switch (s) {
    case LeafShape::kOvate: return "ovate";
    case LeafShape::kElliptic: return "elliptic";
    case LeafShape::kLanceolate: return "lanceolate";
    case LeafShape::kLobed: return "lobed";
    case LeafShape::kNeedle: return "needle";
  }
  return "elliptic";
}

namespace {

// t^a (1 − t)^b normalised to a maximum of 1 (at t = a / (a + b)).
double beta_profile(double t, double a, double b) {
  if (t <= 0 || t >= 1) return 0;
  const double tm = a / (a + b);
  return std::pow(t / tm, a) * std::pow((1 - t) / (1 - tm), b);
}

}  // namespace

double leaf_half_width(LeafShape shape, double t) {
  if (t <= 0 || t >= 1) return 0;
  switch (shape) {
    case LeafShape::kOvate: return 0.47 * beta_profile(t, 0.45, 0.85);
    case LeafShape::kElliptic: return 0.44 * beta_profile(t, 0.75, 0.75);
    case LeafShape::kLanceolate: return 0.40 * beta_profile(t, 0.6, 1.3);
    case LeafShape::kLobed: {
      // Oak: obovate with 4–5 rounded lobes per side and deep sinuses, small basal auricles.
      const double base = beta_profile(t, 0.9, 0.6);
      const double lobes = 0.55 + 0.45 * std::pow(std::fabs(std::sin(3.14159265 * (4.5 * t + 0.1))), 0.55);
      return 0.48 * base * lobes;
    }
    case LeafShape::kNeedle: {
      const double tip = t > 0.8 ? std::sqrt((1 - t) / 0.2) : 1.0;
      const double base = t < 0.04 ? std::sqrt(t / 0.04) : 1.0;
      return 0.32 * tip * base;
    }
  }
  return 0;
}

Image hl2_from_thickness(const Image& thickness, const Image& coverage, const Hl2Options& o) {
  SYLVA_CHECK_EQ(thickness.channels, 1);
  SYLVA_CHECK_EQ(coverage.channels, 1);
  SYLVA_CHECK(thickness.width == coverage.width && thickness.height == coverage.height);
  const int W = thickness.width, H = thickness.height;
  // Transmittance times coverage (channels 0–2) and coverage (3), for the normalised blur.
  Image t(W, H, 4);
  const int steps = std::max(1, o.march_steps);
  auto sample = [&](double fx, double fy) {  // bilinear, clamped, zero outside the image
    if (fx < -0.5 || fy < -0.5 || fx > W - 0.5 || fy > H - 0.5) return 0.0;
    const double x0 = std::floor(fx), y0 = std::floor(fy);
    const double ax = fx - x0, ay = fy - y0;
    const int ix = static_cast<int>(x0), iy = static_cast<int>(y0);
    auto g = [&](int x, int y) { return static_cast<double>(thickness.clamped(x, y, 0)); };
    return mix(mix(g(ix, iy), g(ix + 1, iy), ax), mix(g(ix, iy + 1), g(ix + 1, iy + 1), ax), ay);
  };
  parallel_rows(H, [&](int y) {
    for (int x = 0; x < W; ++x) {
      const double a = coverage.at(x, y, 0);
      float* p = t.px(x, y);
      for (int i = 0; i < 3; ++i) {
        const double* h = kHl2Basis[i];
        const double hz = std::fabs(h[2]);
        // Lateral footprint of the refracted path, in texels; image y grows downwards, B up.
        const double d0 = thickness.at(x, y, 0) * o.thickness_px / hz;
        double sum = 0;
        for (int k = 0; k < steps; ++k) {
          const double s = (k + 0.5) / steps * d0;
          sum += sample(x + h[0] * s, y - h[1] * s);
        }
        const double tbar = sum / steps;
        p[i] = static_cast<float>(a * std::exp(-o.extinction * tbar / hz));
      }
      p[3] = static_cast<float>(a);
    }
  });
  Image blurred = gaussian_blur(t, o.diffusion_px, /*wrap=*/false);
  Image out(W, H, 3);
  parallel_rows(H, [&](int y) {
    for (int x = 0; x < W; ++x) {
      const float* b = blurred.px(x, y);
      for (int i = 0; i < 3; ++i)
        out.at(x, y, i) = b[3] > 1e-6f ? std::clamp(b[i] / b[3], 0.0f, 1.0f) : 0.0f;
    }
  });
  return out;
}

namespace {

struct LeafTexel {
  double alpha = 0, thickness = 0, height = 0.5, roughness = 0.5, vein = 0;
  glm::dvec3 colour{0};
};

LeafTexel leaf_texel(const LeafOptions& o, uint64_t key, int x, int y) {
  const double W = o.width, H = o.height;
  const double u = (x + 0.5) / W, v = (y + 0.5) / H;
  const double along = 1.0 - v, z = u - 0.5, az = std::fabs(z);
  const bool needle = o.shape == LeafShape::kNeedle;
  const double petiole = needle ? 0.0 : o.petiole;
  const double tip = 0.985;
  const double t = (along - petiole) / (tip - petiole);
  const double hw = leaf_half_width(o.shape, t);
  LeafTexel r;
  // Coverage: blade (anti-aliased over one texel) and the stalk.
  const double blade = std::clamp((hw - az) * W + 0.5, 0.0, 1.0);
  const double stalk_w = 2.2 * W / 256.0;
  const double stalk = along > 0.005 && along < petiole + 0.02
                           ? std::clamp(stalk_w - az * W + 0.5, 0.0, 1.0) : 0.0;
  r.alpha = std::max(blade, stalk);
  if (r.alpha <= 0) return r;
  const double q = hw > 1e-9 ? std::min(az / hw, 1.0) : 1.0;  // 0 midrib .. 1 margin
  // Veins: midrib, secondary veins curving towards the tip (alternate on the two sides), a
  // faint tertiary network from cellular noise.
  const double midrib_px = (needle ? 1.2 : 2.6 - 1.8 * std::clamp(t, 0.0, 1.0)) * W / 256.0;
  const double midrib = 1.0 - smoothstep(midrib_px * 0.5, midrib_px + 0.8, az * W);
  double secondary = 0;
  if (!needle && t > 0 && t < 1) {
    const int n = std::max(1, o.vein_pairs);
    const double curve = 0.28 * std::pow(q, 0.8) * (hw / 0.45);
    const double side = z < 0 ? 0.5 : 0.0;
    const double s = (t - curve) * n + side;
    const double k = std::round(s);
    if (k >= 1 && k <= n) {
      const double d_px = std::fabs(s - k) / n * (tip - petiole) * H * 0.8;
      const double width_px = (1.3 - 0.7 * q) * W / 256.0;
      secondary = (1.0 - smoothstep(width_px * 0.4, width_px + 0.7, d_px)) *
                  (1.0 - smoothstep(0.75, 0.98, q));
    }
  }
  const CellSample net = cellular(subkey(key, 11), u, v, 22, 40, 0.9);
  const double tertiary = needle ? 0.0 : 0.35 * (1.0 - smoothstep(0.0, 0.06, net.f2 - net.f1));
  const double vein = std::max({midrib, secondary, tertiary});
  const double vein_main = std::max(midrib, secondary);
  r.vein = vein;
  // Colour: mottled blade, lighter veins, slightly darker towards the margin.
  const double mottle = fbm(subkey(key, 12), u, v, 4, 8, 4);
  const double hue = fbm(subkey(key, 13), u, v, 2, 3, 3);
  glm::dvec3 c = o.base_colour * (1.0 + o.colour_variation * mottle);
  c = mix(c, glm::dvec3(o.base_colour.x * 1.6, o.base_colour.y * 1.15, o.base_colour.z * 0.6),
          o.colour_variation * 1.5 * smoothstep(0.0, 0.6, hue));
  c *= 1.0 - 0.15 * smoothstep(0.7, 1.0, q);
  if (needle) c = mix(c, c * glm::dvec3(1.3, 1.35, 1.5), 0.5 * midrib);
  c = mix(c, o.vein_colour, 0.8 * vein);
  if (o.spots > 0) {
    const CellSample sp = cellular(subkey(key, 14), u, v, 6, 12, 0.9);
    if (hash01(key, 14, sp.id) < o.spots) {
      const double rad = 0.15 + 0.25 * hash01(key, 15, sp.id);
      const double m = 1.0 - smoothstep(rad * 0.6, rad, sp.f1);
      c = mix(c, c * glm::dvec3(0.35, 0.25, 0.15), m);
    }
  }
  if (stalk > blade) c = o.vein_colour * 0.9;
  r.colour = c;
  // Thickness (1 = midrib), height (front surface: veins sunken, blade slightly domed).
  const double lamina = 0.42 + 0.04 * mottle;
  r.thickness = r.alpha * std::max({lamina, 0.42 + 0.30 * secondary, 0.42 + 0.12 * tertiary,
                                    midrib, stalk > blade ? 1.0 : 0.0});
  r.height = 0.55 + 0.12 * (1.0 - q * q) - 0.25 * vein_main - 0.08 * tertiary + 0.03 * mottle;
  r.roughness = 0.45 + 0.15 * vein;
  return r;
}

}  // namespace

MaterialMaps make_leaf(const LeafOptions& o, uint64_t key) {
  SYLVA_CHECK(o.width >= 8 && o.height >= 8);
  MaterialMaps m;
  m.albedo = Image(o.width, o.height, 4);
  m.translucency = Image(o.width, o.height, 3);
  m.thickness = Image(o.width, o.height, 1);
  m.height = Image(o.width, o.height, 1);
  m.roughness = Image(o.width, o.height, 1);
  Image coverage(o.width, o.height, 1);
  const uint64_t k = derive_key(key, {static_cast<uint64_t>(o.shape), 100});
  parallel_rows(o.height, [&](int y) {
    for (int x = 0; x < o.width; ++x) {
      const LeafTexel t = leaf_texel(o, k, x, y);
      // Colour of transparent texels: the nearest leaf colour is unknown here, so use the base
      // colour (keeps mip-mapped edges from fringing towards black).
      const glm::dvec3 c = t.alpha > 0 ? t.colour : o.base_colour;
      float* a = m.albedo.px(x, y);
      a[0] = static_cast<float>(std::clamp(c.x, 0.0, 1.0));
      a[1] = static_cast<float>(std::clamp(c.y, 0.0, 1.0));
      a[2] = static_cast<float>(std::clamp(c.z, 0.0, 1.0));
      a[3] = static_cast<float>(t.alpha);
      // Transmitted light is yellow-green and brighter than the reflected colour (chlorophyll
      // absorbs red and blue); veins transmit a little more yellow.
      glm::dvec3 tr = c * glm::dvec3(1.5, 1.9, 0.8) * o.translucency_gain;
      tr = mix(tr, tr * glm::dvec3(1.2, 1.05, 0.7), t.vein);
      set_rgb(m.translucency, x, y, clamp01(tr));
      m.thickness.at(x, y, 0) = static_cast<float>(std::clamp(t.thickness, 0.0, 1.0));
      m.height.at(x, y, 0) = static_cast<float>(std::clamp(t.height, 0.0, 1.0));
      m.roughness.at(x, y, 0) = static_cast<float>(t.roughness);
      coverage.at(x, y, 0) = static_cast<float>(t.alpha);
    }
  });
  m.normal = normal_from_height(m.height, o.normal_strength * o.width / 64.0, /*wrap=*/false);
  m.hl2 = hl2_from_thickness(m.thickness, coverage, Hl2Options{});
  return m;
}

}  // namespace sylva::materials
