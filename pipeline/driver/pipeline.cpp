#include "pipeline/driver/pipeline.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <chrono>
#include <ctime>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/frames.h"
#include "pipeline/core/log.h"
#include "pipeline/core/signals.h"
#include "pipeline/core/text.h"
#include "pipeline/core/threads.h"
#include "pipeline/core/yaml.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/dataset/resolve.h"
#include "pipeline/dataset/validate.h"
#include "pipeline/driver/board.h"
#include "pipeline/driver/process.h"
#include "pipeline/formats/plants_csv.h"
#include "sylva/version.h"

namespace sylva::driver {

// ---- stages ---------------------------------------------------------------------------

const std::vector<StageInfo>& stage_table() {
  static const std::vector<StageInfo> t = {
      {"lsystem", "sylva-lsystem", "species grammar", "lsystem/<species>/s<g>_v<v>.mods"},
      {"mesh", "sylva-mesh", "module strings, species file",
       "mesh/<species>/sizes.csv, mesh/<species>/s<g>_v<v>_lod{0,1,2}.glb"},
      {"terrain", "sylva-terrain", "recipe terrain section",
       "terrain/ (heightmap.exr, tiles, ground cover)"},
      {"ecosystem", "sylva-ecosystem", "sizes tables, heightmap", "ecosystem/plants.csv, maps, stats"},
      {"quadtree", "sylva-quadtree", "terrain, plants, meshes", "quadtree/scene.sylvascene + pages-<hash>/"},
      {"materials", "sylva-materials", "recipe materials section, species names",
       "materials/materials.json (+ PNG maps)"},
      {"export", "sylva-export", "scene, meshes", "export/forest.glb"},
      {"render", "sylva-render", "scene, HDRI", "render/<shot>/frame.####.exr (+ .png)"},
      {"dataset", "sylva-dataset", "a shot's frames, cameras, plants",
       "render/<shot>/colmap/, transforms.json, depth/, masks/, coco.json, flow/"},
  };
  return t;
}

static const StageInfo& stage(const std::string& name) {
  for (const auto& s : stage_table())
    if (s.name == name) return s;
  throw InternalError("unknown stage " + name);
}

bool stage_available(const fs::path& bin_dir, const StageInfo& s) {
  return ::access((bin_dir / s.program).c_str(), X_OK) == 0;
}

fs::path dataset_dir(const LoadedRecipe& r, const fs::path& out) {
  if (!out.empty()) return fs::absolute(out).lexically_normal();
  return (fs::current_path() / "out" / r.recipe.name).lexically_normal();
}

// ---- parameters each node reads -------------------------------------------------------

// Node id of part K of N of the scene ("quadtree/part-3-of-8").
static std::string scene_part_id(int part, int parts) {
  return "quadtree/part-" + std::to_string(part) + "-of-" + std::to_string(parts);
}

namespace {

std::string seed_text(const Recipe& r) { return "seed = " + std::to_string(r.seed) + "\n"; }

template <class S> std::string text_of(const S& s, const std::string& prefix) {
  S copy = s;
  return params::canonical_text(copy, prefix);
}

std::string grammar_text(const Species& s) {
  YamlFile yf = load_yaml_file(s.file);
  YAML::Emitter e;
  e << yf.root["grammar"];
  return std::string("grammar = ") + e.c_str() + "\n";
}

std::string species_geometry_text(const Species& s) {
  return text_of(s.params.growth, "species." + s.name) +
         text_of(s.params.geometry, "species." + s.name);
}

// Tool version: the release plus the executable's content hash, so a rebuilt stage reruns.
std::string tool_version(const fs::path& program) {
  static std::mutex m;
  static std::map<std::string, std::string> cache;
  std::lock_guard lock(m);
  auto it = cache.find(program.string());
  if (it != cache.end()) return it->second;
  std::string v = std::string(kGenerator) + " " + program.filename().string();
  try {
    v += " " + hash_file(program).hex().substr(0, 16);
  } catch (const IoError&) {
  }
  return cache[program.string()] = v;
}

std::string mods_file(const std::string& sp, int g, int v) { return dataset::module_string_path(sp, g, v); }
std::string species_file(const std::string& sp) { return dataset::species_copy_path(sp); }

int growth_stages(const Species& s) {
  return s.params.growth.max_iterations - s.params.growth.min_iterations + 1;
}

struct GraphContext {
  const LoadedRecipe* recipe;
  fs::path bin;
  std::set<std::string> available;
};

Node lsystem_node(const GraphContext& c, const Species& s, int g, int v) {
  const Recipe& r = c.recipe->recipe;
  fs::path exe = c.bin / stage("lsystem").program;
  Node n;
  n.id = "lsystem/" + s.name + "/s" + std::to_string(g) + "/v" + std::to_string(v);
  n.stage = "lsystem";
  n.argv = {exe.string(), species_file(s.name), "-n",
            std::to_string(s.params.growth.min_iterations + g), "--seed", std::to_string(r.seed),
            "--model", std::to_string(v), "--max-modules", std::to_string(r.lsystem.max_modules),
            "--max-iterations", std::to_string(r.lsystem.max_iterations),
            "--format", r.lsystem.format, "-o", mods_file(s.name, g, v)};
  n.tool = tool_version(exe);
  n.params = seed_text(r) + text_of(r.lsystem, "lsystem") + grammar_text(s);
  n.outputs = {mods_file(s.name, g, v)};
  return n;
}

Node mesh_node(const GraphContext& c, const Species& s, int g, int v) {
  const Recipe& r = c.recipe->recipe;
  fs::path exe = c.bin / stage("mesh").program;
  Node n;
  n.id = "mesh/" + s.name + "/s" + std::to_string(g) + "/v" + std::to_string(v);
  n.stage = "mesh";
  n.argv = {exe.string(), species_file(s.name), "--modules", mods_file(s.name, g, v),
            "--growth-stage", std::to_string(g), "--variant", std::to_string(v),
            "--seed", std::to_string(r.seed), "-o", dataset::mesh_species_dir(s.name)};
  n.tool = tool_version(exe);
  n.params = seed_text(r) + species_geometry_text(s);
  n.inputs = {mods_file(s.name, g, v)};
  for (int lod = 0; lod < dataset::kTreeLods; ++lod) n.outputs.push_back(dataset::lod_mesh_path(s.name, g, v, lod));
  n.outputs.push_back(dataset::model_counts_path(s.name, g, v));
  n.deps = {"lsystem/" + s.name + "/s" + std::to_string(g) + "/v" + std::to_string(v)};
  return n;
}

// (species, growth stage, variant) triples placed by plants.csv, sorted. The list is read
// and checked by its one reader (pipeline/formats/plants_csv.h) against the recipe.
std::vector<std::tuple<std::string, int, int>> placed_models(const LoadedRecipe& lr,
                                                             const fs::path& plants_csv) {
  PlantsCheck check;
  check.terrain_width = lr.recipe.terrain.width;
  check.species.emplace();
  for (const auto& s : lr.recipe.species) check.species->push_back(s.name);
  std::set<std::tuple<std::string, int, int>> seen;
  for (const PlantRow& p : read_plants_csv(plants_csv, check))
    seen.emplace(p.species, p.growth_stage, p.variant);
  return {seen.begin(), seen.end()};
}

// The user texture files of the materials section and of the species files, as
// sylva-materials reads them (dataset::resolve_input), keyed by where the recipe names
// them: the manifest records the key and the content hash, never the file's path.
std::vector<ExternalInput> material_user_files(const LoadedRecipe& lr) {
  std::vector<ExternalInput> out;
  for (size_t i = 0; i < lr.recipe.materials.files.size(); ++i)
    for (const auto& [kind, p] : lr.recipe.materials.files[i].kinds())
      if (!p->empty())
        out.push_back({"recipe:materials.files[" + std::to_string(i) + "]." + kind,
                       fs::absolute(dataset::resolve_input(lr.dir, *p, dataset::InputKind::kTexture))});
  for (const auto& s : lr.recipe.species)
    for (auto [material, maps] : {std::pair{"bark", &s.params.textures.bark},
                                  std::pair{"leaf", &s.params.textures.leaf}})
      for (const auto& [kind, p] : maps->kinds())
        if (!p->empty())
          out.push_back({"recipe:species." + s.name + ".textures." + material + "." + kind,
                         fs::absolute(dataset::resolve_input(lr.dir, *p, dataset::InputKind::kTexture))});
  return out;
}

// The materials section as read, but user files by content (inputs) and only their
// extension by name (it names the copied map), not by their path text, which the lock
// file rebases; and the species names (each gets bark_ and leaf_ materials styled by name)
// with the maps their species files name, the same way.
std::string materials_params_text(const Recipe& r) {
  MaterialParams mp = r.materials;
  for (auto& f : mp.files)
    for (auto& [kind, p] : f.kinds())
      if (!p->empty()) *p = "<input>" + fs::path(*p).extension().string();
  std::string text = seed_text(r) + text_of(mp, "materials");
  for (const auto& s : r.species) {
    text += "species = " + s.name + "\n";
    for (auto [material, maps] : {std::pair{"bark", &s.params.textures.bark},
                                  std::pair{"leaf", &s.params.textures.leaf}})
      for (const auto& [kind, p] : maps->kinds())
        if (!p->empty())
          text += "species." + s.name + ".textures." + material + "." + kind + " = <input>" +
                  fs::path(*p).extension().string() + "\n";
  }
  return text;
}

}  // namespace

std::vector<Node> build_graph(const LoadedRecipe& lr, const fs::path& /*dataset*/,
                              const fs::path& bin_dir, std::vector<std::string>* missing,
                              const GraphOptions& opts) {
  const Recipe& r = lr.recipe;
  auto ctx = std::make_shared<GraphContext>();
  ctx->recipe = &lr;
  ctx->bin = bin_dir;
  for (const auto& s : stage_table())
    if (opts.skip.count(s.name)) continue;
    else if (stage_available(bin_dir, s)) ctx->available.insert(s.name);
    else if (missing) missing->push_back(s.name);
  auto has = [&](const char* s) { return ctx->available.count(s) > 0; };
  std::vector<Node> nodes;
  const std::string lock = dataset::kLockFile;

  // L-system skeleton (variant 0 of every growth stage) and the sizes tables.
  bool trees = has("lsystem") && has("mesh");
  if (has("lsystem"))
    for (const auto& s : r.species)
      for (int g = 0; g < growth_stages(s); ++g) nodes.push_back(lsystem_node(*ctx, s, g, 0));
  if (trees) {
    fs::path exe = bin_dir / stage("mesh").program;
    for (const auto& s : r.species) {
      Node n;
      n.id = "mesh/" + s.name + "/sizes";
      n.stage = "mesh";
      n.argv = {exe.string(), "sizes", species_file(s.name), "--modules"};
      for (int g = 0; g < growth_stages(s); ++g) {
        n.argv.push_back(std::to_string(g) + "=" + mods_file(s.name, g, 0));
        n.inputs.push_back(mods_file(s.name, g, 0));
        n.deps.push_back("lsystem/" + s.name + "/s" + std::to_string(g) + "/v0");
      }
      n.argv.insert(n.argv.end(), {"-o", dataset::sizes_path(s.name)});
      n.tool = tool_version(exe);
      n.params = species_geometry_text(s);
      n.outputs = {dataset::sizes_path(s.name)};
      nodes.push_back(std::move(n));
    }
  }
  if (has("terrain")) {
    fs::path exe = bin_dir / stage("terrain").program;
    Node n;
    n.id = "terrain";
    n.stage = "terrain";
    n.argv = {exe.string(), "--recipe", lock, "--seed", std::to_string(r.seed)};
    // Twig ground cover: every variant of growth stage 0 of each twig grammar, meshed.
    if (trees && r.terrain.ground_cover.twigs.density > 0)
      for (const auto& t : r.twig_species)
        for (int v = 0; v < t.params.growth.variants; ++v) {
          nodes.push_back(lsystem_node(*ctx, t, 0, v));
          Node m = mesh_node(*ctx, t, 0, v);
          n.argv.insert(n.argv.end(), {"--twig-model", m.outputs[0]});
          n.inputs.push_back(m.outputs[0]);
          n.deps.push_back(m.id);
          nodes.push_back(std::move(m));
        }
    n.argv.insert(n.argv.end(), {"-o", dataset::kTerrainDir});
    n.tool = tool_version(exe);
    n.params = seed_text(r) + text_of(r.terrain, "terrain");
    n.outputs = {dataset::kTerrainDir};
    if (opts.terrain_parts > 1) {
      // Part nodes build only tiles: the recipe is all they read (no twig meshes). The node
      // that takes the tiles from them keeps the one-process command line (the parts are
      // named by the environment), so its fingerprint is a local run's.
      const std::string parts_dir = dataset::farm_terrain_parts_dir();
      const std::string n_text = std::to_string(opts.terrain_parts);
      if (opts.terrain_part >= opts.terrain_parts)
        throw InputError(SourceLoc{"--terrain-part " + std::to_string(opts.terrain_part)},
                         "expected a part below --terrain-parts " + n_text);
      std::vector<Node> parts;
      for (int k = 0; k < opts.terrain_parts; ++k) {
        if (opts.terrain_part >= 0 && opts.terrain_part != k) continue;
        Node p;
        p.id = "terrain/part-" + std::to_string(k) + "-of-" + n_text;
        p.stage = "terrain";
        p.argv = {exe.string(), "--recipe", lock, "--seed", std::to_string(r.seed), "-o", dataset::kTerrainDir,
                  "--part", std::to_string(k) + "/" + n_text, "--parts-dir", parts_dir};
        p.tool = n.tool;
        p.params = n.params;
        p.outputs = {parts_dir + "/part-" + std::to_string(k) + "-of-" + n_text};
        n.deps.push_back(p.id);
        parts.push_back(std::move(p));
      }
      // A farm task of one part: that node alone (nothing else is up to date yet).
      if (opts.terrain_part >= 0) return parts;
      for (auto& p : parts) nodes.push_back(std::move(p));
      n.env = {"SYLVA_TERRAIN_PARTS=" + parts_dir + ":" + n_text};
    }
    nodes.push_back(std::move(n));
  }
  bool eco = has("ecosystem") && has("terrain") && (trees || r.species.empty());
  if (eco) {
    fs::path exe = bin_dir / stage("ecosystem").program;
    Node n;
    n.id = "ecosystem";
    n.stage = "ecosystem";
    n.argv = {exe.string(), "--recipe", lock, "--seed", std::to_string(r.seed)};
    for (const auto& s : r.species) {
      n.argv.insert(n.argv.end(), {"--sizes", s.name + "=" + dataset::sizes_path(s.name)});
      n.inputs.push_back(dataset::sizes_path(s.name));
      n.deps.push_back("mesh/" + s.name + "/sizes");
    }
    n.argv.insert(n.argv.end(), {"--heightmap", dataset::heightmap_path(), "-o", dataset::kEcosystemDir});
    n.inputs.push_back(dataset::heightmap_path());
    n.deps.push_back("terrain");
    n.tool = tool_version(exe);
    n.params = seed_text(r) + text_of(r.ecosystem, "ecosystem") + "terrain.width = " +
               format_double(r.terrain.width) + "\n";
    for (const auto& s : r.species)
      n.params += "species = " + s.name + "\n" + text_of(s.params.ecology, "species." + s.name) +
                  text_of(s.params.growth, "species." + s.name);
    n.outputs = {dataset::kEcosystemDir};
    bool scene = has("quadtree");
    bool exporter = scene && has("export") && opts.scene_part < 0;
    // The nodes that read the placed meshes: the scene (or its parts), the export.
    std::vector<std::string> mesh_readers;
    if (scene && opts.scene_part < 0) mesh_readers.push_back("quadtree");
    if (scene && opts.scene_parts > 1)
      for (int k = 0; k < opts.scene_parts; ++k)
        if (opts.scene_part < 0 || opts.scene_part == k) mesh_readers.push_back(scene_part_id(k, opts.scene_parts));
    if (exporter) mesh_readers.push_back("export");
    // Full meshes for exactly the placed (species, stage, variant) triples.
    n.expand = [ctx, mesh_readers](const fs::path& dataset) {
      std::vector<Node> more;
      std::map<std::string, const Species*> by_name;
      for (const auto& s : ctx->recipe->recipe.species) by_name[s.name] = &s;
      for (const auto& [sp, g, v] : placed_models(*ctx->recipe, dataset / dataset::plants_path())) {
        auto it = by_name.find(sp);
        if (it == by_name.end() || g < 0 || g >= growth_stages(*it->second) || v < 0 ||
            v >= it->second->params.growth.variants)
          throw InputError(SourceLoc{dataset::plants_path()},
                           "plants.csv places " + sp + " stage " + std::to_string(g) +
                               " variant " + std::to_string(v) + ", which the recipe does not define");
        if (v != 0) more.push_back(lsystem_node(*ctx, *it->second, g, v));
        Node m = mesh_node(*ctx, *it->second, g, v);
        m.feeds = mesh_readers;
        more.push_back(std::move(m));
      }
      return more;
    };
    nodes.push_back(std::move(n));
  }
  if (eco && has("quadtree")) {
    fs::path exe = bin_dir / stage("quadtree").program;
    Node n;
    n.id = "quadtree";
    n.stage = "quadtree";
    n.argv = {exe.string(), "--recipe", lock, "--terrain", dataset::kTerrainDir, "--plants",
              dataset::plants_path(), "--mesh", dataset::kMeshDir, "-o", dataset::scene_path()};
    n.tool = tool_version(exe);
    n.params = text_of(r.quadtree, "quadtree") + "terrain.width = " + format_double(r.terrain.width) +
               "\nterrain.depth = " + std::to_string(r.terrain.depth) + "\n";
    n.inputs = {dataset::kTerrainDir, dataset::plants_path()};
    n.deps = {"terrain", "ecosystem"};
    // The scene index and its pages folder beside it (quadtree/pages-<hash>/): the whole
    // folder, so that a damaged or removed page makes the node stale and a rerun clears
    // the old pages. Its consumers read the index, which holds every page's XXH3-64.
    n.outputs = {dataset::kQuadtreeDir};
    if (opts.scene_parts > 1) {
      if (opts.scene_part >= opts.scene_parts)
        throw InputError(SourceLoc{"--scene-part " + std::to_string(opts.scene_part)},
                         "expected a part below --scene-parts " + std::to_string(opts.scene_parts));
      // Part nodes: the same command plus --part (their records are checked by the merge
      // against the inputs they were made from). The merge is told by the environment, so
      // its command line, and so its fingerprint, is the one-process node's: a dataset
      // built in parts is up to date for a plain `sylva run` (the files are the same).
      const std::string parts_dir = dataset::farm_scene_parts_dir();
      for (int k = 0; k < opts.scene_parts; ++k) {
        if (opts.scene_part >= 0 && opts.scene_part != k) continue;
        Node p = n;
        p.id = scene_part_id(k, opts.scene_parts);
        p.argv.insert(p.argv.end(), {"--part", std::to_string(k) + "/" + std::to_string(opts.scene_parts),
                                     "--parts-dir", parts_dir});
        p.outputs = {parts_dir + "/part-" + std::to_string(k) + "-of-" + std::to_string(opts.scene_parts)};
        n.deps.push_back(p.id);
        nodes.push_back(std::move(p));
      }
      n.env = {"SYLVA_SCENE_PARTS=" + parts_dir + ":" + std::to_string(opts.scene_parts)};
    }
    // A farm task of one part builds nothing that needs the whole scene.
    if (opts.scene_part < 0) nodes.push_back(std::move(n));
  }
  if (opts.scene_part >= 0) {
    ctx->available.erase("export");
    ctx->available.erase("render");
    ctx->available.erase("dataset");
  }
  // Materials read only the recipe: they run beside the whole tree/terrain branch. The
  // export and render nodes use them when the stage is built and not skipped.
  const bool materials = has("materials");
  const std::string material_set = dataset::material_set_path();
  if (materials) {
    fs::path exe = bin_dir / stage("materials").program;
    Node n;
    n.id = "materials";
    n.stage = "materials";
    n.argv = {exe.string(), "--recipe", lock, "--seed", std::to_string(r.seed), "-o", dataset::kMaterialsDir};
    n.tool = tool_version(exe);
    n.params = materials_params_text(r);
    n.external_inputs = material_user_files(lr);
    n.outputs = {dataset::kMaterialsDir};
    nodes.push_back(std::move(n));
  }
  // The material set as an input of a consumer (the whole folder: the maps by content).
  auto use_materials = [&](Node& n) {
    if (!materials) return;
    n.argv.insert(n.argv.end(), {"--materials", material_set});
    n.inputs.push_back(dataset::kMaterialsDir);
    n.deps.push_back("materials");
  };
  const std::string scene = dataset::scene_path();
  if (eco && has("quadtree") && has("export")) {
    fs::path exe = bin_dir / stage("export").program;
    Node n;
    n.id = "export";
    n.stage = "export";
    // export.format 3dtiles: a stand-alone tileset in export/ (tileset.json, written last,
    // the shared meshes.bin and tiles/), no forest.glb.
    const bool tileset = r.exporter.format == "3dtiles";
    n.argv = {exe.string(), "--recipe", lock, "--scene", scene, "-o",
              tileset ? std::string(dataset::kExportDir) : dataset::forest_path()};
    n.tool = tool_version(exe);
    n.params = text_of(r.exporter, "export");
    n.inputs = {scene};  // + the placed meshes, fed by the ecosystem's expansion
    n.deps = {"quadtree"};
    use_materials(n);
    // without the node, never the implicit ../materials/ a former run may have left
    if (!materials) n.argv.insert(n.argv.end(), {"--materials", "none"});
    if (tileset)
      n.outputs = {std::string(dataset::kExportDir) + "/" + dataset::kTilesetName,
                   std::string(dataset::kExportDir) + "/" + dataset::kMeshLibraryName,
                   std::string(dataset::kExportDir) + "/" + dataset::kTilesDir};
    else
      n.outputs = {dataset::forest_path()};
    nodes.push_back(std::move(n));
  }
  if (eco && has("quadtree") && has("render")) {
    fs::path exe = bin_dir / stage("render").program;
    std::vector<int> frames = parse_frames(r.render.frames, "render.frames");
    if (!opts.frames.empty()) {
      std::vector<int> wanted = parse_frames(opts.frames, "--frames");
      std::set<int> shot(frames.begin(), frames.end());
      std::vector<int> outside;
      for (int f : wanted)
        if (!shot.count(f)) outside.push_back(f);
      if (!outside.empty())
        throw InputError(SourceLoc{"--frames " + opts.frames},
                         "frames " + format_frames(outside) + " are not in the shot (render.frames = " +
                             r.render.frames + ")");
      frames = wanted;
    }
    fs::path sky = r.render.hdri.empty() ? fs::path() : fs::absolute(dataset::sky_file(lr));
    const bool whole_shot = frames == parse_frames(r.render.frames, "render.frames");
    std::vector<std::string> chunk_ids;
    for (const auto& chunk : chunk_frames(frames, std::max(1, opts.render_chunk))) {
      std::string spec = format_frames(chunk.frames);
      Node n;
      n.id = "render/" + r.render.shot + "/" + spec;
      n.stage = "render";
      n.argv = {exe.string(), "--recipe", lock, "--scene", scene, "--frames", spec,
                "-o", dataset::shot_dir(r.render.shot)};
      n.tool = tool_version(exe);
      // The section as read, but the sky map by content (an input), not by its path text,
      // which the lock file rebases.
      RenderParams rp = r.render;
      if (!sky.empty()) rp.hdri = "<input>";
      n.params = text_of(rp, "render");
      n.inputs = {scene};
      if (!sky.empty()) n.external_inputs.push_back({"recipe:render.hdri", sky});
      n.deps = {"quadtree"};
      use_materials(n);
      for (int f : chunk.frames) {
        n.outputs.push_back(dataset::frame_exr_path(r.render.shot, f));
        if (r.render.preview) n.outputs.push_back(dataset::frame_preview_path(r.render.shot, f));
      }
      n.incremental = true;
      chunk_ids.push_back(n.id);
      nodes.push_back(std::move(n));
    }
    // The dataset writers: once per shot, after every frame of it, and only when this run
    // renders the whole shot: their files list every frame, so a `--frames` subset would
    // replace them with a model of part of the shot. Their inputs are the frames by
    // content, so a rerendered frame makes them stale however the shot was chunked.
    if (has("dataset") && !r.dataset.formats.empty() && whole_shot) {
      fs::path dexe = bin_dir / stage("dataset").program;
      const std::string shot = r.render.shot, dir = dataset::shot_dir(shot);
      Node w;
      w.id = "dataset/" + shot;
      w.stage = "dataset";
      w.argv = {dexe.string(), "--recipe", lock, "--plants", dataset::plants_path(), "--frames",
                format_frames(frames), "-o", dir};
      w.tool = tool_version(exe) + "\n" + tool_version(dexe);
      RenderParams rp = r.render;
      if (!sky.empty()) rp.hdri = "<input>";
      w.params = text_of(r.dataset, "dataset") + text_of(rp, "render");
      w.inputs = {dataset::plants_path(), dataset::cameras_path(shot), dir + "/" + dataset::kClassesName};
      for (int f : frames) {
        w.inputs.push_back(dataset::frame_exr_path(shot, f));
        if (r.render.preview) w.inputs.push_back(dataset::frame_preview_path(shot, f));
      }
      w.deps = chunk_ids;
      auto wants = [&](const char* f) {
        return std::find(r.dataset.formats.begin(), r.dataset.formats.end(), f) != r.dataset.formats.end();
      };
      if (wants("colmap")) w.outputs.push_back(dir + "/" + dataset::kColmapDir);
      if (wants("nerf")) {
        w.outputs.push_back(dir + "/" + dataset::kTransformsName);
        w.outputs.push_back(dir + "/" + dataset::kDepthDir);
      }
      if (wants("masks")) w.outputs.push_back(dir + "/" + dataset::kMasksDir);
      if (wants("coco")) w.outputs.push_back(dir + "/" + dataset::kCocoName);
      // Random cameras have no flow: consecutive frames are unrelated views.
      if (wants("flow") && r.render.camera.mode != "random" && frames.size() > 1)
        w.outputs.push_back(dir + "/" + dataset::kFlowDir);
      nodes.push_back(std::move(w));
    }
  }
  return nodes;
}

// ---- dataset inputs -------------------------------------------------------------------

static void write_if_changed(const fs::path& p, const std::string& text) {
  std::error_code ec;
  if (fs::exists(p, ec)) {
    try {
      if (read_file(p) == text) return;
    } catch (const IoError&) {
    }
  }
  write_file_atomic(p, text);
}

// The species file as the recipe resolves it, to be written at `copy_path`: texture files
// (held absolute) are written relative to the copy, so no absolute path enters the dataset
// and the copy reads the same files as the recipe did.
static std::string resolved_species_yaml(const Species& s, const fs::path& copy_path) {
  YamlFile yf = load_yaml_file(s.file);
  YAML::Node root = YAML::Clone(yf.root);
  Species copy = s;
  for (auto* maps : {&copy.params.textures.bark, &copy.params.textures.leaf})
    for (auto [kind, path] : maps->kinds()) {
      if (path->empty() || !fs::path(*path).is_absolute()) continue;
      std::error_code ec;
      fs::path rel = fs::relative(*path, fs::absolute(copy_path.parent_path(), ec), ec);
      if (!ec && !rel.empty()) *path = rel.generic_string();
    }
  params::YamlWriter w;
  copy.params.visit(w);
  YAML::Node resolved = YAML::Load(w.str());
  for (auto it = resolved.begin(); it != resolved.end(); ++it)
    root[it->first.Scalar()] = it->second;
  root["name"] = s.name;
  YAML::Emitter e;
  e << root;
  return std::string("# resolved by ") + kGenerator + " from " + s.use + " and the recipe\n" +
         e.c_str() + "\n";
}

void write_dataset_inputs(LoadedRecipe& r, const fs::path& dataset) {
  write_if_changed(dataset / dataset::kLockFile, lock_yaml(r.recipe, r.dir, dataset));
  for (const auto* list : {&r.recipe.species, &r.recipe.twig_species})
    for (const auto& s : *list) {
      const fs::path copy = dataset / species_file(s.name);
      write_if_changed(copy, resolved_species_yaml(s, copy));
    }
}

// ---- interrupts -----------------------------------------------------------------------

void install_driver_interrupt_handler() {
  on_interrupt([](int) {
    Engine::request_stop();
    signal_children(SIGTERM);
    for (int k = 0; k < 500 && running_children() > 0; ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (running_children() > 0) {
      signal_children(SIGKILL);
      for (int k = 0; k < 200 && running_children() > 0; ++k)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    Engine::remove_inflight_outputs();
  });
}

// ---- commands -------------------------------------------------------------------------

namespace {

void check_stage_names(const DriverOptions& o) {
  DiagnosticSink sink;
  std::vector<std::string> names;
  for (const auto& s : stage_table()) names.push_back(s.name);
  auto check = [&](const std::string& flag, const std::string& v) {
    if (std::find(names.begin(), names.end(), v) == names.end())
      sink.error(SourceLoc{flag + " " + v}, "unknown stage '" + v + "'" + did_you_mean(v, names) +
                                                "; stages: " + join(names, ", "));
  };
  for (const auto& s : o.only) check("--only", s);
  for (const auto& s : o.skip) check("--skip", s);
  if (!o.from.empty()) check("--from", o.from);
  if (o.scene_part >= 0 && o.scene_parts < 2)
    sink.error(SourceLoc{"--scene-part " + std::to_string(o.scene_part)},
               "--scene-part needs --scene-parts N (N >= 2)");
  if (o.terrain_part >= 0 && o.terrain_parts < 2)
    sink.error(SourceLoc{"--terrain-part " + std::to_string(o.terrain_part)},
               "--terrain-part needs --terrain-parts N (N >= 2)");
  sink.throw_if_any();
}

std::vector<std::string> stage_order() {
  std::vector<std::string> v;
  for (const auto& s : stage_table()) v.push_back(s.name);
  return v;
}

std::string run_id() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y%m%dT%H%M%SZ", &tm);
  return std::string(buf) + "-" + std::to_string(getpid());
}

// Removes temporaries a killed process left (names containing ".tmp-<pid>"). With
// `dead_only` (runs that share the dataset with other drivers), only the reports/ ones whose
// writer process no longer exists on this machine.
void sweep_temporaries(const fs::path& dataset, bool dead_only) {
  std::error_code ec;
  std::vector<fs::path> doomed;
  for (auto it = fs::recursive_directory_iterator(dataset, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    std::string name = it->path().filename().string();
    size_t at = name.find(".tmp-");
    if (at == std::string::npos) continue;
    if (dead_only) {
      // Only the driver's own reports: a frame's temporary may be a live renderer's on
      // another farm node (pids are per machine); render nodes clear their own.
      if (fs::relative(it->path(), dataset, ec).begin()->string() != dataset::kReportsDir) continue;
      auto pid = parse_int(name.substr(at + 5, name.find_first_not_of("0123456789", at + 5) - at - 5));
      if (!pid || *pid <= 0 || ::kill(static_cast<pid_t>(*pid), 0) == 0 || errno != ESRCH) continue;
    }
    doomed.push_back(it->path());
  }
  for (const auto& p : doomed) fs::remove_all(p, ec);
}

// Creates a folder of the dataset (and its parents): IoError naming it and why, e.g. a
// read-only file system or an existing file in the way.
void make_dataset_dir(const fs::path& dir) {
  std::error_code ec;
  if (fs::is_directory(dir, ec)) return;
  fs::create_directories(dir, ec);
  if (ec) {
    std::string why = ec.message();
    for (fs::path p = dir; !p.empty() && p != p.parent_path(); p = p.parent_path()) {
      std::error_code e2;
      if (fs::exists(p, e2) && !fs::is_directory(p, e2)) {
        why = "'" + p.string() + "' exists and is not a folder";
        break;
      }
    }
    throw IoError("cannot create the dataset folder " + dir.string() + ": " + why);
  }
}

class DatasetLock {
 public:
  explicit DatasetLock(const fs::path& dataset, bool shared = false) {
    make_dataset_dir(dataset / dataset::kLogsDir);
    const fs::path lock = dataset / dataset::lock_file_path();
    fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw IoError("cannot open the dataset lock " + lock.string() + ": " + std::strerror(errno));
    if (flock(fd_, (shared ? LOCK_SH : LOCK_EX) | LOCK_NB) != 0) {
      int err = errno;
      ::close(fd_);
      fd_ = -1;
      if (err == EWOULDBLOCK)
        throw IoError("another 'sylva run' is using " + dataset.string() + " (" +
                      dataset::lock_file_path() + " is held)");
      throw IoError("cannot lock " + lock.string() + ": " + std::strerror(err));
    }
  }
  ~DatasetLock() {
    if (fd_ >= 0) ::close(fd_);
  }

 private:
  int fd_ = -1;
};

GraphOptions graph_options(const DriverOptions& o) {
  GraphOptions g;
  g.skip = std::set<std::string>(o.skip.begin(), o.skip.end());
  g.frames = o.frames;
  g.render_chunk = o.render_chunk;
  g.scene_parts = o.scene_parts;
  g.scene_part = o.scene_part;
  g.terrain_parts = o.terrain_parts;
  g.terrain_part = o.terrain_part;
  return g;
}

int cores_of(const DriverOptions& o) { return o.threads > 0 ? o.threads : hardware_threads(); }
int jobs_of(const DriverOptions& o) {
  int cores = cores_of(o);
  return std::clamp(o.jobs > 0 ? o.jobs : cores, 1, cores);
}

// A shot's frames that are no longer part of it (render.frames shrank): their EXR and
// preview files are removed, so the shot folder holds exactly the shot (cameras.json
// already lists only the shot's frames). Returns how many files were removed.
int remove_frames_outside_the_shot(const fs::path& dataset, const Recipe& r) {
  const fs::path shot = dataset / dataset::shot_dir(r.render.shot);
  std::error_code ec;
  if (!fs::is_directory(shot, ec)) return 0;
  const std::vector<int> frames = parse_frames(r.render.frames, "render.frames");
  const std::set<int> in_shot(frames.begin(), frames.end());
  std::vector<fs::path> doomed;
  for (const auto& e : fs::directory_iterator(shot, ec)) {
    int f = dataset::frame_of_file(e.path().filename().string());
    if (f > 0 && !in_shot.count(f)) doomed.push_back(e.path());
  }
  int removed = 0;
  for (const auto& p : doomed) removed += fs::remove(p, ec) ? 1 : 0;
  return removed;
}

// The stages whose nodes would run: the graph's stages, narrowed by --only (what
// dataset::validate_recipe checks the recipe's files for).
std::vector<std::string> running_stages(const DriverOptions& o, const std::vector<Node>& nodes) {
  std::set<std::string> s;
  for (const auto& n : nodes)
    if (o.only.empty() || std::find(o.only.begin(), o.only.end(), n.stage) != o.only.end())
      s.insert(n.stage);
  // The placed meshes are added after the ecosystem: a graph with trees also meshes.
  if (s.count("lsystem") || s.count("ecosystem")) s.insert("mesh");
  return {s.begin(), s.end()};
}

// `--only STAGE` whose nodes could not run because nodes of other stages they read are not
// up to date (never built, missing or stale outputs): nothing of STAGE can be trusted to
// run, so this is invalid input (2), with what is missing and the command that makes it.
int report_missing_upstream(const DriverOptions& o, const RunSummary& sum) {
  std::set<std::string> only(o.only.begin(), o.only.end());
  bool only_blocked = false;
  for (const auto& n : sum.nodes)
    if (only.count(n.stage) && n.outcome == Outcome::kBlocked) only_blocked = true;
  if (!only_blocked) return 0;
  std::vector<std::string> stages;  // upstream stages to build, in graph order
  std::vector<const NodeReport*> held;
  for (const auto& n : sum.nodes)
    if (!only.count(n.stage) && n.outcome == Outcome::kNotRun &&
        n.reason.rfind("excluded by --only", 0) == 0) {
      held.push_back(&n);
      if (std::find(stages.begin(), stages.end(), n.stage) == stages.end()) stages.push_back(n.stage);
    }
  if (held.empty()) return 0;
  std::vector<std::string> order = stage_order();
  std::sort(stages.begin(), stages.end(), [&](const std::string& a, const std::string& b) {
    return std::find(order.begin(), order.end(), a) < std::find(order.begin(), order.end(), b);
  });
  std::fprintf(o.console, "\n--only %s: nothing could run: the outputs it reads are not up to date:\n",
               join(o.only, " --only ").c_str());
  size_t shown = 0;
  for (const NodeReport* n : held) {
    if (shown++ == 8) {
      std::fprintf(o.console, "  ... and %zu more node(s)\n", held.size() - 8);
      break;
    }
    std::fprintf(o.console, "  %s: %s\n", n->id.c_str(), n->reason.c_str());
  }
  std::string cmd = "sylva run " + o.recipe.string();
  if (!o.out.empty()) cmd += " -o " + o.out.string();
  for (const auto& s : o.sets) cmd += " --set " + s;
  std::fprintf(o.console,
               "make them with: %s\n  (without --only it builds what is missing (%s and what "
               "depends on it) and skips what is up to date)\n",
               cmd.c_str(), join(stages, ", ").c_str());
  return static_cast<int>(ExitCode::kInvalidInput);
}

}  // namespace

int cmd_run(const DriverOptions& o) {
  check_stage_names(o);
  LoadedRecipe lr = load_recipe(o.recipe, o.sets);
  fs::path dataset = dataset_dir(lr, o.out);
  std::vector<std::string> missing;
  std::vector<Node> nodes = build_graph(lr, dataset, o.bin_dir, &missing, graph_options(o));
  // Every check of the recipe's files and limits before anything runs or is written.
  dataset::validate_recipe(lr, running_stages(o, nodes));
  make_dataset_dir(dataset);
  // Render-only runs (farm tasks) may share the dataset with each other; they sweep only the
  // temporaries of dead writers (the others may belong to a renderer of another task).
  bool render_only = o.only.size() > 0 &&
                     std::all_of(o.only.begin(), o.only.end(), [](const std::string& s) { return s == "render"; });
  // So may the scene parts' tasks: each writes only its own part folder (and its record,
  // merged into the manifest under the manifest's lock).
  const bool part_task = (o.scene_part >= 0 && o.only.size() == 1 && o.only[0] == "quadtree") ||
                         (o.terrain_part >= 0 && o.only.size() == 1 && o.only[0] == "terrain");
  const bool shared = render_only || part_task;
  DatasetLock lock(dataset, shared);
  sweep_temporaries(dataset, shared);
  write_dataset_inputs(lr, dataset);
  if (std::any_of(nodes.begin(), nodes.end(), [](const Node& n) { return n.stage == "render"; }))
    if (int n = remove_frames_outside_the_shot(dataset, lr.recipe))
      log::info("removed ", n, " frame file(s) no longer in the shot (render.frames = ", lr.recipe.render.frames, ")");
  if (!missing.empty())
    log::warn("stages not built, left out of the graph (with what depends on them): ",
              join(missing, ", "), " (looked in ", o.bin_dir.string(), ")");
  if (std::find(missing.begin(), missing.end(), "materials") != missing.end())
    log::warn("without sylva-materials, export and render use their neutral/built-in textures");
  int cores = cores_of(o), jobs = jobs_of(o);
  EngineOptions eo;
  eo.dataset = dataset;
  eo.jobs = jobs;
  eo.child_threads = std::max(1, cores / jobs);
  eo.only = std::set<std::string>(o.only.begin(), o.only.end());
  eo.from = o.from;
  eo.run_id = run_id();
  Board board(o.console, stage_order(), jobs, o.tty, o.quiet);
  eo.observer = &board;
  if (!o.quiet)
    std::fprintf(o.console, "sylva: %s -> %s (%d job%s x %d thread%s)\n", o.recipe.string().c_str(),
                 dataset.string().c_str(), jobs, jobs == 1 ? "" : "s", eo.child_threads,
                 eo.child_threads == 1 ? "" : "s");
  auto t0 = std::chrono::steady_clock::now();
  Engine engine(eo);
  for (auto& n : nodes) engine.add(std::move(n));
  RunSummary sum = engine.run();
  // Interrupted: the watcher thread is stopping the children and removing their partial
  // outputs; it ends the process with 130/143. Nothing more is written here.
  if (interrupt_signal() != 0) exit_process(0);
  double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  board.finish();
  std::string table = Board::summary_table(sum, stage_order(), wall);
  int code = 0;
  for (const auto& n : sum.nodes) {
    if (n.outcome != Outcome::kFailed) continue;
    if (code == 0) code = (n.exit_code >= 2 && n.exit_code <= 4) ? n.exit_code : 1;
    std::string tail = tail_of_file(dataset / n.log, 15);
    std::fprintf(o.console, "\nnode %s failed: %s\n", n.id.c_str(), n.reason.c_str());
    if (!tail.empty()) {
      std::istringstream in(tail);
      std::string line;
      while (std::getline(in, line)) std::fprintf(o.console, "  | %s\n", line.c_str());
    }
    std::fprintf(o.console, "  full log: %s\n  rerun by hand: %s\n", (dataset / n.log).c_str(),
                 n.command.c_str());
  }
  int blocked = sum.count(Outcome::kBlocked);
  if (blocked)
    std::fprintf(o.console, "%d node(s) not run: an upstream node failed or was excluded\n", blocked);
  if (code == 0 && !o.only.empty()) code = report_missing_upstream(o, sum);
  for (const auto& n : sum.nodes)
    if (n.outcome == Outcome::kNotRun && code == 0 && !sum.interrupted &&
        n.reason.rfind("excluded by --only", 0) != 0) {
      std::fprintf(o.console, "node %s not run: %s\n", n.id.c_str(), n.reason.c_str());
      code = 1;
    }
  if (!o.quiet) std::fprintf(o.console, "\n%s", table.c_str());
  // reports/sylva.json: the run's summary (not part of the dataset's content).
  nlohmann::json rep = {{"run", eo.run_id}, {"recipe", lr.recipe.name}, {"jobs", jobs},
                        {"threads_per_job", eo.child_threads}, {"wall_seconds", wall},
                        {"nodes", nlohmann::json::array()}};
  for (const auto& n : sum.nodes)
    rep["nodes"].push_back({{"id", n.id}, {"stage", n.stage}, {"outcome", outcome_name(n.outcome)},
                            {"reason", n.reason}, {"seconds", n.seconds},
                            {"output_bytes", n.output_bytes}});
  try {
    write_file_atomic(dataset / dataset::report_path(dataset::kDriverReport), rep.dump(1) + "\n");
  } catch (const IoError& e) {
    // Drivers sharing the dataset (farm tasks) race for the report; it is not an output.
    if (!shared) throw;
    log::warn("report not written: ", e.what());
  }
  if (code == 0 && !o.quiet) std::fprintf(o.console, "dataset: %s\n", dataset.c_str());
  return code;
}

int cmd_status(const DriverOptions& o) {
  check_stage_names(o);
  LoadedRecipe lr = load_recipe(o.recipe, o.sets);
  fs::path dataset = dataset_dir(lr, o.out);
  std::vector<std::string> missing;
  std::vector<Node> nodes = build_graph(lr, dataset, o.bin_dir, &missing, graph_options(o));
  std::FILE* out = stdout;
  std::fprintf(out, "dataset %s\n", dataset.c_str());
  std::error_code ec;
  if (!fs::exists(dataset, ec)) {
    std::fprintf(out, "not built yet: every node is stale (%zu nodes before the mesh expansion)\n",
                 nodes.size());
    return 0;
  }
  {
    std::string lock = lock_yaml(lr.recipe, lr.dir, dataset);
    std::string old;
    try {
      old = read_file(dataset / dataset::kLockFile);
    } catch (const IoError&) {
    }
    if (old != lock) std::fprintf(out, "recipe.lock.yaml: parameters differ from the last run\n");
  }
  EngineOptions eo;
  eo.dataset = dataset;
  eo.dry_run = true;
  eo.jobs = 1;
  eo.from = o.from;
  Engine engine(eo);
  for (auto& n : nodes) engine.add(std::move(n));
  RunSummary sum = engine.run();
  std::map<std::string, std::pair<int, int>> per_stage;  // up to date, stale
  for (const auto& n : sum.nodes) {
    auto& c = per_stage[n.stage];
    if (n.outcome == Outcome::kSkipped) {
      c.first++;
    } else {
      c.second++;
      std::fprintf(out, "  stale  %-28s %s\n", n.id.c_str(), n.reason.c_str());
    }
  }
  for (const auto& st : stage_order()) {
    auto it = per_stage.find(st);
    if (it == per_stage.end()) continue;
    std::fprintf(out, "%-10s %4d up to date, %4d stale\n", st.c_str(), it->second.first,
                 it->second.second);
  }
  bool eco_stale = false;
  for (const auto& n : sum.nodes)
    if (n.id == "ecosystem" && n.outcome != Outcome::kSkipped) eco_stale = true;
  if (eco_stale)
    std::fprintf(out, "(the meshes of placed trees are known once the ecosystem node has run)\n");
  if (!missing.empty())
    std::fprintf(out, "stages not built (left out): %s\n", join(missing, ", ").c_str());
  auto lists = [](const std::vector<std::string>& v, const char* s) {
    return std::find(v.begin(), v.end(), s) != v.end();
  };
  if (lists(missing, "materials") || lists(o.skip, "materials"))
    std::fprintf(out, "materials left out: export and render run without --materials "
                      "(neutral/built-in textures)\n");
  return 0;
}

int cmd_clean(const DriverOptions& o) {
  LoadedRecipe lr = load_recipe(o.recipe, o.sets);
  fs::path dataset = dataset_dir(lr, o.out);
  std::error_code ec;
  if (!fs::exists(dataset, ec)) {
    std::printf("nothing to clean: %s does not exist\n", dataset.c_str());
    return 0;
  }
  bool ours = fs::exists(dataset / dataset::kLockFile, ec);
  for (const auto& s : stage_table()) ours = ours || fs::exists(dataset / dataset::manifest_path(s.name), ec);
  if (!ours)
    throw InputError(SourceLoc{dataset.string()},
                     "not removed: it does not look like a Sylva dataset (no recipe.lock.yaml)");
  DatasetLock lock(dataset);
  uint64_t bytes = 0;
  for (auto it = fs::recursive_directory_iterator(dataset, ec); !ec && it != fs::end(it); it.increment(ec))
    if (it->is_regular_file(ec)) bytes += it->file_size(ec);
  fs::remove_all(dataset, ec);
  if (ec) throw IoError("cannot remove " + dataset.string() + ": " + ec.message());
  std::printf("removed %s (%s)\n", dataset.c_str(), human_bytes(bytes).c_str());
  return 0;
}

int cmd_validate(const DriverOptions& o) {
  check_stage_names(o);
  LoadedRecipe lr = load_recipe(o.recipe, o.sets);
  fs::path dataset = dataset_dir(lr, o.out);
  std::vector<std::string> missing;
  std::vector<Node> nodes = build_graph(lr, dataset, o.bin_dir, &missing, graph_options(o));
  dataset::validate_recipe(lr, running_stages(o, nodes));
  const Recipe& r = lr.recipe;
  int stages = 0, variants = 0;
  for (const auto& s : r.species) {
    stages += s.params.growth.max_iterations - s.params.growth.min_iterations + 1;
    variants += (s.params.growth.max_iterations - s.params.growth.min_iterations + 1) *
                s.params.growth.variants;
  }
  std::printf("%s: valid recipe '%s' (seed %llu)\n", o.recipe.c_str(), r.name.c_str(),
              static_cast<unsigned long long>(r.seed));
  std::printf("  %zu species, %d growth stages, up to %d models (species x stage x variant)\n",
              r.species.size(), stages, variants);
  std::printf("  terrain %s m, quadtree depth %d (%lld leaf tiles)\n",
              format_double(r.terrain.width).c_str(), r.terrain.depth,
              static_cast<long long>(int64_t{1} << (2 * r.terrain.depth)));
  std::printf("  graph: %zu nodes before the mesh expansion; output %s\n", nodes.size(),
              dataset.c_str());
  if (!missing.empty())
    std::printf("  note: stages not built (left out of the graph): %s\n", join(missing, ", ").c_str());
  return 0;
}

int cmd_stages(const DriverOptions& o) {
  std::printf("%-10s %-16s %-10s %-40s %s\n", "stage", "executable", "status", "reads", "writes");
  for (const auto& s : stage_table())
    std::printf("%-10s %-16s %-10s %-40s %s\n", s.name.c_str(), s.program.c_str(),
                stage_available(o.bin_dir, s) ? "built" : "missing", s.reads.c_str(),
                s.writes.c_str());
  if (o.recipe.empty()) return 0;
  LoadedRecipe lr = load_recipe(o.recipe, o.sets);
  std::vector<Node> nodes = build_graph(lr, dataset_dir(lr, o.out), o.bin_dir, nullptr, graph_options(o));
  std::printf("\ngraph of %s (%zu nodes; placed meshes are added after the ecosystem):\n",
              o.recipe.c_str(), nodes.size());
  for (const auto& n : nodes) {
    std::printf("  %-28s", n.id.c_str());
    if (!n.deps.empty()) std::printf(" <- %s", join(n.deps, ", ").c_str());
    std::printf("\n");
  }
  return 0;
}

}  // namespace sylva::driver
