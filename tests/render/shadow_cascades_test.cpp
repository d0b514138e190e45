// Cascaded shadow maps around the camera (renderer.h fit_cascades): the fit as pure geometry
// (texel size independent of the scene, split depths, bounding-sphere boxes that enclose
// their slice, texel snapping), then analytic renders in process: the shadow of a box pole
// on a plane under a known sun falls where the geometry says, in the first cascade and in a
// far one, and nowhere beyond shadow_distance; the per-cascade cache keeps what it may.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/packing.hpp>

#include "pipeline/core/error.h"
#include "stages/render/camera.h"
#include "stages/render/environment.h"
#include "stages/render/gl_context.h"
#include "stages/render/renderer.h"

using namespace sylva;
using namespace sylva::render;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

RenderSettings settings_for(const std::string& quality, int width = 1400, int height = 780) {
  RenderParams p;
  p.quality = quality;
  p.width = width, p.height = height;
  return RenderSettings::from(p);
}

CameraView view_of(const RenderSettings& s, glm::dvec3 eye, double yaw, double pitch) {
  CameraPose pose;
  pose.position = eye, pose.yaw = yaw, pose.pitch = pitch, pose.fov = s.fov;
  return make_view(pose, s.width, s.height, s.near, s.far);
}

size_t cascade_at(const std::vector<ShadowCascade>& cs, double depth) {
  for (size_t c = 0; c < cs.size(); ++c)
    if (depth <= cs[c].far) return c;
  return cs.size();
}

glm::dvec3 light_point(const ShadowCascade& c, const glm::dvec3& p) {
  return glm::dvec3(c.light_from_world * glm::dvec4(p, 1.0));
}

// Light-space axes of a cascade (unit, world): rows of its matrix times the box size.
glm::dvec3 light_axis(const ShadowCascade& c, int row) {
  glm::dvec3 a(c.light_from_world[0][row], c.light_from_world[1][row], c.light_from_world[2][row]);
  return a * (row == 2 ? -c.depth_range : c.radius);
}

// The 8 corners of the view frustum between planar depths z0 and z1 (world).
std::vector<glm::dvec3> slice_corners(const CameraView& v, double z0, double z1) {
  const glm::dmat4 world_from_camera = v.world_from_camera_gl();
  const double tx = 1 / v.clip_from_camera[0][0], ty = 1 / v.clip_from_camera[1][1];
  std::vector<glm::dvec3> out;
  for (double z : {z0, z1})
    for (int sx : {-1, 1})
      for (int sy : {-1, 1})
        out.push_back(glm::dvec3(world_from_camera * glm::dvec4(sx * tx * z, sy * ty * z, -z, 1.0)));
  return out;
}

}  // namespace

// ---- the fit ---------------------------------------------------------------------------

// The texel at a view depth is that of the cascade holding it, whose sphere depends on the
// view only; a cascade whose sphere would hold the whole scene takes the scene's box instead
// (finer: the low preset's far cascade in a 1 ha scene), never a coarser one.
TEST(render_shadow_cascades, texel_near_the_camera_does_not_depend_on_the_scene_size) {
  for (const char* quality : {"high", "low"})
    for (double depth : {5.0, 10.0}) {
      const RenderSettings s = settings_for(quality);
      const CameraView v = view_of(s, {3, 1.7, -2}, 30, -5);
      std::vector<double> texels;
      std::vector<bool> fits;
      for (double width : {100.0, 1000.0, 10000.0}) {
        const glm::dvec3 lo(-width / 2, -2, -width / 2), hi(width / 2, 30, width / 2);
        const auto cs = fit_cascades(v, s, lo, hi);
        ASSERT_EQ(cs.size(), static_cast<size_t>(s.shadow_cascades));
        const size_t c = cascade_at(cs, depth);
        ASSERT_LT(c, cs.size());
        texels.push_back(cs[c].texel), fits.push_back(cs[c].fits_scene);
        // the old single map: the scene box's bounding sphere on a 4096² (high) / 2048² (low) map
        const double old_texel = 2 * std::max(0.5 * glm::length(hi - lo), 1.0) / (std::string(quality) == "high" ? 4096 : 2048);
        std::printf("%s, %5.0f m box: texel at %2.0f m %.4f m (cascade %zu of %zu%s; whole-scene map %.4f m)\n",
                    quality, width, depth, cs[c].texel, c, cs.size(), cs[c].fits_scene ? ", the scene's box" : "",
                    old_texel);
        // finer than the old map near the camera: both presets at 5 m, high at 10 m (low's
        // second cascade starts at 9 m and is the scene's 1024² box in a 1 ha scene)
        if (width == 100.0 && (depth < 6 || std::string(quality) == "high")) {
          EXPECT_LT(cs[c].texel, old_texel);
        }
      }
      EXPECT_FALSE(fits[1] || fits[2]);
      EXPECT_EQ(texels[1], texels[2]);
      if (fits[0]) {
        EXPECT_LT(texels[0], texels[1]);
      } else {
        EXPECT_EQ(texels[0], texels[1]);
      }
      // the high preset's cascade at 10 m is a sphere's even in a 1 ha scene
      if (std::string(quality) == "high") {
        EXPECT_FALSE(fits[0]);
      }
    }
}

TEST(render_shadow_cascades, splits_are_monotonic_and_cover_near_to_shadow_distance) {
  RenderSettings s = settings_for("high", 640, 360);
  const CameraView v = view_of(s, {0, 2, 0}, 0, 0);
  const glm::dvec3 lo(-50, 0, -50), hi(50, 25, 50);
  for (int n = 1; n <= kMaxShadowCascades; ++n)
    for (double lambda : {0.0, 0.5, 0.75, 1.0})
      for (double distance : {50.0, 200.0, 1000.0}) {
        s.shadow_cascades = n, s.shadow_split_lambda = lambda, s.shadow_distance = distance;
        const auto cs = fit_cascades(v, s, lo, hi);
        ASSERT_EQ(cs.size(), static_cast<size_t>(n));
        const double end = std::min(distance, s.far);
        EXPECT_EQ(cs.front().near, s.near);
        EXPECT_EQ(cs.back().far, end);
        for (int c = 0; c < n; ++c) {
          EXPECT_LT(cs[c].near, cs[c].far);
          if (c + 1 < n) {
            EXPECT_EQ(cs[c].far, cs[c + 1].near);
          }
          if (c > 0) {
            EXPECT_GE(cs[c].radius, cs[c - 1].radius);
          }
          if (c > 0 && cs[c - 1].fits_scene) {
            EXPECT_TRUE(cs[c].fits_scene);
          }
          // the scheme's end points: uniform and logarithmic
          const double t = static_cast<double>(c + 1) / n;
          if (lambda == 0.0) {
            EXPECT_NEAR(cs[c].far, s.near + (end - s.near) * t, 1e-9 * end);
          }
          if (lambda == 1.0) {
            EXPECT_NEAR(cs[c].far, s.near * std::pow(end / s.near, t), 1e-9 * end);
          }
        }
      }
  // Each light box encloses its slice (with the band where the previous cascade blends into
  // it), and reaches towards the sun up to the scene's top above every point of the slice.
  s.shadow_cascades = 3, s.shadow_split_lambda = 0.75, s.shadow_distance = 200;
  for (double yaw : {0.0, 77.0, 200.0})
    for (double pitch : {-40.0, 0.0, 35.0}) {
      const CameraView w = view_of(s, {12, 3, -7}, yaw, pitch);
      const auto cs = fit_cascades(w, s, lo, hi);
      const glm::dvec3 sun = glm::normalize(s.sun_direction);
      for (size_t c = 0; c < cs.size(); ++c) {
        const double z0 = c == 0 ? cs[c].near : cs[c].near - kCascadeBlend * (cs[c].near - cs[c - 1].near);
        std::vector<glm::dvec3> points = slice_corners(w, z0, cs[c].far);
        if (cs[c].fits_scene) {  // the scene's box: every corner of the scene instead
          points.clear();
          for (int k = 0; k < 8; ++k)
            points.push_back({(k & 1) ? hi.x : lo.x, (k & 2) ? hi.y : lo.y, (k & 4) ? hi.z : lo.z});
        }
        for (const glm::dvec3& p : points) {
          const glm::dvec3 l = light_point(cs[c], p);
          EXPECT_LE(std::abs(l.x), 1.0) << "cascade " << c;
          EXPECT_LE(std::abs(l.y), 1.0) << "cascade " << c;
          EXPECT_GE(l.z, 0.0) << "cascade " << c;
          EXPECT_LE(l.z, 1.0) << "cascade " << c;
          // a caster at the scene's top on the way to the sun (where that is inside the scene)
          const glm::dvec3 top = p + sun * ((hi.y - p.y) / sun.y);
          if (p.y < hi.y && top.x >= lo.x && top.x <= hi.x && top.z >= lo.z && top.z <= hi.z) {
            EXPECT_GE(light_point(cs[c], top).z, 0.0) << "cascade " << c << ": the caster above is cut off";
          }
        }
      }
    }
}

TEST(render_shadow_cascades, snapped_boxes_stay_put_under_sub_cell_moves_and_keep_their_size_when_turning) {
  const RenderSettings s = settings_for("high");
  const glm::dvec3 lo(-50, 0, -50), hi(50, 25, 50);
  const double yaw = 40, pitch = -10;
  const double cell = std::floor(s.shadow_map_size / static_cast<double>(kCascadeCellShare));  // texels
  ASSERT_GE(cell, 2.0);
  glm::dvec3 eye(1.3, 1.7, 2.1);
  // centre cascade 0 in its cell: moves of less than half a cell across the light
  // (perpendicular to the sun) then keep every box identical
  auto cs = fit_cascades(view_of(s, eye, yaw, pitch), s, lo, hi);
  {
    const ShadowCascade& c0 = cs[0];
    const glm::dvec3 ax = light_axis(c0, 0), ay = light_axis(c0, 1);
    // the unsnapped centre (the sphere's, on the axis) in cells: shift the eye by its residual
    const CameraView v0 = view_of(s, eye, yaw, pitch);
    const double tx = 1 / v0.clip_from_camera[0][0], ty = 1 / v0.clip_from_camera[1][1];
    const double k2 = tx * tx + ty * ty, lo0 = c0.near, hi0 = c0.far;
    const double zc = std::min(hi0, 0.5 * (hi0 + lo0) * (1 + k2));
    const glm::dvec3 raw = eye + forward_of(v0.pose) * zc;
    const double step = cell * c0.texel;
    const double rx = glm::dot(raw, ax) / step, ry = glm::dot(raw, ay) / step;
    eye -= ax * ((rx - std::round(rx)) * step) + ay * ((ry - std::round(ry)) * step);
  }
  cs = fit_cascades(view_of(s, eye, yaw, pitch), s, lo, hi);
  const glm::dvec3 ax = light_axis(cs[0], 0), ay = light_axis(cs[0], 1);
  for (double fx : {-0.4, 0.0, 0.4})
    for (double fy : {-0.4, 0.0, 0.4}) {
      const glm::dvec3 moved = eye + (fx * ax + fy * ay) * (cell * cs[0].texel);
      const auto m = fit_cascades(view_of(s, moved, yaw, pitch), s, lo, hi);
      EXPECT_TRUE(m[0].same_box(cs[0])) << fx << ", " << fy;
      EXPECT_EQ(m[0].light_from_world, cs[0].light_from_world);
    }
  // Any sub-cell move: each box is the same or moved by whole cells of its own grid (at most
  // one per axis), never by a fraction of a texel (which would make its texels crawl).
  int same = 0, total = 0;
  for (int i = 0; i < 100; ++i) {
    const glm::dvec3 step(0.9 * std::sin(i * 1.7), 0.3 * std::cos(i * 0.9), 0.9 * std::cos(i * 2.3));
    const glm::dvec3 moved = eye + step * (cell * cs[0].texel * 0.5);
    const auto m = fit_cascades(view_of(s, moved, yaw, pitch), s, lo, hi);
    for (size_t c = 0; c < cs.size(); ++c) {
      ++total;
      if (m[c].same_box(cs[c])) { ++same; continue; }
      const glm::dvec3 shift = (m[c].centre - cs[c].centre) / (cell * cs[c].texel);
      const double sx = glm::dot(shift, light_axis(cs[c], 0)), sy = glm::dot(shift, light_axis(cs[c], 1));
      EXPECT_NEAR(sx, std::round(sx), 1e-6) << "cascade " << c;
      EXPECT_NEAR(sy, std::round(sy), 1e-6) << "cascade " << c;
      EXPECT_LE(std::abs(sx), 1.0 + 1e-6);
      EXPECT_LE(std::abs(sy), 1.0 + 1e-6);
      EXPECT_EQ(m[c].radius, cs[c].radius);
    }
  }
  std::printf("sub-cell moves: %d of %d cascade boxes unchanged\n", same, total);
  EXPECT_GE(same, total / 2);
  // the box holds its sphere wherever the sphere's centre lies in its cell: the same texel as
  // a texel-snapped box but for the cell (a 1.6 % larger texel at 64 cells a side)
  for (const ShadowCascade& c : cs) {
    if (c.fits_scene) continue;
    EXPECT_LT(c.texel * s.shadow_map_size / (2 * c.radius), 1.0 + 1e-12);
  }
  // turning: every cascade keeps its size (and texel), whatever the direction
  for (double y = 0; y < 360; y += 23)
    for (double p = -60; p <= 60; p += 30) {
      const auto m = fit_cascades(view_of(s, eye, y, p), s, lo, hi);
      for (size_t c = 0; c < cs.size(); ++c) {
        EXPECT_EQ(m[c].radius, cs[c].radius);
        EXPECT_EQ(m[c].texel, cs[c].texel);
      }
    }
  // A far cascade whose sphere would hold the whole (small) scene uses the scene's box: finer
  // than the sphere's, and the same for every view (rendered once).
  RenderSettings far = s;
  far.shadow_distance = 200;
  const auto a = fit_cascades(view_of(far, eye, yaw, pitch), far, lo, hi);
  const auto b = fit_cascades(view_of(far, eye + glm::dvec3(20, 0, -13), yaw + 100, pitch + 20), far, lo, hi);
  ASSERT_EQ(a.size(), 3u);
  EXPECT_FALSE(a[0].fits_scene);
  EXPECT_TRUE(a[2].fits_scene);
  EXPECT_TRUE(a[2].same_box(b[2]));
  EXPECT_FALSE(a[0].same_box(b[0]));
  // a big scene: the sphere's box, whose texel does not depend on the scene's size
  const auto big = fit_cascades(view_of(far, eye, yaw, pitch), far, 100.0 * lo, 100.0 * hi);
  EXPECT_FALSE(big[2].fits_scene);
  EXPECT_GT(big[2].texel, a[2].texel);
  // no cascades without shadows
  RenderSettings off = s;
  off.shadow_map_size = 0;
  EXPECT_TRUE(fit_cascades(view_of(off, eye, yaw, pitch), off, lo, hi).empty());
}

// ---- analytic renders ------------------------------------------------------------------

namespace {

GlContext& gl() {
  static GlContext context(Backend::kOsmesa);
  return context;
}

EquirectImage grey_sky() {
  EquirectImage sky;
  sky.width = 16, sky.height = 8;
  sky.rgb.assign(static_cast<size_t>(sky.width) * sky.height * 3, 0.5f);
  return sky;
}

// A box pole of half width `hw` and height `h` standing on the ground at (x, z).
struct Pole {
  double x, z, hw, h;
};

void add_box(MeshPrimitive& p, glm::vec3 lo, glm::vec3 hi) {
  const glm::vec3 c[8] = {{lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {hi.x, hi.y, lo.z}, {lo.x, hi.y, lo.z},
                          {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z}, {hi.x, hi.y, hi.z}, {lo.x, hi.y, hi.z}};
  // faces (counter-clockwise from outside) with their normals
  const int f[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 4, 7, 3}, {1, 2, 6, 5}, {3, 7, 6, 2}, {0, 1, 5, 4}};
  const glm::vec3 n[6] = {{0, 0, -1}, {0, 0, 1}, {-1, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}};
  for (int i = 0; i < 6; ++i) {
    const uint32_t base = static_cast<uint32_t>(p.positions.size());
    for (int k = 0; k < 4; ++k) p.positions.push_back(c[f[i][k]]), p.normals.push_back(n[i]);
    for (uint32_t k : {0u, 1u, 2u, 0u, 2u, 3u}) p.indices.push_back(base + k);
  }
}

// A 4 km "plain" ground at y = 0 (a shadow caster too: it must not shade itself) and the poles
// (plant ids 1, 2, ...), untextured grey.
RenderScene pole_scene(const std::vector<Pole>& poles) {
  RenderScene s;
  MeshPrimitive ground;
  ground.material = "plain";
  const float h = 2000;
  ground.positions = {{-h, 0, -h}, {h, 0, -h}, {h, 0, h}, {-h, 0, h}};
  ground.normals.assign(4, glm::vec3(0, 1, 0));
  ground.indices = {0, 2, 1, 0, 3, 2};
  RenderMesh gm;
  gm.mesh.name = "ground";
  gm.mesh.primitives.push_back(ground);
  s.meshes.push_back(gm);
  DrawBatch gb;
  gb.kind = BatchKind::kTerrain;
  gb.lods = {0};
  gb.world_from_object = {glm::mat4(1)};
  gb.instance_ids = {kTerrainIdBase};
  s.batches.push_back(gb);
  for (size_t i = 0; i < poles.size(); ++i) {
    const Pole& p = poles[i];
    MeshPrimitive box;
    box.material = "plain";
    add_box(box, glm::vec3(p.x - p.hw, 0, p.z - p.hw), glm::vec3(p.x + p.hw, p.h, p.z + p.hw));
    RenderMesh m;
    m.mesh.name = "pole" + std::to_string(i);
    m.mesh.primitives.push_back(box);
    s.meshes.push_back(m);
    DrawBatch b;
    b.kind = BatchKind::kTree;
    b.lods = {static_cast<uint32_t>(s.meshes.size() - 1)};
    b.world_from_object = {glm::mat4(1)};
    b.instance_ids = {static_cast<uint32_t>(i + 1)};
    s.batches.push_back(b);
  }
  s.finalize();
  return s;
}

// Where the ray from ground point p towards the sun meets the pole grown by `margin` (m).
bool shaded_by(const Pole& pole, const glm::dvec3& p, const glm::dvec3& sun, double margin) {
  const glm::dvec3 lo(pole.x - pole.hw - margin, -1, pole.z - pole.hw - margin);
  const glm::dvec3 hi(pole.x + pole.hw + margin, pole.h + margin, pole.z + pole.hw + margin);
  double t0 = 0, t1 = 1e9;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(sun[a]) < 1e-12) {
      if (p[a] < lo[a] || p[a] > hi[a]) return false;
      continue;
    }
    double ta = (lo[a] - p[a]) / sun[a], tb = (hi[a] - p[a]) / sun[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta), t1 = std::min(t1, tb);
  }
  return t0 <= t1;
}

struct GroundStats {
  int shadow = 0, lit = 0;
  double shadow_worst = 0, lit_worst = 0;  // largest |R - expected| / expected
  double shadow_mean = 0, lit_mean = 0;    // mean R
  size_t cascade_min = 99, cascade_max = 0;  // of the shadowed pixels
};

// Renders `view` and compares every ground pixel's red channel with the analytic value: lit
// (ambient + n·l) where no pole is within `margin` of the ray to the sun, ambient only where
// the ray meets the pole shrunk by `margin`; pixels between are skipped.
GroundStats measure(Renderer& r, const CameraView& view, const std::vector<Pole>& poles,
                    double margin, bool expect_shadow) {
  FrameImage img;
  r.render(view, img);
  const RenderSettings& s = r.settings();
  const glm::dvec3 sun = glm::normalize(s.sun_direction);
  const double albedo = 0.5;
  const double lit_value = albedo * (s.ambient + sun.y * s.sun_colour.r);
  const double shadow_value = albedo * s.ambient;
  const glm::dmat4 world_from_camera = view.world_from_camera_gl();
  const glm::dvec3 eye = view.pose.position;
  const auto& cs = r.shadow_cascades();
  GroundStats g;
  for (int y = 0; y < view.height; ++y)
    for (int x = 0; x < view.width; ++x) {
      const size_t i = static_cast<size_t>(y) * view.width + x;
      if (img.instance[i] != kTerrainIdBase) continue;
      const glm::dvec3 dir = glm::dvec3(world_from_camera * glm::dvec4((x + 0.5 - view.cx) / view.fx,
                                                                       -(y + 0.5 - view.cy) / view.fy, -1, 0));
      if (dir.y >= 0) continue;
      const glm::dvec3 p = eye + dir * (-eye.y / dir.y);  // planar depth = the ray parameter
      const double depth = -eye.y / dir.y;
      bool inside = false, near_edge = false;
      for (const Pole& pole : poles) {
        inside = inside || shaded_by({pole.x, pole.z, pole.hw - margin, pole.h - margin}, p, sun, 0);
        near_edge = near_edge || shaded_by(pole, p, sun, margin);
      }
      const double red = glm::unpackHalf1x16(img.rgba[i * 4]);
      if (inside && expect_shadow) {
        ++g.shadow;
        g.shadow_mean += red;
        g.shadow_worst = std::max(g.shadow_worst, std::abs(red - shadow_value) / shadow_value);
        const size_t c = cascade_at(cs, depth);
        g.cascade_min = std::min(g.cascade_min, c), g.cascade_max = std::max(g.cascade_max, c);
      } else if (!near_edge || (inside && !expect_shadow)) {
        if (depth > 0.85 * s.far) continue;
        ++g.lit;
        g.lit_mean += red;
        g.lit_worst = std::max(g.lit_worst, std::abs(red - lit_value) / lit_value);
      }
    }
  if (g.shadow) g.shadow_mean /= g.shadow;
  if (g.lit) g.lit_mean /= g.lit;
  std::printf("  %d shadow pixels (mean R %.4f, expected %.4f, worst %.3f, cascades %zu-%zu), "
              "%d lit (mean %.4f, expected %.4f, worst %.3f)\n",
              g.shadow, g.shadow_mean, shadow_value, g.shadow_worst, g.cascade_min, g.cascade_max,
              g.lit, g.lit_mean, lit_value, g.lit_worst);
  return g;
}

RenderSettings analytic_settings(int width, int height) {
  RenderParams p;
  p.quality = "high";
  p.width = width, p.height = height;
  p.ssao.enabled = p.scattering.enabled = p.translucency.enabled = "false";
  p.sun_direction = {0.5, 1.0, -0.3};
  RenderSettings s = RenderSettings::from(p);
  s.terrain_haze = 0;
  return s;
}

}  // namespace

TEST(render_shadow_cascades, a_pole_casts_its_shadow_where_geometry_says_in_the_first_cascade) {
  gl();
  const RenderSettings s = analytic_settings(320, 180);
  const std::vector<Pole> poles = {{0.0, 6.0, 0.3, 3.0}};
  const RenderScene scene = pole_scene(poles);
  Renderer r(s, scene, grey_sky());
  const CameraView view = view_of(s, {0.5, 3, 0}, 0, -25);
  // a band of a few texels of cascade 0 (plus the depth bias along the ground) is ambiguous
  std::printf("first cascade:\n");
  const GroundStats g = measure(r, view, poles, 0.08, true);
  EXPECT_GT(g.shadow, 200);
  EXPECT_GT(g.lit, 10000);
  EXPECT_EQ(g.cascade_max, 0u);
  EXPECT_LT(g.shadow_worst, 0.02) << "light leaks into the shadow (peter-panning or holes)";
  EXPECT_LT(g.lit_worst, 0.01) << "lit ground is shadowed (acne)";
}

TEST(render_shadow_cascades, a_pole_casts_its_shadow_in_a_far_cascade_and_none_beyond_shadow_distance) {
  gl();
  RenderSettings s = analytic_settings(480, 270);
  const std::vector<Pole> poles = {{0.0, 110.0, 3.0, 25.0}};
  const RenderScene scene = pole_scene(poles);
  const CameraView view = view_of(s, {0, 40, 0}, 0, -20);
  {
    Renderer r(s, scene, grey_sky());
    std::printf("far cascade:\n");
    const GroundStats g = measure(r, view, poles, 0.6, true);
    EXPECT_GT(g.shadow, 100);
    EXPECT_GT(g.lit, 10000);
    EXPECT_GE(g.cascade_min, 1u) << "the shadow lies in a far cascade";
    EXPECT_EQ(g.cascade_max, r.shadow_cascades().size() - 1);
    EXPECT_LT(g.shadow_worst, 0.02);
    EXPECT_LT(g.lit_worst, 0.01);
  }
  {
    // the same view with the cascades ending at 80 m: the pole's shadow (at ~117 m of view
    // depth) is gone, and the ground there is exactly as bright as lit ground
    s.shadow_distance = 80;
    Renderer r(s, scene, grey_sky());
    std::printf("beyond shadow_distance:\n");
    const GroundStats g = measure(r, view, poles, 0.6, false);
    EXPECT_EQ(g.shadow, 0);
    EXPECT_GT(g.lit, 10000);
    EXPECT_LT(g.lit_worst, 0.01) << "shadow beyond shadow_distance";
  }
}

TEST(render_shadow_cascades, cascades_are_re_rendered_only_when_their_box_moves) {
  gl();
  const RenderSettings s = analytic_settings(160, 90);
  const std::vector<Pole> poles = {{0.0, 6.0, 0.3, 3.0}, {-5.0, 30.0, 1.0, 8.0}};
  const RenderScene scene = pole_scene(poles);
  Renderer r(s, scene, grey_sky());
  const CameraView a = view_of(s, {0.5, 3, 0}, 0, -25), b = view_of(s, {0.5, 3, 0}, 60, -10);
  FrameImage first, img;
  PassTimes t;
  r.render(a, first, &t);
  EXPECT_EQ(t.shadow_cascades_drawn, static_cast<uint32_t>(s.shadow_cascades));
  EXPECT_GT(t.shadow_triangles, 0u);
  r.render(a, img, &t);  // the same view: every map is kept
  EXPECT_EQ(t.shadow_cascades_drawn, 0u);
  EXPECT_EQ(t.shadow_triangles, 0u);
  EXPECT_TRUE(img.rgba == first.rgba);
  r.render(b, img, &t);  // turned: the spheres' centres move
  EXPECT_EQ(t.shadow_cascades_drawn, static_cast<uint32_t>(s.shadow_cascades));
  r.render(a, img, &t);  // back: re-rendered maps give the same frame as the first
  EXPECT_TRUE(img.rgba == first.rgba);
  EXPECT_EQ(r.light_from_world(), glm::mat4(r.shadow_cascades()[0].light_from_world));
}

// A camera walking and slowly turning (4 cm and 0.2° a frame, a path at 30 fps): the maps
// are kept for several frames, and every frame is the frame a renderer with no maps yet
// makes of the same view, bit for bit; a map the view's receivers have left is drawn again.
TEST(render_shadow_cascades, a_walking_camera_keeps_its_maps_while_they_serve_it_and_the_frames_are_unchanged) {
  gl();
  RenderSettings s = analytic_settings(160, 90);
  s.sun_direction = glm::normalize(glm::dvec3(0.6, 0.35, -0.5));  // low: long shadows
  std::vector<Pole> poles;
  for (int i = -12; i <= 12; ++i)
    for (int j = -12; j <= 12; ++j)
      poles.push_back({i * 2.5 + 0.4 * j, j * 2.5 - 0.3 * i, 0.2, 2.0 + ((i * 5 + j * 3) & 7) * 1.5});
  const RenderScene scene = pole_scene(poles);
  Renderer walker(s, scene, grey_sky());
  const int frames = 16;
  uint32_t drawn = 0;
  for (int f = 0; f < frames; ++f) {
    const double yaw = 20 + 0.2 * f;
    const glm::dvec3 eye(0.5 + 0.04 * f * std::sin(yaw * kDeg), 1.7, -0.04 * f * std::cos(yaw * kDeg));
    const CameraView v = view_of(s, eye, yaw, -8);
    FrameImage a, b;
    PassTimes t;
    walker.render(v, a, &t);
    drawn += t.shadow_cascades_drawn;
    Renderer fresh(s, scene, grey_sky());
    fresh.render(v, b);
    ASSERT_TRUE(a.rgba == b.rgba) << "frame " << f;
    ASSERT_TRUE(a.depth == b.depth) << "frame " << f;
  }
  const uint32_t every = static_cast<uint32_t>(frames * s.shadow_cascades);
  std::printf("walking camera: %u of %u cascade maps drawn in %d frames\n", drawn, every, frames);
  EXPECT_LT(drawn, every / 2);
  // a view whose receivers lie elsewhere in the same boxes is not served by the kept maps
  const auto near = fit_cascades(view_of(s, {0.5, 1.7, 0}, 20, -8), s, glm::dvec3(scene.bounds_min), glm::dvec3(scene.bounds_max));
  const auto back = fit_cascades(view_of(s, {0.5, 1.7, 0}, 200, -8), s, glm::dvec3(scene.bounds_min), glm::dvec3(scene.bounds_max));
  for (size_t c = 0; c < near.size(); ++c) {
    EXPECT_TRUE(near[c].serves(near[c]));
    if (!near[c].fits_scene) {
      EXPECT_FALSE(near[c].serves(back[c])) << "cascade " << c;
    }
  }
}

// ---- streamed meshes ---------------------------------------------------------------------

namespace {

// Hands out the pole meshes on demand, as a streaming visibility does (GpuScene reads them in
// batches, the next batch on a worker while this thread uploads the current one), counting
// the batches and failing the `fail_batch`-th (0: none).
class StreamedPoles final : public Visibility {
 public:
  explicit StreamedPoles(int fail_batch) : fail_batch_(fail_batch) {}
  void select(const RenderScene& scene, const CameraView& view, const RenderSettings& s, DrawList& out) override {
    inner_.select(scene, view, s, out);
  }
  void prefetch(const RenderScene&, const std::vector<uint32_t>& indices) override {
    const int batch = ++batches;
    if (std::this_thread::get_id() != renderer_thread_) ++off_thread;
    if (batch == fail_batch_) throw IoError("pole mesh " + std::to_string(indices.at(0)) + ": cannot be read");
  }
  std::atomic<int> batches{0}, off_thread{0};

 private:
  InstanceVisibility inner_;
  int fail_batch_;
  std::thread::id renderer_thread_ = std::this_thread::get_id();
};

}  // namespace

// Meshes uploaded as draws first need them, read batch by batch (the second batch and later
// on a worker when one is free): the same frame as the scene uploaded whole; a batch that
// fails to read, wherever it was read, fails the frame with its error (the renderer exits 3
// on an IoError) instead of drawing without it.
TEST(render_shadow_cascades, streamed_meshes_give_the_held_scenes_frame_and_a_failed_read_fails_it) {
  gl();
  const RenderSettings s = analytic_settings(160, 90);
  std::vector<Pole> poles;
  for (int i = -6; i <= 6; ++i)
    for (int j = -6; j <= 6; ++j) poles.push_back({i * 3.0 + 0.2 * j, j * 3.0 - 0.1 * i, 0.2, 2.0 + ((i + 2 * j) & 3)});
  const RenderScene held = pole_scene(poles);
  RenderScene streamed = held;
  streamed.streamed = true;
  const CameraView v = view_of(s, {0.5, 1.7, -8}, 15, -10);
  FrameImage whole, img;
  Renderer(s, held, grey_sky()).render(v, whole);
  StreamedPoles reads(0);
  Renderer(s, streamed, grey_sky(), &reads).render(v, img);
  // (whether a batch is read on a worker or, when none is free, by this thread in the wait
  // is up to the scheduler: counted, not asserted)
  EXPECT_GE(reads.batches.load(), 3);
  std::printf("streamed poles: %d batches, %d read on a worker\n", reads.batches.load(), reads.off_thread.load());
  EXPECT_TRUE(img.rgba == whole.rgba);
  EXPECT_TRUE(img.depth == whole.depth);
  for (int fail = 1; fail <= reads.batches.load(); ++fail) {
    StreamedPoles failing(fail);
    Renderer r(s, streamed, grey_sky(), &failing);
    EXPECT_THROW(r.render(v, img), IoError) << "batch " << fail;
  }
}

// ---- caster culling and the scissor -----------------------------------------------------

namespace {

// A seeded uniform stream in [0, 1) (an LCG: the same numbers everywhere).
struct Uniform {
  uint64_t state;
  double operator()() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  }
};

// `count` points of `view`'s frustum between view depths z0 and z1 (corners and edges often:
// the slice's extremes) lie inside the map `sc` was drawn for: its caster planes (and slack)
// by 3 texels, and each point's texel 3 texels inside its drawn rectangle (normal offset 1.5
// texels, PCF one more, and rounding).
::testing::AssertionResult receivers_inside(const ShadowCascade& sc, const CameraView& view, double z0, double z1,
                                            int map_size, Uniform& uniform, int count) {
  const double tx = 1 / view.clip_from_camera[0][0], ty = 1 / view.clip_from_camera[1][1];
  const glm::dmat4 world_from_camera = view.world_from_camera_gl();
  const glm::ivec4& r = sc.drawn_rect();
  for (int k = 0; k < count; ++k) {
    auto pick = [&]() { const double u = uniform(); return u < 0.2 ? 0.0 : u > 0.8 ? 1.0 : u; };
    const double z = z0 + (z1 - z0) * pick();
    const glm::dvec3 p(world_from_camera * glm::dvec4((2 * pick() - 1) * tx * z, (2 * pick() - 1) * ty * z, -z, 1));
    for (const glm::dvec4& pl : sc.caster_planes)
      if (glm::dot(glm::dvec3(pl), p) + pl.w + sc.slack < 3.0 * sc.texel)
        return ::testing::AssertionFailure() << "point at depth " << z << " outside a caster plane";
    const glm::dvec3 l = light_point(sc, p);
    const double u = (l.x * 0.5 + 0.5) * map_size, w = (l.y * 0.5 + 0.5) * map_size;
    if (u - 3 < r.x || w - 3 < r.y || u + 3 > r.z || w + 3 > r.w)
      return ::testing::AssertionFailure() << "texel (" << u << ", " << w << ") outside the drawn rectangle";
  }
  return ::testing::AssertionSuccess();
}

}  // namespace

// Every point a cascade is read for (its slice of the view frustum, from where the previous
// cascade starts blending into it) lies inside its caster planes by their reach, and every
// texel its lookup reads (normal offset 1.5 texels, PCF one more) inside its texel rectangle;
// the culling is tighter than the light box (planes, a rectangle smaller than the map).
TEST(render_shadow_cascades, caster_planes_and_texel_rectangle_hold_every_receiver) {
  const RenderSettings s = settings_for("high");
  const glm::dvec3 lo(-500, 0, -500), hi(500, 30, 500);
  Uniform uniform{12345};
  int smaller = 0, cascades = 0;
  for (int v = 0; v < 24; ++v) {
    const CameraView view = view_of(s, {uniform() * 100 - 50, 1 + uniform() * 20, uniform() * 100 - 50},
                                    uniform() * 360, uniform() * 100 - 50);
    const auto cs = fit_cascades(view, s, lo, hi);
    for (size_t c = 0; c < cs.size(); ++c) {
      const ShadowCascade& sc = cs[c];
      ASSERT_FALSE(sc.fits_scene);
      EXPECT_FALSE(sc.caster_planes.empty());
      ++cascades;
      const glm::ivec4 r = sc.texel_rect;
      if ((r.z - r.x) * static_cast<int64_t>(r.w - r.y) < static_cast<int64_t>(s.shadow_map_size) * s.shadow_map_size)
        ++smaller;
      const double z0 = c == 0 ? sc.near : sc.near - kCascadeBlend * (sc.near - (c == 1 ? view.near : cs[c - 2].far));
      ASSERT_TRUE(receivers_inside(sc, view, z0, sc.far, s.shadow_map_size, uniform, 400)) << "view " << v << " cascade " << c;
    }
  }
  std::printf("%d of %d cascades draw into less than their whole map\n", smaller, cascades);
  EXPECT_GT(smaller, cascades / 2);
}

// ShadowCascade::serves is sound: whenever a map drawn for one view is kept for a nearby one
// (a step and a turn of a walking or looking-around camera), every point the nearby view
// reads that cascade for lies inside the kept map's caster planes and its texels inside the
// kept map's rectangle (by the same 3 texels as above); and it keeps maps often enough to
// matter.
TEST(render_shadow_cascades, a_kept_map_holds_every_receiver_of_the_view_it_serves) {
  const RenderSettings s = settings_for("high");
  const glm::dvec3 lo(-500, 0, -500), hi(500, 30, 500);
  Uniform uniform{777};
  int kept = 0, pairs = 0, kept_slack = 0, pairs_slack = 0;
  for (int v = 0; v < 40; ++v) {
    const glm::dvec3 eye(uniform() * 100 - 50, 1 + uniform() * 3, uniform() * 100 - 50);
    const double yaw = uniform() * 360, pitch = uniform() * 30 - 15;
    auto drawn = fit_cascades(view_of(s, eye, yaw, pitch), s, lo, hi);
    if (v % 4 < 3)  // drawn for a walking camera (with slack); the others as for a jump
      for (ShadowCascade& c : drawn) c.slack = c.cell;
    for (int step = 1; step <= 8; ++step) {
      // up to 8 frames of a walk (4 cm) and turn (0.2-1.6°), or a faster turn
      const double turn = (v % 2 ? 0.2 : 1.0) * step * (uniform() - 0.3);
      const glm::dvec3 moved = eye + glm::dvec3(uniform() - 0.5, 0.1 * (uniform() - 0.5), uniform() - 0.5) * (0.08 * step);
      const CameraView view = view_of(s, moved, yaw + turn, pitch + 0.3 * turn);
      const auto now = fit_cascades(view, s, lo, hi);
      for (size_t c = 0; c < now.size(); ++c) {
        ++pairs;
        pairs_slack += drawn[c].slack > 0;
        if (!drawn[c].serves(now[c])) continue;
        ++kept;
        kept_slack += drawn[c].slack > 0;
        EXPECT_TRUE(drawn[c].next_to(now[c]));
        const double z0 = c == 0 ? now[c].near : now[c].near - kCascadeBlend * (now[c].near - (c == 1 ? view.near : now[c - 2].far));
        ASSERT_TRUE(receivers_inside(drawn[c], view, z0, now[c].far, s.shadow_map_size, uniform, 200))
            << "view " << v << " step " << step << " cascade " << c;
      }
    }
  }
  std::printf("%d of %d nearby views kept the map (%d of %d with slack)\n", kept, pairs, kept_slack, pairs_slack);
  EXPECT_GT(kept_slack, pairs_slack / 5);
}

namespace {

// Every caster in each cascade's light box: the culling by caster planes switched off.
class AllCasters final : public Visibility {
 public:
  void select(const RenderScene& scene, const CameraView& view, const RenderSettings& s, DrawList& out) override {
    inner_.select(scene, view, s, out);
  }
  void select_casters(const RenderScene& scene, const ShadowCascade& cascade, int lod, DrawList& out) override {
    ShadowCascade box_only = cascade;
    box_only.caster_planes.clear();
    select_shadow_casters(scene, lod, out, &box_only);
  }

 private:
  InstanceVisibility inner_;
};

}  // namespace

// A field of poles all around the camera, under a low sun: the frame with the culled casters
// is the frame with every caster in the boxes, bit for bit, for less shadow-map work.
TEST(render_shadow_cascades, caster_culling_leaves_the_frame_unchanged) {
  gl();
  RenderSettings s = analytic_settings(320, 180);
  s.sun_direction = glm::normalize(glm::dvec3(0.6, 0.35, -0.5));
  std::vector<Pole> poles;
  for (int i = -8; i <= 8; ++i)
    for (int j = -8; j <= 8; ++j)
      poles.push_back({i * 7.0 + 0.3 * j, j * 7.0 - 0.2 * i, 0.4, 4.0 + ((i * 7 + j * 3) & 7) * 2.5});
  const RenderScene scene = pole_scene(poles);
  AllCasters all;
  Renderer culled(s, scene, grey_sky()), every(s, scene, grey_sky(), &all);
  uint64_t culled_tris = 0, every_tris = 0;
  for (const CameraView& v : {view_of(s, {1, 2, 3}, 0, -15), view_of(s, {-10, 6, 4}, 130, -30),
                              view_of(s, {5, 1.5, -8}, 250, 5)}) {
    FrameImage a, b;
    PassTimes ta, tb;
    culled.render(v, a, &ta);
    every.render(v, b, &tb);
    EXPECT_TRUE(a.rgba == b.rgba);
    EXPECT_TRUE(a.depth == b.depth);
    culled_tris += ta.shadow_triangles, every_tris += tb.shadow_triangles;
  }
  std::printf("shadow triangles: %llu culled, %llu in the boxes\n",
              static_cast<unsigned long long>(culled_tris), static_cast<unsigned long long>(every_tris));
  EXPECT_LT(culled_tris, every_tris * 3 / 4);
}
