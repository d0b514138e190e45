#include "pipeline/formats/mesh_glb.h"

#include <meshoptimizer.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <span>
#include <tuple>

#include <glm/geometric.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/formats/mesh_quantize.h"
#include "pipeline/formats/tangents.h"
#include "sylva/version.h"

namespace sylva {

size_t Mesh::vertex_count() const {
  size_t n = 0;
  for (const auto& p : primitives) n += p.positions.size();
  return n;
}

size_t Mesh::triangle_count() const {
  size_t n = 0;
  for (const auto& p : primitives) n += p.indices.size() / 3;
  return n;
}

void optimize_vertex_order(Mesh& mesh) {
  for (MeshPrimitive& p : mesh.primitives) {
    const size_t n = p.positions.size();
    if (n == 0 || p.indices.empty()) continue;
    meshopt_optimizeVertexCache(p.indices.data(), p.indices.data(), p.indices.size(), n);
    std::vector<unsigned int> remap(n);
    const size_t used = meshopt_optimizeVertexFetchRemap(remap.data(), p.indices.data(), p.indices.size(), n);
    meshopt_remapIndexBuffer(p.indices.data(), p.indices.data(), p.indices.size(), remap.data());
    auto apply = [&](auto& attribute) {
      if (attribute.empty()) return;
      auto old = std::move(attribute);
      attribute.resize(used);
      for (size_t i = 0; i < n; ++i)
        if (remap[i] != ~0u) attribute[remap[i]] = old[i];
    };
    apply(p.positions);
    apply(p.normals);
    apply(p.tangents);
    apply(p.uvs);
  }
}

namespace {

using json = nlohmann::json;

constexpr const char* kVersionKey = "sylva_mesh_format";  // in asset.extras
constexpr const char* kMeshopt = "EXT_meshopt_compression";
constexpr const char* kQuantization = "KHR_mesh_quantization";
constexpr int kMaxJsonDepth = 64;

// glTF constants
constexpr int kByte = 5120, kUnsignedByte = 5121, kShort = 5122, kUnsignedShort = 5123,
              kUnsignedInt = 5125, kFloat = 5126;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;
constexpr uint32_t kGlbMagic = 0x46546C67, kChunkJson = 0x4E4F534A, kChunkBin = 0x004E4942;

[[noreturn]] void fail(const std::string& name, const std::string& what) {
  throw InputError(SourceLoc{name, 0, 0}, what);
}

// ---- GLB container --------------------------------------------------------------------

struct GlbChunks {
  std::string_view json, bin;
  bool has_bin = false;
};

uint32_t u32_at(std::string_view b, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

GlbChunks split_glb(std::string_view b, const std::string& name) {
  if (b.size() < 20) fail(name, "not a readable glTF binary: " + std::to_string(b.size()) + " bytes");
  if (u32_at(b, 0) != kGlbMagic) fail(name, "not a readable glTF binary: no 'glTF' magic");
  if (u32_at(b, 4) != 2) fail(name, "not a readable glTF binary: GLB container version " + std::to_string(u32_at(b, 4)) + " (2 expected)");
  if (u32_at(b, 8) != b.size())
    fail(name, "not a readable glTF binary: its header declares " + std::to_string(u32_at(b, 8)) +
                   " bytes, the file has " + std::to_string(b.size()) + " (truncated?)");
  const size_t json_len = u32_at(b, 12);
  if (u32_at(b, 16) != kChunkJson || json_len > b.size() - 20)
    fail(name, "not a readable glTF binary: the first chunk is not JSON inside the file");
  GlbChunks c;
  c.json = b.substr(20, json_len);
  size_t at = 20 + json_len;
  if (at < b.size()) {
    if (b.size() - at < 8) fail(name, "not a readable glTF binary: a chunk header runs past the end");
    const size_t bin_len = u32_at(b, at);
    if (bin_len > b.size() - at - 8) fail(name, "not a readable glTF binary: the BIN chunk runs past the end");
    if (u32_at(b, at + 4) == kChunkBin) {
      c.bin = b.substr(at + 8, bin_len);
      c.has_bin = true;
    }
  }
  return c;
}

std::string join_glb(std::string json_text, std::string bin) {
  while (json_text.size() % 4) json_text.push_back(' ');
  while (bin.size() % 4) bin.push_back('\0');
  std::string out;
  auto put = [&out](uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
  const size_t total = 12 + 8 + json_text.size() + (bin.empty() ? 0 : 8 + bin.size());
  SYLVA_CHECK_LE(total, size_t{std::numeric_limits<uint32_t>::max()});
  out.reserve(total);
  put(kGlbMagic);
  put(2);
  put(static_cast<uint32_t>(total));
  put(static_cast<uint32_t>(json_text.size()));
  put(kChunkJson);
  out += json_text;
  if (!bin.empty()) {
    put(static_cast<uint32_t>(bin.size()));
    put(kChunkBin);
    out += bin;
  }
  return out;
}

json parse_json_chunk(std::string_view text, const std::string& name) {
  struct TooDeep {};
  try {
    return json::parse(text.begin(), text.end(), [](int depth, json::parse_event_t, json&) {
      if (depth > kMaxJsonDepth) throw TooDeep{};
      return true;
    });
  } catch (const TooDeep&) {
    fail(name, "glTF JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  } catch (const json::exception& e) {
    fail(name, std::string("not a readable glTF binary: its JSON does not parse: ") + e.what());
  }
}

int format_version(const json& doc, const std::string& name) {
  if (!doc.is_object()) fail(name, "glTF JSON is not an object");
  auto asset = doc.find("asset");
  if (asset == doc.end() || !asset->is_object()) fail(name, "glTF JSON without an 'asset' object");
  auto extras = asset->find("extras");
  if (extras == asset->end() || !extras->is_object() || !extras->contains(kVersionKey)) return kMeshFormatV1;
  const json& v = (*extras)[kVersionKey];
  std::string generator = "an unknown generator";
  if (auto g = asset->find("generator"); g != asset->end() && g->is_string()) generator = "'" + g->get<std::string>() + "'";
  if (!v.is_number_integer() || v.get<int64_t>() < kMeshFormatV1 || v.get<int64_t>() > kMeshFormatVersion)
    fail(name, "mesh format version " + v.dump() + " (written by " + generator +
                   ") is not one this reader knows: it reads versions " + std::to_string(kMeshFormatV1) +
                   " to " + std::to_string(kMeshFormatVersion) + " (a newer Sylva wrote it?)");
  return static_cast<int>(v.get<int64_t>());
}

bool finite_within(double v) { return std::isfinite(v) && std::abs(v) <= quant::kMaxValue; }

// ---- version 1 reader (lossless float32, tinygltf) ------------------------------------

nlohmann::json from_value(const tinygltf::Value& v) {
  if (v.IsObject()) {
    nlohmann::json o = nlohmann::json::object();
    for (const auto& k : v.Keys()) o[k] = from_value(v.Get(k));
    return o;
  }
  if (v.IsArray()) {
    nlohmann::json a = nlohmann::json::array();
    for (size_t i = 0; i < v.ArrayLen(); ++i) a.push_back(from_value(v.Get(static_cast<int>(i))));
    return a;
  }
  if (v.IsString()) return v.Get<std::string>();
  if (v.IsBool()) return v.Get<bool>();
  if (v.IsInt()) return v.Get<int>();
  if (v.IsNumber()) return v.GetNumberAsDouble();
  return nullptr;
}

template <class V>
void read_accessor_v1(const tinygltf::Model& m, int index, int type, std::vector<V>& out,
                      const std::string& name) {
  auto bad = [&](const std::string& w) { fail(name, w); };
  if (index < 0 || index >= static_cast<int>(m.accessors.size())) bad("accessor index out of range");
  const auto& a = m.accessors[static_cast<size_t>(index)];
  if (a.type != type || a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT)
    bad("accessor " + std::to_string(index) + " is not float of the expected type (lossless meshes only)");
  if (a.bufferView < 0 || a.bufferView >= static_cast<int>(m.bufferViews.size())) bad("bad bufferView");
  const auto& v = m.bufferViews[static_cast<size_t>(a.bufferView)];
  if (v.buffer < 0 || v.buffer >= static_cast<int>(m.buffers.size())) bad("bufferView names no buffer");
  const auto& b = m.buffers[static_cast<size_t>(v.buffer)].data;
  const size_t stride = v.byteStride ? v.byteStride : sizeof(V);
  // Every size comes from the file: compared by division, so that no product wraps.
  const size_t start = v.byteOffset + a.byteOffset;
  if (stride < sizeof(V) || start < v.byteOffset || start > b.size() ||
      (a.count && (b.size() - start < sizeof(V) || a.count - 1 > (b.size() - start - sizeof(V)) / stride)))
    bad("accessor exceeds its buffer");
  out.resize(a.count);
  for (size_t i = 0; i < a.count; ++i) std::memcpy(&out[i], b.data() + start + i * stride, sizeof(V));
}

// What the version 2 writer needs of every value, so that a version 1 mesh that is read
// can always be written again: finite coordinates within ±1e30, directions of non-zero
// length.
void check_values_v1(const MeshPrimitive& p, const std::string& name) {
  auto bad = [&](const char* what, size_t i) {
    fail(name, std::string(what) + " of vertex " + std::to_string(i) + " of primitive '" + p.material +
                   "' is not finite, beyond ±1e30 or of zero length");
  };
  auto dir_ok = [](const glm::vec3& d) {
    return finite_within(d.x) && finite_within(d.y) && finite_within(d.z) && glm::length(glm::dvec3(d)) > 0;
  };
  for (size_t i = 0; i < p.positions.size(); ++i)
    if (!finite_within(p.positions[i].x) || !finite_within(p.positions[i].y) || !finite_within(p.positions[i].z))
      bad("the position", i);
  for (size_t i = 0; i < p.normals.size(); ++i)
    if (!dir_ok(p.normals[i])) bad("the normal", i);
  for (size_t i = 0; i < p.tangents.size(); ++i)
    if (!dir_ok(glm::vec3(p.tangents[i])) || !std::isfinite(p.tangents[i].w)) bad("the tangent", i);
  for (size_t i = 0; i < p.uvs.size(); ++i)
    if (!finite_within(p.uvs[i].x) || !finite_within(p.uvs[i].y)) bad("the texture coordinate", i);
}

Mesh decode_v1(std::string_view bytes, const std::string& name) {
  tinygltf::Model m;
  tinygltf::TinyGLTF loader;
  // A mesh file is self-contained (its buffer is the GLB's BIN chunk): a buffer or image URI
  // naming another file is refused instead of followed (it could name anything on disk).
  tinygltf::FsCallbacks no_files{};
  no_files.FileExists = [](const std::string&, void*) { return false; };
  no_files.ExpandFilePath = [](const std::string& p, void*) { return p; };
  no_files.ReadWholeFile = [](std::vector<unsigned char>*, std::string* why, const std::string& p, void*) {
    if (why) *why += "refers to the external file '" + p + "' (mesh files are self-contained)";
    return false;
  };
  no_files.WriteWholeFile = [](std::string*, const std::string&, const std::vector<unsigned char>&, void*) {
    return false;
  };
  loader.SetFsCallbacks(no_files);
  std::string err, warn;
  if (!loader.LoadBinaryFromMemory(&m, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                   static_cast<unsigned>(bytes.size())))
    fail(name, "not a readable glTF binary: " + err);
  Mesh mesh;
  if (!m.scenes.empty()) mesh.extras = from_value(m.scenes[0].extras);
  if (mesh.extras.is_null()) mesh.extras = nlohmann::json::object();
  if (m.meshes.empty()) return mesh;
  const auto& gm = m.meshes[0];
  mesh.name = gm.name;
  if (gm.extras.IsObject()) mesh.extras = from_value(gm.extras);
  for (const auto& gp : gm.primitives) {
    MeshPrimitive p;
    if (gp.material >= 0 && gp.material < static_cast<int>(m.materials.size())) {
      const auto& mat = m.materials[static_cast<size_t>(gp.material)];
      p.material = mat.name;
      p.double_sided = mat.doubleSided;
      p.alpha_mask = mat.alphaMode == "MASK";
    }
    auto attr = [&](const char* k) {
      auto it = gp.attributes.find(k);
      return it == gp.attributes.end() ? -1 : it->second;
    };
    read_accessor_v1(m, attr("POSITION"), TINYGLTF_TYPE_VEC3, p.positions, name);
    if (attr("NORMAL") >= 0) read_accessor_v1(m, attr("NORMAL"), TINYGLTF_TYPE_VEC3, p.normals, name);
    if (attr("TANGENT") >= 0) read_accessor_v1(m, attr("TANGENT"), TINYGLTF_TYPE_VEC4, p.tangents, name);
    if (attr("TEXCOORD_0") >= 0) read_accessor_v1(m, attr("TEXCOORD_0"), TINYGLTF_TYPE_VEC2, p.uvs, name);
    if (gp.indices < 0) fail(name, "primitive without indices");
    if (gp.indices >= static_cast<int>(m.accessors.size())) fail(name, "indices accessor out of range");
    const auto& ia = m.accessors[static_cast<size_t>(gp.indices)];
    if (ia.bufferView < 0 || ia.bufferView >= static_cast<int>(m.bufferViews.size()))
      fail(name, "indices bufferView out of range");
    const auto& iv = m.bufferViews[static_cast<size_t>(ia.bufferView)];
    if (iv.buffer < 0 || iv.buffer >= static_cast<int>(m.buffers.size())) fail(name, "indices bufferView names no buffer");
    const auto& ib = m.buffers[static_cast<size_t>(iv.buffer)].data;
    const size_t istart = iv.byteOffset + ia.byteOffset;
    if (ia.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT || istart < iv.byteOffset ||
        istart > ib.size() || ia.count > (ib.size() - istart) / 4)
      fail(name, "indices must be uint32 inside their buffer");
    p.indices.resize(ia.count);
    if (ia.count) std::memcpy(p.indices.data(), ib.data() + istart, ia.count * 4);
    for (uint32_t i : p.indices)
      if (i >= p.positions.size()) fail(name, "index out of range");
    if (auto n = p.positions.size(); (!p.normals.empty() && p.normals.size() != n) ||
                                     (!p.tangents.empty() && p.tangents.size() != n) ||
                                     (!p.uvs.empty() && p.uvs.size() != n) || p.indices.size() % 3)
      fail(name, "attribute counts differ from POSITION's, or the indices are not whole triangles");
    check_values_v1(p, name);
    mesh.primitives.push_back(std::move(p));
  }
  return mesh;
}

// ---- version 2 writer -----------------------------------------------------------------

// meshoptimizer's encoders default to index codec version 0; EXT_meshopt_compression's
// TRIANGLES mode is version 1 (header 0xe1). The vertex codec has only version 0 (0xa0).
void set_codec_versions() {
  static std::once_flag once;
  std::call_once(once, [] {
    meshopt_encodeVertexVersion(0);
    meshopt_encodeIndexVersion(1);
  });
}

class V2Writer {
 public:
  // A meshopt-compressed bufferView of `count` elements of `stride` bytes; returns its index.
  size_t add_attributes(const void* data, size_t count, size_t stride, const char* filter) {
    std::vector<unsigned char> enc(meshopt_encodeVertexBufferBound(count, stride));
    const size_t n = meshopt_encodeVertexBuffer(enc.data(), enc.size(), data, count, stride);
    SYLVA_CHECK(n > 0);
    json ext = {{"byteStride", stride}, {"count", count}, {"mode", "ATTRIBUTES"}};
    if (filter) ext["filter"] = filter;
    return add_view(enc.data(), n, count * stride, ext, kArrayBuffer, stride);
  }
  size_t add_triangles(const std::vector<uint32_t>& indices, size_t vertices, size_t stride) {
    std::vector<unsigned char> enc(meshopt_encodeIndexBufferBound(indices.size(), vertices));
    const size_t n = meshopt_encodeIndexBuffer(enc.data(), enc.size(), indices.data(), indices.size());
    SYLVA_CHECK(n > 0);
    json ext = {{"byteStride", stride}, {"count", indices.size()}, {"mode", "TRIANGLES"}};
    return add_view(enc.data(), n, indices.size() * stride, ext, kElementArrayBuffer, 0);
  }
  size_t add_accessor(json a) {
    accessors.push_back(std::move(a));
    return accessors.size() - 1;
  }

  json views = json::array(), accessors = json::array();
  std::string bin;
  size_t fallback = 0;  // bytes of the uncompressed views (the fallback buffer)

 private:
  size_t add_view(const unsigned char* enc, size_t n, size_t raw, json ext, int target, size_t stride) {
    while (bin.size() % 4) bin.push_back('\0');
    ext["buffer"] = 0;
    ext["byteOffset"] = bin.size();
    ext["byteLength"] = n;
    bin.append(reinterpret_cast<const char*>(enc), n);
    fallback = (fallback + 3) / 4 * 4;
    json v = {{"buffer", 1}, {"byteOffset", fallback}, {"byteLength", raw}, {"target", target},
              {"extensions", {{kMeshopt, std::move(ext)}}}};
    if (stride) v["byteStride"] = stride;
    fallback += raw;
    views.push_back(std::move(v));
    return views.size() - 1;
  }
};

// Octahedral directions (xyz) with `w` in the fourth int16 component.
std::vector<int16_t> oct_encode(const std::vector<glm::vec3>& dirs, const std::vector<float>& w) {
  std::vector<float> in(dirs.size() * 4);
  for (size_t i = 0; i < dirs.size(); ++i) {
    const glm::dvec3 d = glm::normalize(glm::dvec3(dirs[i]));
    in[4 * i] = static_cast<float>(d.x), in[4 * i + 1] = static_cast<float>(d.y);
    in[4 * i + 2] = static_cast<float>(d.z), in[4 * i + 3] = w.empty() ? 0.0f : w[i];
  }
  std::vector<int16_t> out(dirs.size() * 4);
  meshopt_encodeFilterOct(out.data(), dirs.size(), 8, kNormalOctBits, in.data());
  return out;
}

// The grid of a mesh's positions: from the tile size for a terrain tile (extras `bounds`
// [x0, z0, x1, z1], FORMATS.md), so that every tile of a quadtree level gets the same grid;
// the finest that fits the mesh's bounding box otherwise, but never finer than
// 2^kPositionMinExponent.
int position_grid(const Mesh& mesh, std::span<const quant::Range> ranges) {
  auto b = mesh.extras.is_object() ? mesh.extras.find("bounds") : mesh.extras.end();
  if (mesh.extras.is_object() && b != mesh.extras.end() && b->is_array() && b->size() == 4 &&
      std::all_of(b->begin(), b->end(), [](const json& v) { return v.is_number(); })) {
    const double side = std::max((*b)[2].get<double>() - (*b)[0].get<double>(),
                                 (*b)[3].get<double>() - (*b)[1].get<double>());
    if (side > 0 && finite_within(side)) return quant::tile_grid(side, ranges);
  }
  return std::max(quant::finest_grid(ranges), quant::kPositionMinExponent);
}

void check_writable(const MeshPrimitive& p, const std::string& mesh) {
  SYLVA_CHECK(p.normals.empty() || p.normals.size() == p.positions.size());
  SYLVA_CHECK(p.tangents.empty() || p.tangents.size() == p.positions.size());
  SYLVA_CHECK(p.uvs.empty() || p.uvs.size() == p.positions.size());
  SYLVA_CHECK_EQ(p.indices.size() % 3, 0u);
  for (uint32_t i : p.indices) SYLVA_CHECK_LT(size_t{i}, p.positions.size());
  auto bad = [&](const char* what) {
    throw InternalError("mesh '" + mesh + "' primitive '" + p.material + "': " + what +
                        " not finite, beyond ±1e30 or of zero length (a meshing bug)");
  };
  for (const auto& v : p.positions)
    if (!finite_within(v.x) || !finite_within(v.y) || !finite_within(v.z)) bad("a position");
  for (const auto& v : p.uvs)
    if (!finite_within(v.x) || !finite_within(v.y)) bad("a texture coordinate");
  auto dir_ok = [](const glm::vec3& d) {
    return finite_within(d.x) && finite_within(d.y) && finite_within(d.z) && glm::length(glm::dvec3(d)) > 0;
  };
  for (const auto& v : p.normals)
    if (!dir_ok(v)) bad("a normal");
  const bool derived = !p.normals.empty() && !p.uvs.empty();
  if (!derived)
    for (const auto& v : p.tangents)
      if (!dir_ok(glm::vec3(v))) bad("a tangent");
}

}  // namespace

std::string encode_mesh_glb(const Mesh& mesh) {
  set_codec_versions();
  std::vector<const MeshPrimitive*> prims;
  for (const auto& p : mesh.primitives) {
    check_writable(p, mesh.name);
    if (!p.positions.empty() && !p.indices.empty()) prims.push_back(&p);  // glTF forbids empty accessors
  }
  json doc;
  doc["asset"] = {{"version", "2.0"}, {"generator", kGenerator}, {"extras", {{kVersionKey, kMeshFormatVersion}}}};
  const bool has_extras = !mesh.extras.empty();
  if (prims.empty()) {  // no geometry: the name and metadata travel in the scene
    json scene = json::object();
    if (has_extras) scene["extras"] = mesh.extras;
    if (!mesh.name.empty()) scene["name"] = mesh.name;
    doc["scenes"] = json::array({scene});
    doc["scene"] = 0;
    return join_glb(doc.dump(), {});
  }

  // ---- the position grid, shared by the mesh's primitives (one node transform)
  std::array<quant::Range, 3> pr;
  for (const auto* p : prims)
    for (const auto& v : p->positions)
      for (int c = 0; c < 3; ++c) pr[static_cast<size_t>(c)].add(v[c]);
  const int pe = position_grid(mesh, pr);
  const double ps = std::ldexp(1.0, pe);
  const bool pos_u16 = quant::fits(pr, pe);  // else floats on the same grid (a steep tile)
  std::array<int64_t, 3> po{};
  for (int c = 0; c < 3; ++c) po[static_cast<size_t>(c)] = pos_u16 ? quant::steps(pr[static_cast<size_t>(c)].lo, pe) : 0;

  V2Writer w;
  json materials = json::array(), primitives = json::array();
  // One glTF material per (slot, double-sided, alpha-masked): two primitives of one slot
  // with different flags keep their own.
  std::map<std::tuple<std::string, bool, bool>, size_t> material_index;
  bool quantized = pos_u16;
  for (const auto* pp : prims) {
    const MeshPrimitive& p = *pp;
    const size_t n = p.positions.size();
    auto [it, inserted] = material_index.try_emplace({p.material, p.double_sided, p.alpha_mask}, materials.size());
    if (inserted) {
      json mat = {{"name", p.material},
                  {"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 0.9}}}};
      if (p.double_sided) mat["doubleSided"] = true;
      if (p.alpha_mask) mat["alphaMode"] = "MASK", mat["alphaCutoff"] = 0.5;
      materials.push_back(std::move(mat));
    }
    json attributes = json::object();

    // ---- POSITION
    if (pos_u16) {
      std::vector<uint16_t> q(n * 4, 0);
      std::array<int64_t, 3> lo{65535, 65535, 65535}, hi{0, 0, 0};
      for (size_t i = 0; i < n; ++i)
        for (size_t c = 0; c < 3; ++c) {
          const int64_t s = quant::steps(p.positions[i][static_cast<int>(c)], pe) - po[c];
          SYLVA_CHECK(s >= 0 && s <= quant::kMaxSteps);
          q[4 * i + c] = static_cast<uint16_t>(s);
          lo[c] = std::min(lo[c], s), hi[c] = std::max(hi[c], s);
        }
      attributes["POSITION"] = w.add_accessor(
          {{"bufferView", w.add_attributes(q.data(), n, 8, nullptr)}, {"componentType", kUnsignedShort},
           {"count", n}, {"type", "VEC3"}, {"min", lo}, {"max", hi}});
    } else {
      std::vector<float> f(n * 3);
      std::array<double, 3> lo{}, hi{};
      for (size_t i = 0; i < n; ++i)
        for (size_t c = 0; c < 3; ++c) {
          const float v = static_cast<float>(quant::snap(p.positions[i][static_cast<int>(c)], pe));
          f[3 * i + c] = v;
          lo[c] = i ? std::min(lo[c], double{v}) : v, hi[c] = i ? std::max(hi[c], double{v}) : v;
        }
      attributes["POSITION"] = w.add_accessor(
          {{"bufferView", w.add_attributes(f.data(), n, 12, nullptr)}, {"componentType", kFloat},
           {"count", n}, {"type", "VEC3"}, {"min", lo}, {"max", hi}});
    }

    // ---- NORMAL: octahedral, int16 storage
    if (!p.normals.empty()) {
      const auto q = oct_encode(p.normals, {});
      attributes["NORMAL"] = w.add_accessor({{"bufferView", w.add_attributes(q.data(), n, 8, "OCTAHEDRAL")},
                                             {"componentType", kShort}, {"normalized", true},
                                             {"count", n}, {"type", "VEC3"}});
      quantized = true;
    }

    // ---- TEXCOORD_0: a grid per axis (≥ 2^-12), offset and scale in the accessor's extras
    if (!p.uvs.empty()) {
      std::array<quant::Range, 2> ur;
      for (const auto& v : p.uvs) ur[0].add(v.x), ur[1].add(v.y);
      const std::array<int, 2> ue{quant::uv_grid(std::span(&ur[0], 1)), quant::uv_grid(std::span(&ur[1], 1))};
      const std::array<int64_t, 2> uo{quant::steps(ur[0].lo, ue[0]), quant::steps(ur[1].lo, ue[1])};
      std::vector<uint16_t> q(n * 2);
      for (size_t i = 0; i < n; ++i)
        for (size_t c = 0; c < 2; ++c) {
          const int64_t s = quant::steps(p.uvs[i][static_cast<int>(c)], ue[c]) - uo[c];
          SYLVA_CHECK(s >= 0 && s <= quant::kMaxSteps);
          q[2 * i + c] = static_cast<uint16_t>(s);
        }
      const json scale = {std::ldexp(1.0, ue[0]), std::ldexp(1.0, ue[1])};
      const json offset = {std::ldexp(static_cast<double>(uo[0]), ue[0]), std::ldexp(static_cast<double>(uo[1]), ue[1])};
      attributes["TEXCOORD_0"] = w.add_accessor({{"bufferView", w.add_attributes(q.data(), n, 4, nullptr)},
                                                 {"componentType", kUnsignedShort}, {"count", n},
                                                 {"type", "VEC2"},
                                                 {"extras", {{"offset", offset}, {"scale", scale}}}});
      quantized = true;
    }

    // ---- TANGENT: derived by the reader; stored only where it cannot be derived
    json prim = {{"attributes", json::object()}, {"material", it->second}, {"mode", 4}};
    if (!p.tangents.empty()) {
      if (!p.normals.empty() && !p.uvs.empty()) {
        prim["extras"] = {{"tangents", "derived"}};
      } else {
        std::vector<glm::vec3> xyz(n);
        std::vector<float> sign(n);
        for (size_t i = 0; i < n; ++i) xyz[i] = glm::vec3(p.tangents[i]), sign[i] = p.tangents[i].w < 0 ? -1.0f : 1.0f;
        const auto q = oct_encode(xyz, sign);
        attributes["TANGENT"] = w.add_accessor({{"bufferView", w.add_attributes(q.data(), n, 8, "OCTAHEDRAL")},
                                                {"componentType", kShort}, {"normalized", true},
                                                {"count", n}, {"type", "VEC4"}});
        quantized = true;
      }
    }

    // ---- indices
    const size_t istride = n <= 65535 ? 2 : 4;  // 65535 is uint16's primitive restart
    prim["indices"] = w.add_accessor({{"bufferView", w.add_triangles(p.indices, n, istride)},
                                      {"componentType", istride == 2 ? kUnsignedShort : kUnsignedInt},
                                      {"count", p.indices.size()}, {"type", "SCALAR"}});
    prim["attributes"] = std::move(attributes);
    primitives.push_back(std::move(prim));
  }

  json used = json::array({kMeshopt});
  if (quantized) used.push_back(kQuantization);
  doc["extensionsUsed"] = used;
  doc["extensionsRequired"] = used;
  doc["buffers"] = json::array(
      {{{"byteLength", w.bin.size()}},
       {{"byteLength", w.fallback}, {"extensions", {{kMeshopt, {{"fallback", true}}}}}}});
  doc["bufferViews"] = std::move(w.views);
  doc["accessors"] = std::move(w.accessors);
  doc["materials"] = std::move(materials);
  json gm = {{"name", mesh.name}, {"primitives", std::move(primitives)}};
  if (has_extras) gm["extras"] = mesh.extras;
  doc["meshes"] = json::array({std::move(gm)});
  json node = {{"mesh", 0}, {"name", mesh.name}};
  if (pos_u16) {
    node["translation"] = {std::ldexp(static_cast<double>(po[0]), pe), std::ldexp(static_cast<double>(po[1]), pe),
                           std::ldexp(static_cast<double>(po[2]), pe)};
    node["scale"] = {ps, ps, ps};
  }
  doc["nodes"] = json::array({std::move(node)});
  doc["scenes"] = json::array({{{"nodes", {0}}}});
  doc["scene"] = 0;
  return join_glb(doc.dump(), std::move(w.bin));
}

namespace {

// ---- version 2 reader -----------------------------------------------------------------

// One accessor's elements: `count` of `stride` bytes from `data`.
struct Elements {
  const uint8_t* data = nullptr;
  size_t count = 0, stride = 0;
  int component = 0;
  bool normalized = false;
  const json* accessor = nullptr;
};

class V2Reader {
 public:
  V2Reader(const json& doc, std::string_view bin, bool has_bin, const std::string& name)
      : doc_(doc), bin_(bin), has_bin_(has_bin), name_(name) {}

  Mesh read();

 private:
  [[noreturn]] void bad(const std::string& what) const { fail(name_, what); }

  const json& list(const char* key) const {
    static const json empty = json::array();
    auto it = doc_.find(key);
    if (it == doc_.end()) return empty;
    if (!it->is_array()) bad(std::string("glTF '") + key + "' is not an array");
    return *it;
  }
  const json& object_at(const char* key, size_t i) const {
    const json& l = list(key);
    if (i >= l.size()) bad(std::string("glTF ") + key + " index " + std::to_string(i) + " out of range");
    if (!l[i].is_object()) bad(std::string("glTF ") + key + "[" + std::to_string(i) + "] is not an object");
    return l[i];
  }
  // A non-negative integer member (≤ 2^40: every size fits a file), or `def` when absent.
  uint64_t uint(const json& o, const char* key, const std::string& where, std::optional<uint64_t> def = {}) const {
    auto it = o.find(key);
    if (it == o.end()) {
      if (!def) bad(where + " has no '" + key + "'");
      return *def;
    }
    if (!it->is_number_integer() || (it->is_number_integer() && !it->is_number_unsigned() && it->get<int64_t>() < 0) ||
        it->get<uint64_t>() > (uint64_t{1} << 40))
      bad(where + " '" + key + "' is not a non-negative integer");
    return it->get<uint64_t>();
  }
  std::string str(const json& o, const char* key, const std::string& where, const char* def) const {
    auto it = o.find(key);
    if (it == o.end()) return def;
    if (!it->is_string()) bad(where + " '" + key + "' is not a string");
    return it->get<std::string>();
  }
  std::vector<double> numbers(const json& o, const char* key, size_t n, double def, const std::string& where) const {
    auto it = o.find(key);
    if (it == o.end()) return std::vector<double>(n, def);
    if (!it->is_array() || it->size() != n) bad(where + " '" + key + "' is not " + std::to_string(n) + " numbers");
    std::vector<double> v;
    for (const auto& x : *it) {
      if (!x.is_number() || !finite_within(x.get<double>())) bad(where + " '" + key + "' holds a value that is not finite or beyond ±1e30");
      v.push_back(x.get<double>());
    }
    return v;
  }

  std::string_view buffer_bytes(size_t index, const std::string& where) const;
  const std::vector<uint8_t>& view(size_t index);
  Elements elements(size_t accessor, const char* type, std::initializer_list<int> components);
  void check_octahedral(const std::vector<uint8_t>& data, size_t count, size_t stride, size_t view) const;

  const json& doc_;
  std::string_view bin_;
  bool has_bin_;
  const std::string& name_;
  std::map<size_t, std::vector<uint8_t>> views_;
};

std::string_view V2Reader::buffer_bytes(size_t index, const std::string& where) const {
  const json& b = object_at("buffers", index);
  if (b.contains("uri"))
    bad(where + " refers to an external file or data URI (mesh files are self-contained)");
  if (index != 0 || !has_bin_) bad(where + " names a buffer that is not the GLB's BIN chunk");
  const uint64_t len = uint(b, "byteLength", "buffer 0");
  if (len > bin_.size()) bad("buffer 0 is longer than the BIN chunk");
  return bin_.substr(0, len);
}

const std::vector<uint8_t>& V2Reader::view(size_t index) {
  if (auto it = views_.find(index); it != views_.end()) return it->second;
  const std::string where = "bufferView " + std::to_string(index);
  const json& v = object_at("bufferViews", index);
  const uint64_t length = uint(v, "byteLength", where);
  const uint64_t parent_stride = uint(v, "byteStride", where, 0);
  std::vector<uint8_t> out;
  auto ext_it = v.find("extensions");
  const json* ext = nullptr;
  if (ext_it != v.end() && ext_it->is_object() && ext_it->contains(kMeshopt)) ext = &(*ext_it)[kMeshopt];
  if (!ext) {  // uncompressed, in the BIN chunk
    const std::string_view b = buffer_bytes(uint(v, "buffer", where), where);
    const uint64_t offset = uint(v, "byteOffset", where, 0);
    if (offset > b.size() || length > b.size() - offset) bad(where + " runs past its buffer");
    out.assign(b.begin() + static_cast<std::ptrdiff_t>(offset), b.begin() + static_cast<std::ptrdiff_t>(offset + length));
    return views_[index] = std::move(out);
  }
  if (!ext->is_object()) bad(where + ": " + kMeshopt + " is not an object");
  const uint64_t parent = uint(v, "buffer", where);
  (void)object_at("buffers", parent);  // the fallback buffer must exist; its bytes are never read
  const std::string_view b = buffer_bytes(uint(*ext, "buffer", where), where + " (" + kMeshopt + ")");
  const uint64_t offset = uint(*ext, "byteOffset", where, 0), len = uint(*ext, "byteLength", where);
  const uint64_t stride = uint(*ext, "byteStride", where), count = uint(*ext, "count", where);
  const std::string mode = str(*ext, "mode", where, ""), filter = str(*ext, "filter", where, "NONE");
  if (offset > b.size() || len > b.size() - offset) bad(where + ": compressed data runs past the BIN chunk");
  if (stride == 0 || stride > 256 || count * stride != length || (parent_stride && parent_stride != stride))
    bad(where + ": " + kMeshopt + " byteStride × count differs from the bufferView's byteLength or byteStride");
  const auto* src = reinterpret_cast<const unsigned char*>(b.data() + offset);
  if (mode == "ATTRIBUTES") {
    // The codec stores at least one header byte per byte of an element per block of
    // ≤ 256 elements, so a stream decodes to at most 256 times its size: a larger claim
    // is refused before anything is allocated.
    if (stride % 4 || length > 256 * len) bad(where + ": ATTRIBUTES stream too short for " + std::to_string(count) + " elements");
    out.resize(length);
    if (int rc = meshopt_decodeVertexBuffer(out.data(), count, stride, src, len); rc != 0)
      bad(where + ": the meshopt vertex stream does not decode (error " + std::to_string(rc) + ")");
    if (filter == "OCTAHEDRAL") {
      if (stride != 4 && stride != 8) bad(where + ": OCTAHEDRAL needs byteStride 4 or 8");
      check_octahedral(out, count, stride, index);
      meshopt_decodeFilterOct(out.data(), count, stride);
    } else if (filter != "NONE") {
      bad(where + ": filter '" + filter + "' is not one this reader uses (NONE, OCTAHEDRAL)");
    }
  } else if (mode == "TRIANGLES") {
    // One code byte per triangle at least.
    if ((stride != 2 && stride != 4) || count % 3 || count / 3 > len || filter != "NONE")
      bad(where + ": TRIANGLES needs byteStride 2 or 4, whole triangles, no filter and a byte per triangle");
    out.resize(length);
    if (int rc = meshopt_decodeIndexBuffer(out.data(), count, stride, src, len); rc != 0)
      bad(where + ": the meshopt triangle stream does not decode (error " + std::to_string(rc) + ")");
  } else {
    bad(where + ": " + kMeshopt + " mode '" + mode + "' is not one this reader uses (ATTRIBUTES, TRIANGLES)");
  }
  return views_[index] = std::move(out);
}

// The octahedral filter's input: x, y within ±one and z = one = 2^(K−1) − 1, 4 ≤ K ≤ bits
// (anything else decodes to unspecified values, EXT_meshopt_compression Appendix B).
void V2Reader::check_octahedral(const std::vector<uint8_t>& data, size_t count, size_t stride, size_t view) const {
  for (size_t i = 0; i < count; ++i) {
    int32_t c[3];
    for (int k = 0; k < 3; ++k) {
      if (stride == 4) {
        c[k] = static_cast<int8_t>(data[i * 4 + static_cast<size_t>(k)]);
      } else {
        int16_t s;
        std::memcpy(&s, data.data() + i * 8 + 2 * static_cast<size_t>(k), 2);
        c[k] = s;
      }
    }
    bool ok = false;
    for (int K = 4; K <= (stride == 4 ? 8 : 16); ++K) ok = ok || c[2] == (1 << (K - 1)) - 1;
    if (!ok || std::abs(c[0]) > c[2] || std::abs(c[1]) > c[2])
      bad("bufferView " + std::to_string(view) + ": element " + std::to_string(i) + " is not an octahedral direction");
  }
}

size_t component_size(int c) {
  switch (c) {
    case kByte: case kUnsignedByte: return 1;
    case kShort: case kUnsignedShort: return 2;
    case kUnsignedInt: case kFloat: return 4;
    default: return 0;
  }
}

size_t type_components(const std::string& t) {
  if (t == "SCALAR") return 1;
  if (t == "VEC2") return 2;
  if (t == "VEC3") return 3;
  if (t == "VEC4") return 4;
  return 0;
}

Elements V2Reader::elements(size_t index, const char* type, std::initializer_list<int> components) {
  const std::string where = "accessor " + std::to_string(index);
  const json& a = object_at("accessors", index);
  if (a.contains("sparse")) bad(where + " is sparse (not used by mesh files)");
  Elements e;
  e.accessor = &a;
  e.component = static_cast<int>(uint(a, "componentType", where));
  e.count = uint(a, "count", where);
  if (auto it = a.find("normalized"); it != a.end()) {
    if (!it->is_boolean()) bad(where + " 'normalized' is not a boolean");
    e.normalized = it->get<bool>();
  }
  if (str(a, "type", where, "") != type ||
      std::find(components.begin(), components.end(), e.component) == components.end())
    bad(where + " is not a " + type + " of the component types this reader accepts");
  if (e.count == 0) bad(where + " has no elements");
  const size_t vi = uint(a, "bufferView", where);
  const json& v = object_at("bufferViews", vi);
  const std::vector<uint8_t>& data = view(vi);
  const size_t elem = component_size(e.component) * type_components(type);
  e.stride = uint(v, "byteStride", where, elem);
  const uint64_t offset = uint(a, "byteOffset", where, 0);
  if (e.stride < elem || e.stride > 256 || offset > data.size() || e.count > data.size() ||
      (e.count - 1) * e.stride + elem > data.size() - offset)
    bad(where + " runs past its bufferView");
  e.data = data.data() + offset;
  return e;
}

template <class T> T load(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

// Component k of element i as a double: raw integers, normalized per glTF, or floats.
double component(const Elements& e, size_t i, size_t k) {
  const uint8_t* p = e.data + i * e.stride + k * component_size(e.component);
  switch (e.component) {
    case kByte: return e.normalized ? std::max(load<int8_t>(p) / 127.0, -1.0) : load<int8_t>(p);
    case kUnsignedByte: return e.normalized ? load<uint8_t>(p) / 255.0 : load<uint8_t>(p);
    case kShort: return e.normalized ? std::max(load<int16_t>(p) / 32767.0, -1.0) : load<int16_t>(p);
    case kUnsignedShort: return e.normalized ? load<uint16_t>(p) / 65535.0 : load<uint16_t>(p);
    case kUnsignedInt: return load<uint32_t>(p);
    default: return load<float>(p);
  }
}

// The meshopt triangle codec may rotate a triangle (a, b, c) → (b, c, a), and does not
// promise to rotate it back when a decoded list is encoded again: every triangle is returned
// in its lexicographically smallest rotation (winding kept), so that what is read depends on
// the triangles only and writing what was read reads back the same indices.
void canonical_rotation(std::vector<uint32_t>& idx) {
  for (size_t k = 0; k + 2 < idx.size(); k += 3) {
    const std::array<uint32_t, 3> t{idx[k], idx[k + 1], idx[k + 2]};
    std::array<uint32_t, 3> best = t;
    for (size_t r = 1; r < 3; ++r) best = std::min(best, std::array<uint32_t, 3>{t[r], t[(r + 1) % 3], t[(r + 2) % 3]});
    idx[k] = best[0], idx[k + 1] = best[1], idx[k + 2] = best[2];
  }
}

Mesh V2Reader::read() {
  // Required extensions beyond the two of this format cannot be honoured.
  if (auto r = doc_.find("extensionsRequired"); r != doc_.end()) {
    if (!r->is_array()) bad("glTF 'extensionsRequired' is not an array");
    for (const auto& x : *r)
      if (!x.is_string() || (x != kMeshopt && x != kQuantization))
        bad("the mesh requires the glTF extension " + x.dump() + ", which this reader does not implement");
  }
  Mesh mesh;
  if (const json& scenes = list("scenes"); !scenes.empty() && scenes[0].is_object()) {
    if (auto x = scenes[0].find("extras"); x != scenes[0].end() && x->is_object()) mesh.extras = *x;
    mesh.name = str(scenes[0], "name", "scene 0", "");  // a mesh without geometry
  }
  const json& meshes = list("meshes");
  if (meshes.empty()) return mesh;
  const json& gm = object_at("meshes", 0);
  mesh.name = str(gm, "name", "mesh 0", "");
  if (auto x = gm.find("extras"); x != gm.end() && x->is_object()) mesh.extras = *x;

  // ---- the dequantisation of POSITION: the transform of the node that shows mesh 0
  std::vector<double> translation(3, 0.0), scale(3, 1.0);
  const json& nodes = list("nodes");
  for (size_t i = 0; i < nodes.size(); ++i) {
    const json& node = object_at("nodes", i);
    auto m = node.find("mesh");
    if (m == node.end() || *m != 0) continue;
    if (node.contains("matrix") || node.contains("rotation"))
      bad("node " + std::to_string(i) + " has a matrix or rotation (mesh files use translation and scale only)");
    translation = numbers(node, "translation", 3, 0.0, "node " + std::to_string(i));
    scale = numbers(node, "scale", 3, 1.0, "node " + std::to_string(i));
    for (double s : scale)
      if (!(s > 0)) bad("node " + std::to_string(i) + " has a scale that is not positive");
    break;
  }

  auto prims_it = gm.find("primitives");
  if (prims_it == gm.end() || !prims_it->is_array()) bad("mesh 0 has no 'primitives' array");
  for (size_t k = 0; k < prims_it->size(); ++k) {
    const std::string where = "primitive " + std::to_string(k);
    const json& gp = (*prims_it)[k];
    if (!gp.is_object()) bad(where + " is not an object");
    if (uint(gp, "mode", where, 4) != 4) bad(where + " is not a triangle list");
    MeshPrimitive p;
    if (gp.contains("material")) {
      const json& mat = object_at("materials", uint(gp, "material", where));
      p.material = str(mat, "name", "material", "");
      if (auto d = mat.find("doubleSided"); d != mat.end()) {
        if (!d->is_boolean()) bad("material 'doubleSided' is not a boolean");
        p.double_sided = d->get<bool>();
      }
      p.alpha_mask = str(mat, "alphaMode", "material", "OPAQUE") == "MASK";
    }
    auto attrs = gp.find("attributes");
    if (attrs == gp.end() || !attrs->is_object()) bad(where + " has no 'attributes' object");
    auto attr = [&](const char* key) -> std::optional<size_t> {
      if (!attrs->contains(key)) return std::nullopt;
      return uint(*attrs, key, where + " attributes");
    };

    // ---- POSITION: q·scale + translation, exact in float for what the writer stores
    const auto pa = attr("POSITION");
    if (!pa) bad(where + " has no POSITION");
    const Elements pe = elements(*pa, "VEC3", {kFloat, kUnsignedShort});
    if (pe.normalized) bad("POSITION is normalized (mesh files store grid steps)");
    p.positions.resize(pe.count);
    for (size_t i = 0; i < pe.count; ++i)
      for (size_t c = 0; c < 3; ++c) {
        const double v = component(pe, i, c) * scale[c] + translation[c];
        if (!finite_within(v)) bad("position " + std::to_string(i) + " is not finite or beyond ±1e30");
        p.positions[i][static_cast<int>(c)] = static_cast<float>(v);
      }
    const size_t n = p.positions.size();

    // ---- NORMAL: unit after the octahedral filter's int16 output
    if (const auto na = attr("NORMAL")) {
      const Elements ne = elements(*na, "VEC3", {kFloat, kShort});
      if (ne.count != n) bad("NORMAL count differs from POSITION's");
      if (ne.component == kShort && !ne.normalized) bad("NORMAL int16 must be normalized");
      p.normals.resize(n);
      for (size_t i = 0; i < n; ++i) {
        glm::dvec3 d(component(ne, i, 0), component(ne, i, 1), component(ne, i, 2));
        const double len = glm::length(d);
        if (!(len > 0) || !std::isfinite(len)) bad("normal " + std::to_string(i) + " has no direction");
        p.normals[i] = glm::vec3(d / len);
      }
    }

    // ---- TEXCOORD_0: offset + scale·q (the accessor's extras; identity without)
    if (const auto ta = attr("TEXCOORD_0")) {
      const Elements te = elements(*ta, "VEC2", {kFloat, kUnsignedShort});
      if (te.count != n) bad("TEXCOORD_0 count differs from POSITION's");
      if (te.normalized) bad("TEXCOORD_0 is normalized (mesh files store grid steps)");
      std::vector<double> off(2, 0.0), sc(2, 1.0);
      if (auto x = te.accessor->find("extras"); x != te.accessor->end() && x->is_object()) {
        off = numbers(*x, "offset", 2, 0.0, "TEXCOORD_0 extras");
        sc = numbers(*x, "scale", 2, 1.0, "TEXCOORD_0 extras");
      }
      p.uvs.resize(n);
      for (size_t i = 0; i < n; ++i)
        for (size_t c = 0; c < 2; ++c) {
          const double v = component(te, i, c) * sc[c] + off[c];
          if (!finite_within(v)) bad("texture coordinate " + std::to_string(i) + " is not finite or beyond ±1e30");
          p.uvs[i][static_cast<int>(c)] = static_cast<float>(v);
        }
    }

    // ---- TANGENT: stored (octahedral + w) only where it cannot be derived
    if (const auto ga = attr("TANGENT")) {
      const Elements ge = elements(*ga, "VEC4", {kFloat, kShort});
      if (ge.count != n) bad("TANGENT count differs from POSITION's");
      if (ge.component == kShort && !ge.normalized) bad("TANGENT int16 must be normalized");
      p.tangents.resize(n);
      for (size_t i = 0; i < n; ++i) {
        glm::dvec3 d(component(ge, i, 0), component(ge, i, 1), component(ge, i, 2));
        const double len = glm::length(d), w = component(ge, i, 3);
        if (!(len > 0) || !std::isfinite(len) || !std::isfinite(w)) bad("tangent " + std::to_string(i) + " has no direction");
        p.tangents[i] = glm::vec4(glm::vec3(d / len), w < 0 ? -1.0f : 1.0f);
      }
    }

    // ---- indices
    if (!gp.contains("indices")) bad(where + " has no indices");
    const Elements ie = elements(uint(gp, "indices", where), "SCALAR", {kUnsignedByte, kUnsignedShort, kUnsignedInt});
    if (ie.count % 3) bad(where + ": the indices are not whole triangles");
    p.indices.resize(ie.count);
    for (size_t i = 0; i < ie.count; ++i) {
      const double v = component(ie, i, 0);
      if (v >= static_cast<double>(n)) bad(where + ": index " + std::to_string(i) + " out of range");
      p.indices[i] = static_cast<uint32_t>(v);
    }
    canonical_rotation(p.indices);

    // ---- tangents derived from what was read
    if (auto x = gp.find("extras"); x != gp.end() && x->is_object() && x->value("tangents", json()) == "derived") {
      if (p.normals.empty() || p.uvs.empty()) bad(where + ": tangents to derive without normals and texture coordinates");
      if (!p.tangents.empty()) bad(where + ": tangents both stored and derived");
      p.tangents = derive_tangents(p.positions, p.normals, p.uvs, p.indices);
    }
    mesh.primitives.push_back(std::move(p));
  }
  return mesh;
}

}  // namespace

int mesh_glb_version(std::string_view bytes, const std::string& name) {
  const GlbChunks c = split_glb(bytes, name);
  return format_version(parse_json_chunk(c.json, name), name);
}

Mesh decode_mesh_glb(std::string_view bytes, const std::string& name) {
  const GlbChunks c = split_glb(bytes, name);
  const json doc = parse_json_chunk(c.json, name);
  if (format_version(doc, name) == kMeshFormatV1) return decode_v1(bytes, name);
  try {
    return V2Reader(doc, c.bin, c.has_bin, name).read();
  } catch (const json::exception& e) {  // a member of an unexpected type
    fail(name, std::string("malformed glTF JSON: ") + e.what());
  }
}

void write_mesh_glb(const std::filesystem::path& path, const Mesh& mesh) {
  write_file_atomic(path, encode_mesh_glb(mesh));
}

Mesh read_mesh_glb(const std::filesystem::path& path) {
  return decode_mesh_glb(read_file(path), path.string());
}

}  // namespace sylva
