// Rendered analytic scenes read back from the EXR (pbrt-style render tests).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "render_helpers.h"
#include "stages/render/render_scene.h"

using namespace render_test;
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr int kW = 160, kH = 90;

struct Ray {
  glm::dvec3 origin, dir;  // dir has forward component 1 (planar depth = t)
};
// Independent of the renderer's camera code: the documented conventions (camera.h).
struct Cam {
  glm::dvec3 eye, f, r, u;
  double fy;
  Cam(glm::dvec3 e, double yaw, double pitch, double fov) : eye(e) {
    f = {std::sin(yaw * kDeg) * std::cos(pitch * kDeg), std::sin(pitch * kDeg),
         std::cos(yaw * kDeg) * std::cos(pitch * kDeg)};
    r = glm::normalize(glm::cross(f, glm::dvec3(0, 1, 0)));
    u = glm::cross(r, f);
    fy = (kH / 2.0) / std::tan(fov * kDeg / 2);
  }
  Ray ray(double x, double y) const {  // image coordinates, origin top-left corner
    return {eye, f + ((x - kW / 2.0) / fy) * r + ((kH / 2.0 - y) / fy) * u};
  }
};

std::string camera_args(const glm::dvec3& p, double yaw, double pitch) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "--set render.width=%d --set render.height=%d --set render.camera.mode=fixed "
                "--set 'render.camera.start_position=[%.17g, %.17g, %.17g]' "
                "--set render.camera.start_yaw=%.17g --set render.camera.start_pitch=%.17g",
                kW, kH, p.x, p.y, p.z, yaw, pitch);
  return buf;
}

}  // namespace

TEST(render_analytic, flat_plane_depth_normals_class_and_sky) {
  fs::path dir = fresh_dir("plane");
  const glm::dvec3 eye(0.3, 2.0, -0.7);
  const double yaw = 30, pitch = -20;
  ASSERT_EQ(run_render("--scene " + scene_file("plane") + " --debug-gl " + camera_args(eye, yaw, pitch) + " -o " +
                           dir.string(), "", dir / "log.txt"), 0)
      << read_bytes(dir / "log.txt");
  ExrFrame f = read_exr(dir / "frame.0001.exr");
  ASSERT_EQ(f.width, kW);
  ASSERT_EQ(f.height, kH);
  Cam cam(eye, yaw, pitch, 45);
  int ground = 0, sky = 0;
  double worst = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      Ray ray = cam.ray(x + 0.5, y + 0.5);
      size_t i = f.at(x, y);
      if (ray.dir.y < 0) {
        double t = -eye.y / ray.dir.y;  // planar depth
        if (t > 150) continue;          // near the far plane (300 m) and the horizon
        ++ground;
        ASSERT_EQ(f.cls[i], uint32_t(sylva::render::SemanticClass::kTerrain)) << x << "," << y;
        ASSERT_EQ(f.instance[i], sylva::render::kTerrainIdBase);
        double rel = std::abs(f.z[i] - t) / t;
        worst = std::max(worst, rel);
        ASSERT_LE(rel, 1e-3) << "pixel " << x << "," << y << ": Z " << f.z[i] << " vs " << t;
        ASSERT_EQ(f.normal[i * 3 + 0], 0.0f);
        ASSERT_EQ(f.normal[i * 3 + 1], 1.0f);
        ASSERT_EQ(f.normal[i * 3 + 2], 0.0f);
      } else if (ray.dir.y > 0.02) {
        ++sky;
        ASSERT_EQ(f.cls[i], uint32_t(sylva::render::SemanticClass::kSky));
        ASSERT_EQ(f.instance[i], sylva::render::kNoInstance);
        ASSERT_TRUE(std::isinf(f.z[i]) && f.z[i] > 0) << f.z[i];
        ASSERT_GT(f.rgba[i * 4 + 0] + f.rgba[i * 4 + 1] + f.rgba[i * 4 + 2], 0.0f);  // HDRI radiance
      }
    }
  EXPECT_GT(ground, kW * kH / 3);
  EXPECT_GT(sky, kW * 2);
  std::printf("plane: %d ground pixels, worst relative depth error %.3g\n", ground, worst);
}

TEST(render_analytic, single_trunk_instance_mask_matches_projected_cylinder) {
  fs::path dir = fresh_dir("trunk");
  const glm::dvec3 eye(0.2, 1.5, 0);
  const double yaw = 4, pitch = 3;
  ASSERT_EQ(run_render("--scene " + scene_file("trunk") + " --debug-gl " + camera_args(eye, yaw, pitch) + " -o " +
                           dir.string(), "", dir / "log.txt"), 0)
      << read_bytes(dir / "log.txt");
  ExrFrame f = read_exr(dir / "frame.0001.exr");
  ASSERT_EQ(f.width, kW);
  Cam cam(eye, yaw, pitch, 45);
  // the trunk scene: radius 0.5, height 20, base (0, 0, 6), id 42
  auto hits = [&](double x, double y) {
    Ray ray = cam.ray(x, y);
    glm::dvec3 o = ray.origin - glm::dvec3(0, 0, 6), d = ray.dir;
    double a = d.x * d.x + d.z * d.z, b = 2 * (o.x * d.x + o.z * d.z), c = o.x * o.x + o.z * o.z - 0.25;
    double disc = b * b - 4 * a * c;
    if (disc < 0 || a == 0) return false;
    double t = (-b - std::sqrt(disc)) / (2 * a);
    if (t <= 0) return false;
    double h = o.y + t * d.y;
    return h >= 0 && h <= 20;
  };
  int inside = 0, mismatched = 0, ambiguous_mismatch = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      bool expected = hits(x + 0.5, y + 0.5);
      bool got = f.instance[f.at(x, y)] == 42;
      inside += expected;
      if (got == expected) continue;
      // a mismatch is allowed only where the silhouette crosses the pixel
      bool ambiguous = false;
      for (double dy : {0.0, 1.0})
        for (double dx : {0.0, 1.0}) ambiguous = ambiguous || hits(x + dx, y + dy) != expected;
      if (ambiguous) ++ambiguous_mismatch;
      else ++mismatched;
      if (got) {
        EXPECT_EQ(f.cls[f.at(x, y)], uint32_t(sylva::render::SemanticClass::kBark));
      }
    }
  EXPECT_GT(inside, 800);
  EXPECT_EQ(mismatched, 0);
  EXPECT_LE(ambiguous_mismatch, kH);  // at most about one pixel per silhouette row pair
  // every trunk pixel is bark
  for (size_t i = 0; i < f.instance.size(); ++i)
    if (f.instance[i] == 42) {
      ASSERT_EQ(f.cls[i], uint32_t(sylva::render::SemanticClass::kBark));
    }
}
