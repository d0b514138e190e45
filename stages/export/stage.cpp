#include "stages/export/stage.h"

#include <iostream>

#include "pipeline/core/log.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/dataset/resolve.h"
#include "pipeline/recipe/recipe.h"
#include "pipeline/scene/paged.h"
#include "stages/export/scene_adapter.h"
#include "stages/export/export.h"
#include "stages/export/tileset.h"

namespace sylva::exporter {

ExportParams resolve_params(const RunOptions& o) {
  ExportParams params;
  if (!o.recipe.empty()) {
    params = load_recipe(o.recipe, o.sets).recipe.exporter;
  } else if (!o.sets.empty()) {
    // Without a recipe, --set export.key=value still applies to the defaults.
    std::string yaml = "export: {}\n";
    YamlFile f = parse_yaml_text(yaml, "<defaults>");
    DiagnosticSink sink;
    params::Overrides ov;
    YAML::Node root = params::apply_overrides(f.root, o.sets, ov, sink);
    sink.throw_if_any();
    for (const auto& kv : root)
      if (kv.first.as<std::string>() != "export")
        throw InputError(SourceLoc{"--set"}, "without --recipe only export.* keys can be set, found '" +
                                                 kv.first.as<std::string>() + "'");
    params = params::read<ExportParams>("--set", root["export"], "export", &ov);
  }
  if (o.compression) {
    if (*o.compression != "none" && *o.compression != "draco" && *o.compression != "meshopt")
      throw InputError(SourceLoc{"--compression"},
                       "expected none|draco|meshopt, found '" + *o.compression + "'");
    params.compression = *o.compression;
  }
  if (o.format) {
    if (*o.format != "glb" && *o.format != "3dtiles")
      throw InputError(SourceLoc{"--format"}, "expected glb|3dtiles, found '" + *o.format + "'");
    params.format = *o.format;
  }
  if (o.no_instancing) params.instancing = false;
  if (o.tiles) {
    if (*o.tiles < 0 || *o.tiles > 12)
      throw InputError(SourceLoc{"--tiles"}, "expected a quadtree level in 0..12, found " +
                                                 std::to_string(*o.tiles));
    params.tiles = *o.tiles;
  }
  params.validate();
  return params;
}

namespace {
void report(const ExportStats& s, const std::filesystem::path& out) {
  log::info("wrote ", out.string(), ": ", s.bytes, " bytes, ", s.meshes, " meshes, ",
            s.plants, " trees, ", s.ground_cover, " ground-cover instances (encode ",
            s.encode_seconds, " s, total ", s.total_seconds, " s)");
}
}  // namespace

std::string recipe_hash(const RunOptions& o) {
  if (o.recipe.empty()) return "";
  return dataset::recipe_hash(load_recipe(o.recipe, o.sets));
}

namespace {
// The material set: options.materials, else materials/materials.json beside the scene's
// folder when there is one; "" = neutral materials.
std::filesystem::path materials_of(const RunOptions& o) {
  if (!std::filesystem::is_regular_file(o.scene))
    throw IoError("cannot read scene '" + o.scene.string() + "'");
  if (!is_quadtree_scene(o.scene))
    throw InputError(SourceLoc{o.scene.string()},
                     "not a scene of sylva-quadtree (" + dataset::scene_path() + ")");
  // "none": neutral materials on purpose (the driver without a materials node), so that a
  // set an earlier run left beside the scene is not used behind the fingerprint's back
  const bool none = o.materials == "none";
  std::filesystem::path materials = none ? std::filesystem::path() : o.materials;
  const std::filesystem::path beside = o.scene.parent_path() / ".." / dataset::material_set_path();
  if (!none && materials.empty() && std::filesystem::exists(beside)) materials = beside;
  if (none)
    log::info("--materials none: neutral materials");
  else if (materials.empty())
    log::warn("no ", dataset::kMaterialSetName, " given (--materials) or found at ",
              beside.lexically_normal().string(), "; using neutral materials");
  return materials;
}
}  // namespace

ExportScene load_models(const RunOptions& o) {
  const std::filesystem::path materials = materials_of(o);
  ExportScene scene = models_of_quadtree_scene(scene::read_scene_index(o.scene).scene,
                                               o.scene.parent_path(), materials);
  scene.recipe_hash = recipe_hash(o);
  return scene;
}

ExportScene load_scene(const RunOptions& o) {
  const std::filesystem::path materials = materials_of(o);
  ExportScene scene = from_quadtree_scene(scene::read_scene_file(o.scene), o.scene.parent_path(), materials);
  const std::string h = recipe_hash(o);
  if (!h.empty()) scene.recipe_hash = h;
  return scene;
}

ExportStats run(const RunOptions& o) {
  const ExportParams params = resolve_params(o);
  if (o.scene.empty()) throw InputError(SourceLoc{"--scene"}, "a scene is required");
  if (o.out.empty())
    throw InputError(SourceLoc{"-o"}, params.format == "3dtiles"
                                          ? "an output folder is required (-o DIR)"
                                          : "an output file is required");
  if (params.format == "3dtiles") {
    if (std::filesystem::is_regular_file(o.out))
      throw InputError(SourceLoc{"-o"}, "'" + o.out.string() +
                                            "' is a file; format 3dtiles writes a folder "
                                            "(tileset.json, meshes.bin, tiles/)");
    // the models move into the writer, which adds each tree's far LOD (no second copy)
    const TilesetStats t = write_tileset(o.scene, load_models(o), params, o.out);
    remove_outputs_of_other_format(o.out, "3dtiles");  // a forest.glb of a glb run before
    log::info("wrote ", (o.out / dataset::kTilesetName).string(), ": ", t.tiles, " tiles (",
              t.tiles_reused, " kept from an earlier run), leaves at level ", t.leaf_level, ", ",
              t.instances, " instances (", t.plants, " trees), ", t.bytes, " bytes (mesh library ",
              t.library_bytes, "), ", t.seconds, " s");
    if (t.far_trees_over_budget > 0)
      log::info(t.far_trees_over_budget, " small trees left out of inner tiles (at most ",
                kMaxFarTreesPerTile, " crown impostors per tile; the leaves hold every tree)");
    ExportStats stats;
    stats.bytes = t.bytes;
    stats.instances = t.instances;
    stats.plants = t.plants;
    stats.ground_cover = t.instances - t.plants;
    stats.total_seconds = t.seconds;
    return stats;
  }
  const ExportScene scene = load_scene(o);
  const ExportStats stats = write_export(scene, params, o.out);
  report(stats, o.out);
  return stats;
}

}  // namespace sylva::exporter
