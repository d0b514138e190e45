// Billboard cards (grass, ferns) and tileable ground surfaces (forest floor, rock).
//
// Cards are drawn from tapered capsules (line segments with a radius interpolated along
// them): a blade of grass is a bent chain of capsules, a fern frond a curved rachis with
// pinnae (variant 2: pinnae divided into pinnules). Shapes come from counter-based streams
// keyed by (material key, item index), and rows are rasterised in parallel, each texel
// compositing every capsule that covers it in list order, so the result is identical for any
// thread count. Ground surfaces scatter litter on a periodic jittered grid (each texel looks
// at the 3×3 neighbouring cells with wrap-around), so they tile.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"
#include "pipeline/materials/noise.h"
#include "pipeline/materials/texture_util.h"
#include "pipeline/materials/textures.h"

namespace sylva::materials {

namespace {

constexpr double kPi = std::numbers::pi;

struct Capsule {
  glm::dvec2 a, b;          // texel coordinates (x right, y down)
  double ra, rb;            // radii at a and b, texels
  glm::dvec3 ca, cb;        // linear colours at a and b
  double ha = 0.6, hb = 0.6;  // height of the centre line at a and b
  // bounding box
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
};

class CapsuleCanvas {
 public:
  void add(Capsule c) {
    const double r = std::max(c.ra, c.rb) + 1.0;
    c.x0 = std::min(c.a.x, c.b.x) - r, c.x1 = std::max(c.a.x, c.b.x) + r;
    c.y0 = std::min(c.a.y, c.b.y) - r, c.y1 = std::max(c.a.y, c.b.y) + r;
    caps_.push_back(c);
  }
  // A chain through points p[i] with radii r[i] and colours c[i].
  void chain(const std::vector<glm::dvec2>& p, const std::vector<double>& r,
             const std::vector<glm::dvec3>& c, const std::vector<double>& h) {
    for (size_t i = 0; i + 1 < p.size(); ++i)
      add({p[i], p[i + 1], r[i], r[i + 1], c[i], c[i + 1], h[i], h[i + 1]});
  }

  MaterialMaps render(int W, int H, double roughness) const {
    MaterialMaps m;
    m.albedo = Image(W, H, 4);
    m.height = Image(W, H, 1);
    m.roughness = Image(W, H, 1, static_cast<float>(roughness));
    parallel_rows(H, [&](int y) {
      const double py = y + 0.5;
      std::vector<double> rgb(static_cast<size_t>(W) * 3, 0.0), alpha(static_cast<size_t>(W), 0.0),
          height(static_cast<size_t>(W), 0.0);
      for (const Capsule& c : caps_) {
        if (py < c.y0 || py > c.y1) continue;
        const glm::dvec2 ab = c.b - c.a;
        const double len2 = std::max(glm::dot(ab, ab), 1e-12);
        const int xa = std::max(0, static_cast<int>(std::floor(c.x0)));
        const int xb = std::min(W - 1, static_cast<int>(std::ceil(c.x1)));
        for (int x = xa; x <= xb; ++x) {
          const glm::dvec2 p(x + 0.5, py);
          const double t = std::clamp(glm::dot(p - c.a, ab) / len2, 0.0, 1.0);
          const double d = glm::length(p - (c.a + t * ab));
          const double r = mix(c.ra, c.rb, t);
          const double cov = std::clamp(r - d + 0.5, 0.0, 1.0);
          if (cov <= 0) continue;
          const double across = std::min(d / std::max(r, 0.5), 1.0);
          const glm::dvec3 col = mix(c.ca, c.cb, t) * (1.0 - 0.3 * across * across);
          const double hgt = mix(c.ha, c.hb, t) * std::sqrt(std::max(0.0, 1.0 - across * across));
          const size_t i = static_cast<size_t>(x);
          for (int k = 0; k < 3; ++k)
            rgb[i * 3 + k] = rgb[i * 3 + k] * (1 - cov) + col[k] * cov;
          alpha[i] = alpha[i] + cov * (1 - alpha[i]);
          height[i] = height[i] * (1 - cov) + hgt * cov;
        }
      }
      for (int x = 0; x < W; ++x) {
        const size_t i = static_cast<size_t>(x);
        float* p = m.albedo.px(x, y);
        // Colour is premultiplied by coverage while compositing; un-premultiply.
        const double a = alpha[i];
        for (int k = 0; k < 3; ++k)
          p[k] = static_cast<float>(a > 1e-6 ? std::clamp(rgb[i * 3 + k] / a, 0.0, 1.0) : 0.0);
        p[3] = static_cast<float>(a);
        m.height.at(x, y, 0) = static_cast<float>(a > 1e-6 ? height[i] / a : 0.0);
      }
    });
    return m;
  }

 private:
  std::vector<Capsule> caps_;
};

glm::dvec2 rotate(glm::dvec2 v, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return {c * v.x - s * v.y, s * v.x + c * v.y};
}

// Fills transparent texels' colour with the mean opaque colour (no dark fringes in mips).
void fill_transparent(Image& albedo) {
  double sum[3] = {0, 0, 0}, w = 0;
  for (int y = 0; y < albedo.height; ++y)
    for (int x = 0; x < albedo.width; ++x) {
      const float* p = albedo.px(x, y);
      for (int k = 0; k < 3; ++k) sum[k] += p[k] * p[3];
      w += p[3];
    }
  if (w <= 0) return;
  for (int y = 0; y < albedo.height; ++y)
    for (int x = 0; x < albedo.width; ++x) {
      float* p = albedo.px(x, y);
      if (p[3] <= 0)
        for (int k = 0; k < 3; ++k) p[k] = static_cast<float>(sum[k] / w);
    }
}

void finish_card(MaterialMaps& m, double strength) {
  m.normal = normal_from_height(m.height, strength * m.height.width / 64.0, /*wrap=*/false);
  fill_transparent(m.albedo);
}

}  // namespace

MaterialMaps make_grass_card(const CardOptions& o, uint64_t key) {
  SYLVA_CHECK(o.width >= 8 && o.height >= 8);
  const double W = o.width, H = o.height, s = W / 512.0;
  CapsuleCanvas canvas;
  const int blades = 90;
  for (int b = 0; b < blades; ++b) {
    RandomStream r(derive_key(key, {1, static_cast<uint64_t>(b)}));
    const double root = W * r.uniform(0.12, 0.88);
    const double height = H * r.uniform(0.4, 0.97) * (1.0 - 0.5 * std::fabs(root / W - 0.5));
    const double lean = r.uniform(-0.45, 0.45) + 0.6 * (root / W - 0.5);
    const double bend = r.uniform(-0.5, 0.5) + 0.8 * lean;
    const double width = s * r.uniform(3.0, 6.5);
    const bool dry = r.next_double() < 0.15;
    const glm::dvec3 base = dry ? glm::dvec3(0.10, 0.08, 0.02) : glm::dvec3(0.02, 0.06, 0.01);
    glm::dvec3 tipc = dry ? glm::dvec3(0.36, 0.30, 0.10) : glm::dvec3(0.10, 0.22, 0.03);
    tipc *= r.uniform(0.75, 1.25);
    const int n = 12;
    std::vector<glm::dvec2> p;
    std::vector<double> rad, hgt;
    std::vector<glm::dvec3> col;
    glm::dvec2 pos(root, H + 2.0);
    for (int i = 0; i <= n; ++i) {
      const double f = static_cast<double>(i) / n;
      p.push_back(pos);
      rad.push_back(width * 0.5 * (1.0 - f) + 0.3 * s);
      col.push_back(mix(base, tipc, std::pow(f, 0.6)));
      hgt.push_back(0.6);
      const double angle = lean + bend * f * f;  // from vertical, radians
      pos += (height / n) * glm::dvec2(std::sin(angle), -std::cos(angle));
    }
    canvas.chain(p, rad, col, hgt);
  }
  MaterialMaps m = canvas.render(o.width, o.height, 0.7);
  finish_card(m, 2.0);
  return m;
}

MaterialMaps make_fern_card(const CardOptions& o, uint64_t key) {
  SYLVA_CHECK(o.width >= 8 && o.height >= 8);
  SYLVA_CHECK(o.variant == 1 || o.variant == 2);
  const double W = o.width, H = o.height, s = W / 512.0;
  const bool divided = o.variant == 2;
  CapsuleCanvas canvas;
  const int fronds = divided ? 4 : 5;
  const glm::dvec3 rachis_colour(0.06, 0.09, 0.02);
  for (int f = 0; f < fronds; ++f) {
    RandomStream r(derive_key(key, {2, static_cast<uint64_t>(o.variant), static_cast<uint64_t>(f)}));
    const double spread = divided ? 0.9 : 1.1;
    const double angle0 = spread * ((f + 0.5) / fronds - 0.5) * 2.0 * 0.75 + r.uniform(-0.1, 0.1);
    const double length = H * r.uniform(0.62, 0.85) * (1.0 - 0.25 * std::fabs(angle0));
    const double arch = (angle0 >= 0 ? 1 : -1) * r.uniform(0.5, 0.9);  // droops outwards
    const glm::dvec3 leaf_colour =
        (divided ? glm::dvec3(0.04, 0.12, 0.015) : glm::dvec3(0.05, 0.15, 0.02)) *
        r.uniform(0.8, 1.2);
    const int n = 48;
    std::vector<glm::dvec2> p, dir;
    glm::dvec2 pos(W * 0.5 + r.uniform(-6, 6) * s, H + 1.0);
    for (int i = 0; i <= n; ++i) {
      const double t = static_cast<double>(i) / n;
      const double a = angle0 + arch * t * t;
      const glm::dvec2 d(std::sin(a), -std::cos(a));
      p.push_back(pos);
      dir.push_back(d);
      pos += (length / n) * d;
    }
    // Pinnae first, the rachis on top.
    const double max_pinna = H * (divided ? 0.15 : 0.17) * r.uniform(0.85, 1.15);
    for (int i = 7; i < n; ++i) {
      const double t = static_cast<double>(i) / n;
      const double outline = std::pow(std::sin(kPi * std::min(1.0, (t - 0.1) / 0.92)), 0.7);
      const double plen = max_pinna * std::max(outline, 0.08);
      for (int side = -1; side <= 1; side += 2) {
        const double tilt = side * (1.25 - 0.35 * t) + r.uniform(-0.06, 0.06);
        const glm::dvec2 pd0 = rotate(dir[static_cast<size_t>(i)], tilt);
        const double curl = -side * 0.35;  // pinna tips bend towards the frond tip
        const int m = 5;
        std::vector<glm::dvec2> pp;
        std::vector<double> pr, ph;
        std::vector<glm::dvec3> pc;
        glm::dvec2 q = p[static_cast<size_t>(i)];
        const double width = s * (divided ? 1.6 : 4.2) * (0.5 + 0.5 * outline);
        const glm::dvec3 cp = leaf_colour * r.uniform(0.85, 1.15);
        for (int k = 0; k <= m; ++k) {
          const double g = static_cast<double>(k) / m;
          pp.push_back(q);
          pr.push_back(width * (1.0 - 0.85 * g) + 0.3 * s);
          pc.push_back(mix(cp * 0.8, cp * 1.2, g));
          ph.push_back(0.5);
          q += (plen / m) * rotate(pd0, curl * g);
        }
        canvas.chain(pp, pr, pc, ph);
        if (divided) {
          // Pinnules along the pinna, alternating sides.
          const int count = std::max(3, static_cast<int>(plen / (3.2 * s)));
          for (int k = 1; k < count; ++k) {
            const double g = static_cast<double>(k) / count;
            const size_t seg = std::min(static_cast<size_t>(g * m), static_cast<size_t>(m - 1));
            const glm::dvec2 base = pp[seg] + (pp[seg + 1] - pp[seg]) * (g * m - static_cast<double>(seg));
            const glm::dvec2 along = glm::normalize(pp[seg + 1] - pp[seg]);
            const double plen2 = plen * 0.22 * (1.0 - 0.8 * g) + 1.0 * s;
            for (int side2 = -1; side2 <= 1; side2 += 2) {
              const glm::dvec2 end = base + plen2 * rotate(along, side2 * 1.0);
              canvas.add({base, end, 1.5 * s, 0.6 * s, cp * 0.95, cp * 1.15, 0.5, 0.4});
            }
          }
        }
      }
    }
    std::vector<double> rr, rh;
    std::vector<glm::dvec3> rc;
    for (int i = 0; i <= n; ++i) {
      const double t = static_cast<double>(i) / n;
      rr.push_back(s * (2.0 - 1.5 * t) + 0.3 * s);
      rc.push_back(rachis_colour);
      rh.push_back(0.8);
    }
    canvas.chain(p, rr, rc, rh);
  }
  MaterialMaps m = canvas.render(o.width, o.height, 0.65);
  finish_card(m, 2.0);
  return m;
}

// ---- ground surfaces ----------------------------------------------------------------------

MaterialMaps make_terrain(const SurfaceOptions& o, uint64_t key) {
  SYLVA_CHECK(o.width >= 8 && o.height >= 8);
  MaterialMaps m;
  m.tileable = true;
  m.albedo = Image(o.width, o.height, 3);
  m.height = Image(o.width, o.height, 1);
  m.roughness = Image(o.width, o.height, 1);
  const int cells = 10;       // litter grid cells per side
  const int per_cell = 3;     // litter items per cell
  static const glm::dvec3 kPalette[] = {
      {0.20, 0.09, 0.035}, {0.30, 0.12, 0.03}, {0.36, 0.25, 0.06},
      {0.09, 0.055, 0.03}, {0.13, 0.12, 0.04}, {0.24, 0.15, 0.07}};
  // Litter items per cell, drawn once (cell (i, j), item k: its own stream).
  struct Litter {
    glm::dvec2 offset;  // centre within the cell, cell units
    double cos_r, sin_r, len, wid, depth, height;
    bool needle;
    glm::dvec3 colour;
  };
  std::vector<Litter> litter(static_cast<size_t>(cells * cells * per_cell));
  for (int j = 0; j < cells; ++j)
    for (int i = 0; i < cells; ++i)
      for (int k = 0; k < per_cell; ++k) {
        RandomStream r(derive_key(key, {5, static_cast<uint64_t>(i), static_cast<uint64_t>(j),
                                        static_cast<uint64_t>(k)}));
        Litter& l = litter[static_cast<size_t>((j * cells + i) * per_cell + k)];
        l.offset.x = r.next_double();
        l.offset.y = r.next_double();
        const double rot = r.uniform(0, 2 * kPi);
        l.cos_r = std::cos(rot), l.sin_r = std::sin(rot);
        l.needle = r.next_double() < 0.3;
        l.len = l.needle ? r.uniform(0.5, 0.9) : r.uniform(0.35, 0.7);
        l.wid = l.needle ? 0.018 : l.len * r.uniform(0.35, 0.55);
        const size_t pi = static_cast<size_t>(r.uniform_int(0, 5));
        l.colour = (l.needle ? glm::dvec3(0.28, 0.13, 0.04) : kPalette[pi]) * r.uniform(0.7, 1.2);
        l.depth = r.next_double();
        l.height = 0.45 + 0.3 * r.next_double();
      }
  const double px_per_cell = static_cast<double>(o.width) / cells;
  parallel_rows(o.height, [&](int y) {
    const double v = (y + 0.5) / o.height + o.offset_v;
    struct Hit { double depth, cov, height; glm::dvec3 colour; };
    std::vector<Hit> hits;
    for (int x = 0; x < o.width; ++x) {
      const double u = (x + 0.5) / o.width + o.offset_u;
      // Soil: dark humus with lighter, drier patches and small pebbles.
      const double soil = fbm(subkey(key, 1), u, v, 6, 6, 6);
      const double dry = fbm(subkey(key, 2), u, v, 3, 3, 4);
      glm::dvec3 c = mix(glm::dvec3(0.045, 0.032, 0.022), glm::dvec3(0.11, 0.08, 0.05),
                         smoothstep(-0.3, 0.5, soil + 0.4 * dry));
      double h = 0.25 + 0.1 * soil;
      const CellSample peb = cellular(subkey(key, 3), u, v, 40, 40, 0.9);
      if (hash01(key, 3, peb.id) < 0.25) {
        const double pm = 1.0 - smoothstep(0.12, 0.2, peb.f1);
        c = mix(c, glm::dvec3(0.16, 0.15, 0.13) * (0.7 + 0.6 * hash01(key, 4, peb.id)), pm);
        h += 0.15 * pm;
      }
      // Litter: leaves and needles on a periodic jittered grid.
      hits.clear();
      const double gx = u * cells, gy = v * cells;
      const int ci = static_cast<int>(std::floor(gx)), cj = static_cast<int>(std::floor(gy));
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int i = ci + di, j = cj + dj;
          const int wi = (i % cells + cells) % cells, wj = (j % cells + cells) % cells;
          for (int k = 0; k < per_cell; ++k) {
            const Litter& l = litter[static_cast<size_t>((wj * cells + wi) * per_cell + k)];
            const glm::dvec2 centre(i + l.offset.x, j + l.offset.y);
            const glm::dvec2 d(gx - centre.x, gy - centre.y);
            if (std::fabs(d.x) > 1.0 || std::fabs(d.y) > 1.0) continue;  // len < 1 cell
            const glm::dvec2 local(l.cos_r * d.x + l.sin_r * d.y, -l.sin_r * d.x + l.cos_r * d.y);
            const double a = local.x / l.len;  // -1 .. 1 along
            if (std::fabs(a) >= 1) continue;
            const double hw = l.needle ? l.wid : l.wid * std::pow(1 - a * a, 0.7);
            const double cov = std::clamp((hw - std::fabs(local.y)) * px_per_cell + 0.5, 0.0, 1.0);
            if (cov <= 0) continue;
            glm::dvec3 col = l.colour;
            if (!l.needle) {
              const double rib = 1.0 - smoothstep(0.0, 0.06, std::fabs(local.y) / l.len);
              col = mix(col, col * 1.4, 0.5 * rib);
              col *= 1.0 - 0.25 * std::pow(std::fabs(local.y) / std::max(hw, 1e-6), 2.0);
            }
            hits.push_back({l.depth, cov, l.height, col});
          }
        }
      std::sort(hits.begin(), hits.end(), [](const Hit& p, const Hit& q) { return p.depth < q.depth; });
      for (const Hit& hit : hits) {
        c = mix(c * 0.75, hit.colour, hit.cov);  // items darken what they cover (contact shade)
        h = mix(h, hit.height + 0.05 * hit.depth, hit.cov);
      }
      set_rgb(m.albedo, x, y, clamp01(c));
      m.height.at(x, y, 0) = static_cast<float>(std::clamp(h, 0.0, 1.0));
      m.roughness.at(x, y, 0) = static_cast<float>(0.9 - 0.1 * (h > 0.4 ? 1 : 0));
    }
  });
  m.normal = normal_from_height(m.height, 3.0 * o.width / 64.0, /*wrap=*/true);
  return m;
}

MaterialMaps make_rock(const SurfaceOptions& o, uint64_t key) {
  SYLVA_CHECK(o.width >= 8 && o.height >= 8);
  MaterialMaps m;
  m.tileable = true;
  m.albedo = Image(o.width, o.height, 3);
  m.height = Image(o.width, o.height, 1);
  m.roughness = Image(o.width, o.height, 1);
  parallel_rows(o.height, [&](int y) {
    const double v = (y + 0.5) / o.height + o.offset_v;
    for (int x = 0; x < o.width; ++x) {
      const double u = (x + 0.5) / o.width + o.offset_u;
      const double base = fbm(subkey(key, 1), u, v, 4, 4, 6);
      const double ridges = ridged_fbm(subkey(key, 2), u, v, 3, 3, 5);
      const double speck = fbm(subkey(key, 3), u, v, 64, 64, 2);
      // Cracks: edges of a strongly warped cellular pattern, interrupted by a mask, so they
      // meander and end instead of outlining paving stones.
      const double wu = wrap01(u + 0.12 * fbm(subkey(key, 7), u, v, 3, 3, 4));
      const double wv = wrap01(v + 0.12 * fbm(subkey(key, 8), u, v, 3, 3, 4));
      const CellSample cr = cellular(subkey(key, 4), wu, wv, 3, 3, 0.9);
      const double crack_mask = smoothstep(-0.15, 0.2, fbm(subkey(key, 9), u, v, 4, 4, 3));
      const double crack = (1.0 - smoothstep(0.0, 0.035 + 0.03 * speck, cr.f2 - cr.f1)) * crack_mask;
      double h = 0.5 + 0.3 * base + 0.25 * (ridges - 0.6) - 0.3 * crack;
      const double tone = fbm(subkey(key, 10), u, v, 2, 2, 3);
      glm::dvec3 c = mix(glm::dvec3(0.17, 0.165, 0.16), glm::dvec3(0.21, 0.18, 0.15), smoothstep(-0.3, 0.3, tone)) *
                     (1.0 + 0.4 * base + 0.25 * speck + 0.3 * (ridges - 0.6));
      c = mix(c, glm::dvec3(0.03, 0.03, 0.03), 0.8 * crack);
      // Lichen (pale grey-green rosettes) and moss in the hollows.
      const double lichen = fbm(subkey(key, 5), u, v, 8, 8, 4);
      c = mix(c, glm::dvec3(0.38, 0.38, 0.26), 0.8 * smoothstep(0.25, 0.4, lichen));
      const double moss = fbm(subkey(key, 6), u, v, 3, 3, 5);
      c = mix(c, glm::dvec3(0.05, 0.09, 0.02), smoothstep(0.15, 0.35, moss - 0.3 * base));
      set_rgb(m.albedo, x, y, clamp01(c));
      m.height.at(x, y, 0) = static_cast<float>(std::clamp(h, 0.0, 1.0));
      m.roughness.at(x, y, 0) = static_cast<float>(0.75 + 0.2 * crack);
    }
  });
  m.normal = normal_from_height(m.height, 4.0 * o.width / 64.0, /*wrap=*/true);
  return m;
}

}  // namespace sylva::materials
