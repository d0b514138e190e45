// A scene file of the quadtree stage's format, rendered through the adapter: tree
// instance ids are the plant ids, terrain ids the leaf node index.
#include <gtest/gtest.h>

#include <glm/gtc/quaternion.hpp>

#include <cmath>
#include <map>
#include <tuple>

#include "pipeline/formats/mesh_glb.h"
#include "pipeline/scene/scene.h"
#include "render_helpers.h"
#include "stages/render/render_scene.h"
#include "stages/render/terrain_apron.h"

using namespace render_test;
namespace fs = std::filesystem;

namespace {
sylva::Mesh quad_mesh(const std::string& material, float x0, float z0, float w) {
  sylva::Mesh m;
  m.name = material;
  sylva::MeshPrimitive p;
  p.material = material;
  p.positions = {{x0, 0, z0 + w}, {x0 + w, 0, z0 + w}, {x0 + w, 0, z0}, {x0, 0, z0}};
  p.normals.assign(4, {0, 1, 0});
  p.tangents.assign(4, {1, 0, 0, 1});
  p.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  p.indices = {0, 1, 2, 0, 2, 3};
  m.primitives.push_back(p);
  return m;
}
sylva::Mesh box_mesh() {  // a 1 m × 4 m × 1 m bark box standing on y = 0
  sylva::Mesh m;
  m.name = "box";
  sylva::MeshPrimitive p;
  p.material = "bark";
  auto face = [&](glm::vec3 n, glm::vec3 u, glm::vec3 v) {
    uint32_t b = static_cast<uint32_t>(p.positions.size());
    glm::vec3 c = n * 0.5f + glm::vec3(0, 2, 0);
    glm::vec3 su = u * 0.5f, sv = v * (std::abs(v.y) > 0 ? 2.0f : 0.5f);
    for (glm::vec3 q : {c - su - sv, c + su - sv, c + su + sv, c - su + sv}) {
      if (std::abs(n.y) > 0) q.y = n.y > 0 ? 4.0f : 0.0f;
      p.positions.push_back(q), p.normals.push_back(n), p.tangents.emplace_back(u, 1.0f), p.uvs.emplace_back(0, 0);
    }
    p.indices.insert(p.indices.end(), {b, b + 1, b + 2, b, b + 2, b + 3});
  };
  face({0, 0, 1}, {1, 0, 0}, {0, 1, 0});
  face({0, 0, -1}, {-1, 0, 0}, {0, 1, 0});
  face({1, 0, 0}, {0, 0, -1}, {0, 1, 0});
  face({-1, 0, 0}, {0, 0, 1}, {0, 1, 0});
  m.primitives.push_back(p);
  return m;
}
}  // namespace

namespace sc = sylva::scene;

// A 40 m terrain of four flat leaf tiles and two bark boxes (plant ids 17 and 23) ahead of
// the origin, written in the quadtree stage's binary format into `dir`: the scene file.
fs::path write_box_scene(const fs::path& dir) {
  sc::Scene s;
  s.width = 40;
  s.depth = 1;
  s.nodes.resize(static_cast<size_t>(sc::Scene::node_count(1)));
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      int64_t n = sc::Scene::index(1, i, j);
      std::string name = "tile_" + std::to_string(n) + ".glb";
      float x0 = -20 + 20 * i, z0 = -20 + 20 * j;
      sylva::write_mesh_glb(dir / name, quad_mesh("plain", x0, z0, 20));
      s.nodes[static_cast<size_t>(n)].tile = name;
      s.nodes[static_cast<size_t>(n)].bounds.extend(glm::dvec3(x0, 0, z0));
      s.nodes[static_cast<size_t>(n)].bounds.extend(glm::dvec3(x0 + 20, 0, z0 + 20));
    }
  sylva::write_mesh_glb(dir / "box.glb", box_mesh());
  sc::PooledModel model;
  model.name = "box";
  model.lods = {"box.glb"};
  s.models.push_back(model);
  std::vector<sc::Aabb> bounds;
  for (auto [x, z, id] : {std::tuple{-2.0, 8.0, 17u}, std::tuple{3.0, 10.0, 23u}}) {
    sc::TreeInstance t;
    t.position = {x, 0, z};
    t.plant_id = id;
    t.height = 4;
    s.trees.push_back(t);
    sc::Aabb b;
    b.extend({x - 0.5, 0, z - 0.5});
    b.extend({x + 0.5, 4, z + 0.5});
    bounds.push_back(b);
  }
  sc::build_index(s, bounds, {});
  sc::write_scene_file(dir / "scene.bin", s, sc::SceneFormat::kBinary);
  return dir / "scene.bin";
}

TEST(render_scene_adapter, quadtree_scene_renders_with_plant_ids) {
  fs::path dir = fresh_dir("scene");
  fs::path scene = write_box_scene(dir);
  ASSERT_EQ(run_render("--scene " + scene.string() +
                           " --debug-gl --set render.width=160 --set render.height=90 "
                           "--set render.camera.mode=fixed --set 'render.camera.start_position=[0, 1.7, 0]' -o " +
                           (dir / "shot").string(), "", dir / "log.txt"), 0)
      << read_bytes(dir / "log.txt");
  ExrFrame f = read_exr(dir / "shot/frame.0001.exr");
  std::map<uint32_t, int> ids;
  for (uint32_t id : f.instance) ++ids[id];
  EXPECT_GT(ids[17], 50);
  EXPECT_GT(ids[23], 50);
  // the camera looks along +z: it sees the two far leaves' tiles (j = 1)
  EXPECT_GT(ids[sylva::render::kTerrainIdBase + uint32_t(sc::Scene::index(1, 0, 1))], 100);
  EXPECT_GT(ids[sylva::render::kTerrainIdBase + uint32_t(sc::Scene::index(1, 1, 1))], 100);
  EXPECT_GT(ids[sylva::render::kNoInstance], 100);  // sky
}

// Past the terrain's edge the world ends; the apron (stages/render/terrain_apron.h) carries
// the ground on, so no pixel below the horizon is sky, and those beyond the edge are terrain
// (class and depth) with the apron's id. Without it (render.terrain_apron=0) they are sky.
TEST(render_scene_adapter, ground_beyond_the_terrain_edge_is_the_apron) {
  fs::path dir = fresh_dir("apron");
  fs::path scene = write_box_scene(dir);
  auto render = [&](const std::string& name, const std::string& sets) {
    EXPECT_EQ(run_render("--scene " + scene.string() +
                             " --set render.width=160 --set render.height=90 --set render.camera.mode=fixed"
                             " --set 'render.camera.start_position=[0, 1.7, 0]' " + sets + " -o " +
                             (dir / name).string(), "", dir / "log.txt"), 0)
        << read_bytes(dir / "log.txt");
    return read_exr(dir / name / "frame.0001.exr");
  };
  ExrFrame with = render("with", ""), without = render("without", "--set render.terrain_apron=0");
  ExrFrame no_haze = render("no_haze", "--set render.terrain_haze=0");
  // Rows from 48 down look at least 1.5 px below the horizon (row 45): the ground there is
  // at most 1.7 m / tan(1.5 px) = 123 m away, inside the far plane (300 m) and the apron.
  int apron = 0, sky_without = 0, sky_above = 0, far = 0;
  double to_sky_hazed = 0, to_sky_plain = 0;  // colour distance to the sky map, far apron pixels
  for (int y = 0; y < with.height; ++y)
    for (int x = 0; x < with.width; ++x) {
      const size_t i = static_cast<size_t>(y) * with.width + x;
      if (y < 44) sky_above += with.cls[i] == 0;
      // Far past the edge the ground fades into the sky map along the ray (render.terrain_haze,
      // 150 m): rows 46 and 47 see the apron 100+ m past it.
      if (with.instance[i] == sylva::render::kTerrainApronId && with.z[i] > 100 &&
          without.cls[i] == 0) {
        ++far;
        for (int c = 0; c < 3; ++c) {
          to_sky_hazed += std::abs(with.rgba[4 * i + c] - without.rgba[4 * i + c]);
          to_sky_plain += std::abs(no_haze.rgba[4 * i + c] - without.rgba[4 * i + c]);
        }
      }
      if (y < 48) continue;
      EXPECT_NE(with.cls[i], 0u) << "sky below the horizon at " << x << ", " << y;
      sky_without += without.cls[i] == 0;
      if (with.instance[i] == sylva::render::kTerrainApronId) {
        ++apron;
        EXPECT_EQ(with.cls[i], 1u);  // terrain
        EXPECT_GT(with.z[i], 20.0f * 0.999f);  // beyond the edge at z = 20
        EXPECT_TRUE(std::isfinite(with.z[i]));
      }
    }
  EXPECT_GT(apron, 160 * 4);
  EXPECT_GT(sky_without, 160 * 4);  // the same rows show the sky past the edge without it
  EXPECT_GT(sky_above, 160 * 20);   // the sky itself is still the sky
  // There the colour is much nearer the sky's than without the haze, with the same labels.
  ASSERT_GT(far, 100);  // of 2 rows × 160 px, less the two boxes
  EXPECT_LT(to_sky_hazed, 0.5 * to_sky_plain) << to_sky_hazed / far << " vs " << to_sky_plain / far;
  EXPECT_EQ(no_haze.cls, with.cls);
}
