#include "stages/materials/stage.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <set>

#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/text.h"

namespace sylva::materials_stage {

namespace fs = std::filesystem;

namespace {

// The map kinds a `files` entry may name, in MaterialFiles order.
constexpr const char* kMapKinds[] = {"albedo", "normal", "roughness", "translucency", "thickness", "hl2"};

std::vector<std::pair<const char*, const std::string*>> user_maps(const MaterialFiles& f) {
  return {{"albedo", &f.albedo},         {"normal", &f.normal},
          {"roughness", &f.roughness},   {"translucency", &f.translucency},
          {"thickness", &f.thickness},   {"hl2", &f.hl2}};
}

// Location of a key path: its own, else the first recorded key inside it (a list item has
// no location of its own, its fields do), else the nearest enclosing key, else the file.
SourceLoc loc_of(const LoadedRecipe& lr, const std::string& path) {
  const params::LocationMap& locs = lr.locations;
  auto it = locs.find(path);
  if (it != locs.end()) return it->second;
  const SourceLoc* first = nullptr;
  for (auto i = locs.lower_bound(path); i != locs.end() && i->first.rfind(path, 0) == 0; ++i) {
    const char next = i->first.size() > path.size() ? i->first[path.size()] : '\0';
    if (next != '.' && next != '[') continue;
    const SourceLoc& l = i->second;
    if (!first || l.line < first->line || (l.line == first->line && l.column < first->column))
      first = &l;
  }
  if (first) return *first;
  std::string p = path;
  while (true) {
    const size_t cut = p.find_last_of(".[");
    if (cut == std::string::npos) break;
    p = p.substr(0, cut);
    it = locs.find(p);
    if (it != locs.end()) return it->second;
  }
  return SourceLoc{lr.file.generic_string()};
}

fs::path resolve(const fs::path& recipe_dir, const std::string& file) {
  fs::path p = file;
  return p.is_relative() && !recipe_dir.empty() ? recipe_dir / p : p;
}

// True for a file name the library writes for a map: <material>_<map>.<ext>.
bool looks_like_map(const std::string& name) {
  const size_t dot = name.rfind('.');
  const std::string stem = name.substr(0, dot);
  for (const char* kind : kMapKinds) {
    const std::string suffix = std::string("_") + kind;
    if (stem.size() > suffix.size() && stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) == 0)
      return true;
  }
  return false;
}

// Removes maps of an earlier run that the new set does not name (a species removed, a user
// file with another extension), so that the folder holds exactly the set.
void remove_stale_maps(const fs::path& out, const materials::MaterialSet& set) {
  std::set<std::string> keep = {materials::kMaterialSetFile};
  for (const auto& m : set.materials)
    for (const auto& [kind, file] : m.maps) keep.insert(file);
  std::error_code ec;
  std::vector<fs::path> doomed;
  for (auto it = fs::directory_iterator(out, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (it->is_regular_file(ec) && !keep.count(name) && looks_like_map(name) &&
        name.find(".tmp-") == std::string::npos)
      doomed.push_back(it->path());
  }
  for (const auto& p : doomed) fs::remove(p, ec);
}

}  // namespace

MaterialParams effective_params(const LoadedRecipe& lr) {
  const Recipe& r = lr.recipe;
  MaterialParams p = r.materials;
  DiagnosticSink sink;
  std::vector<std::string> species;
  for (const auto& s : r.species) species.push_back(s.name);

  // ---- the section's species entries
  std::set<std::string> listed;
  for (size_t i = 0; i < p.species.size(); ++i) {
    const std::string key = "materials.species[" + std::to_string(i) + "]";
    const std::string& name = p.species[i].name;
    if (name.empty()) {
      sink.error(loc_of(lr, key), "'" + key + "': a species entry needs a 'name' (one of: " +
                                      join(species, ", ") + ")");
    } else if (!listed.insert(name).second) {
      sink.error(loc_of(lr, key + ".name"), "'" + key + ".name': species '" + name + "' is listed twice");
    } else if (std::find(species.begin(), species.end(), name) == species.end()) {
      sink.error(loc_of(lr, key + ".name"),
                 "'" + key + ".name': '" + name + "' is not a species of this recipe" +
                     did_you_mean(name, species) +
                     (species.empty() ? std::string("; the recipe has no species")
                                      : "; species: " + join(species, ", ")));
    }
  }
  // ---- defaults for the recipe species the section does not mention
  for (const auto& s : r.species)
    if (!listed.count(s.name)) {
      MaterialSpeciesParams e;
      e.name = s.name;  // bark style, leaf shape and colour chosen by name (material_set.h)
      p.species.push_back(e);
    }

  // ---- user files: known materials, once each, existing files
  const std::vector<std::string> names = materials::material_names(p);
  std::set<std::string> named;
  for (size_t i = 0; i < p.files.size(); ++i) {
    const MaterialFiles& f = p.files[i];
    const std::string key = "materials.files[" + std::to_string(i) + "]";
    if (!std::binary_search(names.begin(), names.end(), f.name)) {
      sink.error(loc_of(lr, key + ".name"),
                 "'" + key + ".name': unknown material '" + f.name + "'" + did_you_mean(f.name, names) +
                     "; materials: " + join(names, ", "));
      continue;
    }
    if (!named.insert(f.name).second) {
      sink.error(loc_of(lr, key + ".name"), "'" + key + ".name': material '" + f.name + "' is listed twice");
      continue;
    }
    for (const auto& [kind, file] : user_maps(f)) {
      if (file->empty()) continue;
      const fs::path src = resolve(lr.dir, *file);
      std::error_code ec;
      if (!fs::is_regular_file(src, ec))
        sink.error(loc_of(lr, key + "." + kind),
                   "'" + key + "." + kind + "': cannot read '" + *file +
                       "' (resolved relative to the recipe: " + src.lexically_normal().generic_string() + ")");
    }
  }
  sink.throw_if_any();
  return p;
}

materials::MaterialSet run(const MaterialsOptions& o) {
  if (o.recipe.empty()) throw InputError(SourceLoc{"command line"}, "--recipe FILE is required");
  if (o.out.empty()) throw InputError(SourceLoc{"command line"}, "-o/--out FOLDER is required");
  const auto t0 = std::chrono::steady_clock::now();
  const LoadedRecipe lr = load_recipe(o.recipe, o.sets);
  const MaterialParams p = effective_params(lr);
  const uint64_t seed = o.seed ? *o.seed : lr.recipe.seed;
  materials::MaterialSet set;
  try {
    set = materials::generate_material_set(p, seed, o.out, lr.dir);
  } catch (const InputError& e) {
    // The library's own checks carry no location (effective_params ran the same checks
    // first, so this is a case it does not know): point at the section.
    std::vector<Diagnostic> ds = e.diagnostics();
    for (auto& d : ds)
      if (d.loc.file.empty()) d.loc = loc_of(lr, "materials");
    throw InputError(ds);
  }
  remove_stale_maps(o.out, set);
  // A user map the material does not have (a translucency map for bark) is not used.
  for (size_t i = 0; i < p.files.size(); ++i) {
    const materials::MaterialEntry* m = set.find(p.files[i].name);
    if (!m) continue;
    for (const auto& [kind, file] : user_maps(p.files[i]))
      if (!file->empty() &&
          std::find(m->user_maps.begin(), m->user_maps.end(), kind) == m->user_maps.end())
        log::warn(loc_of(lr, "materials.files[" + std::to_string(i) + "]." + kind).str(),
                  ": material '", m->name, "' (", m->kind, ") has no ", kind, " map; '", *file,
                  "' is not used");
  }
  size_t maps = 0;
  for (const auto& m : set.materials) maps += m.maps.size();
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                      std::chrono::steady_clock::now() - t0).count();
  log::info("wrote ", (o.out / materials::kMaterialSetFile).generic_string(), ": ",
            set.materials.size(), " materials, ", maps, " maps in ", ms, " ms");
  return set;
}

}  // namespace sylva::materials_stage
