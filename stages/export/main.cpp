// sylva-export: the forest as a Draco-compressed, instanced glTF 2.0 binary.
#include <cstdlib>

#include "pipeline/core/cli.h"
#include "stages/export/stage.h"

int main(int argc, char** argv) {
  using namespace sylva::exporter;
  sylva::cli::Common common;
  CLI::App app{"Exports the forest as glTF 2.0 (Draco, GPU instancing, LODs, metadata)",
               "sylva-export"};
  {
    sylva::ExportParams defaults;
    app.footer("\nParameters (recipe section `export`, or --set export.KEY=VALUE):\n" +
               sylva::params::help_table(sylva::params::describe(defaults, "export")));
  }
  app.require_subcommand(0, 1);
  app.fallthrough();  // --threads, -q, --set ... also after the subcommand
  sylva::cli::add_common(app, common);
  RunOptions run;
  std::string recipe, scene, compression, materials, format;
  int tiles = -1;
  auto add_export_options = [&](CLI::App& a, bool need_scene) {
    a.add_option("--recipe", recipe, "recipe or recipe.lock.yaml (section `export`)");
    auto* s = a.add_option("--scene", scene, "the scene of sylva-quadtree (quadtree/scene.sylvascene)");
    a.add_option("--materials", materials, "materials.json (default: ../materials/ beside the scene; none = neutral materials)");
    if (need_scene) s->required();
    a.add_option("--compression", compression, "none | draco | meshopt (overrides export.compression)");
    a.add_flag("--no-instancing", run.no_instancing, "one node per instance (Blender-class importers)");
    a.add_option("--format", format, "glb (one file, -o forest.glb) | 3dtiles (a stand-alone 3D Tiles 1.1 tileset, -o DIR)");
    a.add_option("--tiles", tiles, "glb: also write tiles/ + tileset.json at this quadtree level (0 = off); "
                                   "3dtiles: level of the leaves (0 = the scene's page level)");
  };
  add_export_options(app, false);

  ViewOptions view;
  std::string dataset, viewer_dir;
  CLI::App* view_cmd = app.add_subcommand("view", "serve DATASET/export/forest.glb or a tileset for a browser walk-through");
  view_cmd->add_option("DATASET", dataset, "dataset folder (holds export/forest.glb or export/tileset.json), or a tileset folder")->required();
  view_cmd->add_option("--port", view.port, "TCP port on 127.0.0.1 (0 = any free port)")
      ->check(CLI::Range(0, 65535));
  view_cmd->add_option("--viewer-dir", viewer_dir, "folder with index.html, viewer.js, node_modules/three");

  return sylva::cli::run(app, argc, argv, common, [&] {
    run.recipe = recipe;
    run.scene = scene;
    run.materials = materials;
    run.out = common.out;
    run.sets = common.sets;
    if (!compression.empty()) run.compression = compression;
    if (!format.empty()) run.format = format;
    if (tiles >= 0) run.tiles = tiles;
    if (*view_cmd) {
      view.dataset = dataset;
      const char* env = std::getenv("SYLVA_VIEWER_DIR");
      view.viewer_dir = !viewer_dir.empty() ? viewer_dir : env ? env : SYLVA_VIEWER_DIR;
      serve_viewer(view);
    } else {
      if (scene.empty())
        throw sylva::InputError(sylva::SourceLoc{"--scene"},
                                "a scene is required (quadtree/scene.sylvascene), or use `view`");
      sylva::exporter::run(run);
    }
  });
}
