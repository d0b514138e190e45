#include "stages/render/render.h"

#include <OpenEXR/ImfThreading.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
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
#include "pipeline/core/hash.h"
#include "pipeline/core/log.h"
#include "pipeline/core/text.h"
#include "sylva/version.h"
#include "stages/render/builtin_scenes.h"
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

fs::path resolve_hdri(const std::string& hdri, const fs::path& recipe_dir) {
  fs::path p(hdri);
  if (p.is_absolute()) return p;
  fs::path first = recipe_dir.empty() ? p : recipe_dir / p;
  if (fs::exists(first)) return first;
#ifdef SYLVA_RECIPES_DIR
  fs::path shipped = fs::path(SYLVA_RECIPES_DIR) / p;
  if (fs::exists(shipped)) return shipped;
#endif
  return first;  // reported as unreadable by read_equirect
}

// Canonical text of the render parameters that change pixels (not frames/shot/camera
// source: the pose itself is hashed per frame).
std::string pixel_params_text(RenderParams p) {
  std::string text;
  for (const params::Entry& e : params::describe(p, "render")) {
    if (e.path == "render.frames" || e.path == "render.shot" || e.path.rfind("render.camera.", 0) == 0)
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

  explicit Stage(const RunOptions& o) : opt(o) {}

  void load() {
    if (!opt.recipe.empty()) {
      loaded = load_recipe(opt.recipe, opt.sets);
    } else {
      loaded.recipe.sylva_recipe = kRecipeVersion;
      loaded.recipe.name = "adhoc";
      if (!opt.sets.empty()) {
        // --set without a recipe: apply onto an empty one
        YamlFile yf = parse_yaml_text("sylva_recipe: 1\nname: adhoc\n", "(defaults)");
        DiagnosticSink sink;
        params::Overrides ov;
        YAML::Node root = params::apply_overrides(yf.root, opt.sets, ov, sink);
        sink.throw_if_any();
        loaded.recipe = params::read<Recipe>(yf.name, root, "", &ov, &loaded.locations);
      }
    }
    if (opt.seed_given) loaded.recipe.seed = opt.seed;
    seed = loaded.recipe.seed;
    RenderParams& p = params();
    if (p.camera.height_min > p.camera.height_max)
      throw InputError(SourceLoc{"render.camera.height_min", 0, 0},
                       "'render.camera.height_min' must not exceed 'render.camera.height_max'");
    if (p.camera.pitch_min > p.camera.pitch_max)
      throw InputError(SourceLoc{"render.camera.pitch_min", 0, 0},
                       "'render.camera.pitch_min' must not exceed 'render.camera.pitch_max'");
    recipe_hash = hash_text(lock_yaml(loaded.recipe)).hex();
    random_spec = {p.camera.height_min, p.camera.height_max, p.camera.pitch_min, p.camera.pitch_max,
                   p.camera.margin, p.camera.trunk_clearance, p.fov, p.camera.edge_distance,
                   static_cast<double>(p.width) / static_cast<double>(p.height)};
    std::string mode = p.camera.mode;
    fs::path camera_file = p.camera.file.empty() ? fs::path() : loaded.dir / p.camera.file;
    if (!opt.camera_file.empty()) mode = "file", camera_file = opt.camera_file;
    if (mode == "file" && !opt.stdin_mode) {
      if (camera_file.empty())
        throw InputError(SourceLoc{"render.camera.file", 0, 0},
                         "render.camera.mode is 'file' but no camera file is given (render.camera.file or --camera)");
      path = read_camera_path(camera_file, p.camera.fps, p.fov);
    }
    p.camera.mode = mode;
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
  if (opt.scene.rfind("builtin:", 0) == 0) {
    st.scene = make_builtin_scene(opt.scene, st.seed);
  } else if (opt.scene.rfind("gallery:", 0) == 0) {
    st.scene = make_gallery_scene(opt.scene.substr(8));
  } else {
#ifdef SYLVA_HAVE_SCENE
    LoadedScene ls = load_scene_file(opt.scene, st.loaded.recipe.quadtree, st.params().terrain_apron);
    st.scene = std::move(ls.scene);
    visibility = std::move(ls.visibility);
#else
    throw InputError(SourceLoc{"--scene", 0, 0}, "this sylva-render was built without pipeline/scene; "
                                                 "only builtin: scenes can be rendered");
#endif
  }
  if (!opt.materials.empty()) attach_material_set(st.scene, opt.materials);
  fs::path hdri = resolve_hdri(st.params().hdri, st.loaded.dir);
  EquirectImage sky = read_equirect(hdri);
  if (settings.sun_from_hdri) {
    settings.sun_direction = sun_from_sky(sky);
    log::info("sun from ", hdri.string(), ": (", settings.sun_direction.x, ", ",
              settings.sun_direction.y, ", ", settings.sun_direction.z, ")");
  }
  std::vector<int> frames;
  if (!opt.stdin_mode) {
    frames = parse_frames(opt.frames.empty() ? st.params().frames : opt.frames,
                          opt.frames.empty() ? "render.frames" : "--frames");
    if (!opt.chunk.empty()) frames = chunk_frames(frames, opt.chunk);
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
  write_classes_json(opt.out / "classes.json");

  FrameImage image;
  const bool preview = st.params().preview;
  auto render_frame = [&](const FrameMeta& meta) -> bool {
    fs::path exr = opt.out / (frame_stem(meta.frame) + ".exr");
    fs::path png = opt.out / (frame_stem(meta.frame) + ".png");
    if (frame_is_current(exr, meta.fingerprint) && (!preview || fs::exists(png))) {
      log::info("frame ", meta.frame, ": up to date, skipped");
      return false;
    }
    auto t0 = std::chrono::steady_clock::now();
    renderer.render(meta.view, image, nullptr);
    write_frame_exr(exr, image, meta);
    if (preview) write_preview_png(png, image);
    double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    log::info("frame ", meta.frame, ": ", static_cast<long>(ms), " ms");
    return true;
  };

  if (!opt.stdin_mode) {
    // cameras.json lists the whole shot, so every chunk writes the same file
    std::vector<int> all = parse_frames(opt.frames.empty() ? st.params().frames : opt.frames, "--frames");
    std::vector<FrameMeta> metas;
    for (int f : all) metas.push_back(st.meta_for(f, st.pose_for(f)));
    write_cameras_json(opt.out / "cameras.json", metas);
    for (int f : frames) render_frame(st.meta_for(f, st.pose_for(f)));
    return;
  }

  // stdin mode: frame 1 at the start pose, then one frame per line
  const RenderCameraParams& cam = st.params().camera;
  CameraPose pose = st.start_pose();
  std::vector<FrameMeta> metas;
  int frame = 1;
  auto emit = [&](const std::string& checkpoint) {
    FrameMeta meta = st.meta_for(frame, pose);
    bool rendered = render_frame(meta);
    metas.push_back(meta);
    write_cameras_json(opt.out / "cameras.json", metas);
    nlohmann::ordered_json j;
    j["frame"] = frame;
    j["file"] = frame_stem(frame) + ".exr";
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
      checkpoint = "checkpoints/" + frame_stem(frame) + ".yaml";
      fs::create_directories(opt.out / "checkpoints", ec);
      write_file_atomic(opt.out / checkpoint, lock_yaml(r));
    }
    if (!step.render) break;
    emit(checkpoint);
  }
}

}  // namespace sylva::render
