// Contact sheet of the procedural materials and skies, for the README and for looking at
// the outputs:  materials_gallery OUT.png [HDRI_DIR MARKER_DIR]   or   materials_gallery --set DIR
// (--set writes the whole material set of aspen, oak, pine and poplar with materials.json).
// With HDRI_DIR, every *.exr there is also written to MARKER_DIR/<name>_sun.png, tone-mapped
// with a red ring around the estimated sun.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "pipeline/materials/material_set.h"
#include "pipeline/materials/sky.h"
#include "pipeline/materials/textures.h"

using namespace sylva::materials;
namespace fs = std::filesystem;

namespace {

// Box-filtered resize to (w, h) (any ratio; samples the covered source texels).
Image resize(const Image& src, int w, int h) {
  Image dst(w, h, src.channels);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int x0 = x * src.width / w, x1 = std::max(x0 + 1, (x + 1) * src.width / w);
      const int y0 = y * src.height / h, y1 = std::max(y0 + 1, (y + 1) * src.height / h);
      for (int c = 0; c < src.channels; ++c) {
        double s = 0;
        for (int yy = y0; yy < y1; ++yy)
          for (int xx = x0; xx < x1; ++xx) s += src.at(xx, yy, c);
        dst.at(x, y, c) = static_cast<float>(s / ((x1 - x0) * (y1 - y0)));
      }
    }
  return dst;
}

// Tiles `src` n × n times (shows that it wraps).
Image tile(const Image& src, int n) {
  Image dst(src.width * n, src.height * n, src.channels);
  for (int y = 0; y < dst.height; ++y)
    for (int x = 0; x < dst.width; ++x)
      for (int c = 0; c < src.channels; ++c) dst.at(x, y, c) = src.at(x % src.width, y % src.height, c);
  return dst;
}

// Copies linear RGB(A) `src` into the RGB sheet at (x0, y0), over a grey background.
void blit(Image& sheet, const Image& src, int x0, int y0, bool linear_data = false) {
  for (int y = 0; y < src.height; ++y)
    for (int x = 0; x < src.width; ++x) {
      const float a = src.channels == 4 ? src.at(x, y, 3) : 1.0f;
      for (int c = 0; c < 3; ++c) {
        float v = src.at(x, y, src.channels == 1 ? 0 : c);
        if (linear_data) v = srgb_decode(v);  // show data maps as stored
        float& d = sheet.at(x0 + x, y0 + y, c);
        d = d * (1 - a) + v * a;
      }
    }
}

Image tonemap(const Image& hdr, double exposure) {
  Image out(hdr.width, hdr.height, 3);
  for (size_t i = 0; i < hdr.data.size() && i / 3 < out.data.size() / 3; ++i) {
    const size_t p = i / static_cast<size_t>(hdr.channels), c = i % static_cast<size_t>(hdr.channels);
    if (c < 3) out.data[p * 3 + c] = static_cast<float>(1.0 - std::exp(-exposure * hdr.data[i]));
  }
  return out;
}

void ring(Image& img, int cx, int cy, int r) {
  for (int a = 0; a < 720; ++a) {
    const double t = a * 3.14159265358979 / 360.0;
    for (int w = 0; w < 2; ++w) {
      const int x = ((cx + static_cast<int>(std::lround((r + w) * std::cos(t)))) % img.width + img.width) % img.width;
      const int y = cy + static_cast<int>(std::lround((r + w) * std::sin(t)));
      if (y < 0 || y >= img.height) continue;
      img.at(x, y, 0) = 1, img.at(x, y, 1) = 0, img.at(x, y, 2) = 0;
    }
  }
}

Image sky_preview(const Image& env, double exposure, int w, int h) {
  const SunEstimate e = estimate_sun(env);
  Image small = tonemap(resize(env, w, h), exposure);
  ring(small, e.pixel_x * w / env.width, e.pixel_y * h / env.height, std::max(3, h / 20));
  return small;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--set") {
    // The full material set of the default species, as the pipeline would write it.
    sylva::MaterialParams p;
    for (const char* s : {"aspen", "oak", "pine", "poplar"}) {
      sylva::MaterialSpeciesParams sp;
      sp.name = s;
      p.species.push_back(sp);
    }
    const MaterialSet set = generate_material_set(p, 1, argv[2]);
    std::printf("wrote %zu materials to %s\n", set.materials.size(), argv[2]);
    return 0;
  }
  if (argc != 2 && argc != 4) {
    std::fprintf(stderr, "usage: materials_gallery OUT.png [HDRI_DIR MARKER_DIR] | --set DIR\n");
    return 2;
  }
  const uint64_t seed = 1;
  const int C = 120;  // cell size
  Image sheet(8 * C, 3 * C, 3, 0.25f);
  // Row 1: bark styles (2×2 tiles), twig, rock, terrain, grass.
  int x = 0;
  for (BarkStyle s : {BarkStyle::kSmooth, BarkStyle::kFurrowed, BarkStyle::kPlated, BarkStyle::kGeneric}) {
    BarkOptions o;
    o.style = s;
    o.width = o.height = 256;
    const MaterialMaps m = make_bark(o, material_key(seed, std::string("bark_") + std::string(to_string(s))));
    blit(sheet, resize(tile(m.albedo, 2), C, C), x, 0);
    x += C;
  }
  blit(sheet, resize(tile(make_rock({256, 256}, material_key(seed, "rock")).albedo, 2), C, C), x, 0);
  x += C;
  blit(sheet, resize(tile(make_terrain({256, 256}, material_key(seed, "terrain")).albedo, 2), C, C), x, 0);
  x += C;
  blit(sheet, resize(make_grass_card({256, 256, 1}, material_key(seed, "grass")).albedo, C, C), x, 0);
  x += C;
  blit(sheet, resize(make_fern_card({256, 256, 1}, material_key(seed, "fern1")).albedo, C, C), x, 0);
  // Row 2: leaves (albedo), the oak leaf's translucency, thickness and HL2 maps, fern 2.
  x = 0;
  const int L = C / 2;
  LeafOptions lobed;
  for (LeafShape s : {LeafShape::kOvate, LeafShape::kElliptic, LeafShape::kLanceolate, LeafShape::kLobed,
                      LeafShape::kNeedle}) {
    LeafOptions o;
    o.shape = s;
    o.width = 128, o.height = 256;
    if (s == LeafShape::kLobed) lobed = o;
    const MaterialMaps m = make_leaf(o, material_key(seed, std::string("leaf_") + std::string(to_string(s))));
    blit(sheet, resize(m.albedo, L, C), x, C);
    x += L;
  }
  {
    LeafOptions o = lobed;
    o.base_colour = {0.22, 0.095, 0.035};
    o.vein_colour = {0.30, 0.17, 0.07};
    o.colour_variation = 0.35;
    o.spots = 0.45;
    blit(sheet, resize(make_leaf(o, material_key(seed, "fallen_leaf")).albedo, L, C), x, C);
    x += L;
  }
  const MaterialMaps oak = make_leaf(lobed, material_key(seed, "leaf_lobed"));
  blit(sheet, resize(oak.translucency, L, C), x, C), x += L;
  blit(sheet, resize(oak.thickness, L, C), x, C, true), x += L;
  blit(sheet, resize(oak.hl2, L, C), x, C, true), x += L;
  blit(sheet, resize(oak.normal, L, C), x, C, true), x += L;
  blit(sheet, resize(make_bark({BarkStyle::kFurrowed, 256, 256, {1, 1, 1}, 6.0},
                               material_key(seed, "bark_furrowed")).normal, C, C), x, C, true);
  x += C;
  blit(sheet, resize(make_fern_card({256, 256, 2}, material_key(seed, "fern2")).albedo, C, C), x, C);
  x += C;
  // The oak leaf back-lit through its HL2 maps (light behind the leaf, towards the tip and
  // to the right): τ = Σ hl_i · max(0, l·H_i), colour = translucency × τ; and front-lit.
  {
    const double l[3] = {0.35, 0.3, -0.89};
    Image back(oak.hl2.width, oak.hl2.height, 4), front(oak.hl2.width, oak.hl2.height, 4);
    for (int y = 0; y < back.height; ++y)
      for (int xx = 0; xx < back.width; ++xx) {
        double tau = 0;
        for (int i = 0; i < 3; ++i)
          tau += oak.hl2.at(xx, y, i) *
                 std::max(0.0, l[0] * kHl2Basis[i][0] + l[1] * kHl2Basis[i][1] + l[2] * kHl2Basis[i][2]);
        const float* n = oak.normal.px(xx, y);
        const double ndl = std::max(0.0, (2 * n[0] - 1) * 0.3 + (2 * n[1] - 1) * 0.3 + (2 * n[2] - 1) * 0.9);
        for (int c = 0; c < 3; ++c) {
          back.at(xx, y, c) = static_cast<float>(2.0 * tau * oak.translucency.at(xx, y, c));
          front.at(xx, y, c) = static_cast<float>(1.6 * ndl * oak.albedo.at(xx, y, c));
        }
        back.at(xx, y, 3) = front.at(xx, y, 3) = oak.albedo.at(xx, y, 3);
      }
    blit(sheet, resize(front, L, C), x, C);
    blit(sheet, resize(back, L, C), x + L, C);
  }
  // Rows 3–4: Preetham skies at 07:00, 10:00, 13:00, 18:30 (48° N, day 172), 2:1 each.
  x = 0;
  for (double hour : {7.0, 10.0, 13.0, 18.5}) {
    PreethamOptions o;
    o.width = 512, o.height = 256;
    o.sun_direction = solar_position(hour, 48.0, 172).direction;
    const PreethamSky sky = make_preetham_sky(o);
    blit(sheet, sky_preview(sky.environment, 1.0, 2 * C, C), x, 2 * C);
    x += 2 * C;
  }
  write_png(sheet, argv[1], Encoding::kSrgb);
  std::printf("wrote %s (%dx%d)\n", argv[1], sheet.width, sheet.height);
  if (argc == 4) {
    for (const auto& entry : fs::directory_iterator(argv[2])) {
      if (entry.path().extension() != ".exr") continue;
      const Image hdri = read_image(entry.path());
      const SunEstimate e = estimate_sun(hdri);
      Image view = tonemap(resize(hdri, 512, 256), 1.0);
      ring(view, e.pixel_x * 512 / hdri.width, e.pixel_y * 256 / hdri.height, 8);
      const fs::path out = fs::path(argv[3]) / (entry.path().stem().string() + "_sun.png");
      write_png(view, out, Encoding::kSrgb);
      std::printf("%s: sun azimuth %.2f° elevation %.2f° (pixel %d, %d of %dx%d) -> %s\n",
                  entry.path().filename().string().c_str(), e.azimuth_deg, e.elevation_deg,
                  e.pixel_x, e.pixel_y, hdri.width, hdri.height, out.string().c_str());
    }
  }
  return 0;
}
