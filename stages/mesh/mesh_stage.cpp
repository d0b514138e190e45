#include "stages/mesh/mesh_stage.h"

#include <map>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/rng.h"
#include "pipeline/dataset/layout.h"
#include "stages/mesh/tree_sizes.h"

namespace sylva::mesh {

TurtleOptions turtle_options(const Species& species, uint64_t seed, int growth_stage,
                             int variant, std::string source) {
  const auto& g = species.params.geometry;
  TurtleOptions o;
  o.initial_radius = g.initial_radius;
  o.min_radius = g.min_radius / species.params.growth.scale;
  o.sub_model_count = static_cast<uint32_t>(g.sub_models.size());
  uint64_t k = derive_key(derive_key(seed, "mesh"), species.name);
  o.jitter_key = derive_key(k, {static_cast<uint64_t>(growth_stage), static_cast<uint64_t>(variant)});
  o.source = std::move(source);
  return o;
}

namespace {

void check_geometry(const Species& species) {
  const auto& g = species.params.geometry;
  DiagnosticSink sink;
  SourceLoc loc{species.file.string(), 0, 0};
  if (g.sub_models.empty()) sink.error(loc, "'sub_models': at least one sub-model (the leaf) is needed");
  for (size_t i = 0; i < g.sub_models.size(); ++i) {
    const auto& o = g.sub_models[i].outline;
    std::string path = "'sub_models[" + std::to_string(i) + "].outline'";
    if (o.size() % 2 || o.size() < 6) {
      sink.error(loc, path + ": expected at least 3 x, z pairs");
      continue;
    }
    // Convexity: every turn of the outline has the same sign.
    size_t n = o.size() / 2;
    int sign = 0;
    for (size_t k = 0; k < n; ++k) {
      double ax = o[2 * ((k + 1) % n)] - o[2 * k], az = o[2 * ((k + 1) % n) + 1] - o[2 * k + 1];
      double bx = o[2 * ((k + 2) % n)] - o[2 * ((k + 1) % n)];
      double bz = o[2 * ((k + 2) % n) + 1] - o[2 * ((k + 1) % n) + 1];
      double cr = ax * bz - az * bx;
      int s = cr > 0 ? 1 : cr < 0 ? -1 : 0;
      if (s != 0 && sign != 0 && s != sign) {
        sink.error(loc, path + ": the outline must be convex (it is fan-triangulated)");
        break;
      }
      if (s != 0) sign = s;
    }
    if (sign == 0) sink.error(loc, path + ": the outline has no area");
  }
  if (g.low_lod_edges > g.edges)
    sink.error(loc, "'low_lod_edges' (" + std::to_string(g.low_lod_edges) +
                        ") must not exceed 'edges' (" + std::to_string(g.edges) + ")");
  sink.throw_if_any();
}

void check_stage(const Species& species, int growth_stage) {
  const auto& gr = species.params.growth;
  int stages = gr.max_iterations - gr.min_iterations + 1;
  if (growth_stage < 0 || growth_stage >= stages)
    throw InputError(SourceLoc{species.file.string(), 0, 0},
                     "growth stage " + std::to_string(growth_stage) + " does not exist: species '" +
                         species.name + "' has stages 0.." + std::to_string(stages - 1) +
                         " (iterations " + std::to_string(gr.min_iterations) + ".." +
                         std::to_string(gr.max_iterations) + ")");
}

nlohmann::json counts_json(const LodCounts& c) {
  return {{"branch_vertices", c.branch_vertices}, {"branch_triangles", c.branch_triangles},
          {"canopy_vertices", c.canopy_vertices}, {"canopy_triangles", c.canopy_triangles},
          {"vertices", c.branch_vertices + c.canopy_vertices},
          {"triangles", c.branch_triangles + c.canopy_triangles}};
}

}  // namespace

TreeModel make_tree(const Species& species, const ModuleString& modules, uint64_t seed,
                    int growth_stage, int variant, const std::string& source) {
  check_geometry(species);
  TurtleOptions o = turtle_options(species, seed, growth_stage, variant, source);
  Skeleton skel = interpret(modules, o);
  TreeModel t;
  t.clamped_radii = skel.clamped_radii;
  try {
    t.lods = build_lods(skel, species.params.geometry, species.params.growth.scale, &t.counts);
  } catch (const InputError& e) {
    throw InputError(SourceLoc{source, 0, 0}, e.diagnostics().front().message);
  }
  for (int l = 0; l < kLodCount; ++l) {
    Mesh& m = t.lods[static_cast<size_t>(l)];
    m.name = species.name + "_s" + std::to_string(growth_stage) + "_v" + std::to_string(variant) +
             "_lod" + std::to_string(l);
    m.extras = counts_json(t.counts[static_cast<size_t>(l)]);
    m.extras["species"] = species.name;
    m.extras["growth_stage"] = growth_stage;
    m.extras["iterations"] = species.params.growth.min_iterations + growth_stage;
    m.extras["variant"] = variant;
    m.extras["lod"] = l;
    m.extras["units"] = "metres";
    m.extras["species_scale"] = species.params.growth.scale;
  }
  return t;
}

void run_mesh(const MeshCommand& c) {
  Species species = load_species(c.species_file);
  check_stage(species, c.growth_stage);
  if (c.variant < 0 || c.variant >= species.params.growth.variants)
    throw InputError(SourceLoc{c.species_file.string(), 0, 0},
                     "variant " + std::to_string(c.variant) + " does not exist: species '" +
                         species.name + "' has variants 0.." +
                         std::to_string(species.params.growth.variants - 1));
  if (c.out_dir.empty()) throw InputError(SourceLoc{}, "missing -o/--out (the output folder)");
  ModuleString mods = read_module_file(c.modules);
  TreeModel t = make_tree(species, mods, c.seed, c.growth_stage, c.variant, c.modules.string());
  if (t.clamped_radii)
    log::warn(c.modules.string(), ": ", t.clamped_radii, " '!' radii below min_radius (",
              species.params.geometry.min_radius, " m) were clamped");
  // Encode everything before the first write, so that a failure leaves no partial node.
  std::array<std::string, kLodCount> bytes;
  // Written in the order its codecs compress best (the model in memory keeps the turtle's
  // ring-major order, which the mesh tests read).
  for (int l = 0; l < kLodCount; ++l) {
    optimize_vertex_order(t.lods[static_cast<size_t>(l)]);
    bytes[static_cast<size_t>(l)] = encode_mesh_glb(t.lods[static_cast<size_t>(l)]);
  }
  nlohmann::json j;
  j["species"] = species.name;
  j["growth_stage"] = c.growth_stage;
  j["iterations"] = species.params.growth.min_iterations + c.growth_stage;
  j["variant"] = c.variant;
  j["clamped_radii"] = t.clamped_radii;
  j["lods"] = nlohmann::json::array();
  for (int l = 0; l < kLodCount; ++l) {
    nlohmann::json e = counts_json(t.counts[static_cast<size_t>(l)]);
    e["file"] = dataset::lod_mesh_name(c.growth_stage, c.variant, l);
    j["lods"].push_back(e);
  }
  std::error_code ec;
  std::filesystem::create_directories(c.out_dir, ec);
  if (ec) throw IoError("cannot create output folder '" + c.out_dir.string() + "': " + ec.message());
  for (int l = 0; l < kLodCount; ++l)
    write_file_atomic(c.out_dir / dataset::lod_mesh_name(c.growth_stage, c.variant, l),
                      bytes[static_cast<size_t>(l)]);
  write_file_atomic(c.out_dir / dataset::model_counts_name(c.growth_stage, c.variant), j.dump(2) + "\n");
  log::info(species.name, " stage ", c.growth_stage, " variant ", c.variant, ": ",
            t.counts[0].branch_vertices + t.counts[0].canopy_vertices, " / ",
            t.counts[1].branch_vertices + t.counts[1].canopy_vertices, " / ",
            t.counts[2].branch_vertices + t.counts[2].canopy_vertices, " vertices (LOD 0/1/2)");
}

SizesTable sizes_table(const Species& species,
                       const std::vector<std::pair<int, const ModuleString*>>& modules,
                       uint64_t seed) {
  check_geometry(species);
  std::map<int, std::vector<GrowthStageSize>> by_stage;
  std::map<int, int> variant_of;
  for (const auto& [stage, mods] : modules) {
    check_stage(species, stage);
    int v = variant_of[stage]++;
    TurtleOptions o = turtle_options(species, seed, stage, v, "modules");
    Skeleton skel = interpret(*mods, o);
    by_stage[stage].push_back(measure(skel, species.params.geometry, species.params.growth.scale));
  }
  SizesTable t;
  t.species = species.name;
  for (auto& [stage, v] : by_stage) {
    GrowthStageSize s = average(v);
    s.growth_stage = stage;
    s.iterations = species.params.growth.min_iterations + stage;
    t.stages.push_back(s);
  }
  return t;
}

void run_sizes(const SizesCommand& c) {
  Species species = load_species(c.species_file);
  if (c.modules.empty()) throw InputError(SourceLoc{}, "sizes: give at least one --modules STAGE=FILE");
  if (c.out.empty()) throw InputError(SourceLoc{}, "missing -o/--out (the sizes.csv path)");
  std::vector<ModuleString> strings;
  strings.reserve(c.modules.size());
  for (const auto& [stage, file] : c.modules) strings.push_back(read_module_file(file));
  std::vector<std::pair<int, const ModuleString*>> refs;
  for (size_t i = 0; i < strings.size(); ++i) refs.emplace_back(c.modules[i].first, &strings[i]);
  SizesTable t = sizes_table(species, refs, c.seed);
  write_sizes_csv(c.out, t);
  log::info(species.name, ": sizes of ", t.stages.size(), " growth stage(s) written to ", c.out.string());
}

}  // namespace sylva::mesh
