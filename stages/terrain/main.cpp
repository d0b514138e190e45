// sylva-terrain: fractal simplex heightmap, quadtree tile meshes and ground cover.
#include "pipeline/core/cli.h"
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
  std::string part, parts_dir;
  int merge = 0;
  sylva::cli::add_parts(app, part, merge, parts_dir);  // tiles; merge: also SYLVA_TERRAIN_PARTS=DIR:N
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
    const sylva::cli::Parts parts = sylva::cli::parse_parts(part, merge, parts_dir, "SYLVA_TERRAIN_PARTS");
    o.part = parts.part, o.parts = parts.parts, o.merge = parts.merge, o.parts_dir = parts.dir;
    sylva::terrain::run(o);
  });
}
