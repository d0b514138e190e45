#include "pipeline/recipe/recipe.h"

#include <algorithm>

#include "pipeline/core/yaml.h"
#include "pipeline/recipe/validate.h"
#include "sylva/version.h"

namespace sylva {

namespace {

namespace fs = std::filesystem;

// Merges mapping `src` into mapping `dst` in place (keeps every node's source mark).
void merge_into(YAML::Node dst, const YAML::Node& src) {
  for (auto it = src.begin(); it != src.end(); ++it) {
    std::string key = it->first.Scalar();
    YAML::Node d = dst[key];
    if (d && d.IsMap() && it->second.IsMap()) merge_into(d, it->second);
    else dst[key] = it->second;
  }
}

std::string shown_path(const fs::path& p) { return p.lexically_normal().generic_string(); }

// The include entries of `root` as (path, node) pairs; malformed entries go to `sink`.
std::vector<std::pair<std::string, YAML::Node>> include_entries(const std::string& name,
                                                                const YAML::Node& root,
                                                                DiagnosticSink& sink) {
  std::vector<std::pair<std::string, YAML::Node>> out;
  YAML::Node inc = root["include"];
  if (!inc) return out;
  if (inc.IsScalar()) {
    out.emplace_back(inc.Scalar(), inc);
  } else if (inc.IsSequence()) {
    for (size_t i = 0; i < inc.size(); ++i) {
      if (inc[i].IsScalar()) out.emplace_back(inc[i].Scalar(), inc[i]);
      else sink.error(yaml_loc(name, inc[i]), "'include[" + std::to_string(i) + "]': expected a file name");
    }
  } else {
    sink.error(yaml_loc(name, inc), "'include': expected a file name or a list of file names");
  }
  return out;
}

// One file of a recipe with includes, in merge order (a later file wins): where each key
// it gives was written, so that the merged recipe's locations name the file a value came
// from (the merged YAML nodes keep their marks but not their file).
struct Layer {
  std::string name;
  params::LocationMap locations;
  bool species = false, twig_species = false;  // gives these lists (a later file replaces them)
};

Layer probe_layer(const std::string& name, const YAML::Node& root, DiagnosticSink& sink) {
  Layer l;
  l.name = name;
  Recipe probe;
  params::Reader r(name, root, sink, "", nullptr, &l.locations);
  probe.visit(r);
  r.finish();
  l.species = static_cast<bool>(root["species"]);
  l.twig_species = static_cast<bool>(root["twig_species"]);
  return l;
}

// Loads `file` with its includes merged beneath it. `chain` holds the files being loaded
// (for cycle detection); `top_dir` is the directory of the recipe given by the user. Each
// included file is appended to `layers` after the files it includes.
YAML::Node load_merged(const fs::path& file, const std::string& name, YAML::Node root,
                       std::vector<fs::path>& chain, const fs::path& top_dir, bool is_top,
                       std::vector<Layer>& layers, DiagnosticSink& sink) {
  fs::path dir = file.parent_path();
  YAML::Node merged;
  bool have_merged = false;  // (a default YAML::Node tests as defined)
  for (const auto& [inc, node] : include_entries(name, root, sink)) {
    fs::path p = dir / inc;
    std::error_code ec;
    fs::path canon = fs::weakly_canonical(p, ec);
    auto cyc = std::find(chain.begin(), chain.end(), canon);
    if (cyc != chain.end()) {
      std::string listing;
      for (auto it = cyc; it != chain.end(); ++it) listing += shown_path(fs::relative(*it, ec)) + " -> ";
      sink.error(yaml_loc(name, node), "include cycle: " + listing + shown_path(fs::relative(canon, ec)));
      continue;
    }
    YamlFile inc_file;
    try {
      inc_file = load_yaml_file(p);
    } catch (const NotRegularFileError& e) {
      const std::string resolved = shown_path(p) == fs::path(inc).lexically_normal().generic_string()
                                       ? ""
                                       : " (resolved relative to the including file: " + shown_path(p) + ")";
      const std::string what = "'include': '" + inc + "'" + resolved + " is " + e.kind();
      // A directory is a mistake in the recipe; a FIFO or device is refused as I/O.
      if (e.directory()) {
        sink.error(yaml_loc(name, node), what + ", not a recipe file");
        continue;
      }
      throw IoError(yaml_loc(name, node).str() + ": " + what +
                    ", not a regular file (inputs are read from regular files only)");
    } catch (const IoError&) {
      sink.error(yaml_loc(name, node), "cannot read included recipe '" + inc +
                                           "' (resolved relative to the including file: " +
                                           shown_path(p) + ")");
      continue;
    } catch (const InputError& e) {
      for (const auto& d : e.diagnostics()) sink.error(d.loc, d.message);
      continue;
    }
    if (!inc_file.root.IsMap()) {
      sink.error(yaml_loc(inc_file.name, inc_file.root), "an included recipe is a YAML mapping");
      continue;
    }
    chain.push_back(canon);
    YAML::Node sub = load_merged(p, inc_file.name, inc_file.root, chain, top_dir, false, layers, sink);
    chain.pop_back();
    if (!have_merged) merged.reset(sub), have_merged = true;
    else merge_into(merged, sub);
  }
  root.remove("include");
  if (!is_top) {
    // Checked on its own, so that errors name this file.
    layers.push_back(probe_layer(name, root, sink));
    load_species_list(name, root["species"], dir, sink);
    load_species_list(name, root["twig_species"], dir, sink, nullptr, "twig_species");
    // Every path of an included file is relative to it; rewrite each relative to the top
    // recipe, so that every path of the merged recipe is: species files, their entries'
    // texture overrides (textures.<bark|leaf>.<map>) and user texture files
    // (materials.files[i].<map>).
    auto to_top = [&](YAML::Node v) {
      if (!v || !v.IsScalar() || v.Scalar().empty() || fs::path(v.Scalar()).is_absolute()) return;
      std::error_code ec;
      fs::path abs = fs::absolute(dir / v.Scalar(), ec);
      v = fs::relative(abs, fs::absolute(top_dir.empty() ? "." : top_dir, ec), ec).generic_string();
    };
    for (const char* key : {"species", "twig_species"}) {
      YAML::Node list = root[key];
      if (!list || !list.IsSequence()) continue;
      for (size_t i = 0; i < list.size(); ++i) {
        YAML::Node e = list[i];
        if (!e.IsMap()) continue;
        to_top(e["use"]);
        YAML::Node tex = e["textures"];
        if (!tex || !tex.IsMap()) continue;
        for (const char* material : {"bark", "leaf"}) {
          YAML::Node maps = tex[material];
          if (maps && maps.IsMap())
            for (auto it = maps.begin(); it != maps.end(); ++it) to_top(it->second);
        }
      }
    }
    const YAML::Node mats = root["materials"];
    if (mats && mats.IsMap() && mats["files"] && mats["files"].IsSequence()) {
      YAML::Node files = mats["files"];
      for (size_t i = 0; i < files.size(); ++i)
        if (files[i].IsMap())
          for (const char* map : {"albedo", "normal", "roughness", "translucency", "thickness", "hl2"})
            to_top(files[i][map]);
    }
  }
  if (!have_merged) return root;
  merge_into(merged, root);
  return merged;
}

}  // namespace

LoadedRecipe load_recipe(const std::filesystem::path& file, const std::vector<std::string>& sets) {
  YamlFile yf = load_yaml_file(file);
  DiagnosticSink sink;
  std::vector<Layer> layers;  // with includes: every file, the top recipe last
  if (yf.root.IsMap() && yf.root["include"]) {
    std::error_code ec;
    std::vector<fs::path> chain = {fs::weakly_canonical(file, ec)};
    DiagnosticSink again;  // the top file's problems are reported by its reading below
    Layer top = probe_layer(yf.name, yf.root, again);
    YAML::Node merged =
        load_merged(file, yf.name, yf.root, chain, file.parent_path(), true, layers, sink);
    sink.throw_if_any();
    layers.push_back(std::move(top));
    yf.root.reset(merged);  // rebind (operator= would assign into the node)
  }
  // The file that gave a list (the last one that has it).
  auto list_file = [&](bool Layer::*has) {
    for (auto it = layers.rbegin(); it != layers.rend(); ++it)
      if ((*it).*has) return it->name;
    return yf.name;
  };
  const std::string species_file = list_file(&Layer::species);
  const std::string twig_file = list_file(&Layer::twig_species);
  params::Overrides overrides;
  YAML::Node root = params::apply_overrides(yf.root, sets, overrides, sink);
  LoadedRecipe out;
  out.file = file;
  out.dir = file.parent_path();
  if (!root.IsMap()) {
    sink.error(yaml_loc(yf.name, yf.root), "a recipe is a YAML mapping starting with 'sylva_recipe: 1'");
    sink.throw_if_any();
  }
  params::Reader r(yf.name, root, sink, "", &overrides, &out.locations);
  out.recipe.visit(r);
  r.finish();
  // A value merged from an included file is where that file wrote it.
  for (auto& [key, loc] : out.locations) {
    if (overrides.find(key)) continue;
    for (auto it = layers.rbegin(); it != layers.rend(); ++it)
      if (auto at = it->locations.find(key); at != it->locations.end()) {
        loc = at->second;
        break;
      }
  }
  out.recipe.species = load_species_list(species_file, root["species"], out.dir, sink, &out.locations);
  out.recipe.twig_species =
      load_species_list(twig_file, root["twig_species"], out.dir, sink, &out.locations, "twig_species");
  // Twig ground cover is drawn with the one shared 'twig' material, so per-species maps
  // would be silently ignored: say where they are and where they belong instead.
  for (const auto& t : out.recipe.twig_species)
    for (auto [material, maps] : {std::pair{"bark", &t.params.textures.bark},
                                  std::pair{"leaf", &t.params.textures.leaf}})
      for (auto [kind, map_file] : maps->kinds()) {
        auto src = t.texture_sources.find(std::string(material) + "." + kind);
        if (map_file->empty() || src == t.texture_sources.end()) continue;
        std::error_code ec;  // the suggestion is relative to the recipe, where it goes
        fs::path dir = fs::absolute(out.dir.empty() ? fs::path(".") : out.dir, ec).lexically_normal();
        if (!dir.has_filename()) dir = dir.parent_path();  // "/a/b/" from "/a/b/."
        std::string rel = fs::path(*map_file).lexically_relative(dir).generic_string();
        sink.error(src->second.loc,
                   "twig species '" + t.name + "': 'textures." + src->first +
                       "' is not used: twig ground cover shares the 'twig' material; give the "
                       "map in the recipe as materials: {files: [{name: twig, " + kind + ": " +
                       (rel.empty() ? *map_file : rel) + "}]} and remove it here");
      }
  for (const auto& t : out.recipe.twig_species)
    for (const auto& s : out.recipe.species)
      if (t.name == s.name)
        sink.error(yaml_loc(twig_file, root["twig_species"]),
                   "'twig_species': name '" + t.name + "' is also a tree species; give one a different 'name:'");
  if (!root["sylva_recipe"])
    sink.error(SourceLoc{yf.name, 1, 1},
               "missing the header 'sylva_recipe: 1' (the recipe format version); add it as the first line");
  if (!root["name"])
    sink.error(SourceLoc{yf.name, 1, 1}, "missing 'name' (the dataset name, e.g. name: my-forest)");
  check_recipe(out, sink);
  sink.throw_if_any();
  check_recipe_limits(out);
  return out;
}

LoadedRecipe default_recipe(const std::string& name, const std::vector<std::string>& sets) {
  YamlFile yf = parse_yaml_text("sylva_recipe: 1\nname: " + params::Traits<std::string>::text(name) + "\n",
                                "(defaults)");
  DiagnosticSink sink;
  params::Overrides overrides;
  YAML::Node root = params::apply_overrides(yf.root, sets, overrides, sink);
  LoadedRecipe out;
  params::Reader r(yf.name, root, sink, "", &overrides, &out.locations);
  out.recipe.visit(r);
  r.finish();
  if (root["species"] || root["twig_species"])
    sink.error(SourceLoc{yf.name}, "species need a recipe file (their 'use:' paths are relative to it)");
  check_recipe(out, sink);
  sink.throw_if_any();
  check_recipe_limits(out);
  return out;
}

SourceLoc LoadedRecipe::locate(const std::string& key) const {
  auto it = locations.find(key);
  if (it != locations.end()) return it->second;
  // The first recorded key inside it (a list item's fields).
  const SourceLoc* first = nullptr;
  for (auto i = locations.lower_bound(key); i != locations.end() && i->first.rfind(key, 0) == 0; ++i) {
    const char next = i->first.size() > key.size() ? i->first[key.size()] : '\0';
    if (next != '.' && next != '[') continue;
    const SourceLoc& l = i->second;
    if (!first || (l.known() && (!first->known() || l.line < first->line ||
                                 (l.line == first->line && l.column < first->column))))
      first = &l;
  }
  if (first) return *first;
  // The nearest enclosing key.
  std::string p = key;
  while (true) {
    const size_t cut = p.find_last_of(".[");
    if (cut == std::string::npos) break;
    p = p.substr(0, cut);
    it = locations.find(p);
    if (it != locations.end()) return it->second;
  }
  return SourceLoc{file.string()};
}

std::string lock_yaml(Recipe& recipe, const std::filesystem::path& recipe_dir,
                      const std::filesystem::path& lock_dir) {
  Recipe copy = recipe;
  std::vector<Species*> all;
  for (auto& s : copy.species) all.push_back(&s);
  for (auto& s : copy.twig_species) all.push_back(&s);
  // Every recipe-relative path is rewritten relative to the lock file's folder, so the
  // lock reads the same files from where it lives (and no absolute path is written).
  auto rebase = [&](std::string& path) {
    if (lock_dir.empty() || path.empty() || std::filesystem::path(path).is_absolute()) return;
    std::error_code ec;
    auto abs_file = std::filesystem::absolute(recipe_dir / path, ec);
    auto abs_lock = std::filesystem::absolute(lock_dir, ec);
    auto rel = std::filesystem::relative(abs_file, abs_lock, ec);
    if (!ec && !rel.empty()) path = rel.generic_string();
  };
  for (Species* sp : all) rebase(sp->use);
  // Species-file textures were made absolute when the species was read (they are relative
  // to their species file); written relative to the lock, a dataset moved together with its
  // sources still finds them.
  for (Species* sp : all)
    for (auto* maps : {&sp->params.textures.bark, &sp->params.textures.leaf})
      for (auto [kind, path] : maps->kinds()) {
        if (lock_dir.empty() || path->empty() || !std::filesystem::path(*path).is_absolute()) continue;
        std::error_code ec;
        auto rel = std::filesystem::relative(*path, std::filesystem::absolute(lock_dir, ec), ec);
        if (!ec && !rel.empty()) *path = rel.generic_string();
      }
  for (auto& m : copy.terrain.ground_cover.models) rebase(m.path);
  rebase(copy.render.camera.file);
  for (auto& f : copy.materials.files)
    for (std::string* path : {&f.albedo, &f.normal, &f.roughness, &f.translucency, &f.thickness, &f.hl2})
      rebase(*path);
  // The HDRI may also be found in the source tree's recipes/ (the renderer's fallback):
  // rebase it only when it exists beside the recipe.
  if (!copy.render.hdri.empty() && std::filesystem::exists(recipe_dir / copy.render.hdri))
    rebase(copy.render.hdri);
  params::YamlWriter w;
  w.raw_line(std::string("# resolved by ") + kGenerator + "; rerunnable as a recipe");
  copy.visit(w);
  return w.str();
}

}  // namespace sylva
