#include "pipeline/recipe/species.h"

#include <map>
#include <set>
#include <utility>

#include "pipeline/core/path_names.h"
#include "pipeline/core/text.h"
#include "pipeline/core/yaml.h"

namespace sylva {

namespace {
// Reads the file-level keys of a species file into `s` (params + optional name).
struct SpeciesFileView {
  Species& s;
  template <class V> void visit(V& v) {
    v.field("name", s.name, "species name");
    v.skip("grammar", "the L-system, read by sylva-lsystem");
    s.params.visit(v);
  }
};
namespace fs = std::filesystem;

// Every texture path of `s` as ("bark.albedo", &path).
std::vector<std::pair<std::string, std::string*>> texture_paths(Species& s) {
  std::vector<std::pair<std::string, std::string*>> out;
  for (auto [material, maps] : {std::pair{"bark", &s.params.textures.bark},
                                std::pair{"leaf", &s.params.textures.leaf}})
    for (auto [kind, path] : maps->kinds()) out.emplace_back(std::string(material) + "." + kind, path);
  return out;
}

// Makes the texture paths of `s` that are relative absolute against `base` and records
// where each was written (`locs`: the reader's key path → location, keys under `prefix`).
// Only paths that differ from `before` (the species file's, for a recipe entry) are
// recorded again, so that restating a value keeps its first location.
void resolve_textures(Species& s, const fs::path& base, const params::LocationMap& locs,
                      const std::string& prefix, const char* relative_to,
                      const std::map<std::string, std::string>& before) {
  for (auto& [key, path] : texture_paths(s)) {
    if (path->empty()) {
      s.texture_sources.erase(key);
      continue;
    }
    const std::string written = *path;
    fs::path p = written;
    if (p.is_relative()) {
      std::error_code ec;
      p = fs::absolute(base / p, ec);
    }
    *path = p.lexically_normal().generic_string();
    auto was = before.find(key);
    if (was != before.end() && was->second == *path) continue;  // restated unchanged
    auto at = locs.find(prefix + "textures." + key);
    s.texture_sources[key] =
        TextureSource{at != locs.end() ? at->second : SourceLoc{}, written, relative_to};
  }
}

}  // namespace

void check_species(const Species& s, const std::string& file, const YAML::Node& node,
                   DiagnosticSink& sink) {
  const auto& g = s.params.growth;
  auto loc = [&](const char* key) {
    YAML::Node n = node && node.IsMap() ? node[key] : YAML::Node();
    return n ? yaml_loc(file, n) : yaml_loc(file, node);
  };
  const std::string who = "species '" + s.name + "': ";
  if (g.min_iterations > g.max_iterations)
    sink.error(loc("min_iterations"), who + "min_iterations (" + std::to_string(g.min_iterations) +
                                          ") is greater than max_iterations (" +
                                          std::to_string(g.max_iterations) + ")");
  if (g.min_scale_factor > g.max_scale_factor)
    sink.error(loc("min_scale_factor"), who + "min_scale_factor is greater than max_scale_factor");
  const auto& e = s.params.ecology;
  if (e.min_elevation > e.max_elevation)
    sink.error(loc("min_elevation"), who + "min_elevation (" + format_double(e.min_elevation) +
                                         ") is above max_elevation (" + format_double(e.max_elevation) + ")");
  // ---- geometry (sylva-mesh)
  const auto& geo = s.params.geometry;
  if (geo.sub_models.empty())
    sink.error(loc("sub_models"), who + "'sub_models': at least one sub-model (the leaf) is needed");
  for (size_t i = 0; i < geo.sub_models.size(); ++i) {
    const auto& o = geo.sub_models[i].outline;
    const std::string path = "'sub_models[" + std::to_string(i) + "].outline'";
    SourceLoc at = loc("sub_models");
    if (node && node.IsMap() && node["sub_models"] && node["sub_models"].IsSequence() &&
        i < node["sub_models"].size()) {
      const YAML::Node item = node["sub_models"][i];
      if (item.IsMap() && item["outline"]) at = yaml_loc(file, item["outline"]);
      else at = yaml_loc(file, item);
    }
    if (o.size() % 2 || o.size() < 6) {
      sink.error(at, who + path + ": expected at least 3 x, z pairs");
      continue;
    }
    // Convexity: every turn of the outline has the same sign.
    const size_t n = o.size() / 2;
    int sign = 0;
    bool convex = true;
    for (size_t k = 0; k < n && convex; ++k) {
      const double ax = o[2 * ((k + 1) % n)] - o[2 * k], az = o[2 * ((k + 1) % n) + 1] - o[2 * k + 1];
      const double bx = o[2 * ((k + 2) % n)] - o[2 * ((k + 1) % n)];
      const double bz = o[2 * ((k + 2) % n) + 1] - o[2 * ((k + 1) % n) + 1];
      const double cr = ax * bz - az * bx;
      const int sg = cr > 0 ? 1 : cr < 0 ? -1 : 0;
      if (sg != 0 && sign != 0 && sg != sign) convex = false;
      if (sg != 0) sign = sg;
    }
    if (!convex) sink.error(at, who + path + ": the outline must be convex (it is fan-triangulated)");
    else if (sign == 0) sink.error(at, who + path + ": the outline has no area");
  }
  if (geo.low_lod_edges > geo.edges)
    sink.error(loc("low_lod_edges"), who + "'low_lod_edges' (" + std::to_string(geo.low_lod_edges) +
                                         ") must not exceed 'edges' (" + std::to_string(geo.edges) + ")");
}

Species load_species(const std::filesystem::path& file) {
  YamlFile yf = load_yaml_file(file);
  DiagnosticSink sink;
  Species s;
  s.file = file;
  s.use = file.string();
  s.name = file.stem().string();
  if (!yf.root.IsMap()) {
    sink.error(yaml_loc(yf.name, yf.root), "a species file is a YAML mapping (grammar: and parameters)");
    sink.throw_if_any();
  }
  SpeciesFileView view{s};
  params::LocationMap locs;
  params::Reader r(yf.name, yf.root, sink, "", nullptr, &locs);
  view.visit(r);
  r.finish();
  resolve_textures(s, file.parent_path(), locs, "", "the species file", {});
  if (yf.root["name"] && locs.count("name")) {
    const std::string why = component_problem(s.name);
    if (!why.empty())
      sink.error(locs["name"], "'name': species name '" + s.name + "' " + why +
                                   "; it becomes the folders lsystem/<name>/ and mesh/<name>/");
  }
  if (!yf.root["grammar"])
    sink.error(SourceLoc{yf.name, 1, 1}, "missing 'grammar:' (the species' L-system)");
  check_species(s, yf.name, yf.root, sink);
  sink.throw_if_any();
  return s;
}

std::vector<Species> load_species_list(const std::string& recipe_name, const YAML::Node& list,
                                       const std::filesystem::path& recipe_dir,
                                       DiagnosticSink& sink, params::LocationMap* locations,
                                       const std::string& key) {
  std::vector<Species> out;
  if (!list) return out;
  if (!list.IsSequence()) {
    sink.error(yaml_loc(recipe_name, list), "'" + key + "': expected a list of {use: FILE, ...}");
    return out;
  }
  std::set<std::string> names;
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node& entry = list[i];
    std::string path = key + "[" + std::to_string(i) + "]";
    if (!entry.IsMap() || !entry["use"] || !entry["use"].IsScalar()) {
      sink.error(yaml_loc(recipe_name, entry),
                 "'" + path + "': expected a mapping with 'use: species/<name>.yaml'");
      continue;
    }
    const std::string use = entry["use"].Scalar();
    const SourceLoc use_loc = yaml_loc(recipe_name, entry["use"]);
    std::filesystem::path file = recipe_dir / use;
    Species s;
    try {
      s = load_species(file);
    } catch (const NotRegularFileError& e) {
      // A directory is a mistake in the recipe; a FIFO or device is refused as I/O.
      if (e.directory()) {
        sink.error(use_loc, "'" + path + ".use': '" + use + "' is a directory, not a species file");
        continue;
      }
      const std::string resolved =
          file.string() == use ? "" : " (resolved relative to the recipe: " + file.string() + ")";
      throw IoError(use_loc.str() + ": '" + path + ".use': '" + use + "'" + resolved + " is " + e.kind() +
                    ", not a regular file (inputs are read from regular files only)");
    } catch (const IoError& e) {
      sink.error(use_loc, "'" + path + ".use': cannot read species file '" + use +
                              "' (resolved relative to the recipe: " + file.string() + ")");
      continue;
    } catch (const InputError& e) {
      for (const auto& d : e.diagnostics()) sink.error(d.loc, d.message);
      continue;
    }
    // Overrides: the entry is read over the file's values (absent keys keep them).
    std::map<std::string, std::string> textures_before;
    for (auto& [tkey, p] : texture_paths(s)) textures_before[tkey] = *p;
    params::LocationMap locs;
    params::Reader r(recipe_name, entry, sink, path, nullptr, &locs);
    s.visit(r);
    r.finish();
    if (locations) locations->insert(locs.begin(), locs.end());
    // Texture paths given by the entry are relative to the recipe (the lock file restates
    // the file's, already absolute).
    resolve_textures(s, recipe_dir, locs, path + ".", "the recipe", textures_before);
    s.use = use;
    check_species(s, recipe_name, entry, sink);
    // The name becomes folders of the dataset (lsystem/<name>/, mesh/<name>/). A name the
    // species file gives was checked there; the entry's and a file stem are checked here.
    const bool entry_named = static_cast<bool>(entry["name"]);
    const std::string why = component_problem(s.name);
    if (!why.empty()) {
      if (entry_named && locs.count(path + ".name"))
        sink.error(locs[path + ".name"], "'" + path + ".name': species name '" + s.name + "' " + why +
                                             "; it becomes the folders lsystem/<name>/ and mesh/<name>/");
      else
        sink.error(use_loc, "'" + path + ".use': the species is named after the file, '" + s.name +
                                "', which " + why +
                                "; it becomes the folders lsystem/<name>/ and mesh/<name>/: rename "
                                "the file or give the entry a 'name:'");
      continue;
    }
    if (!names.insert(s.name).second)
      sink.error(yaml_loc(recipe_name, entry), "'" + path + "': species name '" + s.name +
                                                   "' is used twice; give one a different 'name:'");
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace sylva
