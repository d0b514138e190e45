#include "stages/terrain/terrain_stage.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <map>
#include <set>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/path_names.h"
#include "pipeline/core/progress.h"
#include "pipeline/core/rng.h"
#include "pipeline/core/text.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/dataset/resolve.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/formats/plants_csv.h"
#include "pipeline/recipe/estimates.h"
#include "pipeline/recipe/recipe.h"
#include "stages/terrain/ground_cover.h"
#include "stages/terrain/model_import.h"
#include "sylva/version.h"

namespace sylva::terrain {

namespace fs = std::filesystem;

namespace {

SourceLoc loc_of(const TerrainInputs& in, const std::string& path) {
  auto it = in.locations.find(path);
  if (it != in.locations.end()) return it->second;
  // The nearest enclosing key that has a location.
  std::string p = path;
  while (true) {
    auto dot = p.find_last_of(".[");
    if (dot == std::string::npos) break;
    p = p.substr(0, dot);
    it = in.locations.find(p);
    if (it != in.locations.end()) return it->second;
  }
  return SourceLoc{in.recipe_name};
}


Placement placement_of(double scale, const std::array<double, 2>& sf, double y_offset, double pitch) {
  return {scale, sf[0], sf[1], y_offset, pitch};
}

// The ground-cover types of a run, with their models in the instance lists' model table.
struct CoverPlan {
  std::vector<CoverType> types;
  std::vector<InstanceModel> models;
};

CoverPlan plan_cover(const TerrainParams& p, size_t twig_models) {
  const auto& gc = p.ground_cover;
  CoverPlan plan;
  const double w = p.width;
  std::vector<std::pair<std::string, const BillboardParams*>> boards;
  for (auto& [n, b] : {std::pair<std::string, const BillboardParams*>{"grass", &gc.grass},
                       {"fern1", &gc.fern1}, {"fern2", &gc.fern2}})
    if (b->density > 0) boards.emplace_back(n, b);
  for (auto& [n, b] : boards) {
    CoverType t;
    t.name = n;
    t.kind = CoverKind::kBillboard;
    t.requested = cover_instance_count(kBillboardBaseDensity, b->density, w, static_cast<int>(boards.size()));
    t.placement = placement_of(b->scale, b->scale_factor, b->y_offset, b->pitch_variability);
    t.models = {static_cast<uint32_t>(plan.models.size())};
    plan.models.push_back({0, n, {dataset::cover_mesh_name(n, 0), dataset::cover_mesh_name(n, 1)}});
    plan.types.push_back(t);
  }
  if (gc.fallen_leaves.density > 0) {
    const auto& f = gc.fallen_leaves;
    CoverType t;
    t.name = "fallen_leaf";
    t.kind = CoverKind::kFallenLeaf;
    t.requested = cover_instance_count(kFallenLeafBaseDensity, f.density, w, 1);
    t.placement = placement_of(f.scale, f.scale_factor, f.y_offset, f.pitch_variability);
    t.models = {static_cast<uint32_t>(plan.models.size())};
    plan.models.push_back({1, "fallen_leaf", {dataset::cover_mesh_name("fallen_leaf", 0)}});
    plan.types.push_back(t);
  }
  if (gc.twigs.density > 0 && twig_models > 0) {
    const auto& tw = gc.twigs;
    CoverType t;
    t.name = "twig";
    t.kind = CoverKind::kTwig;
    t.requested = cover_instance_count(kTwigBaseDensity, tw.density, w, 1);
    // Twig meshes are in metres after prepare_twig(): the instance scale is the factor.
    t.placement = placement_of(1.0, tw.scale_factor, tw.y_offset, tw.pitch_variability);
    t.types_per_tile = tw.types_per_tile;
    for (size_t k = 0; k < twig_models; ++k) {
      t.models.push_back(static_cast<uint32_t>(plan.models.size()));
      const std::string n = "twig" + std::to_string(k);
      plan.models.push_back({2, n, {dataset::cover_mesh_name(n, 0)}});
    }
    plan.types.push_back(t);
  }
  int n_models = 0;
  for (const auto& m : gc.models) n_models += m.density > 0 ? 1 : 0;
  for (const auto& m : gc.models) {
    if (m.density <= 0) continue;
    CoverType t;
    t.name = "model:" + m.name;
    t.kind = CoverKind::kModel;
    t.requested = cover_instance_count(kModelBaseDensity, m.density, w, n_models);
    t.placement = placement_of(m.scale, m.scale_factor, m.y_offset, m.pitch_variability);
    t.models = {static_cast<uint32_t>(plan.models.size())};
    plan.models.push_back({3, m.name, {dataset::cover_mesh_name(m.name, 0)}});
    plan.types.push_back(t);
  }
  for (auto& t : plan.types) t.total = static_cast<int64_t>(std::floor(t.requested));
  return plan;
}

std::vector<PlantDisc> read_plants(const fs::path& file, double exclusion, double terrain_width) {
  PlantsCheck check;
  check.terrain_width = terrain_width;
  std::vector<PlantDisc> discs;
  for (const PlantRow& p : read_plants_csv(file, check))
    discs.push_back({{p.x, p.z}, exclusion + p.trunk_radius});
  return discs;
}

// Removes files with extension `ext` in `dir` that this run did not write.
void remove_stale(const fs::path& dir, const std::set<std::string>& keep, const std::string& ext) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec)) continue;
    const std::string f = e.path().filename().string();
    if (f.size() > ext.size() && f.compare(f.size() - ext.size(), ext.size(), ext) == 0 && !keep.count(f))
      fs::remove(e.path(), ec);
  }
}

void make_dir(const fs::path& d) {
  std::error_code ec;
  fs::create_directories(d, ec);
  if (ec) throw IoError("cannot create folder " + d.string() + ": " + ec.message());
}

}  // namespace

TerrainLayout make_layout(const TerrainParams& p) {
  TerrainLayout l;
  l.width = p.width;
  l.depth = p.depth;
  l.texture_scale = p.texture_scale;
  l.skirt_margin = p.tiles.skirt_margin;
  if (p.tiles.vertices.empty()) {
    l.vertices.assign(static_cast<size_t>(p.depth) + 1, p.tiles.leaf_vertices);
  } else {
    for (double v : p.tiles.vertices) l.vertices.push_back(static_cast<int>(v));
  }
  return l;
}

NoiseSettings make_noise_settings(const TerrainParams& p, uint64_t seed) {
  NoiseSettings s;
  s.seed = derive_key(seed, "terrain.noise");
  s.octaves = p.noise.octaves;
  s.frequency = p.noise.frequency;
  s.lacunarity = p.noise.lacunarity;
  s.gain = p.noise.gain;
  s.vertical_scale = p.noise.vertical_scale;
  s.x_scale = p.noise.x_scale;
  s.z_scale = p.noise.z_scale;
  return s;
}

void validate(const TerrainParams& p, const TerrainInputs& in) {
  DiagnosticSink sink;
  // ---- vertex counts per level
  const auto& tv = p.tiles.vertices;
  const int64_t leaf_span = p.tiles.leaf_vertices - 1;  // grid steps of a leaf tile
  if (!tv.empty()) {
    const std::string key = "terrain.tiles.vertices";
    if (tv.size() != static_cast<size_t>(p.depth) + 1) {
      sink.error(loc_of(in, key), "'" + key + "': expected " + std::to_string(p.depth + 1) +
                                      " entries (levels 0.." + std::to_string(p.depth) + "), found " +
                                      std::to_string(tv.size()));
    } else {
      for (int d = 0; d <= p.depth; ++d) {
        const double v = tv[static_cast<size_t>(d)];
        const std::string at = "'" + key + "[" + std::to_string(d) + "]' = " + format_double(v) + ": ";
        if (v != std::floor(v) || v < 2 || v > kMaxTileVertices) {
          sink.error(loc_of(in, key), at + "expected an integer in [2, " + std::to_string(kMaxTileVertices) + "]");
          continue;
        }
        const int64_t span = leaf_span << (p.depth - d);
        const auto n1 = static_cast<int64_t>(v) - 1;
        if (d == p.depth && static_cast<int>(v) != p.tiles.leaf_vertices)
          sink.error(loc_of(in, key), at + "the last entry is the leaf level and must equal "
                                           "terrain.tiles.leaf_vertices (" +
                                           std::to_string(p.tiles.leaf_vertices) + ")");
        else if (span % n1 != 0)
          sink.error(loc_of(in, key),
                     at + "a level-" + std::to_string(d) + " tile spans " + std::to_string(span) +
                         " heightmap steps, so (vertices - 1) must divide " + std::to_string(span) +
                         " (e.g. " + std::to_string(span / std::max<int64_t>(1, span / n1) + 1) + ")");
      }
    }
  }
  // ---- per-type ranges
  auto check_sf = [&](const std::string& key, const std::array<double, 2>& sf) {
    if (!(sf[0] > 0) || !(sf[0] <= sf[1]))
      sink.error(loc_of(in, key), "'" + key + "': expected [min, max] with 0 < min <= max, found [" +
                                      format_double(sf[0]) + ", " + format_double(sf[1]) + "]");
  };
  const auto& gc = p.ground_cover;
  check_sf("terrain.ground_cover.grass.scale_factor", gc.grass.scale_factor);
  check_sf("terrain.ground_cover.fern1.scale_factor", gc.fern1.scale_factor);
  check_sf("terrain.ground_cover.fern2.scale_factor", gc.fern2.scale_factor);
  check_sf("terrain.ground_cover.fallen_leaves.scale_factor", gc.fallen_leaves.scale_factor);
  check_sf("terrain.ground_cover.twigs.scale_factor", gc.twigs.scale_factor);
  std::set<std::string> names{"grass", "fern1", "fern2", "fallen_leaf"};
  for (size_t k = 0; k < gc.models.size(); ++k) {
    const auto& m = gc.models[k];
    const std::string key = "terrain.ground_cover.models[" + std::to_string(k) + "]";
    check_sf(key + ".scale_factor", m.scale_factor);
    if (std::string why = component_problem(m.name); !why.empty())
      sink.error(loc_of(in, key + ".name"), "'" + key + ".name': '" + m.name + "' " + why + " (it names " +
                                                dataset::cover_mesh_name(m.name, 0) + ")");
    else if (m.name.rfind("twig", 0) == 0 || !names.insert(m.name).second)
      sink.error(loc_of(in, key + ".name"), "'" + key + ".name': '" + m.name +
                                                "' is already used by another ground-cover type");
    if (m.path.empty()) sink.error(loc_of(in, key), "'" + key + ".path': the model file is required");
    if (m.material.empty() || m.material.find_first_of(" \t\n") != std::string::npos)
      sink.error(loc_of(in, key + ".material"), "'" + key + ".material': expected a name without spaces");
  }
  if (gc.twigs.required && gc.twigs.density > 0 && in.twig_models.empty())
    sink.error(loc_of(in, "terrain.ground_cover.twigs.required"),
               "twigs are required (terrain.ground_cover.twigs.required) but no --twig-model file was given; "
               "make them with sylva-lsystem + sylva-mesh from recipes/species/twig.yaml");
  sink.throw_if_any();

  // ---- limits
  const TerrainLayout layout = make_layout(p);
  const double verts = static_cast<double>(layout.total_vertices());
  if (verts > p.tiles.max_vertices)
    throw LimitError("limit terrain.tiles.max_vertices (" + format_double(p.tiles.max_vertices) +
                     ") exceeded: depth " + std::to_string(p.depth) + " with these vertex counts makes " +
                     format_double(verts) + " tile vertices; lower terrain.depth or "
                     "terrain.tiles.leaf_vertices, or raise it with --set terrain.tiles.max_vertices=N");
  CoverPlan plan = plan_cover(p, in.twig_models.size());
  double total = 0;
  for (const auto& t : plan.types) total += std::floor(t.requested);
  if (total > gc.max_instances)
    throw LimitError("limit terrain.ground_cover.max_instances (" + format_double(gc.max_instances) +
                     ") exceeded: the densities ask for " + format_double(total) +
                     " ground-cover instances (n_I = d0·density·w²/n_T); lower the densities or raise it "
                     "with --set terrain.ground_cover.max_instances=N");
}

nlohmann::json run(const TerrainParams& p, const TerrainInputs& in, const fs::path& out) {
  const auto t_start = std::chrono::steady_clock::now();
  validate(p, in);
  const auto& gc = p.ground_cover;

  // ---- read every input before anything is written
  std::vector<Mesh> twigs;
  if (gc.twigs.density > 0) {
    for (size_t k = 0; k < in.twig_models.size(); ++k)
      twigs.push_back(prepare_twig(read_mesh_glb(in.twig_models[k]), "twig" + std::to_string(k) + "_lod0",
                                   gc.twigs.scale, gc.twigs.lay_flat));
    if (in.twig_models.empty())
      log::info("no --twig-model given: twigs are skipped (make them with sylva-lsystem + sylva-mesh "
                "from recipes/species/twig.yaml)");
  }
  std::vector<std::pair<std::string, ImportedModel>> models;
  for (size_t k = 0; k < gc.models.size(); ++k) {
    const auto& m = gc.models[k];
    if (m.density <= 0) continue;
    const std::string key = "terrain.ground_cover.models[" + std::to_string(k) + "].path";
    const fs::path file = dataset::resolve_input(in.recipe_dir, m.path, dataset::InputKind::kModel);
    try {
      models.emplace_back(m.name, import_model(file, m.name, m.material));
    } catch (const InputError& e) {
      const std::string why = e.diagnostics().empty() ? e.what() : e.diagnostics()[0].message;
      throw InputError(loc_of(in, key), "'" + key + "': " + file.generic_string() + ": " + why);
    }
  }
  ExclusionMap exclusion;
  if (!in.plants.empty() && gc.trunk_exclusion > 0) exclusion = ExclusionMap(read_plants(in.plants, gc.trunk_exclusion, p.width));
  else if (!in.plants.empty()) log::info("--plants given but terrain.ground_cover.trunk_exclusion is 0: no exclusion");

  // ---- terrain
  const TerrainLayout layout = make_layout(p);
  const FractalNoise noise(make_noise_settings(p, in.seed));
  Heightfield hf = build_heightfield(layout, noise);
  {
    TerrainNoiseParams np = p.noise;
    hf.noise_description = params::canonical_text(np, "terrain.noise");
    hf.seed = std::to_string(in.seed);
  }
  const TileBuilder tiles(layout, hf, noise);
  const QuadtreeGrid& grid = tiles.grid();

  make_dir(out / dataset::kTilesDir);
  make_dir(out / dataset::kGroundCoverDir);
  make_dir(out / dataset::kInstancesDir);
  write_heightmap_exr(out / dataset::kHeightmapName, hf);

  const int64_t node_count = grid.node_count();
  std::vector<int64_t> tile_tris(static_cast<size_t>(node_count));
  {
    Progress progress("terrain tiles", static_cast<uint64_t>(node_count));
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, node_count, 1), [&](const tbb::blocked_range<int64_t>& r) {
      for (int64_t k = r.begin(); k < r.end(); ++k) {
        const TileKey key = grid.key(k);
        Mesh m = tiles.build(key);
        tile_tris[static_cast<size_t>(k)] = static_cast<int64_t>(m.triangle_count());
        write_mesh_glb(out / dataset::tile_mesh_name(key.name()), m);
        progress.advance();
      }
    });
    progress.finish();
  }

  // ---- ground-cover meshes
  const uint64_t mesh_key = derive_key(in.seed, "terrain.ground_cover.mesh");
  std::set<std::string> cover_files;
  auto write_cover = [&](const Mesh& m, const std::string& file) {
    write_mesh_glb(out / file, m);
    cover_files.insert(fs::path(file).filename().string());
  };
  for (auto& [n, b] : {std::pair<std::string, const BillboardParams*>{"grass", &gc.grass},
                       {"fern1", &gc.fern1}, {"fern2", &gc.fern2}}) {
    if (b->density <= 0) continue;
    for (int lod = 0; lod < 2; ++lod)
      write_cover(build_billboard_mesh(n, *b, lod, derive_key(mesh_key, n)), dataset::cover_mesh_name(n, lod));
  }
  if (gc.fallen_leaves.density > 0) write_cover(build_fallen_leaf_mesh(gc.fallen_leaves), dataset::cover_mesh_name("fallen_leaf", 0));
  for (size_t k = 0; k < twigs.size(); ++k) write_cover(twigs[k], dataset::cover_mesh_name("twig" + std::to_string(k), 0));
  for (const auto& [n, im] : models) {
    write_cover(im.mesh, dataset::cover_mesh_name(n, 0));
    copy_textures(im, out / dataset::kGroundCoverDir);
  }

  // ---- instances per leaf tile
  const CoverPlan plan = plan_cover(p, twigs.size());
  const int64_t leaves = grid.leaf_count();
  const uint64_t count_key = derive_key(in.seed, "terrain.ground_cover.count");
  std::vector<std::vector<int64_t>> counts;  // [type][leaf]
  for (const auto& t : plan.types) counts.push_back(distribute_counts(t.total, leaves, derive_key(count_key, t.name)));
  std::vector<uint32_t> first_id(static_cast<size_t>(leaves) * plan.types.size());
  {
    uint64_t next = kGroundCoverIdBase;
    for (int64_t l = 0; l < leaves; ++l)
      for (size_t t = 0; t < plan.types.size(); ++t) {
        first_id[static_cast<size_t>(l) * plan.types.size() + t] = static_cast<uint32_t>(next);
        next += static_cast<uint64_t>(counts[t][static_cast<size_t>(l)]);
      }
  }
  std::vector<int64_t> placed(static_cast<size_t>(leaves) * plan.types.size(), 0);
  std::vector<int64_t> dropped(placed.size(), 0);
  const int64_t first_leaf = (grid.level_count(p.depth) - 1) / 3;
  {
    Progress progress("ground cover", static_cast<uint64_t>(leaves));
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, leaves, 1), [&](const tbb::blocked_range<int64_t>& r) {
      for (int64_t l = r.begin(); l < r.end(); ++l) {
        const TileKey key = grid.key(first_leaf + l);
        InstanceList list;
        list.tile_level = key.level, list.tile_i = key.i, list.tile_j = key.j;
        list.kinds = cover_kind_names();
        list.models = plan.models;
        const Bounds2 b = grid.bounds(key);
        for (size_t t = 0; t < plan.types.size(); ++t) {
          const size_t slot = static_cast<size_t>(l) * plan.types.size() + t;
          TilePlacement tp = place_in_tile(plan.types[t], key, b, counts[t][static_cast<size_t>(l)],
                                           first_id[slot], hf, exclusion, in.seed);
          placed[slot] = static_cast<int64_t>(tp.instances.size());
          dropped[slot] = tp.excluded;
          list.instances.insert(list.instances.end(), tp.instances.begin(), tp.instances.end());
        }
        write_instance_file(out / dataset::tile_instances_name(key.name()), list, in.format);
        progress.advance();
      }
    });
    progress.finish();
  }

  // ---- summary
  nlohmann::json summary;
  summary["format"] = "sylva-terrain-summary";
  summary["version"] = 1;
  summary["generator"] = kGenerator;
  summary["seed"] = std::to_string(in.seed);
  summary["width"] = p.width;
  summary["depth"] = p.depth;
  summary["heightmap"] = {{"file", dataset::kHeightmapName}, {"resolution", hf.resolution()},
                          {"spacing", hf.spacing()}, {"min_height", hf.min_height()},
                          {"max_height", hf.max_height()}};
  nlohmann::json levels = nlohmann::json::array();
  int64_t total_tris = 0;
  for (int64_t k = 0; k < node_count; ++k) total_tris += tile_tris[static_cast<size_t>(k)];
  for (int d = 0; d <= p.depth; ++d)
    levels.push_back({{"level", d}, {"tiles", grid.level_count(d)},
                      {"vertices_per_side", layout.vertices[static_cast<size_t>(d)]},
                      {"vertices_per_tile", layout.tile_vertex_count(d)},
                      {"vertices", grid.level_count(d) * layout.tile_vertex_count(d)}});
  summary["tiles"] = {{"folder", dataset::kTilesDir}, {"levels", levels}, {"total_vertices", layout.total_vertices()},
                      {"total_triangles", total_tris}, {"skirt_depth", tiles.skirt_depth()}};
  nlohmann::json types = nlohmann::json::object();
  int64_t all = 0;
  for (size_t t = 0; t < plan.types.size(); ++t) {
    int64_t n = 0, x = 0;
    for (int64_t l = 0; l < leaves; ++l) {
      n += placed[static_cast<size_t>(l) * plan.types.size() + t];
      x += dropped[static_cast<size_t>(l) * plan.types.size() + t];
    }
    all += n;
    nlohmann::json meshes = nlohmann::json::array();
    for (uint32_t m : plan.types[t].models)
      for (const auto& f : plan.models[m].lods) meshes.push_back(f);
    types[plan.types[t].name] = {{"kind", cover_kind_names()[static_cast<size_t>(plan.types[t].kind)]},
                                 {"requested", plan.types[t].requested}, {"planned", plan.types[t].total},
                                 {"placed", n}, {"excluded", x}, {"meshes", meshes}};
  }
  summary["ground_cover"] = {{"types", types}, {"instances", all}, {"folder", dataset::kInstancesDir},
                             {"twigs_skipped", gc.twigs.density > 0 && twigs.empty()}};
  summary["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  // ---- remove what an earlier run left and this one did not write
  std::set<std::string> tile_files, inst_files;
  for (int64_t k = 0; k < node_count; ++k)
    tile_files.insert(fs::path(dataset::tile_mesh_name(grid.key(k).name())).filename().string());
  for (int64_t l = 0; l < leaves; ++l)
    inst_files.insert(fs::path(dataset::tile_instances_name(grid.key(first_leaf + l).name())).filename().string());
  remove_stale(out / dataset::kTilesDir, tile_files, ".glb");
  remove_stale(out / dataset::kInstancesDir, inst_files, ".inst");
  remove_stale(out / dataset::kGroundCoverDir, cover_files, ".glb");

  nlohmann::json on_disk = summary;
  on_disk.erase("seconds");  // keep terrain.json byte-identical between runs
  write_file_atomic(out / dataset::kTerrainInfoName, on_disk.dump(2) + "\n");
  log::info("terrain: ", layout.total_vertices(), " tile vertices in ", node_count, " tiles, ", all,
            " ground-cover instances, skirt depth ", format_double(tiles.skirt_depth()), " m");
  return summary;
}

nlohmann::json run(const TerrainOptions& o) {
  if (o.recipe.empty()) throw InputError(SourceLoc{"command line"}, "--recipe FILE is required");
  if (o.out.empty()) throw InputError(SourceLoc{"command line"}, "-o/--out FOLDER is required");
  LoadedRecipe lr = load_recipe(o.recipe, o.sets);
  TerrainInputs in;
  in.seed = o.seed ? *o.seed : lr.recipe.seed;
  in.recipe_dir = lr.dir;
  in.recipe_name = o.recipe.generic_string();
  in.locations = lr.locations;
  in.twig_models = o.twig_models;
  in.plants = o.plants;
  in.format = o.format;
  return run(lr.recipe.terrain, in, o.out);
}

}  // namespace sylva::terrain
