// In-process renderer: no GL error in any pass, no memory growth over 200 frames, the same
// frame twice is identical.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "stages/render/environment.h"
#include "stages/render/gl_context.h"
#include "stages/render/renderer.h"
#include "stages/render/scene_adapter.h"
#include "tests/support/render_scenes.h"
#include "tests/support/scratch_dir.h"

using namespace sylva::render;

namespace {
long rss_kib() {
  std::ifstream f("/proc/self/statm");
  long size = 0, resident = 0;
  f >> size >> resident;
  return resident * (sysconf(_SC_PAGESIZE) / 1024);
}
EquirectImage gradient_sky() {
  EquirectImage sky;
  sky.width = 32, sky.height = 16;
  for (int y = 0; y < sky.height; ++y)
    for (int x = 0; x < sky.width; ++x) sky.rgb.insert(sky.rgb.end(), {0.3f, 0.5f, 1.0f - y / 32.0f});
  return sky;
}
}  // namespace

TEST(render_gl, no_errors_no_memory_growth_over_200_frames_and_repeatable) {
  set_gl_checks(true);  // every pass throws on a GL error
  GlContext gl(Backend::kOsmesa);
  EXPECT_NE(gl.version().find("4.5"), std::string::npos) << gl.version();
  // the small test forest through the real scene file, adapter and quadtree visibility
  // the dataset stays until the process ends (scratch_dir): a streamed scene reads pages and
  // meshes when a frame first needs them
  const auto dir = sylva::test::scratch_dir("render_gl");
  LoadedScene loaded = load_scene_file(
      sylva::test::write_scene_dataset(sylva::test::named_scene("forest-small", 3), dir), sylva::QuadtreeParams{}, 0);
  const RenderScene& scene = loaded.scene;
  sylva::RenderParams params;
  params.width = 64, params.height = 36, params.quality = "low", params.shadow_map_size = 512;
  RenderSettings settings = RenderSettings::from(params);
  Renderer renderer(settings, scene, gradient_sky(), loaded.visibility.get());
  RandomCameraSpec spec;
  spec.margin = 2;
  FrameImage img, first;
  long rss_warm = 0;
  for (int frame = 1; frame <= 200; ++frame) {
    CameraView view = make_view(random_camera(scene, spec, 3, frame), 64, 36, 0.1, 300);
    ASSERT_NO_THROW(renderer.render(view, img));
    if (frame == 1) first = img;
    if (frame == 20) rss_warm = rss_kib();
  }
  long rss_end = rss_kib();
  std::printf("RSS after 20 frames %ld KiB, after 200 frames %ld KiB\n", rss_warm, rss_end);
  EXPECT_LT(rss_end - rss_warm, 4096) << "memory grows by " << (rss_end - rss_warm) << " KiB over 180 frames";
  // the first frame again: identical buffers
  renderer.render(make_view(random_camera(scene, spec, 3, 1), 64, 36, 0.1, 300), img);
  EXPECT_TRUE(img.rgba == first.rgba);
  EXPECT_TRUE(img.depth == first.depth);
  EXPECT_TRUE(img.normal == first.normal);
  EXPECT_TRUE(img.cls == first.cls);
  EXPECT_TRUE(img.instance == first.instance);
  EXPECT_TRUE(img.preview == first.preview);
}
