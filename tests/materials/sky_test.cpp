#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include <unistd.h>

#include <glm/geometric.hpp>
#include <tbb/global_control.h>

#include "pipeline/materials/sky.h"
#include "tests/support/scratch_dir.h"

using namespace sylva::materials;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

glm::dvec3 dir_from(double azimuth_deg, double elevation_deg) {
  const double a = azimuth_deg * kDeg, e = elevation_deg * kDeg;
  return {std::sin(a) * std::cos(e), std::sin(e), -std::cos(a) * std::cos(e)};
}

double angle_deg(const glm::dvec3& a, const glm::dvec3& b) {
  return std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0, 1.0)) / kDeg;
}

// Dim, slightly varying background, a broad dimmer blob elsewhere, and a bright disc.
Image synthetic_hdri(int W, int H, const glm::dvec3& sun, double radius_deg) {
  Image img(W, H, 3);
  const glm::dvec3 decoy = glm::normalize(glm::dvec3(-sun.x, 0.3, -sun.z) + glm::dvec3(0.01, 0, 0));
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      const glm::dvec3 d = equirect_pixel_direction(i, j, W, H);
      double v = 0.2 + 0.1 * std::max(d.y, 0.0);
      if (angle_deg(d, decoy) < 12) v += 3.0;     // a bright cloud: large but not the sun
      if (angle_deg(d, sun) < radius_deg) v += 60.0;
      float* p = img.px(i, j);
      p[0] = static_cast<float>(v), p[1] = static_cast<float>(v * 0.95), p[2] = static_cast<float>(v * 0.9);
    }
  return img;
}

}  // namespace

TEST(materials_sky, equirect_convention_and_round_trip) {
  const glm::dvec3 north = equirect_direction(0.5, 0.5);
  EXPECT_NEAR(north.z, -1.0, 1e-12);
  const glm::dvec3 east = equirect_direction(0.75, 0.5);
  EXPECT_NEAR(east.x, 1.0, 1e-12);
  const glm::dvec3 west = equirect_direction(0.25, 0.5);
  EXPECT_NEAR(west.x, -1.0, 1e-12);
  EXPECT_NEAR(equirect_direction(0.1, 0.0).y, 1.0, 1e-12);   // top row = zenith
  EXPECT_NEAR(equirect_direction(0.1, 1.0).y, -1.0, 1e-12);  // bottom row = nadir
  for (int a = 1; a < 40; ++a)
    for (int b = 1; b < 20; ++b) {
      const double u = a / 40.0 + 0.003, v = b / 20.0 - 0.002;
      const glm::dvec3 d = equirect_direction(u, v);
      EXPECT_NEAR(glm::length(d), 1.0, 1e-12);
      const glm::dvec2 uv = equirect_uv(d);
      EXPECT_NEAR(uv.x, u, 1e-12);
      EXPECT_NEAR(uv.y, v, 1e-12);
      // The formula of shaders/equirect_to_cube.frag, which samples the map.
      EXPECT_NEAR(0.5 + std::atan2(d.x, -d.z) / (2 * std::numbers::pi), u, 1e-12);
      EXPECT_NEAR(0.5 - std::asin(d.y) / std::numbers::pi, v, 1e-12);
    }
}

TEST(materials_sky, sun_estimate_within_one_degree_in_all_four_quadrants) {
  for (double az : {35.0, 128.0, -57.0, -141.0, 179.0})
    for (double el : {4.0, 27.0, 63.0, 82.0}) {
      const glm::dvec3 sun = dir_from(az, el);
      const Image hdri = synthetic_hdri(512, 256, sun, 1.6);
      const SunEstimate e = estimate_sun(hdri);
      SCOPED_TRACE("azimuth " + std::to_string(az) + " elevation " + std::to_string(el));
      EXPECT_LT(angle_deg(e.direction, sun), 1.0);
      EXPECT_NEAR(e.elevation_deg, el, 1.0);
      // Same quadrant (the reference's bug put sin θ < 0 suns in the wrong hemisphere).
      EXPECT_EQ(e.direction.x > 0, sun.x > 0);
      EXPECT_EQ(e.direction.z > 0, sun.z > 0);
    }
}

TEST(materials_sky, sun_estimate_across_the_seam_and_with_a_point_sun) {
  // A sun exactly on the left/right seam (azimuth 180°, south) and a single-pixel sun.
  const glm::dvec3 sun = dir_from(180.0, 20.0);
  const SunEstimate e = estimate_sun(synthetic_hdri(512, 256, sun, 1.2));
  EXPECT_LT(angle_deg(e.direction, sun), 1.0);
  Image img(256, 128, 3, 0.5f);
  for (int c = 0; c < 3; ++c) img.at(200, 30, c) = 1000.0f;
  const SunEstimate p = estimate_sun(img);
  EXPECT_LE(std::abs(p.pixel_x - 200), 1);  // any window containing the pixel ties
  EXPECT_LE(std::abs(p.pixel_y - 30), 1);
  EXPECT_LT(angle_deg(p.direction, equirect_pixel_direction(200, 30, 256, 128)), 1e-9);
}

TEST(materials_sky, real_daylight_hdris_put_the_sun_above_the_horizon) {
  const std::filesystem::path dir = "/work/shared/data/hdri";
  if (!std::filesystem::exists(dir / "forest.exr")) GTEST_SKIP() << "no HDRIs in " << dir;
  for (const char* name : {"forest.exr", "courtyard.exr", "sunrise.exr", "sunset.exr"}) {
    const Image hdri = read_image(dir / name);
    const SunEstimate e = estimate_sun(hdri);
    SCOPED_TRACE(name);
    EXPECT_GT(e.elevation_deg, 0.0);
    EXPECT_LT(e.elevation_deg, 90.0);
  }
}

TEST(materials_sky, solar_position_known_cases) {
  // Equinox (20 March = day 79), 45° N, solar noon: elevation ≈ 45°, due south (+z).
  SolarPosition p = solar_position(12.0, 45.0, 79);
  EXPECT_NEAR(p.elevation_deg, 45.0, 0.6);
  EXPECT_NEAR(std::fabs(p.azimuth_deg), 180.0, 1e-6);
  EXPECT_GT(p.direction.z, 0.6);
  // Sunrise at the equinox is due east (+x), at 06:00 solar time.
  p = solar_position(6.0, 45.0, 79);
  EXPECT_NEAR(p.elevation_deg, 0.0, 0.6);
  EXPECT_NEAR(p.azimuth_deg, 90.0, 1.0);
  EXPECT_GT(p.direction.x, 0.99);
  // Afternoon sun is in the west.
  EXPECT_LT(solar_position(15.0, 45.0, 79).direction.x, -0.3);
  // Summer solstice (day 172) at 50° N, noon: 90 - 50 + 23.44 = 63.44°.
  EXPECT_NEAR(solar_position(12.0, 50.0, 172).elevation_deg, 63.44, 0.3);
  // Southern hemisphere noon sun is in the north (−z).
  EXPECT_LT(solar_position(12.0, -35.0, 172).direction.z, -0.5);
  EXPECT_NEAR(glm::length(p.direction), 1.0, 1e-12);
}

TEST(materials_sky, preetham_sky_properties) {
  for (double el : {8.0, 35.0, 70.0}) {
    PreethamOptions o;
    o.width = 512, o.height = 256;
    o.sun_direction = dir_from(-110.0, el);
    const PreethamSky sky = make_preetham_sky(o);
    SCOPED_TRACE("elevation " + std::to_string(el));
    for (float v : sky.environment.data) {
      ASSERT_TRUE(std::isfinite(v));
      ASSERT_GE(v, 0.0f);
    }
    // The brightest region is the sun, and estimation recovers its direction.
    const SunEstimate e = estimate_sun(sky.environment);
    EXPECT_LT(angle_deg(e.direction, o.sun_direction), 1.0);
    // Circumsolar brightening: the sky 10° from the sun is brighter than opposite it.
    auto sample = [&](const glm::dvec3& d) {
      const glm::dvec2 uv = equirect_uv(d);
      const int i = std::min(o.width - 1, static_cast<int>(uv.x * o.width));
      const int j = std::min(o.height - 1, static_cast<int>(uv.y * o.height));
      const float* p = sky.environment.px(i, j);
      return glm::dvec3(p[0], p[1], p[2]);
    };
    const glm::dvec3 near = sample(dir_from(-110.0 + 10.0, el));
    const glm::dvec3 far = sample(dir_from(70.0, std::max(el, 20.0)));
    EXPECT_GT(luminance(near.x, near.y, near.z), 2.0 * luminance(far.x, far.y, far.z));
    EXPECT_GT(sky.sun_colour.x, 0.0);
  }
  // High sun: the zenith is bluer than the horizon.
  PreethamOptions o;
  o.width = 256, o.height = 128;
  o.sun_direction = dir_from(20.0, 65.0);
  const PreethamSky sky = make_preetham_sky(o);
  const float* zen = sky.environment.px(10, 0);
  const glm::dvec2 huv = equirect_uv(dir_from(-160.0, 2.0));
  const float* hor = sky.environment.px(static_cast<int>(huv.x * 256), static_cast<int>(huv.y * 128));
  const double zb = zen[2] / (zen[0] + zen[1] + zen[2]), hb = hor[2] / (hor[0] + hor[1] + hor[2]);
  EXPECT_GT(zb, hb + 0.02);
  EXPECT_GT(zen[2], zen[0]);  // and blue, not white
  // The sun is redder near the horizon than high up.
  o.sun_direction = dir_from(20.0, 5.0);
  const PreethamSky low = make_preetham_sky(o);
  EXPECT_GT(low.sun_colour.x / low.sun_colour.z, 1.3 * sky.sun_colour.x / sky.sun_colour.z);
}

TEST(materials_sky, preetham_is_thread_count_independent) {
  PreethamOptions o;
  o.width = 128, o.height = 64;
  o.sun_direction = solar_position(9.5, 48.0, 200).direction;
  Image a, b;
  {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
    a = make_preetham_sky(o).environment;
  }
  {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 2);
    b = make_preetham_sky(o).environment;
  }
  EXPECT_TRUE(a == b);
}

TEST(materials_sky, environment_map_round_trips_through_exr) {
  PreethamOptions o;
  o.width = 64, o.height = 32;
  o.sun_direction = dir_from(45.0, 30.0);
  const Image env = make_preetham_sky(o).environment;
  const std::filesystem::path file = sylva::test::scratch_dir("sky") / "sky.exr";
  write_exr(env, file);
  const Image back = read_image(file);
  EXPECT_TRUE(back == env);  // 32-bit float, lossless
  EXPECT_LT(angle_deg(estimate_sun(back).direction, o.sun_direction), 1.5);  // 5.6° pixels
}
