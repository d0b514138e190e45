// sylva-mesh: tree meshes (3 LODs) per species × growth stage × variant, and the species'
// sizes table. Thin main over stages/mesh/mesh_stage.h.
//
//   sylva-mesh SPECIES.yaml --modules FILE --growth-stage S --variant V [--seed N] -o OUTDIR
//   sylva-mesh sizes SPECIES.yaml --modules S=FILE [--modules S=FILE ...] [--seed N] -o sizes.csv

#include <cstring>

#include "pipeline/core/cli.h"
#include "pipeline/core/text.h"
#include "stages/mesh/mesh_stage.h"

int main(int argc, char** argv) {
  sylva::cli::Common common;
  if (argc > 1 && std::strcmp(argv[1], "sizes") == 0) {
    CLI::App app{"Measures the trunk and canopy cylinders of every growth stage (sizes.csv) from "
                 "module strings, without meshing",
                 "sylva-mesh sizes"};
    sylva::cli::add_common(app, common, {.seed = true, .out = true, .sets = false});
    sylva::mesh::SizesCommand c;
    std::string species;
    std::vector<std::string> mods;
    app.add_option("species", species, "species file (recipes/species/<name>.yaml)")->required();
    app.add_option("--modules", mods,
                   "STAGE=FILE: module string of growth stage STAGE (repeat; several files of "
                   "one stage are variants and are averaged; FILE alone = next stage)")
        ->required()
        ->take_all();
    return sylva::cli::run(app, argc - 1, argv + 1, common, [&] {
      c.species_file = species;
      c.out = common.out;
      c.seed = common.seed_given ? common.seed : 1;
      int next = 0;
      for (const auto& m : mods) {
        auto eq = m.find('=');
        int stage = next;
        std::string file = m;
        if (eq != std::string::npos) {
          auto s = sylva::parse_int(m.substr(0, eq));
          if (!s || *s < 0)
            throw sylva::InputError(sylva::SourceLoc{"--modules", 0, 0},
                                    "'" + m + "': expected STAGE=FILE with STAGE >= 0");
          stage = static_cast<int>(*s);
          file = m.substr(eq + 1);
        }
        next = stage + 1;
        c.modules.emplace_back(stage, file);
      }
      sylva::mesh::run_sizes(c);
    });
  }
  CLI::App app{"Turtle interpretation of a module string into tree meshes: LOD 0/1/2 .glb files "
               "(metres, species scale applied) and a JSON of their vertex counts",
               "sylva-mesh"};
  sylva::cli::add_common(app, common, {.seed = true, .out = true, .sets = false});
  sylva::mesh::MeshCommand c;
  std::string species, modules;
  app.add_option("species", species, "species file (recipes/species/<name>.yaml)")->required();
  app.add_option("--modules", modules, "module string file from sylva-lsystem (binary or text)")
      ->required();
  app.add_option("--growth-stage", c.growth_stage, "growth stage S (iterations = min_iterations + S)")
      ->required();
  app.add_option("--variant", c.variant, "variant V (0 .. variants-1)")->required();
  app.footer("Writes OUTDIR/s<S>_v<V>_lod0.glb, _lod1.glb, _lod2.glb and OUTDIR/s<S>_v<V>.json.\n"
             "Run 'sylva-mesh sizes --help' for the sizes table.");
  return sylva::cli::run(app, argc, argv, common, [&] {
    c.species_file = species;
    c.modules = modules;
    c.out_dir = common.out;
    c.seed = common.seed_given ? common.seed : 1;
    sylva::mesh::run_mesh(c);
  });
}
