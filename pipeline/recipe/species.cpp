#include "pipeline/recipe/species.h"

#include <map>
#include <set>
#include <utility>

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
  if (g.min_iterations > g.max_iterations)
    sink.error(loc("min_iterations"), "species '" + s.name + "': min_iterations (" +
                                          std::to_string(g.min_iterations) +
                                          ") is greater than max_iterations (" +
                                          std::to_string(g.max_iterations) + ")");
  if (g.min_scale_factor > g.max_scale_factor)
    sink.error(loc("min_scale_factor"), "species '" + s.name +
                                            "': min_scale_factor is greater than max_scale_factor");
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
  if (!yf.root["grammar"])
    sink.error(SourceLoc{yf.name, 1, 1}, "missing 'grammar:' (the species' L-system)");
  check_species(s, yf.name, yf.root, sink);
  sink.throw_if_any();
  return s;
}

std::vector<Species> load_species_list(const std::string& recipe_name, const YAML::Node& list,
                                       const std::filesystem::path& recipe_dir,
                                       DiagnosticSink& sink) {
  std::vector<Species> out;
  if (!list) return out;
  if (!list.IsSequence()) {
    sink.error(yaml_loc(recipe_name, list), "'species': expected a list of {use: FILE, ...}");
    return out;
  }
  std::set<std::string> names;
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node& entry = list[i];
    std::string path = "species[" + std::to_string(i) + "]";
    if (!entry.IsMap() || !entry["use"] || !entry["use"].IsScalar()) {
      sink.error(yaml_loc(recipe_name, entry),
                 "'" + path + "': expected a mapping with 'use: species/<name>.yaml'");
      continue;
    }
    std::filesystem::path file = recipe_dir / entry["use"].Scalar();
    Species s;
    try {
      s = load_species(file);
    } catch (const IoError& e) {
      sink.error(yaml_loc(recipe_name, entry["use"]),
                 "'" + path + ".use': cannot read species file '" + entry["use"].Scalar() +
                     "' (resolved relative to the recipe: " + file.string() + ")");
      continue;
    } catch (const InputError& e) {
      for (const auto& d : e.diagnostics()) sink.error(d.loc, d.message);
      continue;
    }
    // Overrides: the entry is read over the file's values (absent keys keep them).
    std::map<std::string, std::string> textures_before;
    for (auto& [key, p] : texture_paths(s)) textures_before[key] = *p;
    params::LocationMap locs;
    params::Reader r(recipe_name, entry, sink, path, nullptr, &locs);
    s.visit(r);
    r.finish();
    // Texture paths given by the entry are relative to the recipe (the lock file restates
    // the file's, already absolute).
    resolve_textures(s, recipe_dir, locs, path + ".", "the recipe", textures_before);
    s.use = entry["use"].Scalar();
    check_species(s, recipe_name, entry, sink);
    if (!names.insert(s.name).second)
      sink.error(yaml_loc(recipe_name, entry), "'" + path + "': species name '" + s.name +
                                                   "' is used twice; give one a different 'name:'");
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace sylva
