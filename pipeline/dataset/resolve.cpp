#include "pipeline/dataset/resolve.h"

#include "pipeline/core/hash.h"

#ifndef SYLVA_RECIPES_DIR
#define SYLVA_RECIPES_DIR ""
#endif

namespace sylva::dataset {

fs::path resolve_input(const fs::path& base_dir, std::string_view path, InputKind kind) {
  fs::path p(path);
  if (p.empty() || p.is_absolute()) return p;
  fs::path beside = base_dir.empty() ? p : base_dir / p;
  if (kind == InputKind::kSky) {
    std::error_code ec;
    if (!fs::exists(beside, ec) && std::string_view(SYLVA_RECIPES_DIR).size() > 0) {
      fs::path shipped = fs::path(SYLVA_RECIPES_DIR) / p;
      if (fs::exists(shipped, ec)) return shipped;
    }
  }
  return beside;
}

fs::path sky_file(const LoadedRecipe& r) {
  return resolve_input(r.dir, r.recipe.render.hdri, InputKind::kSky);
}

fs::path camera_file(const LoadedRecipe& r) {
  if (r.recipe.render.camera.file.empty()) return {};
  return resolve_input(r.dir, r.recipe.render.camera.file, InputKind::kCameraPath);
}

namespace {
// "content:<hash>" of a regular file, else the path as written (a missing file is an error
// for whoever reads it; the hash stays defined).
std::string by_content(const fs::path& file, const std::string& written) {
  std::error_code ec;
  if (written.empty() || !fs::is_regular_file(file, ec)) return written;
  try {
    return "content:" + hash_file(file).hex();
  } catch (const IoError&) {
    return written;
  }
}
}  // namespace

std::string recipe_hash(const LoadedRecipe& lr) {
  Recipe copy = lr.recipe;
  for (auto* list : {&copy.species, &copy.twig_species})
    for (Species& s : *list) {
      s.use = by_content(s.file, s.use);
      for (auto* maps : {&s.params.textures.bark, &s.params.textures.leaf})
        for (auto [kind, path] : maps->kinds())
          *path = by_content(resolve_input(lr.dir, *path, InputKind::kTexture), *path);
    }
  for (auto& m : copy.terrain.ground_cover.models)
    m.path = by_content(resolve_input(lr.dir, m.path, InputKind::kModel), m.path);
  copy.render.camera.file = by_content(camera_file(lr), copy.render.camera.file);
  copy.render.hdri = by_content(sky_file(lr), copy.render.hdri);
  for (auto& f : copy.materials.files)
    for (auto [kind, path] : f.kinds())
      *path = by_content(resolve_input(lr.dir, *path, InputKind::kTexture), *path);
  // The dataset name is where the dataset goes, not what it holds.
  copy.name.clear();
  return hash_text(lock_yaml(copy)).hex();
}

}  // namespace sylva::dataset
