// Fuzzes recipe loading (pipeline/recipe/recipe.h load_recipe) with its includes and species
// files. load_recipe reads files, so each input is written as `recipe.yaml` into this
// process's scratch folder beside two fixed files it may name: `base.yaml` (a recipe to
// `include:`) and `species/tree.yaml` (a species file to `use:`); the seed corpus names
// both. Any input ends in a recipe or a typed user-facing error. An accepted recipe's lock
// file (lock_yaml) must load again as a recipe and lock to the same text: the lock file is
// documented as rerunnable.
#include <cstdint>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/recipe/recipe.h"
#include "tests/fuzz/fuzz_support.h"

namespace fs = std::filesystem;
using sylva::fuzz::finding;

namespace {

constexpr std::string_view kBase = R"(# included by the fuzzed recipe
terrain:
  width: 20
  depth: 1
  tiles: {leaf_vertices: 5}
ecosystem:
  steps: 4
species:
  - use: species/tree.yaml
    density: 1.0
)";

constexpr std::string_view kSpecies = R"(density: 0.5
max_age: 50
min_iterations: 1
max_iterations: 2
variants: 1
scale: 0.01
sub_models:
  - name: leaf
    material: leaf
    length: 0.7
    width: 0.7
    outline: [0, -0.5, 1, -0.5, 1, 0.5, 0, 0.5]
grammar:
  constants:
    r: {range: [0.5, 0.6], per: model}
  axiom: "!(r) F(10) A"
  rules:
    - "A -> [&(30) F(5) L] /(137) A"
)";

const fs::path& dir() {
  static const fs::path d = [] {
    fs::path p = sylva::fuzz::scratch_dir() / "recipe";
    sylva::fuzz::write_bytes(p / "base.yaml", kBase);
    sylva::fuzz::write_bytes(p / "species" / "tree.yaml", kSpecies);
    return p;
  }();
  return d;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const fs::path file = dir() / "recipe.yaml";
  sylva::fuzz::write_bytes(file, std::string_view(reinterpret_cast<const char*>(data), size));
  sylva::LoadedRecipe loaded;
  try {
    loaded = sylva::load_recipe(file);
  } catch (const sylva::InputError&) {
    return 0;
  } catch (const sylva::IoError&) {
    return 0;
  } catch (const sylva::LimitError&) {
    return 0;
  }
  try {
    const std::string lock = sylva::lock_yaml(loaded.recipe, loaded.dir, dir());
    sylva::fuzz::write_bytes(dir() / "lock.yaml", lock);
    sylva::LoadedRecipe again = sylva::load_recipe(dir() / "lock.yaml");
    if (sylva::lock_yaml(again.recipe, again.dir, dir()) != lock)
      finding("the lock file of an accepted recipe locks to different text");
  } catch (const sylva::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    finding("the lock file of an accepted recipe does not load as a recipe");
  }
  return 0;
}
