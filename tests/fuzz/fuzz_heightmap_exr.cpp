// Fuzzes the heightmap reader (pipeline/terrain/heightfield.h read_heightmap_exr, OpenEXR
// underneath). It reads a file, so each input is written to this process's scratch folder
// first. Any input ends in a Heightfield, an InputError or an IoError; an accepted one must
// answer height queries with finite values. OpenEXR is the system library (not instrumented
// for coverage), so beyond Sylva's own checks this target mutates blindly; its value is in
// the sanitizers and the -rss_limit_mb / -malloc_limit_mb checks (huge data windows).
#include <cmath>
#include <cstdint>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/terrain/heightfield.h"
#include "tests/fuzz/fuzz_support.h"

using sylva::fuzz::finding;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path file = sylva::fuzz::scratch_dir() / "heightmap.exr";
  sylva::fuzz::write_bytes(file, std::string_view(reinterpret_cast<const char*>(data), size));
  try {
    sylva::terrain::Heightfield hf = sylva::terrain::read_heightmap_exr(file);
    const double w = hf.width();
    for (double x : {-w, -0.5 * w, 0.0, 0.3 * w, w})
      for (double z : {-w, 0.0, 0.7 * w})
        if (!std::isfinite(hf.height(x, z))) finding("non-finite height of an accepted heightmap");
  } catch (const sylva::InputError&) {
  } catch (const sylva::IoError&) {
  }
  return 0;
}
