#include "pipeline/recipe/recipe.h"

#include "pipeline/core/yaml.h"
#include "sylva/version.h"

namespace sylva {

static bool valid_name(const std::string& n) {
  if (n.empty() || n.size() > 128) return false;
  for (char c : n)
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
          c == '-' || c == '_' || c == '.'))
      return false;
  return n != "." && n != "..";
}

LoadedRecipe load_recipe(const std::filesystem::path& file, const std::vector<std::string>& sets) {
  YamlFile yf = load_yaml_file(file);
  DiagnosticSink sink;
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
  out.recipe.species = load_species_list(yf.name, root["species"], out.dir, sink);
  Recipe& rc = out.recipe;
  if (!root["sylva_recipe"])
    sink.error(SourceLoc{yf.name, 1, 1},
               "missing the header 'sylva_recipe: 1' (the recipe format version); add it as the first line");
  if (!root["name"])
    sink.error(SourceLoc{yf.name, 1, 1}, "missing 'name' (the dataset name, e.g. name: my-forest)");
  else if (!valid_name(rc.name) && out.locations.count("name"))
    sink.error(out.locations["name"],
               "'name': use letters, digits, '-', '_' or '.' (it becomes a folder name)");
  sink.throw_if_any();
  return out;
}

std::string lock_yaml(Recipe& recipe, const std::filesystem::path& recipe_dir,
                      const std::filesystem::path& lock_dir) {
  Recipe copy = recipe;
  for (auto& s : copy.species) {
    if (lock_dir.empty()) continue;
    std::error_code ec;
    auto abs_file = std::filesystem::absolute(recipe_dir / s.use, ec);
    auto abs_lock = std::filesystem::absolute(lock_dir, ec);
    s.use = std::filesystem::relative(abs_file, abs_lock, ec).generic_string();
  }
  params::YamlWriter w;
  w.raw_line(std::string("# resolved by ") + kGenerator + "; rerunnable as a recipe");
  copy.visit(w);
  return w.str();
}

}  // namespace sylva
