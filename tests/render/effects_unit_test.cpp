// Lighting effects: settings, presets, the SSAO kernel and the sun from an HDRI (no GL).
#include <gtest/gtest.h>

#include <cmath>

#include <glm/geometric.hpp>

#include "pipeline/core/error.h"
#include "stages/render/environment.h"
#include "stages/render/renderer.h"

using namespace sylva;
using namespace sylva::render;

namespace {
constexpr double kPi = 3.14159265358979323846;
}

TEST(render_effects_unit, presets_and_switches) {
  RenderParams p;
  p.quality = "high";
  RenderSettings h = RenderSettings::from(p);
  EXPECT_TRUE(h.ssao && h.translucency && h.scattering);
  EXPECT_EQ(h.ssao_kernel, 32);
  EXPECT_EQ(h.scatter_samples, 100);
  EXPECT_DOUBLE_EQ(h.scatter_density, 1.3);
  EXPECT_DOUBLE_EQ(h.scatter_decay, 0.99);
  EXPECT_DOUBLE_EQ(h.scatter_exposure, 0.0015);
  EXPECT_DOUBLE_EQ(h.scatter_max_brightness, 100);
  EXPECT_DOUBLE_EQ(h.ssao_radius, 0.5);
  EXPECT_EQ(h.ssao_blur, 4);
  p.quality = "low";
  RenderSettings l = RenderSettings::from(p);
  EXPECT_FALSE(l.ssao);
  EXPECT_FALSE(l.scattering);
  EXPECT_TRUE(l.translucency);
  p.ssao.enabled = "true";
  p.scattering.enabled = "true";
  p.translucency.enabled = "false";
  l = RenderSettings::from(p);
  EXPECT_TRUE(l.ssao && l.scattering && !l.translucency);
  EXPECT_EQ(l.ssao_kernel, 16);
  p.ssao.kernel_size = kMaxSsaoKernel;
  EXPECT_EQ(RenderSettings::from(p).ssao_kernel, kMaxSsaoKernel);
  p.ssao.kernel_size = kMaxSsaoKernel + 1;
  EXPECT_THROW(RenderSettings::from(p), InputError);
  p.ssao.kernel_size = 0;
  p.scattering.samples = kMaxScatterSamples + 1;
  EXPECT_THROW(RenderSettings::from(p), InputError);
}

TEST(render_effects_unit, ssao_kernel_is_a_deterministic_hemisphere_in_a_fixed_buffer) {
  for (int n : {1, 16, 32, 64, 128}) {
    auto k = make_ssao_kernel(n);
    ASSERT_EQ(static_cast<int>(k.size()), kMaxSsaoKernel);
    EXPECT_EQ(k, make_ssao_kernel(n));
    double mean_len = 0;
    for (int i = 0; i < kMaxSsaoKernel; ++i) {
      if (i >= n) {
        EXPECT_EQ(k[i], glm::vec4(0));
        continue;
      }
      EXPECT_GE(k[i].z, 0.0f);
      EXPECT_LE(glm::length(glm::vec3(k[i])), 1.0f);
      mean_len += glm::length(glm::vec3(k[i])) / n;
    }
    if (n >= 32) {
      EXPECT_LT(mean_len, 0.4) << "samples concentrate near the centre";
    }
  }
  EXPECT_NE(make_ssao_kernel(32)[0], make_ssao_kernel(64)[0]);
}

TEST(render_effects_unit, sun_from_hdri_in_every_quadrant) {
  // the sky convention: u = 0.5 + atan2(x, -z) / 2pi, v = 0.5 - asin(y) / pi
  const int w = 256, h = 128;
  for (int az = 0; az < 360; az += 45)
    for (double el : {10.0, 50.0}) {
      glm::dvec3 d(std::sin(az * kPi / 180) * std::cos(el * kPi / 180), std::sin(el * kPi / 180),
                   -std::cos(az * kPi / 180) * std::cos(el * kPi / 180));
      EquirectImage img;
      img.width = w, img.height = h;
      img.rgb.assign(static_cast<size_t>(w) * h * 3, 1.0f);
      double u = 0.5 + std::atan2(d.x, -d.z) / (2 * kPi), v = 0.5 - std::asin(d.y) / kPi;
      int cx = static_cast<int>(u * w), cy = static_cast<int>(v * h);
      for (int y = cy - 1; y <= cy + 1; ++y)
        for (int x = cx - 1; x <= cx + 1; ++x)
          for (int c = 0; c < 3; ++c) img.rgb[(static_cast<size_t>(y) * w + (x + w) % w) * 3 + c] = 500;
      glm::dvec3 e = sun_from_sky(img);
      double err = std::acos(std::min(1.0, glm::dot(e, d))) * 180 / kPi;
      EXPECT_LT(err, 2.0) << "azimuth " << az << " elevation " << el << ": " << e.x << "," << e.y << "," << e.z;
    }
}
