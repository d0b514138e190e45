#include "stages/materials/stage.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <map>
#include <set>

#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/text.h"
#include "pipeline/dataset/resolve.h"

namespace sylva::materials_stage {

namespace fs = std::filesystem;

namespace {

// The map kinds a `files` entry may name, in MaterialFiles order.
constexpr const char* kMapKinds[] = {"albedo", "normal", "roughness", "translucency", "thickness", "hl2"};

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

namespace {

// Where a user map of the effective table was named: for messages about it.
struct MapOrigin {
  SourceLoc loc;
  std::string key;  // "materials.files[0].albedo", "textures.bark.albedo", ...
};
using MapOrigins = std::map<std::string, MapOrigin>;  // "<material>.<kind>" → origin

// A user file the stage can copy: a regular file that opens for reading.
bool readable(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec) && std::ifstream(p, std::ios::binary).good();
}

// Merges the `textures:` of every recipe species into `p.files` as its bark_<name> and
// leaf_<name> entries. Precedence: a map the recipe's `materials.files` names for the same
// material wins (the species file's is reported as unused); the species' other maps are
// added to that entry. Unreadable files are errors at the species file's key.
void add_species_textures(const LoadedRecipe& lr, MaterialParams& p, DiagnosticSink& sink,
                          MapOrigins* origins) {
  const auto& all = lr.recipe.species;
  for (size_t si = 0; si < all.size(); ++si) {
    const Species& s = all[si];
    for (auto [material, maps] : {std::pair{"bark", &s.params.textures.bark},
                                  std::pair{"leaf", &s.params.textures.leaf}}) {
      if (maps->empty()) continue;
      const std::string name = std::string(material) + "_" + s.name;
      auto entry = std::find_if(p.files.begin(), p.files.end(),
                                [&](const MaterialFiles& f) { return f.name == name; });
      if (entry == p.files.end()) {
        MaterialFiles f;
        f.name = name;
        p.files.push_back(f);
        entry = p.files.end() - 1;
      }
      const size_t recipe_index = static_cast<size_t>(entry - p.files.begin());
      std::vector<std::pair<const char*, std::string*>> target = entry->kinds();
      for (size_t k = 0; k < target.size(); ++k) {
        const std::string& file = *maps->kinds()[k].second;
        if (file.empty()) continue;
        const char* kind = target[k].first;
        const std::string sub = std::string(material) + "." + kind;
        const auto src_it = s.texture_sources.find(sub);
        const TextureSource src = src_it != s.texture_sources.end()
                                      ? src_it->second
                                      : TextureSource{SourceLoc{s.file.generic_string()}, file,
                                                      "the species file"};
        const std::string key = (src.relative_to == "the recipe"
                                     ? "species[" + std::to_string(si) + "].textures."
                                     : std::string("textures.")) + sub;
        if (!target[k].second->empty()) {
          const std::string recipe_key =
              "materials.files[" + std::to_string(recipe_index) + "]." + kind;
          log::warn(src.loc.str(), ": '", key, "' (", src.text, ") is not used: '", recipe_key,
                    "' at ", loc_of(lr, recipe_key).str(), " names the ", kind, " map of '",
                    name, "' (the recipe wins)");
          continue;
        }
        if (!readable(file)) {
          sink.error(src.loc, "'" + key + "': cannot read '" + src.text + "' (resolved relative to " +
                                  src.relative_to + ": " + file + ")");
          continue;
        }
        *target[k].second = file;  // absolute (load_species)
        if (origins) (*origins)[name + "." + kind] = MapOrigin{src.loc, key};
      }
    }
  }
}

// effective_params(), recording where each user map was named when `origins` is given.
MaterialParams effective(const LoadedRecipe& lr, MapOrigins* origins) {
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
    for (const auto& [kind, file] : f.kinds()) {
      if (file->empty()) continue;
      const fs::path src = dataset::resolve_input(lr.dir, *file, dataset::InputKind::kTexture);
      if (origins) (*origins)[f.name + "." + kind] = MapOrigin{loc_of(lr, key + "." + kind), key + "." + kind};
      if (!readable(src))
        sink.error(loc_of(lr, key + "." + kind),
                   "'" + key + "." + kind + "': cannot read '" + *file +
                       "' (resolved relative to the recipe: " + src.lexically_normal().generic_string() + ")");
    }
  }
  add_species_textures(lr, p, sink, origins);
  sink.throw_if_any();
  return p;
}

}  // namespace

MaterialParams effective_params(const LoadedRecipe& lr) { return effective(lr, nullptr); }

materials::MaterialSet run(const MaterialsOptions& o) {
  if (o.recipe.empty()) throw InputError(SourceLoc{"command line"}, "--recipe FILE is required");
  if (o.out.empty()) throw InputError(SourceLoc{"command line"}, "-o/--out FOLDER is required");
  const auto t0 = std::chrono::steady_clock::now();
  const LoadedRecipe lr = load_recipe(o.recipe, o.sets);
  MapOrigins origins;
  const MaterialParams p = effective(lr, &origins);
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
  for (const MaterialFiles& f : p.files) {
    const materials::MaterialEntry* m = set.find(f.name);
    if (!m) continue;
    for (const auto& [kind, file] : f.kinds()) {
      if (file->empty() ||
          std::find(m->user_maps.begin(), m->user_maps.end(), kind) != m->user_maps.end())
        continue;
      auto at = origins.find(f.name + "." + kind);
      const MapOrigin origin = at != origins.end() ? at->second : MapOrigin{loc_of(lr, "materials"), "materials"};
      log::warn(origin.loc.str(), ": '", origin.key, "': material '", m->name, "' (", m->kind, ") has no ",
                kind, " map; '", *file, "' is not used");
    }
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
