// sylva-render benchmark: per-pass times and triangles of a 1400×780 frame of the synthetic
// default-proportion forest (the "forest" test scene of tests/support/render_scenes.h, written
// as a real scene by the sylva_test_scene tool beside this executable and read through the
// scene adapter with its quadtree LOD and culling), low and high quality (and high with every effect off, so the
// effect passes can be compared), LP_NUM_THREADS 1 and 2. The sun is low and ahead of the
// start view (0.2, 0.4, 1) so that the scattering pass runs there; its median is over the
// frames where the sun was in front. "shadow" is the shadow cascades' median per frame (part of
// "total"): consecutive views differ, so every cascade is re-rendered in every frame, the worst
// case of the per-cascade cache; "shadow tris" is their mean per frame; "per cascade" gives
// each cascade's median wall ms / median process CPU ms (llvmpipe's threads included: steadier
// on a shared machine) / mean triangles per frame (0 where the map was kept: the far cascade
// of a small scene holds the whole scene and is drawn once).
// Usage: render_bench [--frames N] [--width W --height H] [--scene FILE [--materials FILE]]
//                     [--quality LIST] [--threads LIST] [--set key=value]...
// --quality picks configurations (default low,high-off,high), --threads the LP_NUM_THREADS
// values (default 1,2); --set overrides a `render` recipe key (e.g. cover_distance=15) in
// every configuration, except width, height, quality and sun_direction, which the benchmark
// fixes.
// The synthetic forest is seen from the seed's start pose (pitched down 5°), then seeded
// random poses. --scene renders the quadtree scene of a dataset instead (e.g.
// out/default/quadtree/scene.sylvascene after `sylva run recipes/default.yaml`), from seeded
// eye-level random poses (1.4–1.9 m, as recipes/default.yaml); --materials its material set.
// The parent re-runs itself once per configuration (llvmpipe reads LP_NUM_THREADS when the
// context is created) and prints one table. Figures go to BENCHMARKS.md "## Rendering".
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <unistd.h>

#include "pipeline/core/params.h"
#include "pipeline/core/yaml.h"
#include "stages/render/frame_output.h"
#include "stages/render/gl_context.h"
#include "stages/render/material_layers.h"
#include "stages/render/renderer.h"
#ifdef SYLVA_BENCH_SCENE
#include "stages/render/scene_adapter.h"
#endif

using namespace sylva::render;

namespace {

// Process CPU time (all threads, llvmpipe's included), ms: on a shared machine the CPU time a
// frame costs is steadier than its wall-clock time.
double cpu_ms() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

struct Inputs {
  std::string scene, materials;
  bool synthetic = false;         // the scene is the synthetic forest (start-pose view first)
  std::vector<std::string> sets;  // render.* overrides
};

// The render section with the --set overrides applied (each key relative to `render`).
sylva::RenderParams params_with(const std::vector<std::string>& sets) {
  if (sets.empty()) return {};
  sylva::YamlFile yf = sylva::parse_yaml_text("{}\n", "--set");
  sylva::DiagnosticSink sink;
  sylva::params::Overrides ov;
  YAML::Node root = sylva::params::apply_overrides(yf.root, sets, ov, sink);
  sink.throw_if_any();
  return sylva::params::read<sylva::RenderParams>(yf.name, root, "", &ov);
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  size_t b = 0;
  while (b <= s.size()) {
    size_t e = s.find(',', b);
    if (e == std::string::npos) e = s.size();
    if (e > b) out.push_back(s.substr(b, e - b));
    b = e + 1;
  }
  return out;
}

int child(const std::string& quality, int frames, int width, int height, const Inputs& in) {
  GlContext gl(Backend::kOsmesa);
  auto t0 = std::chrono::steady_clock::now();
  RenderScene scene;
  std::unique_ptr<Visibility> visibility;
#ifdef SYLVA_BENCH_SCENE
  LoadedScene ls = load_scene_file(in.scene, sylva::QuadtreeParams{}, params_with(in.sets).terrain_apron);
  scene = std::move(ls.scene);
  visibility = std::move(ls.visibility);
#else
  std::fprintf(stderr, "built without pipeline/scene: no scene can be read\n");
  return 1;
#endif
  if (!in.materials.empty()) attach_material_set(scene, in.materials);
  double scene_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  sylva::RenderParams params = params_with(in.sets);
  const bool effects_off = quality == "high-off";
  params.width = width, params.height = height, params.quality = effects_off ? "high" : quality;
  params.sun_direction = {0.2, 0.4, 1.0};
  if (effects_off)
    params.ssao.enabled = params.translucency.enabled = params.scattering.enabled = "false";
  RenderSettings settings = RenderSettings::from(params);
  EquirectImage sky = read_equirect(std::filesystem::path(SYLVA_SOURCE_DIR) / "recipes/hdri/forest.exr");
  t0 = std::chrono::steady_clock::now();
  Renderer renderer(settings, scene, sky, visibility.get());
  double setup_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  // the seed's start pose, slightly pitched down, then seeded random poses
  std::vector<CameraView> views;
  CameraPose start;
  start.pitch = -5;
  RandomCameraSpec spec;
  if (in.synthetic) {
    views.push_back(make_view(start, width, height, 0.1, 300));
  } else {
    spec.height_min = 1.4, spec.height_max = 1.9, spec.pitch_min = -8, spec.pitch_max = 12;
    // one view towards the sun (the scattering pass runs only then)
    CameraPose towards = random_camera(scene, spec, 1, frames);
    towards.yaw = std::atan2(params.sun_direction.x, params.sun_direction.z) * 180 / 3.14159265358979;
    towards.pitch = 10;
    views.push_back(make_view(towards, width, height, 0.1, 300));
  }
  for (int f = 1; f < frames; ++f) views.push_back(make_view(random_camera(scene, spec, 1, f), width, height, 0.1, 300));
  FrameImage img;
  PassTimes first;
  renderer.render(views[0], img, &first);  // JIT
  std::vector<double> geo, light, post, read, cull, total, write, ssao, scatter, cpu, shadow;
  std::vector<double> cascade_ms[kMaxShadowCascades], cascade_cpu[kMaxShadowCascades];
  uint64_t cascade_tris[kMaxShadowCascades] = {};
  uint64_t tris = 0, tris_max = 0, shadow_tris = 0;
  // the EXR write is timed into a file of this process, removed after the frames
  const std::filesystem::path exr =
      std::filesystem::temp_directory_path() / ("sylva_render_bench_" + std::to_string(::getpid()) + ".exr");
  for (int rep = 0; rep < 2; ++rep)
    for (const CameraView& v : views) {
      PassTimes t;
      const double c0 = cpu_ms();
      renderer.render(v, img, &t);
      cpu.push_back(cpu_ms() - c0);
      geo.push_back(t.geometry_ms), light.push_back(t.lighting_ms), post.push_back(t.post_ms);
      read.push_back(t.readback_ms), cull.push_back(t.cull_ms), total.push_back(t.total_ms);
      ssao.push_back(t.ssao_ms);
      shadow.push_back(t.shadow_ms), shadow_tris += t.shadow_triangles;
      for (int c = 0; c < kMaxShadowCascades; ++c)
        cascade_ms[c].push_back(t.shadow_cascade_ms[c]), cascade_cpu[c].push_back(t.shadow_cascade_cpu_ms[c]),
            cascade_tris[c] += t.shadow_cascade_triangles[c];
      if (t.scatter_ms > 0.5) scatter.push_back(t.scatter_ms);
      tris += t.triangles, tris_max = std::max(tris_max, t.triangles);
      auto w0 = std::chrono::steady_clock::now();
      FrameMeta meta;
      meta.view = v;
      write_frame_exr(exr, img, meta);
      write.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - w0).count());
    }
  std::filesystem::remove(exr);
  const char* lp = std::getenv("LP_NUM_THREADS");
  // per cascade: median ms, median CPU ms and mean triangles per frame (0 where kept)
  std::string per_cascade;
  for (int c = 0; c < settings.shadow_cascades && c < kMaxShadowCascades; ++c) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s%.0f / %.0f / %.2f M", c ? ", " : "", median(cascade_ms[c]),
                  median(cascade_cpu[c]), cascade_tris[c] / 1e6 / static_cast<double>(total.size()));
    per_cascade += buf;
  }
  std::printf("| %s | %s | %.0f | %s | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f | **%.0f** | %.0f | %.0f | %.2f M (max %.2f M) | %.2f M |\n",
              quality.c_str(), lp ? lp : "default", median(shadow), per_cascade.c_str(), median(cull), median(geo),
              median(ssao), median(light), median(scatter),
              median(post), median(read), setup_ms, median(total), median(cpu), median(write),
              tris / 1e6 / static_cast<double>(total.size()), tris_max / 1e6,
              shadow_tris / 1e6 / static_cast<double>(total.size()));
  std::fprintf(stderr, "scene build %.0f ms, %zu instances, first frame %.0f ms\n", scene_ms,
               scene.instance_count(), first.total_ms);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 4, width = 1400, height = 780;
  std::string role, quality;
  Inputs in;
  std::vector<std::string> qualities{"low", "high-off", "high"}, thread_counts{"1", "2"};
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) frames = std::atoi(argv[++i]);
    else if (a == "--width" && i + 1 < argc) width = std::atoi(argv[++i]);
    else if (a == "--height" && i + 1 < argc) height = std::atoi(argv[++i]);
    else if (a == "--child" && i + 1 < argc) role = "child", quality = argv[++i];
    else if (a == "--scene" && i + 1 < argc) in.scene = argv[++i];
    else if (a == "--synthetic") in.synthetic = true;
    else if (a == "--materials" && i + 1 < argc) in.materials = argv[++i];
    else if (a == "--quality" && i + 1 < argc) qualities = split_list(argv[++i]);
    else if (a == "--threads" && i + 1 < argc) thread_counts = split_list(argv[++i]);
    else if (a == "--set" && i + 1 < argc) in.sets.push_back(argv[++i]);
    else {
      std::fprintf(stderr, "render_bench: unknown or incomplete argument '%s'\n", a.c_str());
      return 2;
    }
  }
  if (role == "child") return child(quality, frames, width, height, in);
  if (in.scene.empty()) {
    // the synthetic forest as a real dataset, written once for every configuration
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / "sylva_render_bench_forest";
    const std::filesystem::path tool = std::filesystem::path(argv[0]).parent_path() / "sylva_test_scene";
    const std::string cmd = "'" + tool.string() + "' forest '" + dir.string() + "' 1 >/dev/null";
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "render_bench: %s failed (build the sylva_test_scene target)\n", cmd.c_str());
      return 1;
    }
    in.scene = (dir / "quadtree/scene.sylvascene").string();
    in.synthetic = true;
  }
  std::printf("sylva-render benchmark: %dx%d, %s%s, %d views x 2, medians (ms)\n", width, height,
              in.synthetic ? "synthetic forest (test scene)" : in.scene.c_str(),
              in.materials.empty() ? "" : (" + " + in.materials).c_str(), frames);
  std::printf("| quality | LP threads | shadow | per cascade (ms / CPU ms / tris) | cull | geometry | SSAO+blur | lighting (+translucency) | scattering | post | readback | set-up | total | CPU/frame | EXR write | tris/frame | shadow tris |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::fflush(stdout);
  for (const std::string& q : qualities)
    for (const std::string& threads : thread_counts) {
      std::string cmd = std::string("LP_NUM_THREADS=") + threads + " " + argv[0] + " --child " + q +
                        " --frames " + std::to_string(frames) + " --width " + std::to_string(width) +
                        " --height " + std::to_string(height);
      cmd += " --scene '" + in.scene + "'";
      if (in.synthetic) cmd += " --synthetic";
      if (!in.materials.empty()) cmd += " --materials '" + in.materials + "'";
      for (const std::string& set : in.sets) cmd += " --set '" + set + "'";
      if (std::system(cmd.c_str()) != 0) return 1;
    }
  if (in.synthetic) std::filesystem::remove_all(std::filesystem::path(in.scene).parent_path().parent_path());
  return 0;
}
