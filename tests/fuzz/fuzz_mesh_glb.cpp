// Fuzzes the lossless mesh reader (pipeline/formats/mesh_glb.h, glTF binary through
// tinygltf). An accepted mesh must be what the header promises and what every consumer
// indexes blindly: normals, tangents and uvs either empty or one per position, a triangle
// list (indices a multiple of 3) with every index below the vertex count; and it must
// re-encode (the writer's SYLVA_CHECKs are InternalErrors) to bytes that decode to the
// same bytes again.
#include <cstdint>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/formats/mesh_glb.h"
#include "tests/fuzz/fuzz_support.h"

using sylva::fuzz::finding;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  sylva::Mesh m;
  try {
    m = sylva::decode_mesh_glb(bytes, "fuzz.glb");
  } catch (const sylva::InputError&) {
    return 0;
  }
  for (const auto& p : m.primitives) {
    const size_t n = p.positions.size();
    if (!p.normals.empty() && p.normals.size() != n) finding("normals count != positions count");
    if (!p.tangents.empty() && p.tangents.size() != n) finding("tangents count != positions count");
    if (!p.uvs.empty() && p.uvs.size() != n) finding("uvs count != positions count");
    if (p.indices.size() % 3) finding("index count is not a multiple of 3");
    for (uint32_t i : p.indices)
      if (i >= n) finding("index out of range");
  }
  try {
    const std::string b = sylva::encode_mesh_glb(m);
    if (sylva::encode_mesh_glb(sylva::decode_mesh_glb(b, "again.glb")) != b)
      finding("round trip differs");
  } catch (const sylva::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    finding("an accepted mesh does not round-trip through its writer");
  }
  return 0;
}
