#include "pipeline/recipe/validate.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <glm/geometric.hpp>

#include "pipeline/core/frames.h"
#include "pipeline/core/path_names.h"
#include "pipeline/core/text.h"
#include "pipeline/recipe/estimates.h"

namespace sylva {

namespace {

// A count as an integer ("20000000", not "2e+07").
std::string count_text(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 9e18)
    return std::to_string(static_cast<long long>(v));
  return format_double(v);
}

// The location of the first of `keys` the recipe (or a --set) gives; else the recipe file.
SourceLoc given(const LoadedRecipe& lr, std::initializer_list<std::string> keys) {
  for (const auto& k : keys)
    if (lr.locations.count(k)) return lr.locate(k);
  return SourceLoc{lr.file.string()};
}

// The location of `a`, or of `b` when only `b` is written (`a` is its default).
SourceLoc pair_loc(const LoadedRecipe& lr, const std::string& a, const std::string& b) {
  return !lr.locations.count(a) && lr.locations.count(b) ? lr.locate(b) : lr.locate(a);
}

void check_component(const LoadedRecipe& lr, const std::string& key, const std::string& value,
                     const std::string& becomes, DiagnosticSink& sink) {
  const std::string why = component_problem(value);
  if (!why.empty())
    sink.error(lr.locate(key), "'" + key + "': '" + value + "' " + why + "; " + becomes +
                                   " (use letters, digits, '-', '_' and '.', not starting with '.' or '-')");
}

void check_render(const LoadedRecipe& lr, DiagnosticSink& sink) {
  const RenderParams& p = lr.recipe.render;
  if (!(p.near < p.far))
    sink.error(pair_loc(lr, "render.near", "render.far"),
               "'render.near' (" + format_double(p.near) + ") must be less than 'render.far' (" +
                   format_double(p.far) + ")");
  if (!(glm::length(p.sun_direction) > 1e-9))
    sink.error(lr.locate("render.sun_direction"), "'render.sun_direction' must not be zero");
  const RenderCameraParams& c = p.camera;
  if (c.height_min > c.height_max)
    sink.error(pair_loc(lr, "render.camera.height_min", "render.camera.height_max"),
               "'render.camera.height_min' (" + format_double(c.height_min) +
                   ") must not exceed 'render.camera.height_max' (" + format_double(c.height_max) + ")");
  if (c.pitch_min > c.pitch_max)
    sink.error(pair_loc(lr, "render.camera.pitch_min", "render.camera.pitch_max"),
               "'render.camera.pitch_min' (" + format_double(c.pitch_min) +
                   ") must not exceed 'render.camera.pitch_max' (" + format_double(c.pitch_max) + ")");
  if (c.mode == "file" && c.file.empty())
    sink.error(pair_loc(lr, "render.camera.mode", "render.camera.file"),
               "'render.camera.mode' is 'file' but 'render.camera.file' names no camera file; give "
               "one (relative to the recipe) or choose the mode random or fixed");
  if (c.mode == "path" && 2 * c.path.margin >= lr.recipe.terrain.width)
    sink.error(pair_loc(lr, "render.camera.path.margin", "render.camera.mode"),
               "'render.camera.path.margin' (" + format_double(c.path.margin) +
                   " m) leaves no terrain for the path camera on a terrain of " +
                   format_double(lr.recipe.terrain.width) + " m (terrain.width); give less than " +
                   format_double(lr.recipe.terrain.width / 2) + " m");
  try {
    parse_frames(p.frames, "render.frames");
  } catch (const InputError& e) {
    for (const Diagnostic& d : e.diagnostics())
      sink.error(lr.locate("render.frames"), "'render.frames': " + d.message);
  }
  check_component(lr, "render.shot", p.shot, "the shot name becomes the folder render/<shot>/", sink);
}

void check_terrain(const LoadedRecipe& lr, DiagnosticSink& sink) {
  const TerrainParams& p = lr.recipe.terrain;
  // ---- vertices per level
  const auto& tv = p.tiles.vertices;
  const int64_t leaf_span = p.tiles.leaf_vertices - 1;  // heightmap steps of a leaf tile
  if (!tv.empty()) {
    const std::string key = "terrain.tiles.vertices";
    if (tv.size() != static_cast<size_t>(p.depth) + 1) {
      sink.error(lr.locate(key), "'" + key + "': expected " + std::to_string(p.depth + 1) +
                                     " entries (levels 0.." + std::to_string(p.depth) + "), found " +
                                     std::to_string(tv.size()));
    } else {
      for (int d = 0; d <= p.depth; ++d) {
        const double v = tv[static_cast<size_t>(d)];
        const std::string at = "'" + key + "[" + std::to_string(d) + "]' = " + format_double(v) + ": ";
        if (v != std::floor(v) || v < 2 || v > kMaxTileVertices) {
          sink.error(lr.locate(key), at + "expected an integer in [2, " + std::to_string(kMaxTileVertices) + "]");
          continue;
        }
        const int64_t span = leaf_span << (p.depth - d);
        const auto n1 = static_cast<int64_t>(v) - 1;
        if (d == p.depth && static_cast<int>(v) != p.tiles.leaf_vertices)
          sink.error(lr.locate(key), at + "the last entry is the leaf level and must equal "
                                          "terrain.tiles.leaf_vertices (" +
                                          std::to_string(p.tiles.leaf_vertices) + ")");
        else if (span % n1 != 0)
          sink.error(lr.locate(key),
                     at + "a level-" + std::to_string(d) + " tile spans " + std::to_string(span) +
                         " heightmap steps, so (vertices - 1) must divide " + std::to_string(span) +
                         " (e.g. " + std::to_string(span / std::max<int64_t>(1, span / n1) + 1) + ")");
      }
    }
  }
  // ---- per-type ranges
  auto check_sf = [&](const std::string& key, const std::array<double, 2>& sf) {
    if (!(sf[0] > 0) || !(sf[0] <= sf[1]))
      sink.error(lr.locate(key), "'" + key + "': expected [min, max] with 0 < min <= max, found [" +
                                     format_double(sf[0]) + ", " + format_double(sf[1]) + "]");
  };
  const auto& gc = p.ground_cover;
  const std::string g = "terrain.ground_cover.";
  check_sf(g + "grass.scale_factor", gc.grass.scale_factor);
  check_sf(g + "fern1.scale_factor", gc.fern1.scale_factor);
  check_sf(g + "fern2.scale_factor", gc.fern2.scale_factor);
  check_sf(g + "fallen_leaves.scale_factor", gc.fallen_leaves.scale_factor);
  check_sf(g + "twigs.scale_factor", gc.twigs.scale_factor);
  // ---- external models: their names become ground_cover/<name>_lod0.glb
  std::set<std::string> names{"grass", "fern1", "fern2", "fallen_leaf"};
  for (size_t k = 0; k < gc.models.size(); ++k) {
    const auto& m = gc.models[k];
    const std::string key = g + "models[" + std::to_string(k) + "]";
    check_sf(key + ".scale_factor", m.scale_factor);
    const std::string why = component_problem(m.name);
    if (!why.empty())
      sink.error(lr.locate(key + ".name"),
                 "'" + key + ".name': '" + m.name + "' " + why +
                     "; it names the file ground_cover/<name>_lod0.glb (use letters, digits, '-', '_' "
                     "and '.', not starting with '.' or '-')");
    else if (m.name.rfind("twig", 0) == 0 || !names.insert(m.name).second)
      sink.error(lr.locate(key + ".name"),
                 "'" + key + ".name': '" + m.name + "' is already used by another ground-cover type");
    if (m.path.empty()) sink.error(lr.locate(key), "'" + key + ".path': the model file is required");
    if (m.material.empty() || m.material.find_first_of(" \t\n") != std::string::npos)
      sink.error(lr.locate(key + ".material"), "'" + key + ".material': expected a name without spaces");
  }
}

void check_export(const LoadedRecipe& lr, DiagnosticSink& sink) {
  const auto& cov = lr.recipe.exporter.lod_screen_coverage;
  const std::string key = "export.lod_screen_coverage";
  for (double c : cov)
    if (!(c > 0 && c <= 1)) {
      sink.error(lr.locate(key), "'" + key + "': every value must be in (0, 1], found " + format_double(c));
      return;
    }
  for (size_t i = 1; i < cov.size(); ++i)
    if (!(cov[i] < cov[i - 1])) {
      sink.error(lr.locate(key), "'" + key + "': values must decrease (highest detail first), found " +
                                     format_double(cov[i - 1]) + " then " + format_double(cov[i]));
      return;
    }
}

void check_materials(const LoadedRecipe& lr, DiagnosticSink& sink) {
  const Recipe& r = lr.recipe;
  std::vector<std::string> species;
  for (const auto& s : r.species) species.push_back(s.name);
  std::set<std::string> listed;
  for (size_t i = 0; i < r.materials.species.size(); ++i) {
    const std::string key = "materials.species[" + std::to_string(i) + "]";
    const std::string& name = r.materials.species[i].name;
    if (name.empty()) {
      sink.error(lr.locate(key), "'" + key + "': a species entry needs a 'name' (one of: " +
                                     join(species, ", ") + ")");
    } else if (!listed.insert(name).second) {
      sink.error(lr.locate(key + ".name"), "'" + key + ".name': species '" + name + "' is listed twice");
    } else if (std::find(species.begin(), species.end(), name) == species.end()) {
      sink.error(lr.locate(key + ".name"),
                 "'" + key + ".name': '" + name + "' is not a species of this recipe" +
                     did_you_mean(name, species) +
                     (species.empty() ? std::string("; the recipe has no species")
                                      : "; species: " + join(species, ", ")));
    }
  }
}

// "grass 15333333, fern1 153333, ..." — the largest first.
std::string breakdown(std::vector<CoverEstimate> types) {
  std::stable_sort(types.begin(), types.end(),
                   [](const CoverEstimate& a, const CoverEstimate& b) { return a.total > b.total; });
  std::string s;
  for (const auto& t : types) {
    if (!s.empty()) s += ", ";
    s += t.name + " " + std::to_string(t.total);
  }
  return s;
}

// Where to point a ground-cover limit: the terrain width if written, else the density of
// the largest type.
SourceLoc cover_loc(const LoadedRecipe& lr, const std::vector<CoverEstimate>& types) {
  if (lr.locations.count("terrain.width")) return lr.locate("terrain.width");
  const CoverEstimate* top = nullptr;
  for (const auto& t : types)
    if (lr.locations.count(t.density_key) && (!top || t.total > top->total)) top = &t;
  return top ? lr.locate(top->density_key) : SourceLoc{lr.file.string()};
}

std::string prefixed(const SourceLoc& loc, const std::string& message) {
  const std::string where = loc.str();
  return where.empty() ? message : where + ": " + message;
}

std::vector<CoverEstimate> cover_of(const Recipe& r) {
  return estimate_ground_cover(r.terrain, !r.twig_species.empty());
}

}  // namespace

void check_recipe(const LoadedRecipe& lr, DiagnosticSink& sink) {
  const Recipe& r = lr.recipe;
  if (lr.locations.count("name"))
    check_component(lr, "name", r.name, "the dataset name becomes the folder out/<name>/", sink);
  check_render(lr, sink);
  check_terrain(lr, sink);
  check_export(lr, sink);
  check_materials(lr, sink);
  // Only the names here: whether the writers' inputs exist (render.preview) matters only
  // when they run (dataset::validate_recipe), not to a renderer run on its own.
  check_dataset_formats(r.dataset.formats, lr.locate("dataset.formats"), sink);
}

void check_recipe_limits(const LoadedRecipe& lr) {
  const Recipe& r = lr.recipe;
  const TerrainParams& t = r.terrain;
  // ---- L-system iterations: the stage's --max-iterations, checked here for every species
  for (const auto* list : {&r.species, &r.twig_species})
    for (size_t i = 0; i < list->size(); ++i) {
      const Species& s = (*list)[i];
      const int iterations = s.params.growth.max_iterations;
      if (iterations <= r.lsystem.max_iterations) continue;
      const std::string key = std::string(list == &r.species ? "species" : "twig_species") + "[" +
                              std::to_string(i) + "].max_iterations";
      const SourceLoc loc = lr.locations.count(key) ? lr.locate(key) : SourceLoc{s.file.generic_string()};
      throw LimitError(prefixed(loc, "species '" + s.name + "' asks for " + std::to_string(iterations) +
                                         " iterations (max_iterations), more than the limit lsystem.max_iterations = " +
                                         std::to_string(r.lsystem.max_iterations) +
                                         "; lower max_iterations or raise it with --set lsystem.max_iterations=N"));
    }
  // ---- tile vertices
  const double verts = estimate_tile_vertices(t);
  if (verts > t.tiles.max_vertices)
    throw LimitError(prefixed(
        given(lr, {"terrain.depth", "terrain.tiles.leaf_vertices", "terrain.tiles.vertices"}),
        "limit terrain.tiles.max_vertices (" + count_text(t.tiles.max_vertices) +
            ") exceeded: depth " + std::to_string(t.depth) + " with these vertex counts makes " +
            count_text(verts) + " tile vertices; lower terrain.depth or terrain.tiles.leaf_vertices, "
            "or raise it with --set terrain.tiles.max_vertices=N"));
  // ---- ground cover
  const std::vector<CoverEstimate> cover = cover_of(r);
  const int64_t n_cover = total_instances(cover);
  const std::string width = format_double(t.width);
  if (static_cast<double>(n_cover) > t.ground_cover.max_instances)
    throw LimitError(prefixed(
        cover_loc(lr, cover),
        "limit terrain.ground_cover.max_instances (" + count_text(t.ground_cover.max_instances) +
            ") exceeded: the densities ask for " + std::to_string(n_cover) +
            " ground-cover instances on a terrain of " + width + " m (n_I = d0·density·w²/n_T: " +
            breakdown(cover) + "); lower terrain.width or the densities, or raise it with "
            "--set terrain.ground_cover.max_instances=N"));
  // The id space is the hard limit behind a raised max_instances.
  if (n_cover > kMaxGroundCoverInstances)
    throw LimitError(prefixed(
        cover_loc(lr, cover),
        "the densities ask for " + std::to_string(n_cover) + " ground-cover instances on a terrain of " +
            width + " m (n_I = d0·density·w²/n_T: " + breakdown(cover) + "), more than the " +
            std::to_string(kMaxGroundCoverInstances) +
            " ground-cover ids (2^30 + n: the renderer's instance ids 2^31 + id must stay below "
            "2^32 - 1); lower terrain.width or the densities (terrain.ground_cover.<type>.density)"));
  // ---- initial plants
  std::vector<double> densities;
  for (const auto& s : r.species) densities.push_back(s.params.ecology.density);
  const std::vector<int64_t> plants = estimate_initial_plants(r.ecosystem, t.width, densities);
  int64_t n_plants = 0;
  std::string per_species;
  for (size_t i = 0; i < plants.size(); ++i) {
    n_plants = n_plants > INT64_MAX - plants[i] ? INT64_MAX : n_plants + plants[i];
    per_species += (i ? ", " : "") + r.species[i].name + " " + std::to_string(plants[i]);
  }
  constexpr int64_t kPlantIds = int64_t{1} << 30;  // the renderer's tree-id space
  const int64_t plant_limit = std::min<int64_t>(r.ecosystem.max_plants, kPlantIds - 1);
  if (n_plants > plant_limit) {
    const bool ids = plant_limit < r.ecosystem.max_plants;
    std::vector<std::string> keys = {"terrain.width", "ecosystem.base_density"};
    for (size_t i = 0; i < r.species.size(); ++i) keys.push_back("species[" + std::to_string(i) + "].density");
    SourceLoc loc{lr.file.string()};
    for (const auto& k : keys)
      if (lr.locations.count(k)) {
        loc = lr.locate(k);
        break;
      }
    throw LimitError(prefixed(
        loc, "the initial population would be " + std::to_string(n_plants) +
                 " plants (w²·d0·density/n_species on a terrain of " + width + " m: " + per_species +
                 "), more than " +
                 (ids ? "the 2^30 - 1 plant ids" : "ecosystem.max_plants = " + std::to_string(r.ecosystem.max_plants)) +
                 "; lower terrain.width, ecosystem.base_density or the species densities" +
                 (ids ? std::string() : ", or raise it with --set ecosystem.max_plants=N")));
  }
  // ---- the scene: the ground cover alone (the trees come on top)
  if (static_cast<double>(n_cover) > r.quadtree.max_instances)
    throw LimitError(prefixed(
        cover_loc(lr, cover),
        "the ground cover alone puts " + std::to_string(n_cover) + " instances into the scene (" +
            breakdown(cover) + "), more than quadtree.max_instances = " +
            count_text(r.quadtree.max_instances) +
            "; lower terrain.width or the ground-cover densities, or raise it with "
            "--set quadtree.max_instances=N"));
}

void check_export_limit(const LoadedRecipe& lr) {
  const Recipe& r = lr.recipe;
  if (r.exporter.format == "3dtiles") return;  // a tileset has no global instance limit
  const std::vector<CoverEstimate> cover = cover_of(r);
  const int64_t n_cover = total_instances(cover);
  if (n_cover > r.exporter.max_instances)
    throw LimitError(prefixed(
        cover_loc(lr, cover),
        "the ground cover alone puts " + std::to_string(n_cover) +
            " instances into export/forest.glb on a terrain of " + format_double(r.terrain.width) +
            " m (" + breakdown(cover) + "), more than export.max_instances = " +
            std::to_string(r.exporter.max_instances) +
            "; lower terrain.width or the ground-cover densities, or raise it with --set "
            "export.max_instances=N (at most 16777216: instance ids are exact in float32 up to 2^24)"));
}

}  // namespace sylva
