#include "stages/render/render.h"

#include <OpenEXR/ImfThreading.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <istream>
#include <memory>
#include <optional>
#include <ostream>
#include <sstream>
#include <thread>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/frames.h"
#include "pipeline/core/hash.h"
#include "pipeline/core/log.h"
#include "pipeline/core/text.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/dataset/resolve.h"
#include "sylva/version.h"
#include "stages/render/environment.h"
#include "stages/render/frame_output.h"
#include "stages/render/gallery_scene.h"
#include "stages/render/gl_context.h"
#include "stages/render/gl_util.h"
#include "stages/render/material_layers.h"
#include "stages/render/renderer.h"
#ifdef SYLVA_HAVE_SCENE
#include "stages/render/scene_adapter.h"
#endif

namespace sylva::render {

namespace fs = std::filesystem;

// ---- stdin commands -------------------------------------------------------------------

StdinStep apply_stdin_line(const std::string& raw, CameraPose& pose, double move_step, double look_step) {
  StdinStep step;
  std::string line = trim(raw);
  std::istringstream words(line);
  std::string first;
  words >> first;
  std::string lower = first;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  auto numbers = [&](size_t count) -> std::optional<std::vector<double>> {
    std::vector<double> v;
    std::string tok;
    while (words >> tok) {
      auto d = parse_double(tok);
      if (!d || !std::isfinite(*d)) return std::nullopt;
      v.push_back(*d);
    }
    if (v.size() != count) return std::nullopt;
    return v;
  };
  if (lower == "quit" || lower == "exit") {
    step.render = false;
    return step;
  }
  if (lower == "render") return step;
  if (lower == "pose") {
    auto v = numbers(6);
    if (!v) {
      step.error = "expected 'pose x y z yaw pitch roll' (6 numbers)";
      return step;
    }
    pose.position = {(*v)[0], (*v)[1], (*v)[2]};
    pose.yaw = (*v)[3], pose.pitch = std::clamp((*v)[4], -89.0, 89.0), pose.roll = (*v)[5];
    return step;
  }
  if (lower == "fov") {
    auto v = numbers(1);
    if (!v || (*v)[0] < 1 || (*v)[0] > 170) {
      step.error = "expected 'fov DEGREES' with 1 <= DEGREES <= 170";
      return step;
    }
    pose.fov = (*v)[0];
    return step;
  }
  // the seed's one-character controls, applied in order
  const double yaw = pose.yaw * 3.14159265358979323846 / 180.0;
  const glm::dvec3 ahead(std::sin(yaw), 0, std::cos(yaw));
  const glm::dvec3 right = glm::normalize(glm::cross(ahead, glm::dvec3(0, 1, 0)));
  for (char c : raw) {
    switch (std::tolower(static_cast<unsigned char>(c))) {
      case 'w': pose.position += ahead * move_step; break;
      case 's': pose.position -= ahead * move_step; break;
      case 'd': pose.position += right * move_step; break;
      case 'a': pose.position -= right * move_step; break;
      case ' ': pose.position.y += move_step; break;
      case '-': pose.position.y -= move_step; break;
      case 'i': pose.pitch = std::min(89.0, pose.pitch + look_step); break;
      case 'k': pose.pitch = std::max(-89.0, pose.pitch - look_step); break;
      case 'j': pose.yaw += look_step; break;
      case 'l': pose.yaw -= look_step; break;
      case 'c': step.checkpoint = true; break;
      case 'x': step.render = false; return step;
      default: break;  // ignored, as in the seed
    }
  }
  return step;
}

// ---- the stage ------------------------------------------------------------------------

namespace {

// " c0 ms/triangles, c1 ..." of the cascades a timed frame re-rendered (-: kept from before)
std::string cascade_text(const PassTimes& t) {
  std::string text;
  for (int c = 0; c < kMaxShadowCascades; ++c) {
    if (t.shadow_cascade_ms[c] <= 0 && t.shadow_cascade_triangles[c] == 0) continue;
    text += " c" + std::to_string(c) + " " + std::to_string(static_cast<long>(t.shadow_cascade_ms[c])) +
            "/" + std::to_string(t.shadow_cascade_triangles[c]);
  }
  return text.empty() ? " -" : text;
}

// Canonical text of the render parameters that change pixels (not frames/shot/camera
// source: the pose itself is hashed per frame; not the sky map's path, which depends on
// where the recipe and the dataset are: its content is hashed instead).
std::string pixel_params_text(RenderParams p) {
  std::string text;
  for (const params::Entry& e : params::describe(p, "render")) {
    // the streaming limits change what is resident, never what is drawn
    if (e.path == "render.frames" || e.path == "render.shot" || e.path == "render.hdri" ||
        e.path == "render.max_resident_pages" || e.path == "render.memory_budget_mb" ||
        e.path.rfind("render.camera.", 0) == 0)
      continue;
    text += e.path + " = " + e.value + "\n";
  }
  return text;
}

struct Stage {
  const RunOptions& opt;
  LoadedRecipe loaded;
  RenderParams& params() { return loaded.recipe.render; }
  uint64_t seed = 1;
  std::string recipe_hash;
  RenderScene scene;
  Hash128 frame_base;  // fingerprint of everything but the pose and frame number
  RandomCameraSpec random_spec;
  std::optional<CameraPath> path;
  // mode path: the keyframes (read before the scene, so that a bad file fails early), then
  // the spline or the walk, made when the first pose is asked (they need the scene)
  PathCameraSpec path_spec;
  std::optional<PathKeyframes> path_keys;
  std::optional<SplinePath> spline;
  std::optional<PathWalk> walk;

  explicit Stage(const RunOptions& o) : opt(o) {}

  void load() {
    // Both validate the render section (camera height/pitch ranges, camera.mode file with a
    // file, near < far, ...) with the recipe's locations (pipeline/recipe/validate.h).
    loaded = opt.recipe.empty() ? default_recipe("adhoc", opt.sets) : load_recipe(opt.recipe, opt.sets);
    if (opt.seed_given) loaded.recipe.seed = opt.seed;
    seed = loaded.recipe.seed;
    RenderParams& p = params();
    recipe_hash = dataset::recipe_hash(loaded);
    random_spec = {p.camera.height_min, p.camera.height_max, p.camera.pitch_min, p.camera.pitch_max,
                   p.camera.margin, p.camera.trunk_clearance, p.fov, p.camera.edge_distance,
                   static_cast<double>(p.width) / static_cast<double>(p.height)};
    std::string mode = p.camera.mode;
    fs::path camera_file = dataset::camera_file(loaded);
    // --camera FILE: keyframes of mode file (linear), or of mode path (a spline) when the recipe walks
    if (!opt.camera_file.empty()) mode = mode == "path" ? mode : "file", camera_file = opt.camera_file;
    if (mode == "file" && !opt.stdin_mode) path = read_camera_path(camera_file, p.camera.fps, p.fov);
    if (mode == "path") {
      const RenderCameraPathParams& c = p.camera.path;
      path_spec = {p.camera.fps, p.fov, c.speed, c.height, c.pitch, c.clearance, c.margin, c.look_ahead,
                   c.smoothing, c.turn_rate, c.turn_acceleration, c.acceleration, c.horizon};
      if (!camera_file.empty() && !opt.stdin_mode) path_keys = read_path_keyframes(camera_file);
    }
    p.camera.mode = mode;
  }

  CameraPose path_pose(int frame) {
    if (path_keys) {
      if (!spline) {
        spline.emplace(*path_keys, scene, path_spec);
        log::info("camera path: ", format_double(spline->length()), " m through ", path_keys->keys.size(),
                  " keyframes, ", spline->frame_count(), " frames at ", format_double(path_spec.speed),
                  " m/s; later frames hold its end");
      }
      return spline->at_frame(frame);
    }
    if (!walk) walk.emplace(scene, path_spec, seed);
    return walk->at_frame(frame);
  }

  CameraPose start_pose() {
    const RenderParams& p = params();
    CameraPose pose;
    pose.position = p.camera.start_position;
    pose.yaw = p.camera.start_yaw, pose.pitch = p.camera.start_pitch, pose.roll = p.camera.start_roll;
    pose.fov = p.fov;
    return pose;
  }

  CameraPose pose_for(int frame) {
    const std::string& mode = params().camera.mode;
    if (mode == "file") return path->at_frame(frame);
    if (mode == "random") return random_camera(scene, random_spec, seed, frame);
    if (mode == "path") return path_pose(frame);
    return start_pose();
  }

  FrameMeta meta_for(int frame, const CameraPose& pose) {
    const RenderParams& p = params();
    FrameMeta m;
    m.frame = frame;
    m.seed = seed;
    m.recipe_hash = recipe_hash;
    m.view = make_view(pose, p.width, p.height, p.near, p.far);
    Hasher h;
    h.add(frame_base);
    h.add(std::to_string(frame));
    for (double v : {pose.position.x, pose.position.y, pose.position.z, pose.yaw, pose.pitch, pose.roll, pose.fov})
      h.add(format_double(v));
    m.fingerprint = h.finish().hex();
    return m;
  }
};

}  // namespace

void run(const RunOptions& opt, std::istream& in, std::ostream& out) {
  Stage st(opt);
  st.load();
  if (opt.out.empty()) throw InputError(SourceLoc{"-o", 0, 0}, "-o/--out: give the shot folder (render/<shot>)");
  RenderSettings settings = RenderSettings::from(st.params());

  // inputs: scene, sky (checked before any output is written)
  std::unique_ptr<Visibility> visibility;
  if (opt.scene.empty()) {
    throw InputError(SourceLoc{"--scene", 0, 0},
                     "--scene: give the scene (" + dataset::scene_path() +
                         " of sylva-quadtree, or gallery:LIST for a species gallery)");
  } else if (opt.scene.rfind("gallery:", 0) == 0) {
    st.scene = make_gallery_scene(opt.scene.substr(8));
  } else {
#ifdef SYLVA_HAVE_SCENE
    LoadedScene ls = load_scene_file(opt.scene, st.loaded.recipe.quadtree, st.params().terrain_apron,
                                     StreamLimits{st.params().max_resident_pages});
    st.scene = std::move(ls.scene);
    visibility = std::move(ls.visibility);
#else
    throw InputError(SourceLoc{"--scene", 0, 0}, "this sylva-render was built without pipeline/scene; "
                                                 "only gallery: scenes can be rendered");
#endif
  }
  if (!opt.materials.empty()) attach_material_set(st.scene, opt.materials);
  const fs::path hdri = dataset::sky_file(st.loaded);
  EquirectImage sky = read_equirect(hdri);
  if (settings.sun_from_hdri) {
    settings.sun_direction = sun_from_sky(sky);
    // the map as the recipe names it: where it was found is no part of any output
    log::info("sun from ", st.params().hdri, ": (", settings.sun_direction.x, ", ",
              settings.sun_direction.y, ", ", settings.sun_direction.z, ")");
  }
  // This run's frames (--frames or render.frames, then one --chunk part of them) and, with a
  // recipe, the shot it declares (render.frames, and this run's frames), whose records
  // cameras.json keeps; without a recipe every frame rendered into the folder.
  std::vector<int> frames;
  std::optional<std::vector<int>> shot;
  if (!opt.stdin_mode) {
    const bool given = !opt.frames.empty();
    frames = parse_frames(given ? opt.frames : st.params().frames, given ? "--frames" : "render.frames");
    if (!opt.chunk.empty()) frames = frames_of_part(frames, opt.chunk, "--chunk");
    if (!opt.recipe.empty()) {
      shot = parse_frames(st.params().frames, "render.frames");
      shot->insert(shot->end(), frames.begin(), frames.end());
    }
  }
  {
    Hasher h;
    h.add(kGenerator);
    h.add("sylva-render-frame-1");
    // This build of the renderer (as the driver's tool_version): a frame that another build
    // rendered, with other shaders or code, is stale even when every input is the same.
    h.add(hash_file("/proc/self/exe"));
    h.add(pixel_params_text(st.params()));
    h.add(st.scene.content_hash);
    h.add(hash_file(hdri));
    st.frame_base = h.finish();
  }

  std::error_code ec;
  fs::create_directories(opt.out, ec);
  if (ec) throw IoError("cannot create " + opt.out.string() + ": " + ec.message());
  Imf::setGlobalThreadCount(opt.threads > 0 ? opt.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  set_gl_checks(opt.debug_gl);
  GlContext gl(parse_backend(opt.backend));
  log::info("GL: ", gl.renderer(), ", ", gl.version());
  Renderer renderer(settings, st.scene, sky, visibility.get());
  write_classes_json(opt.out / dataset::kClassesName);

  FrameImage image;
  const bool preview = st.params().preview;
  // --threads 1 asks for one core: no thread beside the render's then
  FrameWriter writer(!opt.stdin_mode && opt.threads != 1);
  auto render_frame = [&](const FrameMeta& meta) -> bool {
    const fs::path exr = opt.out / dataset::frame_exr_name(meta.frame);
    const fs::path png = opt.out / dataset::frame_preview_name(meta.frame);
    if (frame_is_current(exr, meta.fingerprint) && (!preview || fs::exists(png))) {
      log::info("frame ", meta.frame, ": up to date, skipped");
      return false;
    }
    auto t0 = std::chrono::steady_clock::now();
    // --log-level debug: each pass timed (a finish after each, so a little slower) and counted
    PassTimes times;
    const bool timed = log::level() >= log::Level::kDebug;
    renderer.render(meta.view, image, timed ? &times : nullptr);
    // The frame's time is this thread's: its render plus any wait for the previous frame's
    // write, so that the frame times of a run add up to its wall time.
    const double waited = writer.write(image, meta, exr, preview ? png : fs::path());
    double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    // what the frame drew, so that frames of different scenes compare by what they show
    const PassTimes& drawn = renderer.last_frame();
    auto millions = [](uint64_t n) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.2f M", static_cast<double>(n) / 1e6);
      return std::string(buf);
    };
    log::info("frame ", meta.frame, ": ", static_cast<long>(ms), " ms, ",
              millions(drawn.triangles + drawn.shadow_triangles), " triangles (",
              millions(drawn.shadow_triangles), " of them into ", drawn.shadow_cascades_drawn,
              drawn.shadow_cascades_drawn == 1 ? " shadow map)" : " shadow maps)");
    if (timed && waited > 0)
      log::debug("frame ", meta.frame, ": waited ", static_cast<long>(waited),
                 " ms for the previous frame's write (", static_cast<long>(writer.last_write_ms()),
                 " ms, beside this frame's render)");
    if (timed)
      log::debug("frame ", meta.frame, " passes (ms): shadow ", static_cast<long>(times.shadow_ms),
                 " (", times.shadow_cascades_drawn, " cascades, ", times.shadow_triangles,
                 " triangles; per cascade", cascade_text(times), "), cull ", static_cast<long>(times.cull_ms), ", geometry ",
                 static_cast<long>(times.geometry_ms), " (", times.triangles, " triangles, ",
                 times.draws, " draws, ", times.instances, " instances; of both, mesh reads ",
                 static_cast<long>(times.mesh_load_ms), "), ssao ",
                 static_cast<long>(times.ssao_ms), ", lighting ", static_cast<long>(times.lighting_ms),
                 ", scattering ", static_cast<long>(times.scatter_ms), ", post ",
                 static_cast<long>(times.post_ms + times.readback_ms));
#ifdef SYLVA_HAVE_SCENE
    if (visibility) {
      const StreamStats ss = stream_stats(visibility.get());
      log::info("stream: pages ", ss.pages_resident, " resident (", ss.pages_loaded, " read, ",
                ss.pages_evicted, " released), ", ss.resident_bytes >> 20, " MiB of pages, ",
                renderer.gpu_resident_bytes() >> 20, " MiB of GPU meshes, ", ss.meshes_loaded,
                " mesh files read");
    }
#endif
    return true;
  };

  if (!opt.stdin_mode) {
    // every pose first: a frame without one fails the run before any frame is written
    std::vector<FrameMeta> metas;
    for (int f : frames) metas.push_back(st.meta_for(f, st.pose_for(f)));
    for (const FrameMeta& m : metas) render_frame(m);
    const double waited = writer.finish();
    log::debug("last frame's write: ", static_cast<long>(writer.last_write_ms()), " ms, waited ",
               static_cast<long>(waited), " ms for it after the render");
    // after the frames and their writes: a record always describes an EXR on disk. Chunks
    // of one shot, running at once, each add theirs (merge_cameras_json locks the shot).
    merge_cameras_json(opt.out, metas, shot);
    return;
  }

  // stdin mode: frame 1 at the start pose, then one frame per line
  const RenderCameraParams& cam = st.params().camera;
  CameraPose pose = st.start_pose();
  std::vector<int> session;  // the frames of this session: the shot of stdin mode
  int frame = 1;
  auto emit = [&](const std::string& checkpoint) {
    FrameMeta meta = st.meta_for(frame, pose);
    bool rendered = render_frame(meta);
    session.push_back(frame);
    merge_cameras_json(opt.out, {meta}, session);
    nlohmann::ordered_json j;
    j["frame"] = frame;
    j["file"] = dataset::frame_exr_name(frame);
    j["pose"] = {{"position", {pose.position.x, pose.position.y, pose.position.z}},
                 {"yaw", pose.yaw}, {"pitch", pose.pitch}, {"roll", pose.roll}, {"fov", pose.fov}};
    j["rendered"] = rendered;
    if (!checkpoint.empty()) j["checkpoint"] = checkpoint;
    out << j.dump() << "\n" << std::flush;
    ++frame;
  };
  emit("");
  std::string line;
  while (std::getline(in, line)) {
    StdinStep step = apply_stdin_line(line, pose, cam.move_step, cam.look_step);
    if (!step.error.empty()) {
      nlohmann::ordered_json j;
      j["error"] = step.error;
      j["line"] = line;
      out << j.dump() << "\n" << std::flush;
      continue;
    }
    std::string checkpoint;
    if (step.checkpoint) {
      Recipe r = st.loaded.recipe;
      r.render.camera.mode = "fixed";
      r.render.camera.start_position = pose.position;
      r.render.camera.start_yaw = pose.yaw;
      r.render.camera.start_pitch = std::clamp(pose.pitch, -89.9, 89.9);
      r.render.camera.start_roll = pose.roll;
      r.render.fov = pose.fov;
      checkpoint = dataset::checkpoint_name(frame);
      fs::create_directories(opt.out / dataset::kCheckpointsDir, ec);
      // paths rewritten relative to the checkpoint's folder: rerunnable, none absolute
      write_file_atomic(opt.out / checkpoint,
                        lock_yaml(r, st.loaded.dir, (opt.out / checkpoint).parent_path()));
    }
    if (!step.render) break;
    emit(checkpoint);
  }
}

}  // namespace sylva::render
