// Lighting effects: settings, presets, the SSAO kernel and the sun from an HDRI (no GL).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include <glm/geometric.hpp>

#include "pipeline/core/error.h"
#include "stages/render/camera.h"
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

// ---- quality presets: texture costs, far LOD, ground-cover fade --------------------------

TEST(render_effects_unit, low_preset_texture_costs_and_far_lod_are_overridable) {
  RenderParams p;
  p.quality = "high";
  RenderSettings h = RenderSettings::from(p);
  EXPECT_TRUE(h.normal_maps);
  EXPECT_TRUE(h.trilinear);
  EXPECT_DOUBLE_EQ(h.far_lod_distance, 75);
  EXPECT_DOUBLE_EQ(h.lod_distance, 30);
  p.quality = "low";
  RenderSettings l = RenderSettings::from(p);
  EXPECT_FALSE(l.normal_maps);
  EXPECT_FALSE(l.trilinear);
  EXPECT_DOUBLE_EQ(l.far_lod_distance, 40);
  EXPECT_DOUBLE_EQ(l.cover_distance, 25);
  EXPECT_DOUBLE_EQ(l.cover_tint, 0.85);
  p.normal_maps = "true";
  p.texture_filter = "trilinear";
  p.far_lod_distance = 15;
  p.cover_tint = 0;
  l = RenderSettings::from(p);
  EXPECT_TRUE(l.normal_maps);
  EXPECT_TRUE(l.trilinear);
  EXPECT_DOUBLE_EQ(l.far_lod_distance, 15);
  EXPECT_DOUBLE_EQ(l.cover_tint, 0);
  p.quality = "high";
  p.normal_maps = "false";
  p.texture_filter = "bilinear";
  h = RenderSettings::from(p);
  EXPECT_FALSE(h.normal_maps);
  EXPECT_FALSE(h.trilinear);
}

TEST(render_effects_unit, cover_fades_out_over_the_last_fifth_of_its_distance) {
  const double d = 25;
  EXPECT_EQ(cover_fade(0, d), 1.0f);
  EXPECT_EQ(cover_fade(0.8 * d, d), 1.0f);
  EXPECT_EQ(cover_fade(d, d), 0.0f);
  EXPECT_EQ(cover_fade(2 * d, d), 0.0f);
  EXPECT_NEAR(cover_fade(0.9 * d, d), 0.5f, 1e-6);
  float last = 1.0f;
  for (double x = 0.8 * d; x <= d; x += 0.01 * d) {  // smooth and never growing
    const float f = cover_fade(x, d);
    EXPECT_LE(f, last);
    EXPECT_GE(f, 0.0f);
    last = f;
  }
}

namespace {
// One tree batch with three LOD meshes (a triangle each) and instances at 10, 30 and 50 m
// straight ahead of a camera at the origin looking along +z.
RenderScene three_lod_trees() {
  RenderScene s;
  s.name = "test:three-lods";
  for (int l = 0; l < 3; ++l) {
    RenderMesh rm;
    MeshPrimitive p;
    p.material = "bark";
    p.positions = {{-0.5f, 0, 0}, {0.5f, 0, 0}, {0, 1, 0}};
    p.normals = {{0, 0, -1}, {0, 0, -1}, {0, 0, -1}};
    p.uvs = {{0, 0}, {1, 0}, {0.5f, 1}};
    p.indices = {0, 1, 2};
    rm.mesh.name = "lod" + std::to_string(l);
    rm.mesh.primitives.push_back(p);
    s.meshes.push_back(std::move(rm));
  }
  DrawBatch b;
  b.kind = BatchKind::kTree;
  b.lods = {0, 1, 2};
  for (float z : {10.0f, 30.0f, 50.0f}) {
    glm::mat4 m(1);
    m[3] = glm::vec4(0, 0, z, 1);
    b.world_from_object.push_back(m);
    b.instance_ids.push_back(static_cast<uint32_t>(z));
  }
  s.batches.push_back(std::move(b));
  s.finalize();
  return s;
}

// Instance id → the mesh it is drawn with.
std::map<uint32_t, uint32_t> drawn_lods(const RenderScene& s, const RenderSettings& settings) {
  CameraPose pose;
  pose.position = {0, 0.5, 0};
  CameraView view = make_view(pose, 160, 90, 0.1, 300);
  InstanceVisibility vis;
  DrawList list;
  vis.select(s, view, settings, list);
  std::map<uint32_t, uint32_t> out;
  for (const DrawRange& r : list.draws)
    for (uint32_t i = r.first; i < r.first + r.count; ++i) out[list.instances[i].id] = r.mesh;
  return out;
}
}  // namespace

TEST(render_effects_unit, trees_beyond_the_far_lod_distance_use_lod_2) {
  const RenderScene s = three_lod_trees();
  RenderParams p;
  p.quality = "high";  // LOD 0 within 30 m, LOD 1 beyond, no far LOD by distance (75 m)
  auto high = drawn_lods(s, RenderSettings::from(p));
  EXPECT_EQ(high, (std::map<uint32_t, uint32_t>{{10, 0}, {30, 0}, {50, 1}}));
  p.quality = "low";  // LOD 1 everywhere, LOD 2 beyond 40 m
  auto low = drawn_lods(s, RenderSettings::from(p));
  EXPECT_EQ(low, (std::map<uint32_t, uint32_t>{{10, 1}, {30, 1}, {50, 2}}));
  p.far_lod_distance = 20;
  auto nearer = drawn_lods(s, RenderSettings::from(p));
  EXPECT_EQ(nearer, (std::map<uint32_t, uint32_t>{{10, 1}, {30, 2}, {50, 2}}));
}
