#include <gtest/gtest.h>

#include <memory>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <glm/geometric.hpp>

#include "pipeline/core/error.h"
#include "stages/render/camera.h"
#include "stages/render/scene_adapter.h"
#include "tests/support/render_scenes.h"
#include "tests/support/scratch_dir.h"

using namespace sylva;
using namespace sylva::render;

namespace {
// A test scene (tests/support/render_scenes.h) through the real scene file and the streaming
// adapter, whose files stay while the test uses it (pages are read when first needed).
struct TestScene {
  std::filesystem::path dir;
  LoadedScene loaded;
  RenderScene& scene() { return loaded.scene; }
  // Every trunk of the scene, through the adapter's trunk query (a streamed scene holds none
  // in RenderScene::trunks).
  std::vector<Trunk> all_trunks() {
    std::vector<Trunk> out;
    loaded.scene.trunk_query->trunks_near(0, 0, 1e6, out);
    return out;
  }
};
std::unique_ptr<TestScene> load_test_scene(const std::string& name, uint64_t seed) {
  auto t = std::make_unique<TestScene>();
  t->dir = sylva::test::scratch_dir("render_camera_scene_" + name);
  t->loaded = load_scene_file(sylva::test::write_scene_dataset(sylva::test::named_scene(name, seed), t->dir),
                              QuadtreeParams{}, 0);
  return t;
}
}  // namespace

TEST(render_camera, view_axes_and_reversed_depth) {
  CameraPose p;
  p.position = {1, 2, 3};
  p.yaw = 90, p.pitch = 0, p.fov = 60;
  CameraView v = make_view(p, 200, 100, 0.1, 300);
  // yaw 90 looks along +x: a point 10 m ahead is at camera z = -10
  glm::dvec4 c = v.camera_from_world * glm::dvec4(11, 2, 3, 1);
  EXPECT_NEAR(c.x, 0, 1e-12);
  EXPECT_NEAR(c.y, 0, 1e-12);
  EXPECT_NEAR(c.z, -10, 1e-12);
  glm::dvec4 clip = v.clip_from_world * glm::dvec4(11, 2, 3, 1);
  EXPECT_NEAR(v.depth_from_buffer(clip.z / clip.w), 10, 1e-9);
  glm::dvec4 near = v.clip_from_world * glm::dvec4(1.1, 2, 3, 1);
  EXPECT_NEAR(near.z / near.w, 1, 1e-12);
  glm::dvec4 far = v.clip_from_world * glm::dvec4(301, 2, 3, 1);
  EXPECT_NEAR(far.z / far.w, 0, 1e-12);
  EXPECT_NEAR(v.fy, 50 / std::tan(30 * 3.14159265358979323846 / 180), 1e-9);
  EXPECT_DOUBLE_EQ(v.cx, 100);
  // OpenCV form: +z forward, +y down
  glm::dmat4 cv = v.world_from_camera_cv();
  EXPECT_NEAR(cv[2].x, 1, 1e-12);
  EXPECT_NEAR(cv[1].y, -1, 1e-12);
}

TEST(render_camera, keyframe_file_interpolates_and_reports_errors) {
  auto dir = sylva::test::scratch_dir("render_camera_test");
  {
    std::ofstream f(dir / "cams.yaml");
    f << "fps: 10\nkeyframes:\n  - time: 0\n    position: [0, 2, 0]\n    yaw: 350\n"
         "  - time: 1\n    position: [10, 2, 0]\n    look_at: [10, 2, 10]\n    fov: 60\n";
  }
  CameraPath path = read_camera_path(dir / "cams.yaml", 30, 45);
  CameraPose mid = path.at_frame(6);  // t = 0.5 s
  EXPECT_NEAR(mid.position.x, 5, 1e-12);
  EXPECT_NEAR(mid.fov, 52.5, 1e-12);
  // 350° → 0° (look_at +z) goes the short way through 355°
  EXPECT_NEAR(std::fmod(mid.yaw + 720, 360), 355, 1e-9);
  EXPECT_NEAR(path.at_frame(100).position.x, 10, 1e-12);
  {
    std::ofstream f(dir / "bad.yaml");
    f << "keyframes:\n  - time: 1\n    position: [0, 2, 0]\n  - time: 0.5\n    position: [0, 2, 0]\n    fvo: 3\n";
  }
  try {
    read_camera_path(dir / "bad.yaml", 30, 45);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    std::string what = e.what();
    EXPECT_NE(what.find("bad.yaml:6:5"), std::string::npos) << what;
    EXPECT_NE(what.find("did you mean 'fov'"), std::string::npos) << what;
  }
}

// Soak finding: a yaw of 1e300 or .inf hung the reader (unwrapping by ±360 in a loop). Such
// angles are refused at their location; large finite ones unwrap in one step.
TEST(render_camera, huge_or_infinite_angles_are_refused_and_large_yaws_unwrap) {
  auto dir = sylva::test::scratch_dir("render_camera_angles");
  for (const char* yaw : {"1e300", ".inf", "-.inf", "1e7"}) {
    {
      std::ofstream f(dir / "cams.yaml");
      f << "keyframes:\n  - {time: 0, position: [0, 2, 0], yaw: 0}\n"
           "  - {time: 1, position: [0, 2, 1], yaw: " << yaw << "}\n";
    }
    try {
      read_camera_path(dir / "cams.yaml", 30, 45);
      ADD_FAILURE() << yaw << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("cams.yaml:3:"), std::string::npos) << e.what();
    }
  }
  {
    std::ofstream f(dir / "cams.yaml");
    f << "keyframes:\n  - {time: 0, position: [0, 2, 0], yaw: 10}\n"
         "  - {time: 1, position: [0, 2, 1], yaw: 720350}\n";  // 2001 turns and -20°
  }
  CameraPath path = read_camera_path(dir / "cams.yaml", 30, 45);
  EXPECT_DOUBLE_EQ(path.poses[1].yaw, -10);
}

TEST(render_camera, random_cameras_are_seeded_and_clear_of_trunks) {
  auto test_scene = load_test_scene("forest-small", 7);
  const RenderScene& scene = test_scene->scene();
  const std::vector<Trunk> trunks = test_scene->all_trunks();
  ASSERT_EQ(trunks.size(), 12u);  // forest-small's trees
  RandomCameraSpec spec;
  spec.margin = 2;
  spec.trunk_clearance = 0.5;
  for (int frame = 1; frame <= 50; ++frame) {
    CameraPose a = random_camera(scene, spec, 7, frame);
    CameraPose b = random_camera(scene, spec, 7, frame);
    EXPECT_EQ(a.position, b.position);
    double ground = scene.ground.at(a.position.x, a.position.z);
    EXPECT_GE(a.position.y - ground, spec.height_min - 1e-9);
    EXPECT_LE(a.position.y - ground, spec.height_max + 1e-9);
    EXPECT_GE(a.pitch, spec.pitch_min);
    EXPECT_LE(a.pitch, spec.pitch_max);
    for (const Trunk& t : trunks)
      EXPECT_GT(glm::length(glm::dvec2(a.position.x - t.base.x, a.position.z - t.base.z)),
                t.radius + spec.trunk_clearance);
  }
  EXPECT_NE(random_camera(scene, spec, 7, 1).position, random_camera(scene, spec, 8, 1).position);
}

// The scene box also holds edge trees' crowns and terrain skirts: cameras stay over the
// ground (shrunk by the margin), not beside the terrain looking at the sky.
TEST(render_camera, random_cameras_stay_over_the_ground) {
  auto test_scene = load_test_scene("plane", 1);
  RenderScene& scene = test_scene->scene();
  scene.ground.x0 = -10, scene.ground.z0 = -20, scene.ground.dx = 1, scene.ground.dz = 2;
  scene.ground.nx = 21, scene.ground.nz = 21;  // x ∈ [−10, 10], z ∈ [−20, 20]
  scene.ground.heights.assign(21 * 21, 0.0f);
  scene.bounds_min = glm::vec3(-60, 0, -60), scene.bounds_max = glm::vec3(60, 30, 60);
  RandomCameraSpec spec;
  spec.margin = 3;
  for (int frame = 1; frame <= 100; ++frame) {
    CameraPose p = random_camera(scene, spec, 3, frame);
    EXPECT_GE(p.position.x, -7.0);
    EXPECT_LE(p.position.x, 7.0);
    EXPECT_GE(p.position.z, -17.0);
    EXPECT_LE(p.position.z, 17.0);
  }
}

TEST(render_camera, terrain_ahead_is_the_nearest_edge_across_the_view) {
  glm::dvec2 lo(-50, -50), hi(50, 50);
  EXPECT_DOUBLE_EQ(terrain_ahead({0, 0}, 0, 0, lo, hi), 50);     // along +z
  EXPECT_DOUBLE_EQ(terrain_ahead({0, 40}, 0, 0, lo, hi), 10);
  EXPECT_DOUBLE_EQ(terrain_ahead({0, 40}, 180, 0, lo, hi), 90);  // along -z
  EXPECT_NEAR(terrain_ahead({30, 0}, 90, 0, lo, hi), 20, 1e-9);  // along +x
  // A 90° view from the centre: the middle ray is the shortest (the side rays meet the
  // edge 50 / cos 45° away); from beside an edge, a side ray is.
  EXPECT_NEAR(terrain_ahead({0, 0}, 0, 90, lo, hi), 50, 1e-9);
  EXPECT_NEAR(terrain_ahead({45, 0}, 0, 90, lo, hi), 5 / std::sin(45 * M_PI / 180), 1e-9);
  EXPECT_DOUBLE_EQ(terrain_ahead({50, 0}, 90, 0, lo, hi), 0);    // on the edge, looking out
}

// Beyond the terrain's edge the world ends: random cameras look inward far enough that no
// horizontal direction of the view leaves the terrain within edge_distance.
TEST(render_camera, random_cameras_see_terrain_up_to_the_edge_distance) {
  auto test_scene = load_test_scene("plane", 1);
  RenderScene& scene = test_scene->scene();
  scene.ground.x0 = -50, scene.ground.z0 = -50, scene.ground.dx = 5, scene.ground.dz = 5;
  scene.ground.nx = 21, scene.ground.nz = 21;  // x, z ∈ [−50, 50]
  scene.ground.heights.assign(21 * 21, 0.0f);
  scene.bounds_min = glm::vec3(-60, 0, -60), scene.bounds_max = glm::vec3(60, 30, 60);
  RandomCameraSpec spec;
  spec.margin = 5, spec.fov = 45, spec.aspect = 1400.0 / 780.0, spec.edge_distance = 35;
  const double hfov = 2 * std::atan(std::tan(22.5 * M_PI / 180) * spec.aspect) * 180 / M_PI;
  RandomCameraSpec any = spec;
  any.edge_distance = 0;
  int short_views = 0;
  for (int frame = 1; frame <= 200; ++frame) {
    CameraPose p = random_camera(scene, spec, 5, frame);
    EXPECT_GE(terrain_ahead({p.position.x, p.position.z}, p.yaw, hfov, {-50, -50}, {50, 50}), 35)
        << "frame " << frame;
    CameraPose q = random_camera(scene, any, 5, frame);
    short_views += terrain_ahead({q.position.x, q.position.z}, q.yaw, hfov, {-50, -50}, {50, 50}) < 35;
  }
  EXPECT_GT(short_views, 40);  // without the limit, many views would show the edge
  // More than the terrain allows: capped at 0.4 × its side (40 m here), still over the
  // ground, and the cameras still spread over it (not only the few best poses at its centre).
  spec.edge_distance = 500;
  double spread = 0;
  for (int frame = 1; frame <= 50; ++frame) {
    CameraPose p = random_camera(scene, spec, 5, frame);
    EXPECT_LE(std::abs(p.position.x), 45.0);
    EXPECT_LE(std::abs(p.position.z), 45.0);
    EXPECT_GE(terrain_ahead({p.position.x, p.position.z}, p.yaw, hfov, {-50, -50}, {50, 50}), 40);
    spread = std::max(spread, std::max(std::abs(p.position.x), std::abs(p.position.z)));
  }
  EXPECT_GT(spread, 20.0);
}
