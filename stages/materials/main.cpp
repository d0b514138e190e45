// sylva-materials: procedural textures (bark, leaves, cards, ground) and materials.json.
#include "pipeline/core/cli.h"
#include "pipeline/materials/material_params.h"
#include "stages/materials/stage.h"

int main(int argc, char** argv) {
  sylva::cli::Common common;
  CLI::App app{"Materials: procedural bark and leaf textures per species (HL2 translucency maps), "
               "grass/fern cards, fallen leaf, twig, terrain and rock, described by materials.json",
               "sylva-materials"};
  sylva::cli::add_common(app, common, {.seed = true});
  std::string recipe;
  app.add_option("--recipe", recipe, "recipe or recipe.lock.yaml (section 'materials', species names)");
  sylva::MaterialParams defaults;
  app.footer("Recipe parameters (--set KEY=VALUE):\n" +
             sylva::params::help_table(sylva::params::describe(defaults, "materials")));
  return sylva::cli::run(app, argc, argv, common, [&] {
    sylva::materials_stage::MaterialsOptions o;
    o.recipe = recipe;
    o.sets = common.sets;
    if (common.seed_given) o.seed = common.seed;
    o.out = common.out;
    sylva::materials_stage::run(o);
  });
}
