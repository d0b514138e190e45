// Lighting effects (issue 9) on tiny controlled scenes, measured from EXR values: each
// effect switched off and on, everything else equal.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "render_helpers.h"

using namespace render_test;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr int kW = 96, kH = 64;

std::string camera(const glm::dvec3& p, double yaw, double pitch) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                " --set render.width=%d --set render.height=%d --set render.camera.mode=fixed"
                " --set 'render.camera.start_position=[%.17g, %.17g, %.17g]'"
                " --set render.camera.start_yaw=%.17g --set render.camera.start_pitch=%.17g",
                kW, kH, p.x, p.y, p.z, yaw, pitch);
  return buf;
}
std::string sun(const glm::dvec3& d) {
  char buf[160];
  std::snprintf(buf, sizeof buf, " --set 'render.sun_direction=[%.17g, %.17g, %.17g]'", d.x, d.y, d.z);
  return buf;
}
// every effect off unless switched on in `extra`
const std::string kAllOff =
    " --set render.ssao.enabled=false --set render.translucency.enabled=false"
    " --set render.scattering.enabled=false --set render.preview=false";

ExrFrame render(const std::string& name, const std::string& scene, const std::string& args) {
  fs::path dir = fresh_dir(name);
  int rc = run_render("--scene " + scene_file(scene) + kAllOff + args + " -o " + dir.string(), "", dir / "log.txt");
  EXPECT_EQ(rc, 0) << read_bytes(dir / "log.txt");
  return read_exr(dir / "frame.0001.exr");
}

double lum(const ExrFrame& f, int x, int y) {
  const float* p = &f.rgba[f.at(x, y) * 4];
  return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
}
double mean_lum(const ExrFrame& f, int x0, int y0, int x1, int y1) {
  double s = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) s += lum(f, x, y);
  return s / ((x1 - x0) * (y1 - y0));
}

glm::dvec3 direction(double yaw, double pitch) {  // the camera convention: yaw 0 = +z, 90 = +x
  return {std::sin(yaw * kDeg) * std::cos(pitch * kDeg), std::sin(pitch * kDeg),
          std::cos(yaw * kDeg) * std::cos(pitch * kDeg)};
}

// An equirectangular sky of radiance 0.5 with a 3×3-pixel sun of radiance 2000 at `d`
// (the sky convention: u = 0.5 looks along -z, u grows towards +x, top row +y).
fs::path write_sun_hdri(const fs::path& file, const glm::dvec3& d) {
  const int w = 128, h = 64;
  std::vector<float> px(static_cast<size_t>(w) * h * 3, 0.5f);
  double u = 0.5 + std::atan2(d.x, -d.z) / (2 * kPi), v = 0.5 - std::asin(d.y) / kPi;
  int cx = static_cast<int>(u * w), cy = static_cast<int>(v * h);
  for (int y = cy - 1; y <= cy + 1; ++y)
    for (int x = cx - 1; x <= cx + 1; ++x)
      for (int c = 0; c < 3; ++c) px[(static_cast<size_t>(y) * w + ((x + w) % w)) * 3 + c] = 2000.0f;
  auto out = OIIO::ImageOutput::create(file.string());
  OIIO::ImageSpec spec(w, h, 3, OIIO::TypeDesc::FLOAT);
  EXPECT_TRUE(out && out->open(file.string(), spec));
  EXPECT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, px.data()));
  out->close();
  return file;
}

}  // namespace

// ---- SSAO ------------------------------------------------------------------------------

TEST(render_effects, ssao_darkens_a_corner_and_leaves_an_open_plane_unchanged) {
  // looking into the corner of two walls from the open quadrant
  const std::string cam = camera({3.0, 1.6, 3.0}, 225, -15);
  ExrFrame off = render("ssao_corner_off", "corner", cam);
  ExrFrame on = render("ssao_corner_on", "corner", cam + " --set render.ssao.enabled=true");
  // the corner edge (x = z = 0) runs vertically through the image centre
  int darker = 0, total = 0;
  double worst_gain = 0;
  for (int y = 10; y < kH - 10; ++y) {
    const int x = kW / 2;
    ++total;
    if (lum(on, x, y) < lum(off, x, y) * 0.99) ++darker;
    worst_gain = std::max(worst_gain, lum(on, x, y) - lum(off, x, y));
  }
  EXPECT_GE(darker, total * 3 / 4) << darker << " of " << total << " corner pixels darker";
  EXPECT_LE(worst_gain, 1e-6) << "SSAO never brightens";
  const double centre_off = mean_lum(off, kW / 2 - 2, kH / 2 - 2, kW / 2 + 2, kH / 2 + 2);
  const double centre_on = mean_lum(on, kW / 2 - 2, kH / 2 - 2, kW / 2 + 2, kH / 2 + 2);
  EXPECT_LT(centre_on, centre_off * 0.95);

  // an open plane seen from above: no occluder within the radius anywhere
  const std::string pcam = camera({0.0, 2.0, 0.0}, 30, -35);
  ExrFrame poff = render("ssao_plane_off", "plane", pcam);
  ExrFrame pon = render("ssao_plane_on", "plane", pcam + " --set render.ssao.enabled=true "
                                                              "--set render.ssao.kernel_size=64");
  int ground = 0, bad = 0, wx = 0, wy = 0;
  double worst = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      size_t i = poff.at(x, y);
      if (!(poff.z[i] < 60)) continue;
      ++ground;
      double rel = std::abs(lum(pon, x, y) - lum(poff, x, y)) / lum(poff, x, y);
      if (rel > worst) worst = rel, wx = x, wy = y;
      if (rel > 1e-3) ++bad;
    }
  EXPECT_EQ(bad, 0) << "worst " << worst << " at " << wx << "," << wy << " z " << poff.z[poff.at(wx, wy)];
  EXPECT_GT(ground, kW * kH / 3);
}

TEST(render_effects, ssao_kernel_beyond_the_buffer_is_an_input_error) {
  fs::path dir = fresh_dir("ssao_kernel");
  EXPECT_EQ(run_render("--scene " + scene_file("plane") + " --set render.ssao.enabled=true --set render.ssao.kernel_size=129" +
                           camera({0, 2, 0}, 0, -30) + " -o " + (dir / "out").string(), "", dir / "log.txt"), 2)
      << read_bytes(dir / "log.txt");
  EXPECT_NE(read_bytes(dir / "log.txt").find("kernel_size"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "out" / "frame.0001.exr"));
  // the largest supported kernel renders
  fs::path ok = fresh_dir("ssao_kernel_max");
  EXPECT_EQ(run_render("--scene " + scene_file("corner") + " --set render.ssao.enabled=true --set render.ssao.kernel_size=128" +
                           camera({3, 1.6, 3}, 225, -15) + " -o " + ok.string(), "", ok / "log.txt"), 0)
      << read_bytes(ok / "log.txt");
}

// ---- translucency ----------------------------------------------------------------------

TEST(render_effects, translucency_brightens_a_back_lit_leaf_only) {
  // the leaf quad faces the camera (-z); its centre is the image centre
  const std::string cam = camera({0.0, 2.0, -2.5}, 0, 0);
  const glm::dvec3 behind = glm::normalize(glm::dvec3(0, 0.5, 1));   // sun beyond the leaf
  const glm::dvec3 front = glm::normalize(glm::dvec3(0, 0.5, -1));   // sun behind the camera
  const std::string on = " --set render.translucency.enabled=true";
  const int x0 = kW / 2 - 3, y0 = kH / 2 - 3, x1 = kW / 2 + 3, y1 = kH / 2 + 3;

  ExrFrame back_off = render("tl_back_off", "leaf", cam + sun(behind));
  ExrFrame back_on = render("tl_back_on", "leaf", cam + sun(behind) + on);
  ASSERT_EQ(back_on.cls[back_on.at(kW / 2, kH / 2)], 3u) << "leaf class at the centre";
  const double b0 = mean_lum(back_off, x0, y0, x1, y1), b1 = mean_lum(back_on, x0, y0, x1, y1);
  EXPECT_GT(b1, b0 * 1.2) << "back-lit: " << b0 << " -> " << b1;
  // expected gain: beta sqrt(3/2pi) tau c_S c_d with tau = 0.5 sqrt(3) |l.n| (constant HL2
  // basis 0.5), l.n = -2/sqrt(5); c_d = ambient term / alpha
  const double tau = 0.5 * std::sqrt(3.0) * 2 / std::sqrt(5.0);
  const double cd = b0 / 0.4;  // back-lit, no direct light: only the ambient term alpha c_d
  const double sun_lum = 0.2126 * 3.8 + 0.7152 * 3.3 + 0.0722 * 3.2;
  const double expected = 0.1 * std::sqrt(3 / (2 * kPi)) * tau * cd * sun_lum;
  EXPECT_NEAR(b1 - b0, expected, 0.15 * expected);

  ExrFrame front_off = render("tl_front_off", "leaf", cam + sun(front));
  ExrFrame front_on = render("tl_front_on", "leaf", cam + sun(front) + on);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) EXPECT_EQ(lum(front_on, x, y), lum(front_off, x, y)) << "front-lit";

  ExrFrame shade_off = render("tl_shade_off", "leaf-shadowed", cam + sun(behind));
  ExrFrame shade_on = render("tl_shade_on", "leaf-shadowed", cam + sun(behind) + on);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) EXPECT_NEAR(lum(shade_on, x, y), lum(shade_off, x, y), 1e-4) << "in shadow";
}

// Without normal maps the geometry pass leaves the shading-normal target out and the
// lighting reads the surface normal (with tau in its alpha) instead. For a material without
// a normal map (the built-in leaf) the shading normal is the surface normal either way, so
// the frames must be equal bit for bit: back-lit, so that tau and c_t are read too.
TEST(render_effects, without_normal_maps_a_leaf_without_one_is_lit_as_with_them) {
  const std::string cam = camera({0.0, 2.0, -2.5}, 0, 0);
  const std::string lit = sun(glm::normalize(glm::dvec3(0, 0.5, 1))) + " --set render.translucency.enabled=true";
  ExrFrame with = render("nm_with", "leaf", cam + lit + " --set render.normal_maps=true");
  ExrFrame without = render("nm_without", "leaf", cam + lit + " --set render.normal_maps=false");
  ExrFrame dark = render("nm_no_translucency", "leaf", cam + lit + " --set render.normal_maps=false"
                                                                   " --set render.translucency.enabled=false");
  ASSERT_EQ(with.rgba.size(), without.rgba.size());
  ASSERT_EQ(without.cls[without.at(kW / 2, kH / 2)], 3u) << "leaf class at the centre";
  int leaf = 0, differing = 0;
  for (size_t i = 0; i < without.cls.size(); ++i) leaf += without.cls[i] == 3u;
  for (size_t i = 0; i < with.rgba.size(); ++i) differing += with.rgba[i] != without.rgba[i];
  for (size_t i = 0; i < with.normal.size(); ++i) differing += with.normal[i] != without.normal[i];
  EXPECT_GT(leaf, kW * kH / 20);
  EXPECT_EQ(differing, 0) << "of " << with.rgba.size() << " colour and " << with.normal.size() << " normal values";
  const int x0 = kW / 2 - 3, y0 = kH / 2 - 3, x1 = kW / 2 + 3, y1 = kH / 2 + 3;
  EXPECT_GT(mean_lum(without, x0, y0, x1, y1), 1.2 * mean_lum(dark, x0, y0, x1, y1)) << "translucency read";
}

// ---- scattering ------------------------------------------------------------------------

TEST(render_effects, scattering_brightens_towards_a_sun_in_front_only) {
  fs::path dir = fresh_dir("scatter_sky");
  const std::string cam = camera({0.0, 2.0, 0.0}, 0, 40);  // sky only (lowest ray 17.5° up)
  const std::string on = " --set render.scattering.enabled=true";
  {
    const glm::dvec3 d = direction(12, 45);
    const std::string sky = " --set render.hdri=" + write_sun_hdri(dir / "front.exr", d).string() +
                            " --set render.sun.from_hdri=true";
    ExrFrame off = render("scatter_front_off", "plane", cam + sky);
    ExrFrame f = render("scatter_front_on", "plane", cam + sky + on);
    // the sun: the brightest pixel without scattering
    int sx = 0, sy = 0;
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x)
        if (lum(off, x, y) > lum(off, sx, sy)) sx = x, sy = y;
    ASSERT_GT(lum(off, sx, sy), 100) << "the sun is in view";
    // along the sun direction (a small window beside the sun disc) vs far from it
    const int nx = std::min(sx + 8, kW - 3);
    double near_gain = mean_lum(f, nx - 2, sy - 2, nx + 2, sy + 2) - mean_lum(off, nx - 2, sy - 2, nx + 2, sy + 2);
    const int fx = sx < kW / 2 ? kW - 3 : 0, fy = sy < kH / 2 ? kH - 3 : 0;
    double far_gain = mean_lum(f, fx, fy, fx + 3, fy + 3) - mean_lum(off, fx, fy, fx + 3, fy + 3);
    EXPECT_GT(near_gain, 0.5) << "sun at " << sx << "," << sy;
    EXPECT_GT(far_gain, 0.0);
    EXPECT_GT(near_gain, 10 * far_gain) << near_gain << " vs " << far_gain;
    // per-sample clamp: no pixel gains more than exposure * s_max * sum of d^i (+ centre)
    const double bound = 0.0015 * 100 * (1 + (1 - std::pow(0.99, 100)) / 0.01);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x)
        for (int c = 0; c < 3; ++c)
          ASSERT_LE(f.rgba[f.at(x, y) * 4 + c] - off.rgba[off.at(x, y) * 4 + c], bound * 1.01);
  }
  {
    const glm::dvec3 d = direction(192, 45);  // behind the camera
    const std::string sky = " --set render.hdri=" + write_sun_hdri(dir / "behind.exr", d).string() +
                            " --set render.sun.from_hdri=true";
    ExrFrame off = render("scatter_behind_off", "plane", cam + sky);
    ExrFrame f = render("scatter_behind_on", "plane", cam + sky + on);
    for (size_t i = 0; i < f.rgba.size(); ++i) ASSERT_EQ(f.rgba[i], off.rgba[i]) << "sun behind: no rays";
  }
}

// A sun far outside the image (high above a level view): the march covers at most one image
// diagonal, so its samples stay about a pixel apart and the shafts below the sky vary
// smoothly from row to row (steps of 5 % of the largest gain here). Marching all the way to
// the projected sun spaced them ~3.5 px apart here (tens of pixels at full size): steps of
// 12 % in this test, ghost bands of every sky gap in a forest.
TEST(render_effects, scattering_from_a_sun_far_outside_the_image_varies_smoothly) {
  fs::path dir = fresh_dir("scatter_far");
  const std::string cam = camera({0.0, 2.0, 0.0}, 0, 0);  // horizon across the middle
  const std::string sky = " --set render.hdri=" + write_sun_hdri(dir / "high.exr", direction(0, 80)).string() +
                          " --set render.sun.from_hdri=true";
  ExrFrame off = render("scatter_far_off", "plane", cam + sky);
  ExrFrame f = render("scatter_far_on", "plane", cam + sky + " --set render.scattering.enabled=true");
  for (int x : {kW / 4, kW / 2, 3 * kW / 4}) {
    std::vector<double> gain;  // below the horizon, down the column
    for (int y = kH / 2 + 2; y < kH; ++y) gain.push_back(lum(f, x, y) - lum(off, x, y));
    const double top = *std::max_element(gain.begin(), gain.end());
    ASSERT_GT(top, 0.0) << "column " << x << ": the sky above lights the ground below";
    for (size_t k = 1; k < gain.size(); ++k)
      EXPECT_LE(std::abs(gain[k] - gain[k - 1]), 0.08 * top)
          << "column " << x << ", rows " << kH / 2 + 1 + k << "-" << kH / 2 + 2 + k;
  }
}

// ---- ground tint ---------------------------------------------------------------------------

// Beyond render.cover_distance the terrain takes the ground cover's colour (cover_tint);
// near terrain, inside the ramp's start (0.6 x cover_distance), is unchanged to the bit.
TEST(render_effects, ground_tint_colours_only_the_terrain_beyond_the_cover) {
  const std::string cam = camera({-12, 1.6, -12}, 45, -20) + " --set render.cover_distance=6";
  ExrFrame bare = render("tint_off", "forest-small", cam + " --set render.cover_tint=0");
  ExrFrame tinted = render("tint_on", "forest-small", cam + " --set render.cover_tint=1");
  ASSERT_EQ(bare.rgba.size(), tinted.rgba.size());
  auto green_share = [](const ExrFrame& f, size_t i) {
    const float* p = &f.rgba[i * 4];
    return static_cast<double>(p[1]) / (static_cast<double>(p[0]) + p[1] + p[2] + 1e-9);
  };
  int near = 0, far = 0;
  double g_bare = 0, g_tinted = 0;
  for (size_t i = 0; i < bare.z.size(); ++i) {
    if (bare.cls[i] != 1 || tinted.cls[i] != 1) continue;  // terrain in both
    // planar depth 2.8 m is within 3.5 m along any ray of this view: before the ramp (3.6 m)
    if (bare.z[i] < 2.8) {
      ++near;
      for (int c = 0; c < 4; ++c) ASSERT_EQ(bare.rgba[i * 4 + c], tinted.rgba[i * 4 + c]) << "near terrain pixel " << i;
    } else if (bare.z[i] > 6.5) {  // beyond the cover: the full tint
      ++far;
      g_bare += green_share(bare, i);
      g_tinted += green_share(tinted, i);
    }
  }
  ASSERT_GT(near, 20);
  ASSERT_GT(far, 100);
  g_bare /= far;
  g_tinted /= far;
  std::printf("ground tint: %d near and %d far terrain pixels, green share %.3f -> %.3f\n", near, far,
              g_bare, g_tinted);
  EXPECT_GT(g_tinted, g_bare + 0.02) << "far terrain takes the (green) cover's colour";
  // A scene without ground cover has nothing to take the colour of: the tint changes nothing.
  const std::string plane = camera({0, 1.7, 0}, 0, -10);
  ExrFrame a = render("tint_plane_off", "plane", plane + " --set render.cover_tint=0");
  ExrFrame b = render("tint_plane_on", "plane", plane + " --set render.cover_tint=1");
  ASSERT_EQ(a.rgba, b.rgba);
}
