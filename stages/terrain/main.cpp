// sylva-terrain: fractal simplex heightmap, quadtree tile meshes and ground cover.
#include <cstdlib>
#include <optional>

#include "pipeline/core/cli.h"
#include "pipeline/core/error.h"
#include "pipeline/core/text.h"
#include "pipeline/formats/instance_list.h"
#include "pipeline/recipe/terrain_params.h"
#include "stages/terrain/terrain_stage.h"

int main(int argc, char** argv) {
  sylva::cli::Common common;
  CLI::App app{"Terrain: noise heightmap (EXR), quadtree tile meshes (every level) and ground "
               "cover (billboards, fallen leaves, twigs, external models) with per-tile instance lists",
               "sylva-terrain"};
  sylva::cli::add_common(app, common, {.seed = true});
  std::string recipe, plants, format = "binary", cat_file;
  std::vector<std::string> twigs;
  app.add_option("--recipe", recipe, "recipe or recipe.lock.yaml (section 'terrain')");
  app.add_option("--twig-model", twigs, "twig mesh (.glb from sylva-mesh), repeatable")->take_all();
  app.add_option("--plants", plants, "plants.csv (columns x, z[, trunk_radius]) for trunk exclusion");
  app.add_option("--format", format, "instance list form")->check(CLI::IsMember({"binary", "text"}));
  std::string part;
  int merge = 0;
  std::string parts_dir;
  app.add_option("--part", part, "write only the tiles of part K/N into --parts-dir (a farm task)");
  app.add_option("--merge", merge, "take the tiles from the N parts in --parts-dir (also: environment "
                                   "SYLVA_TERRAIN_PARTS=DIR:N)");
  app.add_option("--parts-dir", parts_dir, "folder of the tile parts (part-K-of-N/)");
  CLI::App* cat = app.add_subcommand("cat", "print an instance list (binary or text) as text on stdout");
  cat->add_option("file", cat_file, "instance list (.inst)")->required();
  app.require_subcommand(0, 1);
  sylva::TerrainParams defaults;
  app.footer("Recipe parameters (--set KEY=VALUE):\n" +
             sylva::params::help_table(sylva::params::describe(defaults, "terrain")));
  return sylva::cli::run(app, argc, argv, common, [&] {
    if (*cat) {
      std::cout << sylva::encode_instance_text(sylva::read_instance_file(cat_file)) << std::flush;
      return;
    }
    sylva::terrain::TerrainOptions o;
    o.recipe = recipe;
    o.sets = common.sets;
    if (common.seed_given) o.seed = common.seed;
    for (const auto& t : twigs) o.twig_models.emplace_back(t);
    o.plants = plants;
    o.out = common.out;
    o.format = format == "text" ? sylva::InstanceFormat::kText : sylva::InstanceFormat::kBinary;
    o.parts_dir = parts_dir;
    if (!part.empty()) {
      const auto slash = part.find('/');
      const auto k = slash == std::string::npos ? std::nullopt : sylva::parse_int(part.substr(0, slash));
      const auto n = slash == std::string::npos ? std::nullopt : sylva::parse_int(part.substr(slash + 1));
      if (!k || !n) throw sylva::InputError(sylva::SourceLoc{"--part " + part}, "expected K/N, e.g. --part 0/4");
      o.part = static_cast<int>(*k), o.parts = static_cast<int>(*n);
    } else if (merge > 0) {
      o.merge = true, o.parts = merge;
    } else if (const char* env = std::getenv("SYLVA_TERRAIN_PARTS"); env && *env) {
      const std::string v = env;
      const auto colon = v.rfind(':');
      const auto n = colon == std::string::npos ? std::nullopt : sylva::parse_int(v.substr(colon + 1));
      if (!n) throw sylva::InputError(sylva::SourceLoc{"SYLVA_TERRAIN_PARTS=" + v}, "expected DIR:N");
      o.merge = true, o.parts_dir = v.substr(0, colon), o.parts = static_cast<int>(*n);
    }
    sylva::terrain::run(o);
  });
}
