// Path cameras (render.camera.mode path, issue 18): the automatic walk never enters a trunk
// (+ clearance), a rock (+ clearance) or the terrain's margin, moves smoothly within its
// stated bounds and is the same whatever frames a run renders; the keyframe spline passes
// through its keyframes at a constant speed without loops; bad keyframe files fail with
// file:line:col; and sylva-render renders a path shot whose cameras are the walk's.
//
// Smoothness bounds asserted on the poses (finite differences at the frame rate, which
// the walk's own limits imply):
//   horizontal speed        <= speed                               (+1e-9)
//   change of speed         <= acceleration / fps per frame        (+1e-9)
//   view yaw rate           <= turn_rate                           (+1e-9)
//   change of view yaw rate <= turn_acceleration / fps per frame   (+1e-6)
//   horizontal acceleration <= acceleration + speed · turn_rate    (+1 %: the vector sum of
//                              tangential and centripetal parts, whatever their mix)
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <memory>
#include <nlohmann/json.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/recipe/recipe.h"
#include "render_helpers.h"
#include "stages/render/camera.h"
#include "stages/render/scene_adapter.h"
#include "tests/support/render_scenes.h"
#include "tests/support/scratch_dir.h"

using namespace sylva;
using namespace sylva::render;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A dense synthetic forest held in memory: a 40 m hilly square, `trees` trunks of radius
// 0.15-0.5 m and `rocks` rocks of reach 0.3-1.2 m, seeded.
RenderScene dense_forest(uint64_t seed, int trees = 160, int rocks = 60) {
  RenderScene s;
  const double half = 20;
  s.bounds_min = glm::vec3(-half, -5, -half), s.bounds_max = glm::vec3(half, 30, half);
  Heightfield& g = s.ground;
  g.nx = g.nz = 41, g.x0 = g.z0 = -half, g.dx = g.dz = 1;
  for (int k = 0; k < g.nz; ++k)
    for (int i = 0; i < g.nx; ++i)
      g.heights.push_back(
          static_cast<float>(1.5 * std::sin(0.21 * (i - 20)) * std::cos(0.17 * (k - 20))));
  RandomStream rs(seed, {hash64("camera_path_test.forest")});
  for (int t = 0; t < trees; ++t) {
    const double x = rs.uniform(-half, half), z = rs.uniform(-half, half);
    s.trunks.push_back(
        {glm::vec3(x, g.at(x, z), z), static_cast<float>(rs.uniform(0.15, 0.5)), 12});
  }
  for (int r = 0; r < rocks; ++r) {
    const double x = rs.uniform(-half, half), z = rs.uniform(-half, half);
    s.rocks.push_back(
        {glm::vec3(x, g.at(x, z), z), static_cast<float>(rs.uniform(0.3, 1.2)), 0.8f});
  }
  return s;
}

PathCameraSpec walk_spec() {
  PathCameraSpec s;
  s.margin = 2;
  return s;
}

struct WalkCheck {
  double length = 0;        // metres walked (horizontal)
  double min_margin = 1e9;  // least distance beyond clearance to any obstacle
  int violations = 0;
  std::string first;
};

// Every pose of frames 1..n against every obstacle and the bounds above.
WalkCheck check_walk(const std::vector<CameraPose>& poses, const std::vector<Trunk>& trunks,
                     const std::vector<Trunk>& rocks, const PathCameraSpec& spec, glm::dvec2 lo,
                     glm::dvec2 hi) {
  WalkCheck c;
  auto fail = [&](const std::string& what) {
    if (c.violations++ == 0) c.first = what;
  };
  const double fps = spec.fps;
  for (size_t n = 0; n < poses.size(); ++n) {
    const glm::dvec2 p(poses[n].position.x, poses[n].position.z);
    const std::string f = "frame " + std::to_string(n + 1) + " at (" + std::to_string(p.x) + ", " +
                          std::to_string(p.y) + ")";
    if (p.x < lo.x + spec.margin - 1e-9 || p.x > hi.x - spec.margin + 1e-9 ||
        p.y < lo.y + spec.margin - 1e-9 || p.y > hi.y - spec.margin + 1e-9)
      fail(f + " is within the margin of the terrain's edge");
    for (const auto* list : {&trunks, &rocks})
      for (const Trunk& t : *list) {
        const double d =
            glm::length(p - glm::dvec2(t.base.x, t.base.z)) - t.radius - spec.clearance;
        c.min_margin = std::min(c.min_margin, d);
        if (d < -1e-9)
          fail(f + " is " + std::to_string(-d) + " m inside the clearance of an obstacle at (" +
               std::to_string(t.base.x) + ", " + std::to_string(t.base.z) + ")");
      }
    if (n == 0) continue;
    const glm::dvec2 q(poses[n - 1].position.x, poses[n - 1].position.z);
    const double v = glm::length(p - q) * fps;
    c.length += glm::length(p - q);
    if (v > spec.speed + 1e-9) fail(f + ": speed " + std::to_string(v));
    const double yaw_rate = (poses[n].yaw - poses[n - 1].yaw) * fps;
    if (std::abs(yaw_rate) > spec.turn_rate + 1e-9)
      fail(f + ": yaw rate " + std::to_string(yaw_rate));
    if (n < 2) continue;
    const glm::dvec2 r(poses[n - 2].position.x, poses[n - 2].position.z);
    const double v0 = glm::length(q - r) * fps;
    if (std::abs(v - v0) > spec.acceleration / fps + 1e-9)
      fail(f + ": speed change " + std::to_string(v - v0));
    const double acc = glm::length(p - 2.0 * q + r) * fps * fps;
    const double acc_bound = spec.acceleration + spec.speed * spec.turn_rate * kPi / 180;
    if (acc > 1.01 * acc_bound) fail(f + ": acceleration " + std::to_string(acc));
    const double yaw_rate0 = (poses[n - 1].yaw - poses[n - 2].yaw) * fps;
    if (std::abs(yaw_rate - yaw_rate0) > spec.turn_acceleration / fps + 1e-6)
      fail(f + ": yaw rate change " + std::to_string(yaw_rate - yaw_rate0));
  }
  return c;
}

std::vector<CameraPose> walk_frames(const RenderScene& scene, const PathCameraSpec& spec,
                                    uint64_t seed, int n) {
  PathWalk walk(scene, spec, seed);
  std::vector<CameraPose> out;
  for (int f = 1; f <= n; ++f) out.push_back(walk.at_frame(f));
  return out;
}

void write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

fs::path temp(const std::string& name) {
  return sylva::test::scratch_dir("camera_path/" + name);
}

std::string what_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return std::string("InputError: ") + e.what();
  } catch (const LimitError& e) {
    return std::string("LimitError: ") + e.what();
  }
  return "no error";
}

int shell(const std::string& cmd) {
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

}  // namespace

// ---- the automatic walk ---------------------------------------------------------------

TEST(render_camera_path, walk_keeps_clear_of_trunks_and_rocks_in_a_dense_forest) {
  const PathCameraSpec spec = walk_spec();
  double least = 1e9;
  for (uint64_t seed : {1, 2, 3, 4, 5}) {
    const RenderScene scene = dense_forest(seed);
    glm::dvec2 lo, hi;
    terrain_square(scene, lo, hi);
    const std::vector<CameraPose> poses = walk_frames(scene, spec, seed, 300);
    const WalkCheck c = check_walk(poses, scene.trunks, scene.rocks, spec, lo, hi);
    EXPECT_EQ(c.violations, 0) << "seed " << seed << ": " << c.first;
    // it walks (10 s at 1.2 m/s, starting at rest: 10.8 m at most; 10.4-10.7 measured) and steers
    EXPECT_GT(c.length, 8.0) << "seed " << seed;
    least = std::min(least, c.min_margin);
    // heights: `height` above the smoothed terrain
    for (const CameraPose& p : poses)
      EXPECT_NEAR(p.position.y - smooth_ground(scene.ground, p.position.x, p.position.z),
                  spec.height, 1e-9);
  }
  // the forest is dense enough that the walks had to pass obstacles close (so the check bites)
  EXPECT_LT(least, 0.5);
}

// A myopic planner (0.2 s horizon) walks into obstacles' way: the braking rule alone keeps
// every frame clear (with admissible() always true this test fails).
TEST(render_camera_path, braking_keeps_a_myopic_walk_clear) {
  PathCameraSpec spec = walk_spec();
  spec.horizon = 0.2;
  for (uint64_t seed : {1, 2, 3}) {
    const RenderScene scene = dense_forest(seed, 260, 90);
    glm::dvec2 lo, hi;
    terrain_square(scene, lo, hi);
    const WalkCheck c =
        check_walk(walk_frames(scene, spec, seed, 900), scene.trunks, scene.rocks, spec, lo, hi);
    EXPECT_EQ(c.violations, 0) << "seed " << seed << ": " << c.first;
  }
}

TEST(render_camera_path, long_walk_stays_clear_and_keeps_moving) {
  // 3000 frames (100 s): several goals, tight spots, stops and turns on the spot
  const PathCameraSpec spec = walk_spec();
  const RenderScene scene = dense_forest(11, 220, 80);
  glm::dvec2 lo, hi;
  terrain_square(scene, lo, hi);
  PathWalk walk(scene, spec, 11);
  std::vector<CameraPose> poses;
  double vmax = 0, wmax = 0;
  for (int f = 1; f <= 3000; ++f) {
    poses.push_back(walk.at_frame(f));
    vmax = std::max(vmax, walk.speed_at(f));
    wmax = std::max(wmax, std::abs(walk.turn_rate_at(f)));
  }
  const WalkCheck c = check_walk(poses, scene.trunks, scene.rocks, spec, lo, hi);
  EXPECT_EQ(c.violations, 0) << c.first;
  // 89.8 m measured of the 120 m at full speed: it is not stuck behind obstacles
  EXPECT_GT(c.length, 0.6 * spec.speed * 100) << "the walk got stuck";
  EXPECT_LE(vmax, spec.speed);
  EXPECT_LE(wmax, spec.turn_rate + 1e-9);
}

TEST(render_camera_path, walk_frames_depend_only_on_seed_and_frame) {
  const PathCameraSpec spec = walk_spec();
  const RenderScene scene = dense_forest(3);
  const std::vector<CameraPose> all = walk_frames(scene, spec, 3, 120);
  // a chunk rendering frames 77-80 only: the same poses, bit for bit
  PathWalk chunk(scene, spec, 3);
  for (int f : {80, 77, 78, 79}) {
    const CameraPose p = chunk.at_frame(f), q = all[static_cast<size_t>(f - 1)];
    EXPECT_EQ(p.position, q.position) << f;
    EXPECT_EQ(p.yaw, q.yaw) << f;
  }
  // another seed, another walk
  EXPECT_NE(walk_frames(scene, spec, 4, 1)[0].position, all[0].position);
}

TEST(render_camera_path, walk_without_a_free_start_is_a_limit_error) {
  RenderScene scene = dense_forest(1, 0, 0);
  for (int i = -20; i <= 20; ++i)
    for (int k = -20; k <= 20; ++k) scene.trunks.push_back({glm::vec3(i, 0, k), 0.3f, 10});
  PathCameraSpec spec = walk_spec();
  spec.clearance = 0.5;  // 0.8 m around trunks 1 m apart: nowhere free
  const std::string what = what_of([&] { PathWalk(scene, spec, 1); });
  EXPECT_NE(what.find("LimitError"), std::string::npos) << what;
  EXPECT_NE(what.find("256 tries"), std::string::npos) << what;
  EXPECT_NE(what.find("render.camera.path.clearance"), std::string::npos) << what;
  spec.clearance = 0.05;  // the same forest with a small clearance has room
  EXPECT_EQ(what_of([&] { PathWalk(scene, spec, 1).at_frame(30); }), "no error");
  spec.margin = 25;
  EXPECT_NE(what_of([&] { PathWalk(scene, spec, 1); }).find("render.camera.path.margin"),
            std::string::npos);
}

// The real ci.yaml scene (with the shipped rock model added), through the pipeline and the
// streaming adapter: trunks and rocks are the adapter's, asked of its pages.
TEST(render_camera_path, walk_on_the_ci_scene_keeps_clear_of_its_trunks_and_rocks) {
  const fs::path bin = render_test::bin_dir();
  for (const char* exe : {"sylva", "sylva-lsystem", "sylva-mesh", "sylva-terrain",
                          "sylva-ecosystem", "sylva-quadtree"})
    if (!fs::exists(bin / exe)) GTEST_SKIP() << exe << " is not built";
  const fs::path dir = temp("ci");
  const fs::path src = SYLVA_SOURCE_DIR;
  write(dir / "ci-rocks.yaml", "sylva_recipe: 1\ninclude: " + (src / "recipes/ci.yaml").string() +
                                   "\nname: ci-rocks\nterrain:\n  ground_cover:\n    models:\n"
                                   "      - {name: rock, path: " +
                                   (src / "recipes/models/rock.obj").string() +
                                   ", density: 6.0, scale: 0.3}\n");
  const std::string cmd = (bin / "sylva").string() + " run " + (dir / "ci-rocks.yaml").string() +
                          " -o " + (dir / "data").string() +
                          " --skip render --skip export --threads 2 -q > " +
                          (dir / "log.txt").string() + " 2>&1";
  ASSERT_EQ(shell(cmd), 0) << render_test::read_bytes(dir / "log.txt");
  LoadedScene ls = load_scene_file(dir / "data" / dataset::scene_path(), QuadtreeParams{}, 0);
  std::vector<Trunk> trunks, rocks;
  ls.scene.trunk_query->trunks_near(0, 0, 1e6, trunks);
  ls.scene.trunk_query->rocks_near(0, 0, 1e6, rocks);
  ASSERT_GT(trunks.size(), 5u);
  ASSERT_GT(rocks.size(), 5u) << "the rock model's instances are not obstacles";
  for (const Trunk& r : rocks) EXPECT_GT(r.radius, 0.05f);
  PathCameraSpec spec;
  spec.margin = 2;
  glm::dvec2 lo, hi;
  terrain_square(ls.scene, lo, hi);
  for (uint64_t seed : {5, 6}) {
    const std::vector<CameraPose> poses = walk_frames(ls.scene, spec, seed, 300);
    const WalkCheck c = check_walk(poses, trunks, rocks, spec, lo, hi);
    EXPECT_EQ(c.violations, 0) << "seed " << seed << ": " << c.first;
    EXPECT_GT(c.length, 6.0) << "seed " << seed;  // 8.0 and 10.4 m measured
  }
}

TEST(render_camera_path, the_shipped_path_recipe_walks) {
  const LoadedRecipe lr = load_recipe(fs::path(SYLVA_SOURCE_DIR) / "recipes/path.yaml");
  const RenderCameraParams& c = lr.recipe.render.camera;
  EXPECT_EQ(c.mode, "path");
  EXPECT_TRUE(c.file.empty());  // the automatic walk
  EXPECT_LT(2 * c.path.margin, lr.recipe.terrain.width);
  EXPECT_GT(lr.recipe.render.frames.size(), 0u);
  // a margin leaving no terrain is refused at its line
  const fs::path dir = temp("recipe");
  write(dir / "r.yaml",
        "sylva_recipe: 1\ninclude: " + (fs::path(SYLVA_SOURCE_DIR) / "recipes/path.yaml").string() +
            "\nrender:\n  camera:\n    path:\n      margin: 50\n");
  try {
    load_recipe(dir / "r.yaml");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("r.yaml:6:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("leaves no terrain"), std::string::npos) << e.what();
  }
}

// ---- keyframe splines -----------------------------------------------------------------

namespace {
RenderScene open_ground(double half = 50) {
  RenderScene s;
  s.bounds_min = glm::vec3(-half, -1, -half), s.bounds_max = glm::vec3(half, 10, half);
  Heightfield& g = s.ground;
  g.nx = g.nz = 21, g.x0 = g.z0 = -half, g.dx = g.dz = 2 * half / 20;
  for (int k = 0; k < g.nz; ++k)
    for (int i = 0; i < g.nx; ++i)
      g.heights.push_back(static_cast<float>(0.5 * std::sin(0.4 * i) + 0.3 * std::cos(0.3 * k)));
  return s;
}
}  // namespace

TEST(render_camera_path, spline_passes_through_keyframes_at_constant_speed) {
  const fs::path dir = temp("spline");
  write(dir / "path.yaml",
        "keyframes:\n"
        "  - position: [-20, 2, -20]\n"
        "  - position: [-5, 2.5, -18]\n"
        "  - position: [0, 3, 0]\n"
        "  - position: [1, 3, 1.5]\n"  // a short segment between long ones at a sharp turn
        "  - position: [20, 2, 5]\n"
        "  - position: [10, 2, 25]\n");
  const RenderScene scene = open_ground();
  PathCameraSpec spec;
  spec.speed = 1.5, spec.fps = 24;
  const PathKeyframes keys = read_path_keyframes(dir / "path.yaml");
  const SplinePath path(keys, scene, spec);
  for (size_t k = 0; k < keys.keys.size(); ++k) {
    const glm::dvec3 p = path.point_at(path.keyframe_distance(k));
    EXPECT_LT(glm::length(p - keys.keys[k].position), 1e-9) << "keyframe " << k;
  }
  const int frames = path.frame_count();
  double polyline = 0;
  for (size_t k = 1; k < keys.keys.size(); ++k)
    polyline += glm::length(keys.keys[k].position - keys.keys[k - 1].position);
  EXPECT_GE(path.length(), polyline);
  EXPECT_LT(path.length(), 1.1 * polyline) << "the spline overshoots";
  EXPECT_EQ(frames, static_cast<int>(std::floor(path.length() * 24 / 1.5)) + 1);
  double worst = 0;
  for (int f = 2; f <= frames; ++f) {
    const double step =
        glm::length(path.at_frame(f).position - path.at_frame(f - 1).position) * spec.fps;
    worst = std::max(worst, std::abs(step - spec.speed) / spec.speed);
  }
  EXPECT_LT(worst, 0.005) << "speed deviates by " << worst * 100 << " %";
  // no loops: every segment is at most 1.2 x its chord (centripetal: 1.013-1.025 here; a
  // uniform Catmull-Rom spline through the same keyframes loops on the short segment, 2.19x),
  // and the direction never turns by more than 10° between frames
  for (size_t k = 1; k < keys.keys.size(); ++k) {
    const double arc = path.keyframe_distance(k) - path.keyframe_distance(k - 1);
    EXPECT_LT(arc, 1.2 * glm::length(keys.keys[k].position - keys.keys[k - 1].position))
        << "segment " << k;
  }
  for (int f = 3; f <= frames; ++f) {
    const glm::dvec3 a = path.at_frame(f - 1).position - path.at_frame(f - 2).position;
    const glm::dvec3 b = path.at_frame(f).position - path.at_frame(f - 1).position;
    EXPECT_GT(glm::dot(glm::normalize(a), glm::normalize(b)), std::cos(10 * kPi / 180))
        << "frame " << f;
  }
  // the last frame is within a frame's step of the end, and later frames hold it
  EXPECT_LT(glm::length(path.at_frame(frames).position - keys.keys.back().position),
            spec.speed / spec.fps + 1e-9);
  EXPECT_EQ(path.at_frame(frames + 50).position, path.at_frame(frames).position);
  EXPECT_EQ(path.at_frame(frames + 50).yaw, path.at_frame(frames).yaw);
}

TEST(render_camera_path, spline_views_follow_the_path_and_keyframe_views_and_heights) {
  const fs::path dir = temp("views");
  write(dir / "path.yaml",
        "heights: above_terrain\n"
        "keyframes:\n"
        "  - {position: [-10, 1.5, 0], yaw: 0}\n"  // looks along +z while moving along +x
        "  - {position: [0, 1.5, 0]}\n"
        "  - {position: [10, 1.5, 0]}\n"
        "  - {position: [20, 1.5, 0]}\n");
  const RenderScene scene = open_ground();
  PathCameraSpec spec;
  spec.look_ahead = 0;
  const PathKeyframes keys = read_path_keyframes(dir / "path.yaml");
  ASSERT_TRUE(keys.above_terrain);
  const SplinePath path(keys, scene, spec);
  EXPECT_NEAR(path.at_frame(1).yaw, 0, 1e-9);
  // between the 2nd and 3rd keyframes the view is the tangent: +x (yaw 90), level
  const int mid = static_cast<int>(std::round(
                      0.5 * (path.keyframe_distance(1) + path.keyframe_distance(2)) * 30 / 1.2)) +
                  1;
  EXPECT_NEAR(path.at_frame(mid).yaw, 90, 0.5);
  EXPECT_NEAR(path.at_frame(mid).pitch, 0, 1e-9);
  // heights above the (smoothed) terrain at every keyframe
  for (size_t k = 0; k < keys.keys.size(); ++k) {
    const glm::dvec3 p = path.point_at(path.keyframe_distance(k));
    EXPECT_NEAR(p.y - smooth_ground(scene.ground, p.x, p.z), 1.5, 1e-9);
  }
  // yaw changes smoothly from the keyframe's view to the tangent
  for (int f = 2; f <= path.frame_count(); ++f)
    EXPECT_LT(std::abs(std::remainder(path.at_frame(f).yaw - path.at_frame(f - 1).yaw, 360)), 3)
        << f;
}

TEST(render_camera_path, spline_yaw_is_continuous_around_a_loop) {
  const fs::path dir = temp("loop");
  std::string text = "keyframes:\n";
  for (int k = 0; k <= 8; ++k)  // once around a 10 m circle, counter-clockwise seen from above
    text += "  - position: [" + std::to_string(10 * std::cos(k * kPi / 4)) + ", 2, " +
            std::to_string(10 * std::sin(k * kPi / 4) + (k == 8 ? 0.5 : 0)) + "]\n";
  write(dir / "loop.yaml", text);
  const RenderScene scene = open_ground();
  PathCameraSpec spec;
  const SplinePath path(read_path_keyframes(dir / "loop.yaml"), scene, spec);
  for (int f = 2; f <= path.frame_count(); ++f)
    ASSERT_LT(std::abs(path.at_frame(f).yaw - path.at_frame(f - 1).yaw), 5) << "frame " << f;
  // one turn: the yaw has gone through 360 degrees less the ends' straight parts, unwrapped
  EXPECT_GT(std::abs(path.at_frame(path.frame_count()).yaw - path.at_frame(1).yaw), 270);
}

TEST(render_camera_path, bad_keyframe_files_name_the_keyframe) {
  const fs::path dir = temp("bad");
  const RenderScene scene = open_ground(30);
  PathCameraSpec spec;
  spec.margin = 5;
  auto error_of = [&](const std::string& text) {
    write(dir / "p.yaml", text);
    return what_of([&] { SplinePath(read_path_keyframes(dir / "p.yaml"), scene, spec); });
  };
  std::string e = error_of("fps: 30\nkeyframes:\n  - position: [0, 2, 0]\n");
  EXPECT_NE(e.find("p.yaml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("at least two keyframes, found 1"), std::string::npos) << e;
  e = error_of("keyframes: []\n");
  EXPECT_NE(e.find("found 0"), std::string::npos) << e;
  e = error_of("keyframes:\n  - position: [0, 2, 0]\n  - position: [nan, 2, 3]\n");
  EXPECT_NE(e.find("p.yaml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("not finite"), std::string::npos) << e;
  e = error_of("keyframes:\n  - position: [0, 2, 0]\n  - position: [1, .inf, 3]\n");
  EXPECT_NE(e.find("p.yaml:3:"), std::string::npos) << e;
  e = error_of("keyframes:\n  - position: [0, 2, 0]\n  - position: [0, 2, 0]\n");
  EXPECT_NE(e.find("repeats the position"), std::string::npos) << e;
  // leaves the terrain (30 m half width minus the 5 m margin): the segment's first keyframe
  e = error_of(
      "keyframes:\n  - position: [0, 2, 0]\n  - position: [10, 2, 0]\n  - position: [10, 2, 24]\n"
      "  - position: [27, 2, 24]\n");
  EXPECT_NE(e.find("InputError"), std::string::npos) << e;
  EXPECT_NE(e.find("p.yaml:5:"), std::string::npos) << e;
  EXPECT_NE(e.find("keyframes[3] leaves the terrain at (27, 2, 24)"), std::string::npos) << e;
  EXPECT_NE(e.find("leaves the terrain"), std::string::npos) << e;
  EXPECT_NE(e.find("render.camera.path.margin"), std::string::npos) << e;
  // under the ground
  e = error_of("keyframes:\n  - position: [0, 2, 0]\n  - position: [10, -3, 0]\n");
  EXPECT_NE(e.find("under the terrain"), std::string::npos) << e;
  // through a trunk
  RenderScene with_trunk = open_ground(30);
  with_trunk.trunks.push_back({glm::vec3(5, 0, 0.1f), 0.4f, 15});
  write(dir / "t.yaml", "keyframes:\n  - position: [0, 2, 0]\n  - position: [10, 2, 0]\n");
  e = what_of([&] { SplinePath(read_path_keyframes(dir / "t.yaml"), with_trunk, spec); });
  EXPECT_NE(e.find("t.yaml:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("passes through the trunk at (5, 0.1"), std::string::npos) << e;
  // the same path beside the trunk is fine
  write(dir / "t.yaml", "keyframes:\n  - position: [0, 2, 2]\n  - position: [10, 2, 2]\n");
  EXPECT_EQ(what_of([&] { SplinePath(read_path_keyframes(dir / "t.yaml"), with_trunk, spec); }),
            "no error");
  // heights: above_terrain is for path cameras only
  write(dir / "f.yaml", "heights: above_terrain\nkeyframes:\n  - {time: 0, position: [0, 2, 0]}\n");
  e = what_of([&] { read_camera_path(dir / "f.yaml", 30, 45); });
  EXPECT_NE(e.find("f.yaml:1:10"), std::string::npos) << e;
}

// ---- sylva-render ---------------------------------------------------------------------

namespace {
std::string render_args(const fs::path& out) {
  return "--scene " + render_test::scene_file("forest-small", 2) +
         " --seed 9 --set render.width=64 --set render.height=36 --set render.quality=low"
         " --set render.ssao.enabled=false --set render.scattering.enabled=false"
         " --set render.camera.mode=path --set render.camera.path.margin=2 -q -o " +
         out.string();
}
std::vector<nlohmann::json> poses_of(const fs::path& shot) {
  std::vector<nlohmann::json> out;
  std::ifstream in(shot / "cameras.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const auto& f : j["frames"]) out.push_back(f["pose"]);
  return out;
}
}  // namespace

TEST(render_camera_path, sylva_render_renders_the_walk_and_chunks_agree) {
  const fs::path dir = temp("render");
  ASSERT_EQ(
      render_test::run_render(render_args(dir / "all") + " --frames 1-6", "", dir / "all.log"), 0)
      << render_test::read_bytes(dir / "all.log");
  ASSERT_EQ(
      render_test::run_render(render_args(dir / "chunk") + " --frames 5-6", "", dir / "chunk.log"),
      0)
      << render_test::read_bytes(dir / "chunk.log");
  const auto all = poses_of(dir / "all"), chunk = poses_of(dir / "chunk");
  ASSERT_EQ(all.size(), 6u);
  ASSERT_EQ(chunk.size(), 2u);
  EXPECT_EQ(chunk[0], all[4]);
  EXPECT_EQ(chunk[1], all[5]);
  // the poses are the walk's, computed here from the same scene file
  LoadedScene ls = load_scene_file(render_test::scene_file("forest-small", 2), QuadtreeParams{}, 0);
  PathCameraSpec spec;
  spec.margin = 2;
  PathWalk walk(ls.scene, spec, 9);
  for (int f = 1; f <= 6; ++f) {
    const CameraPose p = walk.at_frame(f);
    const auto& j = all[static_cast<size_t>(f - 1)];
    EXPECT_NEAR(j["position"][0].get<double>(), p.position.x, 1e-9) << f;
    EXPECT_NEAR(j["position"][2].get<double>(), p.position.z, 1e-9) << f;
    EXPECT_NEAR(j["yaw"].get<double>(), p.yaw, 1e-9) << f;
  }
  // a frame was rendered: the EXR is there and sees something
  const render_test::ExrFrame fr = render_test::read_exr(dir / "all" / "frame.0006.exr");
  EXPECT_EQ(fr.width, 64);
  size_t terrain = 0;
  for (uint32_t c : fr.cls) terrain += c == static_cast<uint32_t>(SemanticClass::kTerrain);
  EXPECT_GT(terrain, 0u);
  // a keyframe spline (render.camera.file, and --camera): frame 1 at the first keyframe,
  // heights above the terrain
  write(dir / "keys.yaml",
        "heights: above_terrain\nkeyframes:\n  - position: [-8, 1.5, -8]\n"
        "  - position: [0, 1.5, -6]\n  - position: [8, 1.5, 0]\n");
  for (const auto& [name, how] : std::vector<std::pair<std::string, std::string>>{
           {"spline", "--set render.camera.file="}, {"spline-cli", "--camera "}}) {
    const fs::path shot = dir / name;
    ASSERT_EQ(render_test::run_render(
                  render_args(shot) + " --frames 1-2 " + how + (dir / "keys.yaml").string(), "",
                  dir / "spline.log"),
              0)
        << render_test::read_bytes(dir / "spline.log");
    const auto sp = poses_of(shot);
    ASSERT_EQ(sp.size(), 2u);
    EXPECT_NEAR(sp[0]["position"][0].get<double>(), -8, 1e-9);
    EXPECT_NEAR(sp[0]["position"][2].get<double>(), -8, 1e-9);
    const double ground = smooth_ground(ls.scene.ground, -8, -8);
    EXPECT_NEAR(sp[0]["position"][1].get<double>(), ground + 1.5, 1e-9);
    EXPECT_NEAR(sp[1]["position"][0].get<double>() - sp[0]["position"][0].get<double>(),
                1.2 / 30 * 0.97, 0.01);
  }
}

TEST(render_camera_path, sylva_render_refuses_bad_path_inputs_with_exit_2) {
  const fs::path dir = temp("render_bad");
  write(dir / "one.yaml", "keyframes:\n  - position: [0, 2, 0]\n");
  ASSERT_EQ(render_test::run_render(
                render_args(dir / "a") + " --set render.camera.file=" + (dir / "one.yaml").string(),
                "", dir / "a.log"),
            2);
  EXPECT_NE(render_test::read_bytes(dir / "a.log").find("one.yaml:2:"), std::string::npos)
      << render_test::read_bytes(dir / "a.log");
  write(dir / "out.yaml", "keyframes:\n  - position: [0, 2, 0]\n  - position: [40, 2, 0]\n");
  ASSERT_EQ(render_test::run_render(
                render_args(dir / "b") + " --set render.camera.file=" + (dir / "out.yaml").string(),
                "", dir / "b.log"),
            2);
  EXPECT_NE(render_test::read_bytes(dir / "b.log").find("out.yaml:3:"), std::string::npos)
      << render_test::read_bytes(dir / "b.log");
  EXPECT_FALSE(fs::exists(dir / "b" / "frame.0001.exr"));
  // no free start for the walk: a LimitError, exit 4, naming the limit
  ASSERT_EQ(
      render_test::run_render(render_args(dir / "d") + " --set render.camera.path.clearance=100",
                              "", dir / "d.log"),
      4);
  EXPECT_NE(render_test::read_bytes(dir / "d.log").find("256 tries"), std::string::npos)
      << render_test::read_bytes(dir / "d.log");
  // a margin that leaves no terrain (the default recipe's 100 m): the recipe check, exit 2
  ASSERT_EQ(render_test::run_render(render_args(dir / "c") + " --set render.camera.path.margin=50",
                                    "", dir / "c.log"),
            2);
  EXPECT_NE(render_test::read_bytes(dir / "c.log").find("render.camera.path.margin"),
            std::string::npos)
      << render_test::read_bytes(dir / "c.log");
}
