// Streaming a paged scene (stages/render/scene_adapter.h): a frame is the image of the whole
// scene whatever the residency limits, memory stays bounded along a camera path, and a
// missing or corrupt page is an I/O error naming it before any frame is written.
#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <fstream>
#include <map>
#include <regex>
#include <set>

#include "pipeline/recipe/quadtree_params.h"
#include "pipeline/scene/far_lod.h"
#include "pipeline/scene/lod.h"
#include "pipeline/scene/paged.h"
#include "render_helpers.h"
#include "stages/render/camera.h"
#include "stages/render/environment.h"
#include "stages/render/gl_context.h"
#include "stages/render/renderer.h"
#include "stages/render/scene_adapter.h"
#include "stages/render/terrain_apron.h"
#include "tests/support/render_scenes.h"

using namespace render_test;
using namespace sylva::render;
namespace fs = std::filesystem;

namespace {

// The synthetic 100 m forest in pages of 12.5 m (64 pages, the leaves of depth 3).
fs::path paged_forest(const fs::path& dir) {
  sylva::test::ForestSpec spec;
  spec.grass = 40000, spec.fallen_leaves = 4000;
  sylva::test::TestScene s = sylva::test::forest_scene(spec, 5);
  return sylva::test::write_scene_dataset(s, dir, /*page_width=*/12.5);
}

const std::string kShot =
    " --set render.width=192 --set render.height=108 --set render.quality=low"
    " --set render.shadow_map_size=512 --set render.camera.margin=5 --set render.frames=1-4";

// Pages and meshes a run loaded and released, from its log ("stream: ..." per frame).
struct StreamLog {
  long loaded = 0, evicted = 0, max_resident = 0;
};
StreamLog stream_log(const fs::path& log) {
  StreamLog s;
  std::ifstream in(log);
  std::string line;
  std::regex re("pages ([0-9]+) resident \\(([0-9]+) read, ([0-9]+) released\\)");
  std::smatch m;
  while (std::getline(in, line))
    if (std::regex_search(line, m, re)) {
      s.max_resident = std::max(s.max_resident, std::stol(m[1]));
      s.loaded = std::stol(m[2]), s.evicted = std::stol(m[3]);
    }
  return s;
}

}  // namespace

// The same shot with every page resident and with one page and the smallest budget: the
// frames (EXR and PNG) are the same bytes, so the limits change memory, never the image.
TEST(render_streaming, frames_do_not_depend_on_the_residency_limits) {
  const fs::path dir = fresh_dir("stream_same");
  const fs::path scene = paged_forest(dir);
  ASSERT_EQ(run_render("--scene " + scene.string() + kShot + " -o " + (dir / "whole").string(), "",
                       dir / "whole.log"), 0)
      << read_bytes(dir / "whole.log");
  ASSERT_EQ(run_render("--scene " + scene.string() + kShot +
                           " --set render.max_resident_pages=1 --set render.memory_budget_mb=64 -o " +
                           (dir / "tight").string(), "", dir / "tight.log"), 0)
      << read_bytes(dir / "tight.log");
  const StreamLog whole = stream_log(dir / "whole.log"), tight = stream_log(dir / "tight.log");
  EXPECT_EQ(whole.evicted, 0) << read_bytes(dir / "whole.log");
  EXPECT_GT(tight.evicted, 0) << read_bytes(dir / "tight.log");
  EXPECT_GT(tight.loaded, whole.loaded);  // released pages were read again
  for (int f = 1; f <= 4; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "frame.%04d.exr", f);
    // every channel bit for bit (the headers differ in the recipe hash only: the limits are
    // part of the recipe, not of the frame's fingerprint)
    const ExrFrame a = read_exr(dir / "whole" / name), b = read_exr(dir / "tight" / name);
    EXPECT_EQ(a.rgba, b.rgba) << name;
    EXPECT_EQ(a.z, b.z) << name;
    EXPECT_EQ(a.normal, b.normal) << name;
    EXPECT_EQ(a.cls, b.cls) << name;
    EXPECT_EQ(a.instance, b.instance) << name;
    std::snprintf(name, sizeof name, "frame.%04d.png", f);
    EXPECT_EQ(read_bytes(dir / "whole" / name), read_bytes(dir / "tight" / name)) << name;
  }
  // the same poses (random cameras ask the streamed trunks) and fingerprints
  const std::string fingerprints = capture("grep -o '\"fingerprint\": *\"[0-9a-f]*\"' " +
                                           (dir / "whole/cameras.json").string());
  EXPECT_FALSE(fingerprints.empty());
  EXPECT_EQ(fingerprints, capture("grep -o '\"fingerprint\": *\"[0-9a-f]*\"' " +
                                  (dir / "tight/cameras.json").string()));
}

// Along a path across the forest, pages and GPU meshes stay within the limits (plus what a
// frame itself needs), and memory does not grow with the distance travelled.
TEST(render_streaming, memory_stays_bounded_along_a_path) {
  const fs::path dir = fresh_dir("stream_path");
  // 200 m in 12.5 m pages (256), the synthetic forest's densities
  sylva::test::ForestSpec spec;
  spec.width = 200, spec.depth = 4, spec.tile_vertices = 17, spec.trees = 384;
  spec.grass = 40000, spec.ferns = 2000, spec.rocks = 200, spec.fallen_leaves = 4000;
  const fs::path scene = sylva::test::write_scene_dataset(sylva::test::forest_scene(spec, 5), dir, 12.5);
  set_gl_checks(true);
  GlContext gl(Backend::kOsmesa);
  LoadedScene loaded = load_scene_file(scene, sylva::QuadtreeParams{}, 0, StreamLimits{6});
  sylva::RenderParams params;
  params.width = 96, params.height = 54, params.quality = "low", params.shadow_map_size = 256;
  params.far = 40, params.memory_budget_mb = 64;
  RenderSettings settings = RenderSettings::from(params);
  EquirectImage sky;
  sky.width = 8, sky.height = 4;
  sky.rgb.assign(8 * 4 * 3, 0.5f);
  Renderer renderer(settings, loaded.scene, sky, loaded.visibility.get());
  FrameImage img;
  uint64_t max_resident = 0, max_used = 0;
  for (int k = 0; k <= 24; ++k) {
    CameraPose pose;
    pose.position = {-90 + 180.0 * k / 24, 3, -80 + 160.0 * k / 24};
    pose.yaw = 45, pose.pitch = -5, pose.fov = 45;
    ASSERT_NO_THROW(renderer.render(make_view(pose, 96, 54, 0.1, 40), img));
    const StreamStats st = stream_stats(loaded.visibility.get());
    // only what the frame itself used may exceed the limit of 6 pages
    EXPECT_LE(st.pages_resident, std::max<uint64_t>(6, st.pages_used_last_frame)) << "frame " << k;
    max_resident = std::max(max_resident, st.pages_resident);
    max_used = std::max(max_used, st.pages_used_last_frame);
    // GPU meshes within the 64 MiB budget less the pages' share
    EXPECT_LE(renderer.gpu_resident_bytes(), uint64_t{64} << 20) << "frame " << k;
  }
  const StreamStats st = stream_stats(loaded.visibility.get());
  // the path crosses the forest: it read far more pages than it ever held
  EXPECT_GT(st.pages_loaded, 2 * max_resident) << st.pages_loaded << " read, at most " << max_resident << " held";
  EXPECT_GT(st.pages_evicted, 0u);
  EXPECT_LT(max_used, 256u / 2);
}

// A page the index names that is gone or damaged: exit 3, the page named, no frame written.
TEST(render_streaming, a_missing_or_corrupt_page_is_an_io_error_naming_it) {
  const fs::path dir = fresh_dir("stream_missing");
  const fs::path scene = paged_forest(dir);
  const sylva::scene::SceneIndex index = sylva::scene::read_scene_index(scene);
  ASSERT_TRUE(index.paged);
  ASSERT_EQ(index.pages.size(), 64u);
  // the page under the terrain's centre, which every shot's first frame reads (ground tint)
  const int side = 1 << index.page_level;
  const auto centre = static_cast<uint32_t>(sylva::scene::Scene::index(index.page_level, side / 2, side / 2));
  const uint32_t k = index.pages_of_node(centre).at(0);
  const fs::path page = scene.parent_path() / index.pages_dir / index.pages[k].file;
  ASSERT_TRUE(fs::exists(page)) << page;
  const std::string bytes = read_bytes(page);

  // exit 3, the page named in the log, no frame
  auto expect_io_error_naming_the_page = [&](const std::string& shot) {
    const fs::path log = dir / (shot + ".log");
    EXPECT_EQ(run_render("--scene " + scene.string() + kShot + " -o " + (dir / shot).string(), "", log), 3)
        << read_bytes(log);
    EXPECT_NE(read_bytes(log).find(index.pages[k].file), std::string::npos) << read_bytes(log);
    EXPECT_FALSE(fs::exists(dir / shot / "frame.0001.exr"));
  };
  fs::remove(page);
  expect_io_error_naming_the_page("missing");

  std::string damaged = bytes;
  damaged[damaged.size() / 2] ^= 0x5a;
  {
    std::ofstream out(page, std::ios::binary);
    out << damaged;
  }
  expect_io_error_naming_the_page("corrupt");
}

// A version-1 scene (one file holding every instance, the text twin) still renders, as one
// page, with the same plant ids.
TEST(render_streaming, a_version_1_scene_renders_as_one_page) {
  const fs::path dir = fresh_dir("stream_v1");
  const fs::path scene = paged_forest(dir);
  const sylva::scene::Scene whole = sylva::scene::read_scene_file(scene);
  // beside the dataset's quadtree folder, so that its relative mesh paths hold (a text scene
  // written beside the index would remove the index's pages)
  fs::create_directories(dir / "quadtree_v1");
  const fs::path v1 = dir / "quadtree_v1" / "scene.txt";
  sylva::scene::write_scene_file(v1, whole, sylva::scene::SceneFormat::kText);
  ASSERT_EQ(sylva::scene::read_scene_index(v1).paged, false);
  const std::string fixed =
      " --set render.width=192 --set render.height=108 --set render.quality=low --set render.camera.mode=fixed"
      " --set 'render.camera.start_position=[0, 2, -30]' --set render.terrain_apron=0";
  ASSERT_EQ(run_render("--scene " + v1.string() + fixed + " -o " + (dir / "v1").string(), "", dir / "v1.log"), 0)
      << read_bytes(dir / "v1.log");
  ASSERT_EQ(run_render("--scene " + scene.string() + fixed + " -o " + (dir / "v2").string(), "", dir / "v2.log"), 0)
      << read_bytes(dir / "v2.log");
  const ExrFrame a = read_exr(dir / "v1/frame.0001.exr"), b = read_exr(dir / "v2/frame.0001.exr");
  // ids and depth are the geometry's: the same scene gives the same ground truth (colour may
  // differ by the ground tint, whose weights a paged scene samples from one page)
  EXPECT_EQ(a.instance, b.instance);
  EXPECT_EQ(a.z, b.z);
  size_t trees = std::count_if(a.instance.begin(), a.instance.end(), [](uint32_t id) { return id < kTreeIdEnd; });
  EXPECT_GT(trees, 500u);
}

// A camera outside the terrain (40 m beyond its edge, looking in): it stands on the apron and
// sees the forest; no page lookup fails for a position off the page grid.
TEST(render_streaming, a_camera_outside_the_terrain_sees_the_apron_and_the_forest) {
  const fs::path dir = fresh_dir("stream_outside");
  const fs::path scene = paged_forest(dir);
  ASSERT_EQ(run_render("--scene " + scene.string() +
                           " --set render.width=192 --set render.height=108 --set render.quality=low"
                           " --set render.camera.mode=fixed --set 'render.camera.start_position=[-90, 3, 0]'"
                           " --set render.camera.start_yaw=90 -o " + (dir / "out").string(), "", dir / "out.log"), 0)
      << read_bytes(dir / "out.log");
  const ExrFrame f = read_exr(dir / "out/frame.0001.exr");
  size_t apron = 0, trees = 0, sky_below = 0;
  for (int y = 0; y < f.height; ++y)
    for (int x = 0; x < f.width; ++x) {
      const uint32_t id = f.instance[f.at(x, y)];
      apron += id == kTerrainApronId;
      trees += id < kTreeIdEnd;
      if (y > f.height * 3 / 4) sky_below += f.cls[f.at(x, y)] == 0;
    }
  EXPECT_GT(apron, 192u * 4);
  EXPECT_GT(trees, 200u);
  EXPECT_EQ(sky_below, 0u);
}

// Trees beyond render.impostor_distance are drawn as their crown impostor (pipeline/scene/
// far_lod.h), built from the coarsest LOD's file when a frame first needs it: the same trees
// stay visible with the same ids, their crowns keep the class and the green of their leaves,
// the frame draws far fewer triangles, and the impostors stream like every other mesh (the
// same bytes under the tightest residency limits).
TEST(render_streaming, trees_beyond_the_impostor_distance_draw_their_crown_impostor) {
  const fs::path dir = fresh_dir("stream_impostor");
  // coarse terrain tiles, so that the frame's triangles are the trees'
  sylva::test::ForestSpec spec;
  spec.tile_vertices = 9;
  const fs::path scene = sylva::test::write_scene_dataset(sylva::test::forest_scene(spec, 5), dir, 12.5);
  const std::string fixed =
      " --set render.width=192 --set render.height=108 --set render.quality=low --set render.camera.mode=fixed"
      " --set 'render.camera.start_position=[0, 2, -45]' --set render.terrain_apron=0 --log-level debug"
      " --set render.cover_distance=0.01";  // no ground cover: the triangles are the trees'
  auto shot = [&](const std::string& name, const std::string& sets) {
    EXPECT_EQ(run_render("--scene " + scene.string() + fixed + sets + " -o " + (dir / name).string(), "",
                         dir / (name + ".log")), 0)
        << read_bytes(dir / (name + ".log"));
    return read_exr(dir / name / "frame.0001.exr");
  };
  // geometry triangles of frame 1, from the debug log
  auto triangles = [&](const std::string& name) {
    std::smatch m;
    const std::string log = read_bytes(dir / (name + ".log"));
    if (!std::regex_search(log, m, std::regex("geometry [0-9]+ \\(([0-9]+) triangles"))) return -1L;
    return std::stol(m[1]);
  };
  const ExrFrame full = shot("full", " --set render.impostor_distance=10000");
  const ExrFrame far = shot("far", " --set render.impostor_distance=8");
  const ExrFrame tight = shot("tight", " --set render.impostor_distance=8 --set render.max_resident_pages=1"
                                       " --set render.memory_budget_mb=64");
  ASSERT_GT(triangles("full"), 0);
  EXPECT_LT(triangles("far"), triangles("full") / 4) << triangles("far") << " vs " << triangles("full");

  std::set<uint32_t> ids_full, ids_far;
  size_t tree_px_full = 0, tree_px_far = 0;
  glm::dvec3 crown(0);
  size_t crown_px = 0;
  for (size_t i = 0; i < full.instance.size(); ++i) {
    if (full.instance[i] < kTreeIdEnd) ids_full.insert(full.instance[i]), ++tree_px_full;
    if (far.instance[i] < kTreeIdEnd) ids_far.insert(far.instance[i]), ++tree_px_far;
    if (far.cls[i] == static_cast<uint32_t>(SemanticClass::kLeaves))
      crown += glm::dvec3(far.rgba[4 * i], far.rgba[4 * i + 1], far.rgba[4 * i + 2]), ++crown_px;
  }
  ASSERT_GT(ids_full.size(), 10u);
  size_t kept = 0;
  for (uint32_t id : ids_full) kept += ids_far.count(id);
  EXPECT_GE(kept * 10, ids_full.size() * 8) << kept << " of " << ids_full.size() << " trees still seen";
  // an opaque envelope covers more than the cards it stands for, but not the whole frame
  EXPECT_GT(tree_px_far, tree_px_full / 2);
  EXPECT_LT(tree_px_far, tree_px_full * 3);
  ASSERT_GT(crown_px, 100u);
  crown /= static_cast<double>(crown_px);
  EXPECT_GT(crown.g, crown.r) << crown.r << " " << crown.g << " " << crown.b;
  EXPECT_GT(crown.g, crown.b) << crown.r << " " << crown.g << " " << crown.b;
  EXPECT_EQ(far.rgba, tight.rgba);
  EXPECT_EQ(far.instance, tight.instance);
  EXPECT_EQ(far.z, tight.z);
}

// Trees and ground cover outside the view are culled by their own spheres, not only by their
// node's: the frame is the frame without any culling, bit for bit, for fewer triangles.
TEST(render_streaming, instances_outside_the_view_are_culled_without_changing_the_frame) {
  const fs::path dir = fresh_dir("stream_cull");
  const fs::path scene = paged_forest(dir);
  auto shot = [&](const std::string& name, const std::string& sets) {
    EXPECT_EQ(run_render("--scene " + scene.string() + kShot + " --log-level debug" + sets + " -o " +
                             (dir / name).string(), "", dir / (name + ".log")), 0)
        << read_bytes(dir / (name + ".log"));
  };
  shot("culled", "");
  shot("every", " --set quadtree.frustum_culling=false");
  // geometry triangles of every frame, from the debug log
  auto triangles = [&](const std::string& name) {
    const std::string log = read_bytes(dir / (name + ".log"));
    long sum = 0;
    const std::regex re("geometry [0-9]+ \\(([0-9]+) triangles");
    for (auto it = std::sregex_iterator(log.begin(), log.end(), re); it != std::sregex_iterator(); ++it)
      sum += std::stol((*it)[1]);
    return sum;
  };
  for (int f = 1; f <= 4; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "frame.%04d.exr", f);
    const ExrFrame a = read_exr(dir / "culled" / name), b = read_exr(dir / "every" / name);
    ASSERT_FALSE(a.rgba.empty()) << name;
    EXPECT_EQ(a.rgba, b.rgba) << name;
    EXPECT_EQ(a.z, b.z) << name;
    EXPECT_EQ(a.cls, b.cls) << name;
    EXPECT_EQ(a.instance, b.instance) << name;
  }
  const long culled = triangles("culled"), every = triangles("every");
  ASSERT_GT(culled, 0);
  std::printf("geometry triangles of 4 frames: %ld culled, %ld without culling\n", culled, every);
  EXPECT_LT(culled, every * 3 / 4);

  // Every tree and cover instance a view draws has a bounding sphere (its mesh's box, as
  // placed) that meets the frustum; the nodes at the frustum's sides also hold instances
  // that do not.
  LoadedScene ls = load_scene_file(scene, sylva::QuadtreeParams{}, 0, StreamLimits{});
  sylva::RenderParams p;
  p.quality = "low";
  const RenderSettings s = RenderSettings::from(p);
  CameraPose pose;
  pose.position = {-20, 2, -30};
  pose.yaw = 30;
  const CameraView view = make_view(pose, s.width, s.height, s.near, s.far);
  const sylva::scene::Frustum frustum = sylva::scene::Frustum::from_matrix(
      glm::perspective(glm::radians(pose.fov), double(view.width) / view.height, view.near, view.far) *
      view.camera_from_world);
  DrawList list;
  ls.visibility->select(ls.scene, view, s, list);
  size_t drawn = 0;
  for (const DrawRange& r : list.draws) {
    const RenderMesh& m = ls.visibility->mesh(ls.scene, r.mesh);
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (const sylva::MeshPrimitive& pr : m.mesh.primitives)
      for (const glm::vec3& v : pr.positions) lo = glm::min(lo, v), hi = glm::max(hi, v);
    for (uint32_t k = r.first; k < r.first + r.count; ++k) {
      const InstanceRecord& rec = list.instances[k];
      if (rec.id >= kTerrainIdBase && rec.id < kCoverIdBase) continue;  // terrain tiles
      const glm::mat4& w = rec.world_from_object;
      const float scale = std::max({glm::length(glm::vec3(w[0])), glm::length(glm::vec3(w[1])),
                                    glm::length(glm::vec3(w[2]))});
      const sylva::scene::Sphere sphere{glm::dvec3(w * glm::vec4((lo + hi) * 0.5f, 1)),
                                        0.5 * glm::length(hi - lo) * scale};
      EXPECT_FALSE(frustum.outside(sphere)) << m.mesh.name << " instance " << rec.id;
      ++drawn;
    }
    ls.visibility->uploaded(r.mesh);
  }
  EXPECT_GT(drawn, 100u);
}

// A cascade redrawn as the camera moves casts a tree at its coarsest LOD as that LOD's
// foliage and its crown impostor's trunk (renderer.h, DrawParts): the same instances in both
// draws and no bark of that LOD. A scene-sized cascade, drawn once, keeps the whole mesh,
// and so do finer LODs.
TEST(render_streaming, far_cascades_cast_the_coarsest_foliage_and_the_impostor_trunk) {
  EXPECT_TRUE(draws_part(DrawParts::kAll, SemanticClass::kBark, true));
  EXPECT_TRUE(draws_part(DrawParts::kFoliage, SemanticClass::kLeaves, true));
  EXPECT_FALSE(draws_part(DrawParts::kFoliage, SemanticClass::kBark, true));
  EXPECT_TRUE(draws_part(DrawParts::kFoliage, SemanticClass::kBark, false));  // a bare tree: whole
  EXPECT_TRUE(draws_part(DrawParts::kImpostorTrunk, SemanticClass::kBark, true));
  EXPECT_FALSE(draws_part(DrawParts::kImpostorTrunk, SemanticClass::kLeaves, true));
  EXPECT_FALSE(draws_part(DrawParts::kImpostorTrunk, SemanticClass::kBark, false));  // drawn above

  const fs::path dir = fresh_dir("stream_far_casters");
  LoadedScene ls = load_scene_file(paged_forest(dir), sylva::QuadtreeParams{}, 0, StreamLimits{});
  sylva::RenderParams p;
  p.quality = "low";
  const RenderSettings s = RenderSettings::from(p);
  CameraPose pose;
  pose.position = {0, 2, -30};
  const CameraView view = make_view(pose, s.width, s.height, s.near, s.far);
  std::vector<ShadowCascade> cascades =
      fit_cascades(view, s, glm::dvec3(ls.scene.bounds_min), glm::dvec3(ls.scene.bounds_max));
  ASSERT_FALSE(cascades.empty());
  ShadowCascade c = cascades.back();
  // per (mesh slot, parts): instance ids
  auto casters = [&](bool fits_scene, int lod) {
    c.fits_scene = fits_scene;
    DrawList list;
    ls.visibility->select_casters(ls.scene, c, lod, list);
    std::map<std::pair<uint32_t, DrawParts>, std::vector<uint32_t>> out;
    for (const DrawRange& r : list.draws)
      for (uint32_t k = r.first; k < r.first + r.count; ++k) out[{r.mesh, r.parts}].push_back(list.instances[k].id);
    return out;
  };
  auto is_far = [&](uint32_t slot) { return sylva::scene::is_far_lod_slot(ls.scene.meshes[slot].mesh.name); };
  size_t trees = 0, trunks = 0;
  // the synthetic trees have two LODs: LOD 1 is the coarsest
  for (const auto& [key, ids] : casters(false, 1)) {
    const auto [slot, parts] = key;
    const bool tree = !ids.empty() && ids.front() < kTreeIdEnd;
    if (!tree) {
      EXPECT_EQ(parts, DrawParts::kAll);
      continue;
    }
    if (is_far(slot)) {
      EXPECT_EQ(parts, DrawParts::kImpostorTrunk) << ls.scene.meshes[slot].mesh.name;
      trunks += ids.size();
    } else {
      EXPECT_EQ(parts, DrawParts::kFoliage) << ls.scene.meshes[slot].mesh.name;
      trees += ids.size();
    }
  }
  EXPECT_GT(trees, 10u);
  EXPECT_EQ(trunks, trees);
  for (bool fits_scene : {true, false})
    for (const auto& [key, ids] : casters(fits_scene, fits_scene ? 1 : 0)) {
      EXPECT_EQ(key.second, DrawParts::kAll);
      EXPECT_FALSE(is_far(key.first));
    }
}
