// sylva-ecosystem: thin command line over sylva::ecosystem::run (ecosystem.h).
#include "pipeline/core/cli.h"
#include "pipeline/core/params.h"
#include "pipeline/recipe/ecosystem_params.h"
#include "stages/ecosystem/ecosystem.h"

int main(int argc, char** argv) {
  sylva::cli::Common common;
  sylva::ecosystem::Options options;
  std::string recipe, heightmap, mesh_dir;
  std::vector<std::string> sizes;
  double width = 0;
  CLI::App app{"Distributes trees by the seed paper's competition simulation; writes "
               "OUT/plants.csv, OUT/map_initial.png, OUT/map.png and OUT/stats.json",
               "sylva-ecosystem"};
  sylva::cli::add_common(app, common, {.seed = true});
  sylva::EcosystemParams defaults;
  app.footer("Recipe parameters (--set ecosystem.KEY=VALUE):\n" +
             sylva::params::help_table(sylva::params::describe(defaults, "ecosystem")) +
             "\nExit codes: 0 ok, 2 invalid input, 3 I/O failure, 4 ecosystem.max_plants exceeded.");
  app.add_option("--recipe", recipe, "recipe or recipe.lock.yaml (species, ecosystem.*, terrain.width)")
      ->required();
  app.add_option("--sizes", sizes, "NAME=FILE: the sizes table of species NAME (repeatable)")
      ->take_all();
  app.add_option("--mesh-dir", mesh_dir,
                 "folder holding <species>/sizes.csv for every species without --sizes");
  app.add_option("--heightmap", heightmap,
                 "terrain heightmap EXR (terrain/heightmap.exr) for plant heights and terrain "
                 "preferences; flat ground at y = 0 without it");
  auto* width_opt = app.add_option("--width", width,
                                   "side of the square forest in metres (default: terrain.width)");
  return sylva::cli::run(app, argc, argv, common, [&] {
    options.recipe = recipe;
    options.sets = common.sets;
    options.out = common.out;
    options.heightmap = heightmap;
    options.mesh_dir = mesh_dir;
    if (common.seed_given) options.seed = common.seed;
    if (width_opt->count() > 0) options.width = width;
    for (const std::string& s : sizes) {
      auto eq = s.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == s.size())
        throw sylva::InputError(sylva::SourceLoc{"--sizes " + s},
                                "expected --sizes NAME=FILE, e.g. --sizes oak=mesh/oak/sizes.csv");
      options.sizes[s.substr(0, eq)] = s.substr(eq + 1);
    }
    sylva::ecosystem::run(options);
  });
}
