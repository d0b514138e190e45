// sylva-quadtree: assembles the scene quadtree. Thin main over quadtree_stage.h.
//
//   sylva-quadtree --recipe R --terrain DIR [--plants FILE] [--mesh DIR] -o SCENE [--format F]
//   ... --part K/N --parts-dir DIR       part K of N of the pages (a farm task; streamed.h)
//   ... --merge N --parts-dir DIR        the scene from the N parts (also: environment
//                                        SYLVA_SCENE_PARTS=DIR:N, which the driver sets so
//                                        that the node's command line is the local one)
//   sylva-quadtree --summary SCENE      counts per level, unique meshes, instances, memory,
//                                       pages and the cover's bytes per instance
//   sylva-quadtree --text SCENE         the scene's text twin on standard output
#include <cstdio>
#include <iostream>

#include "pipeline/core/cli.h"
#include "pipeline/scene/paged.h"
#include "stages/quadtree/quadtree_stage.h"

int main(int argc, char** argv) {
  sylva::cli::Common common;
  sylva::quadtree::Options o;
  std::string format = "binary", summary, text;
  CLI::App app{"Assembles the scene: a complete quadtree of depth terrain.depth with terrain "
               "tiles, ground cover and tree instances referencing pooled LOD meshes",
               "sylva-quadtree"};
  sylva::cli::add_common(app, common);
  app.add_option("--recipe", o.recipe, "recipe or recipe.lock.yaml (terrain, quadtree, species)");
  app.add_option("--terrain", o.terrain, "sylva-terrain output folder");
  app.add_option("--plants", o.plants, "ecosystem plants.csv (omit for a scene without trees)");
  app.add_option("--mesh", o.mesh, "sylva-mesh output folder (<species>/s<g>_v<v>_lod<k>.glb)");
  app.add_option("--format", format, "scene file form")->check(CLI::IsMember({"binary", "text"}));
  std::string part, parts_dir;
  int merge = 0;
  sylva::cli::add_parts(app, part, merge, parts_dir);  // page rows; cover regenerated on demand
  app.add_option("--summary", summary, "print the summary of a scene file and exit");
  app.add_option("--text", text, "print a scene file's text twin and exit");
  return sylva::cli::run(app, argc, argv, common, [&] {
    if (!summary.empty()) {
      const sylva::scene::SceneIndex x = sylva::scene::read_scene_index(summary);
      sylva::scene::Scene s = sylva::scene::read_scene_file(summary);
      std::error_code ec;
      uint64_t bytes = std::filesystem::file_size(summary, ec);
      for (const auto& p : x.pages) bytes += x.paged ? p.bytes : 0;  // on disk: index + pages
      std::fputs(sylva::scene::summary(s, bytes).c_str(), stdout);
      std::fputs(sylva::scene::paged_summary(x, summary).c_str(), stdout);
      return;
    }
    if (!text.empty()) {
      std::fputs(sylva::scene::encode_scene_text(sylva::scene::read_scene_file(text)).c_str(), stdout);
      return;
    }
    if (o.recipe.empty()) throw sylva::InputError(sylva::SourceLoc{"--recipe"}, "missing --recipe FILE");
    const sylva::cli::Parts parts = sylva::cli::parse_parts(part, merge, parts_dir, "SYLVA_SCENE_PARTS");
    o.part = parts.part, o.parts = parts.parts, o.merge = parts.merge, o.parts_dir = parts.dir;
    o.sets = common.sets;
    o.out = common.out;
    o.format = format == "text" ? sylva::scene::SceneFormat::kText : sylva::scene::SceneFormat::kBinary;
    sylva::quadtree::run(o);
  });
}
