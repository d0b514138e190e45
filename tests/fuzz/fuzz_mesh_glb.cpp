// Fuzzes the mesh reader (pipeline/formats/mesh_glb.h): version 1 through tinygltf, version 2
// (KHR_mesh_quantization + EXT_meshopt_compression) through meshoptimizer's decoders. An
// accepted mesh must be what the header promises and what every consumer indexes blindly:
// normals, tangents and uvs either empty or one per position, a triangle list (indices a
// multiple of 3) with every index below the vertex count. And it must keep the version 2
// promise: the writer accepts it (its SYLVA_CHECKs are InternalErrors), keeps its structure
// (name, extras, materials, attribute counts, the same triangles, each possibly rotated), and
// quantisation is idempotent: with b = read(write(read(x))), write(b) read back equals b,
// every value bitwise.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "pipeline/core/error.h"
#include "pipeline/formats/mesh_glb.h"
#include "tests/fuzz/fuzz_support.h"

using sylva::fuzz::finding;

namespace {

template <class T> bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

bool same_triangles(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b) {
  if (a.size() != b.size()) return false;
  for (size_t k = 0; k + 2 < a.size(); k += 3) {
    bool ok = false;
    for (size_t r = 0; r < 3 && !ok; ++r)
      ok = a[k] == b[k + r] && a[k + 1] == b[k + (r + 1) % 3] && a[k + 2] == b[k + (r + 2) % 3];
    if (!ok) return false;
  }
  return true;
}

void check_structure(const sylva::Mesh& m) {
  for (const auto& p : m.primitives) {
    const size_t n = p.positions.size();
    if (!p.normals.empty() && p.normals.size() != n) finding("normals count != positions count");
    if (!p.tangents.empty() && p.tangents.size() != n) finding("tangents count != positions count");
    if (!p.uvs.empty() && p.uvs.size() != n) finding("uvs count != positions count");
    if (p.indices.size() % 3) finding("index count is not a multiple of 3");
    for (uint32_t i : p.indices)
      if (i >= n) finding("index out of range");
  }
}

// What the writer keeps of `a` in `b` = read(write(a)): everything but the quantised values.
void check_kept(const sylva::Mesh& a, const sylva::Mesh& b) {
  if (a.name != b.name || a.extras != b.extras) {
    std::fprintf(stderr, "read: '%s' %s\nwritten and read back: '%s' %s\n", a.name.c_str(), a.extras.dump().c_str(),
                 b.name.c_str(), b.extras.dump().c_str());
    finding("the writer changed the mesh name or extras");
  }
  std::vector<const sylva::MeshPrimitive*> kept;  // glTF forbids empty accessors: dropped
  for (const auto& p : a.primitives)
    if (!p.positions.empty() && !p.indices.empty()) kept.push_back(&p);
  if (kept.size() != b.primitives.size()) finding("the writer changed the number of primitives");
  for (size_t k = 0; k < kept.size(); ++k) {
    const sylva::MeshPrimitive &p = *kept[k], &q = b.primitives[k];
    if (p.material != q.material || p.double_sided != q.double_sided || p.alpha_mask != q.alpha_mask)
      finding("the writer changed a material");
    if (p.positions.size() != q.positions.size() || p.normals.size() != q.normals.size() ||
        p.uvs.size() != q.uvs.size() || p.tangents.size() != q.tangents.size())
      finding("the writer changed an attribute count");
    if (!same_triangles(p.indices, q.indices)) finding("the writer changed the triangles");
  }
}

void check_same_values(const sylva::Mesh& b, const sylva::Mesh& c) {
  if (b.name != c.name || b.extras != c.extras || b.primitives.size() != c.primitives.size())
    finding("writing a mesh read back changed its structure");
  for (size_t k = 0; k < b.primitives.size(); ++k) {
    const sylva::MeshPrimitive &p = b.primitives[k], &q = c.primitives[k];
    if (!same_bits(p.positions, q.positions)) finding("quantisation not idempotent: positions");
    if (!same_bits(p.normals, q.normals)) finding("quantisation not idempotent: normals");
    if (!same_bits(p.uvs, q.uvs)) finding("quantisation not idempotent: texture coordinates");
    if (!same_bits(p.tangents, q.tangents)) finding("quantisation not idempotent: tangents");
    if (p.indices != q.indices) finding("quantisation not idempotent: indices");
    if (p.material != q.material || p.double_sided != q.double_sided || p.alpha_mask != q.alpha_mask)
      finding("writing a mesh read back changed a material");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  sylva::Mesh a;
  try {
    a = sylva::decode_mesh_glb(bytes, "fuzz.glb");
  } catch (const sylva::InputError&) {
    return 0;
  }
  check_structure(a);
  try {
    const sylva::Mesh b = sylva::decode_mesh_glb(sylva::encode_mesh_glb(a), "once.glb");
    check_structure(b);
    check_kept(a, b);
    const sylva::Mesh c = sylva::decode_mesh_glb(sylva::encode_mesh_glb(b), "twice.glb");
    check_same_values(b, c);
  } catch (const sylva::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    finding("an accepted mesh does not round-trip through its writer");
  }
  return 0;
}
