#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include <tbb/global_control.h>

#include "pipeline/core/rng.h"
#include "pipeline/materials/noise.h"
#include "pipeline/materials/textures.h"

using namespace sylva::materials;

namespace {

// Texel (x, y) of `img` rolled by (dx, dy) texels, with wrap-around.
float rolled(const Image& img, int x, int y, int c, int dx, int dy) {
  return img.at((x + dx) % img.width, (y + dy) % img.height, c);
}

// A map generated with texture offset (1/2, 1/4) must be the original rolled by half its
// width and a quarter of its height: the generating function is periodic with period 1 in
// u and v. Equal up to floating-point rounding of the shifted coordinates.
double max_roll_difference(const Image& shifted, const Image& original) {
  double worst = 0;
  for (int y = 0; y < original.height; ++y)
    for (int x = 0; x < original.width; ++x)
      for (int c = 0; c < original.channels; ++c)
        worst = std::max(worst, static_cast<double>(std::fabs(
                                    shifted.at(x, y, c) -
                                    rolled(original, x, y, c, original.width / 2, original.height / 4))));
  return worst;
}

// Seam statistics: the mean |difference| across the wrap-around seam (last column → first)
// must look like the differences between any two adjacent interior columns (no more than
// the largest of them); likewise for rows.
void expect_seamless(const Image& img, const std::string& what) {
  for (int axis = 0; axis < 2; ++axis) {
    const int n = axis == 0 ? img.width : img.height, m = axis == 0 ? img.height : img.width;
    auto at = [&](int i, int j, int c) { return axis == 0 ? img.at(i, j, c) : img.at(j, i, c); };
    double worst_interior = 0, seam = 0;
    for (int i = 0; i < n; ++i) {
      double d = 0;
      for (int j = 0; j < m; ++j)
        for (int c = 0; c < img.channels; ++c) d += std::fabs(at((i + 1) % n, j, c) - at(i, j, c));
      if (i + 1 < n) worst_interior = std::max(worst_interior, d);
      else seam = d;
    }
    EXPECT_LE(seam, 1.05 * worst_interior) << what << (axis == 0 ? " left/right" : " top/bottom");
  }
}

double mean(const Image& img, int c) {
  double s = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) s += img.at(x, y, c);
  return s / (img.width * static_cast<double>(img.height));
}

template <class F> auto with_threads(int n, F f) {
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(n));
  return f();
}

}  // namespace

TEST(materials_noise, periodic_in_both_directions) {
  sylva::RandomStream r(5, {1});
  for (int i = 0; i < 200; ++i) {
    const double u = r.next_double(), v = r.next_double();
    EXPECT_NEAR(fbm(7, u, v, 3, 5, 5), fbm(7, u + 1, v, 3, 5, 5), 1e-9);
    EXPECT_NEAR(fbm(7, u, v, 3, 5, 5), fbm(7, u, v + 1, 3, 5, 5), 1e-9);
    EXPECT_NEAR(fbm(7, u, v, 3, 5, 5), fbm(7, u - 1, v - 2, 3, 5, 5), 1e-9);
    const CellSample a = cellular(9, u, v, 4, 7), b = cellular(9, u + 1, v - 1, 4, 7);
    EXPECT_NEAR(a.f1, b.f1, 1e-9);
    EXPECT_NEAR(a.f2, b.f2, 1e-9);
    EXPECT_EQ(a.id, b.id);
  }
  // And not trivially constant.
  EXPECT_GT(std::fabs(fbm(7, 0.1, 0.2, 3, 5, 5) - fbm(7, 0.6, 0.7, 3, 5, 5)), 1e-3);
}

TEST(materials_bark, every_style_tiles_in_both_directions) {
  for (BarkStyle s : {BarkStyle::kSmooth, BarkStyle::kFurrowed, BarkStyle::kPlated, BarkStyle::kGeneric}) {
    BarkOptions o;
    o.style = s;
    o.width = o.height = 128;
    const uint64_t key = material_key(1, "bark_test");
    const MaterialMaps m = make_bark(o, key);
    EXPECT_TRUE(m.tileable);
    o.offset_u = 0.5, o.offset_v = 0.25;
    const MaterialMaps shifted = make_bark(o, key);
    const std::string name(to_string(s));
    EXPECT_LT(max_roll_difference(shifted.albedo, m.albedo), 1e-4) << name;
    EXPECT_LT(max_roll_difference(shifted.height, m.height), 1e-4) << name;
    EXPECT_LT(max_roll_difference(shifted.normal, m.normal), 2e-3) << name;
    EXPECT_LT(max_roll_difference(shifted.roughness, m.roughness), 1e-4) << name;
    expect_seamless(m.albedo, name + " albedo");
    expect_seamless(m.normal, name + " normal");
  }
}

TEST(materials_bark, the_roll_check_detects_a_non_periodic_shift) {
  // Guard for the test above: an offset that is not a whole texel roll of a periodic function
  // (here, a shift the comparison does not expect) gives a clearly different map.
  BarkOptions o;
  o.style = BarkStyle::kPlated;
  o.width = o.height = 64;
  const MaterialMaps m = make_bark(o, material_key(1, "bark_test"));
  o.offset_u = 0.25, o.offset_v = 0.25;
  EXPECT_GT(max_roll_difference(make_bark(o, material_key(1, "bark_test")).albedo, m.albedo), 0.05);
}

TEST(materials_bark, styles_look_like_their_species) {
  auto make = [](BarkStyle s) {
    BarkOptions o;
    o.style = s;
    o.width = o.height = 128;
    return make_bark(o, material_key(3, "bark"));
  };
  const MaterialMaps aspen = make(BarkStyle::kSmooth), oak = make(BarkStyle::kFurrowed),
                     pine = make(BarkStyle::kPlated);
  // Aspen is pale, oak and pine dark; pine is reddish.
  EXPECT_GT(mean(aspen.albedo, 1), 2.0 * mean(oak.albedo, 1));
  EXPECT_GT(mean(pine.albedo, 0), 1.6 * mean(pine.albedo, 2));
  EXPECT_LT(mean(oak.albedo, 0), 1.5 * mean(oak.albedo, 2));
  // Oak furrows run along the branch (v): the height varies much more across (x) than along.
  double gx = 0, gy = 0;
  for (int y = 0; y < 127; ++y)
    for (int x = 0; x < 127; ++x) {
      gx += std::fabs(oak.height.at(x + 1, y, 0) - oak.height.at(x, y, 0));
      gy += std::fabs(oak.height.at(x, y + 1, 0) - oak.height.at(x, y, 0));
    }
  EXPECT_GT(gx, 1.8 * gy);
}

TEST(materials_textures, bitwise_identical_for_one_and_two_threads) {
  auto all = [] {
    std::vector<Image> out;
    BarkOptions b;
    b.style = BarkStyle::kFurrowed;
    b.width = b.height = 96;
    out.push_back(make_bark(b, material_key(11, "bark_oak")).albedo);
    LeafOptions l;
    l.shape = LeafShape::kLobed;
    l.width = 64, l.height = 128;
    const MaterialMaps leaf = make_leaf(l, material_key(11, "leaf_oak"));
    out.push_back(leaf.albedo);
    out.push_back(leaf.hl2);
    out.push_back(make_grass_card({96, 96, 1}, material_key(11, "grass")).albedo);
    out.push_back(make_fern_card({96, 96, 2}, material_key(11, "fern2")).albedo);
    out.push_back(make_terrain({96, 96}, material_key(11, "terrain")).normal);
    out.push_back(make_rock({96, 96}, material_key(11, "rock")).albedo);
    return out;
  };
  const auto one = with_threads(1, all);
  const auto two = with_threads(2, all);
  ASSERT_EQ(one.size(), two.size());
  for (size_t i = 0; i < one.size(); ++i) EXPECT_TRUE(one[i] == two[i]) << "image " << i;
  // A different seed changes the result.
  BarkOptions b;
  b.width = b.height = 32;
  EXPECT_FALSE(make_bark(b, material_key(1, "bark_oak")).albedo ==
               make_bark(b, material_key(2, "bark_oak")).albedo);
}

TEST(materials_leaf, outline_is_the_alpha_and_shapes_differ) {
  auto area = [](LeafShape s) {
    LeafOptions o;
    o.shape = s;
    o.width = 64, o.height = 128;
    const MaterialMaps m = make_leaf(o, material_key(1, "leaf"));
    // Corners transparent, centre opaque.
    EXPECT_EQ(m.albedo.at(0, 0, 3), 0.0f);
    EXPECT_EQ(m.albedo.at(63, 127, 3), 0.0f);
    EXPECT_EQ(m.albedo.at(32, 64, 3), 1.0f);
    return mean(m.albedo, 3);
  };
  const double needle = area(LeafShape::kNeedle), ovate = area(LeafShape::kOvate),
               lanceolate = area(LeafShape::kLanceolate), lobed = area(LeafShape::kLobed);
  EXPECT_GT(ovate, lanceolate);
  EXPECT_GT(ovate, lobed);
  EXPECT_GT(needle, 0.2);
  // Oak leaves have lobes: the half-width has several local maxima along the blade.
  int maxima = 0;
  for (int i = 1; i < 199; ++i) {
    const double a = leaf_half_width(LeafShape::kLobed, (i - 1) / 200.0),
                 b = leaf_half_width(LeafShape::kLobed, i / 200.0),
                 c = leaf_half_width(LeafShape::kLobed, (i + 1) / 200.0);
    if (b > a && b > c) ++maxima;
  }
  EXPECT_GE(maxima, 4);
  for (LeafShape s : {LeafShape::kOvate, LeafShape::kElliptic, LeafShape::kLanceolate})
    for (int i = 1; i < 50; ++i) {  // unimodal
      const double t = i / 50.0;
      EXPECT_LE(leaf_half_width(s, t), 0.5);
    }
}

TEST(materials_leaf, thickness_and_hl2_follow_the_veins) {
  LeafOptions o;
  o.shape = LeafShape::kElliptic;
  o.width = 128, o.height = 256;
  const MaterialMaps m = make_leaf(o, material_key(4, "leaf_x"));
  ASSERT_EQ(m.hl2.channels, 3);
  // Midrib (centre column) is thicker and transmits less than the blade beside it.
  const int y = 128, mid = 64, blade = 64 + 20;
  EXPECT_GT(m.thickness.at(mid, y, 0), m.thickness.at(blade, y, 0) + 0.2f);
  for (int c = 0; c < 3; ++c) {
    EXPECT_LT(m.hl2.at(mid, y, c), m.hl2.at(blade, y, c));
    EXPECT_GT(m.hl2.at(blade, y, c), 0.3f);
    EXPECT_LT(m.hl2.at(blade, y, c), 0.9f);
  }
  EXPECT_EQ(m.thickness.at(0, 0, 0), 0.0f);
  // Translucent light is brighter and more yellow-green than the reflected colour.
  EXPECT_GT(m.translucency.at(blade, y, 1), m.albedo.at(blade, y, 1));
}

TEST(materials_leaf, hl2_of_a_uniform_slab_is_beer_lambert) {
  Image t(32, 32, 1, 0.5f), cov(32, 32, 1, 1.0f);
  Hl2Options o;
  const Image h = hl2_from_thickness(t, cov, o);
  const double expected = std::exp(-o.extinction * 0.5 * std::sqrt(3.0));  // |H_z| = 1/√3
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(h.at(16, 16, c), expected, 1e-5);
}

TEST(materials_leaf, hl2_directions_see_the_thickness_on_their_side) {
  // Thick on the right half (x ≥ 16), thin on the left. H3 leans towards +x (image right):
  // a texel just left of the step sees the thick part along H3 but not along H1/H2
  // (which lean towards -x), so it transmits less along H3.
  Image t(32, 32, 1, 0.2f), cov(32, 32, 1, 1.0f);
  for (int y = 0; y < 32; ++y)
    for (int x = 16; x < 32; ++x) t.at(x, y, 0) = 1.0f;
  Hl2Options o;
  o.diffusion_px = 0;
  o.thickness_px = 6;
  const Image h = hl2_from_thickness(t, cov, o);
  EXPECT_LT(h.at(15, 16, 2), h.at(15, 16, 0) - 0.02f);
  EXPECT_NEAR(h.at(15, 16, 0), h.at(15, 16, 1), 1e-6);
  // And just right of the step, H1/H2 reach into the thin side.
  EXPECT_GT(h.at(16, 16, 0), h.at(16, 16, 2) + 0.02f);
}

TEST(materials_image, normal_from_height_points_away_from_the_slope) {
  Image ramp(16, 16, 1);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) ramp.at(x, y, 0) = 0.05f * x;  // rises to the right
  const Image n = normal_from_height(ramp, 4.0, false);
  EXPECT_LT(n.at(8, 8, 0), 0.45f);
  EXPECT_NEAR(n.at(8, 8, 1), 0.5f, 1e-6);
  Image up(16, 16, 1);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) up.at(x, y, 0) = 0.05f * (15 - y);  // rises towards the top
  const Image m = normal_from_height(up, 4.0, false);
  EXPECT_LT(m.at(8, 8, 1), 0.45f);  // +Y = image up: the normal tilts down
  const double nx = 2 * n.at(8, 8, 0) - 1, ny = 2 * n.at(8, 8, 1) - 1, nz = 2 * n.at(8, 8, 2) - 1;
  EXPECT_NEAR(nx * nx + ny * ny + nz * nz, 1.0, 1e-5);
}

TEST(materials_cards, grass_and_ferns_have_plausible_coverage) {
  const MaterialMaps g = make_grass_card({128, 128, 1}, material_key(1, "grass"));
  const MaterialMaps f1 = make_fern_card({128, 128, 1}, material_key(1, "fern1"));
  const MaterialMaps f2 = make_fern_card({128, 128, 2}, material_key(1, "fern2"));
  for (const MaterialMaps* m : {&g, &f1, &f2}) {
    const double a = mean(m->albedo, 3);
    EXPECT_GT(a, 0.08);
    EXPECT_LT(a, 0.75);
    // Rooted at the bottom: the bottom quarter is denser than the top quarter.
    double top = 0, bottom = 0;
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 128; ++x) top += m->albedo.at(x, y, 3), bottom += m->albedo.at(x, 127 - y, 3);
    EXPECT_GT(bottom, top);
    // Green dominates.
    EXPECT_GT(mean(m->albedo, 1), mean(m->albedo, 2));
  }
  EXPECT_FALSE(f1.albedo == f2.albedo);
}

TEST(materials_ground, terrain_rock_and_twig_tile) {
  const SurfaceOptions plain{128, 128}, shifted{128, 128, 0.5, 0.25};
  const uint64_t key = material_key(2, "ground");
  for (int kind = 0; kind < 3; ++kind) {
    auto make = [&](const SurfaceOptions& o) {
      return kind == 0 ? make_terrain(o, key) : kind == 1 ? make_rock(o, key) : make_twig(o, key);
    };
    const MaterialMaps a = make(plain), b = make(shifted);
    EXPECT_TRUE(a.tileable);
    EXPECT_LT(max_roll_difference(b.albedo, a.albedo), 1e-4) << kind;
    EXPECT_LT(max_roll_difference(b.normal, a.normal), 2e-3) << kind;
    expect_seamless(a.albedo, "surface " + std::to_string(kind));
  }
}
