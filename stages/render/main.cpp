// sylva-render: headless deferred renderer → EXR frames with ground truth (see render.h).
#include "pipeline/core/cli.h"
#include "stages/render/render.h"

int main(int argc, char** argv) {
  sylva::cli::Common common;
  sylva::render::RunOptions opt;
  CLI::App app{"Renders frames of the forest into multi-layer EXR files with ground truth",
               "sylva-render"};
  sylva::cli::add_common(app, common, {.seed = true});
  {
    sylva::RenderParams defaults;
    app.footer("\nParameters (recipe section `render`, or --set render.KEY=VALUE):\n" +
               sylva::params::help_table(sylva::params::describe(defaults, "render")));
  }
  std::string recipe, camera;
  app.add_option("--recipe", recipe, "recipe or recipe.lock.yaml (default: built-in defaults)");
  app.add_option("--scene", opt.scene,
                 "scene file of sylva-quadtree (quadtree/scene.sylvascene), or gallery:LIST "
                 "(a species gallery from mesh files, stages/render/gallery_scene.h)");
  app.add_option("--frames", opt.frames,
                 "frames: 7, 1-100, 1-100:5 or lists such as 1-10,20,30-32 (default: render.frames)");
  app.add_option("--chunk", opt.chunk, "render only part N of M of the frames: N/M");
  app.add_option("--camera", camera, "camera keyframe file (selects render.camera.mode file)");
  app.add_option("--materials", opt.materials,
                 "materials.json of sylva-materials: its maps replace the built-in textures");
  app.add_flag("--stdin", opt.stdin_mode, "drive the camera from stdin, one line per frame");
  app.add_option("--backend", opt.backend, "GL context: osmesa (llvmpipe) | egl")
      ->check(CLI::IsMember({"osmesa", "egl"}))
      ->capture_default_str();
  app.add_flag("--debug-gl", opt.debug_gl, "check glGetError after every pass");
  return sylva::cli::run(app, argc, argv, common, [&] {
    opt.recipe = recipe;
    opt.camera_file = camera;
    opt.sets = common.sets;
    opt.seed = common.seed;
    opt.seed_given = common.seed_given;
    opt.threads = common.threads;
    opt.out = common.out;
    sylva::render::run(opt, std::cin, std::cout);
  });
}
