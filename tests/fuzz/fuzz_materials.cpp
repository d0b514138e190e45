// Fuzzes the material-set reader (pipeline/materials/material_set.h, materials.json). It
// reads a file, so each input is written to this process's scratch folder first. Any input
// ends in a MaterialSet, an InputError (malformed, wrong version) or an IoError.
#include <cstdint>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/materials/material_set.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path file = sylva::fuzz::scratch_dir() / "materials.json";
  sylva::fuzz::write_bytes(file, std::string_view(reinterpret_cast<const char*>(data), size));
  try {
    sylva::materials::MaterialSet set = sylva::materials::read_material_set(file);
    for (const auto& m : set.materials) (void)set.find(m.name);
  } catch (const sylva::InputError&) {
  } catch (const sylva::IoError&) {
  }
  return 0;
}
