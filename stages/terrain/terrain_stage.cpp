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
#include "stages/terrain/tile_parts.h"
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

NoiseSettings make_noise_settings(const TerrainParams& p, uint64_t seed) { return noise_settings(p, seed); }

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
  if (gc.twigs.required && gc.twigs.density > 0 && in.twig_models.empty() && in.part < 0)  // parts: tiles only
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
  const CoverTypes plan = plan_cover_types(p, in.twig_models.size());
  double total = 0;
  for (const auto& t : plan.types) total += std::floor(t.requested);
  if (total > gc.max_instances)
    throw LimitError("limit terrain.ground_cover.max_instances (" + format_double(gc.max_instances) +
                     ") exceeded: the densities ask for " + format_double(total) +
                     " ground-cover instances (n_I = d0·density·w²/n_T); lower the densities or raise it "
                     "with --set terrain.ground_cover.max_instances=N");
  if (total > static_cast<double>(kMaxGroundCoverInstances))
    throw LimitError("the densities ask for " + format_double(total) + " ground-cover instances, more than the " +
                     std::to_string(kMaxGroundCoverInstances) + " ground-cover ids (2^30 + n); lower "
                     "terrain.width or the densities (terrain.ground_cover.<type>.density)");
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
  if (!in.plants.empty() && gc.trunk_exclusion > 0) {
    // A reader regenerates a tile from the recipe alone: it has no plant list to exclude by.
    if (!gc.store_instances)
      throw InputError(loc_of(in, "terrain.ground_cover.store_instances"),
                       "terrain.ground_cover.store_instances = false cannot be combined with trunk "
                       "exclusion (--plants with terrain.ground_cover.trunk_exclusion > 0): readers "
                       "regenerate the cover without the plant list; store the instances or set "
                       "trunk_exclusion to 0");
    exclusion = ExclusionMap(read_plants(in.plants, gc.trunk_exclusion, p.width));
  } else if (!in.plants.empty()) {
    log::info("--plants given but terrain.ground_cover.trunk_exclusion is 0: no exclusion");
  }

  // ---- terrain
  const TerrainLayout layout = make_layout(p);
  // The plan of the ground cover: types, model table, counts and ids per leaf, the noise.
  const CoverPlan plan(p, in.seed, twigs.size());
  const FractalNoise& noise = plan.noise();
  Heightfield hf = build_heightfield(layout, noise);
  {
    TerrainNoiseParams np = p.noise;
    hf.noise_description = params::canonical_text(np, "terrain.noise");
    hf.seed = std::to_string(in.seed);
  }
  const TileBuilder tiles(layout, hf, noise);
  const QuadtreeGrid& grid = tiles.grid();
  if (in.part >= 0 || in.merge) {
    if (in.parts < 1 || in.parts > grid.node_count() || (in.part >= in.parts))
      throw InputError(SourceLoc{"--part"}, "part " + std::to_string(in.part) + " of " + std::to_string(in.parts) +
                                                ": expected 0 <= K < N <= " + std::to_string(grid.node_count()) +
                                                " (the terrain's tiles)");
    if (in.parts_dir.empty()) throw InputError(SourceLoc{"--parts-dir"}, "missing the parts folder (--parts-dir DIR)");
  }
  const uint64_t parts_key = tile_parts_key(p, in.seed, in.parts, grid.node_count());
  if (in.part >= 0) {
    // A farm task: this part's tiles only (no heightmap, cover or summary: the merge writes them).
    write_tile_part(tiles, in.part, in.parts, in.parts_dir, parts_key);
    nlohmann::json part;
    part["part"] = in.part;
    part["parts"] = in.parts;
    return part;
  }

  make_dir(out / dataset::kTilesDir);
  make_dir(out / dataset::kGroundCoverDir);
  if (gc.store_instances) make_dir(out / dataset::kInstancesDir);
  write_heightmap_exr(out / dataset::kHeightmapName, hf);

  const int64_t node_count = grid.node_count();
  std::vector<int64_t> tile_tris(static_cast<size_t>(node_count));
  if (in.merge) {
    adopt_tile_parts(grid, in.parts, in.parts_dir, parts_key, out, tile_tris);
  } else {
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

  // ---- instances per leaf tile: the shared generator (pipeline/terrain/ground_cover.h) on
  //      the heightmap's samples, exactly what a reader regenerates from the noise
  const size_t n_types = plan.types().size();
  const int64_t leaves = plan.leaf_count();
  std::vector<int64_t> placed(static_cast<size_t>(leaves) * n_types, 0);
  std::vector<int64_t> dropped(placed.size(), 0);
  if (!gc.store_instances) {
    // Nothing stored and nothing excluded (refused above): every planned instance is placed,
    // and readers regenerate them (generate_tile_cover) when they need a tile.
    for (int64_t l = 0; l < leaves; ++l)
      for (size_t t = 0; t < n_types; ++t) placed[static_cast<size_t>(l) * n_types + t] = plan.count(l, t);
  } else {
    Progress progress("ground cover", static_cast<uint64_t>(leaves));
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, leaves, 1), [&](const tbb::blocked_range<int64_t>& r) {
      for (int64_t l = r.begin(); l < r.end(); ++l) {
        const TileKey key = plan.leaf_key(l);
        const TileSurface surface(hf, grid.bounds(key));
        CoverTileStats stats;
        std::vector<Instance> cover = generate_tile_cover(plan, surface, key, exclusion, &stats);
        for (size_t t = 0; t < n_types; ++t) {
          placed[static_cast<size_t>(l) * n_types + t] = stats.placed[t];
          dropped[static_cast<size_t>(l) * n_types + t] = stats.excluded[t];
        }
        write_instance_file(out / dataset::tile_instances_name(key.name()),
                            tile_instance_list(plan, key, std::move(cover)), in.format);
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
  for (size_t t = 0; t < n_types; ++t) {
    const CoverType& type = plan.types()[t];
    int64_t n = 0, x = 0;
    for (int64_t l = 0; l < leaves; ++l) {
      n += placed[static_cast<size_t>(l) * n_types + t];
      x += dropped[static_cast<size_t>(l) * n_types + t];
    }
    all += n;
    nlohmann::json meshes = nlohmann::json::array();
    for (uint32_t m : type.models)
      for (const auto& f : plan.models()[m].lods) meshes.push_back(f);
    types[type.name] = {{"kind", cover_kind_names()[static_cast<size_t>(type.kind)]},
                        {"requested", type.requested}, {"planned", type.total},
                        {"placed", n}, {"excluded", x}, {"meshes", meshes}};
  }
  summary["ground_cover"] = {{"types", types}, {"instances", all}, {"folder", gc.store_instances ? nlohmann::json(dataset::kInstancesDir) : nlohmann::json()},
                             {"twigs_skipped", gc.twigs.density > 0 && twigs.empty()},
                             {"twig_models", twigs.size()},
                             {"instances_stored", gc.store_instances},
                             {"cover_params", cover_params_hash(p).hex()},
                             {"ids", {{"first", kGroundCoverIdBase},
                                      {"end", kGroundCoverIdBase + static_cast<uint64_t>(plan.planned_total())}}}};
  summary["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  // ---- remove what an earlier run left and this one did not write
  std::set<std::string> tile_files, inst_files;
  for (int64_t k = 0; k < node_count; ++k)
    tile_files.insert(fs::path(dataset::tile_mesh_name(grid.key(k).name())).filename().string());
  for (int64_t l = 0; l < leaves; ++l)
    inst_files.insert(fs::path(dataset::tile_instances_name(plan.leaf_key(l).name())).filename().string());
  remove_stale(out / dataset::kTilesDir, tile_files, ".glb");
  if (gc.store_instances) {
    remove_stale(out / dataset::kInstancesDir, inst_files, ".inst");
  } else {
    // An earlier run's lists would contradict terrain.json: none stay.
    std::error_code ec;
    fs::remove_all(out / dataset::kInstancesDir, ec);
    if (ec) throw IoError("cannot remove " + (out / dataset::kInstancesDir).generic_string() + ": " + ec.message());
  }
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
  in.part = o.part, in.parts = o.parts, in.merge = o.merge, in.parts_dir = o.parts_dir;
  return run(lr.recipe.terrain, in, o.out);
}

}  // namespace sylva::terrain
