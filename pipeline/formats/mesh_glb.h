#pragma once
// Meshes as glTF 2.0 binary (.glb): the format of every intermediate mesh (tree models per
// species × growth stage × variant × LOD, terrain tiles, ground-cover models).
//
// Written as version 2 (FORMATS.md "Tree meshes"): quantised attributes
// (KHR_mesh_quantization) compressed with meshoptimizer's codecs (EXT_meshopt_compression):
//  * POSITION uint16 on a power-of-two grid per mesh, never finer than 2^-11 m (the
//    dequantisation in the node's translation and uniform scale): error ≤ max(L/65535,
//    2^-12 m) per axis, L the mesh's largest bounding-box side (≤ 0.46 mm for a 30 m tree,
//    ≤ 0.25 mm below 16 m). Terrain tiles (extras `bounds`) use a
//    grid from the tile size (error ≤ 4·side/65535), so neighbouring tiles keep their
//    shared edge vertices bitwise.
//  * NORMAL 12-bit octahedral (int16 storage): ≤ 0.07° (0.061° measured; FORMATS.md).
//  * TEXCOORD_0 uint16 on a power-of-two grid per primitive and axis, never finer than
//    2^-12 (offset and scale in the accessor's extras): error ≤ max(range/65535, 2^-13).
//  * TANGENT not stored: the reader derives it (tangents.h) from positions, normals and
//    uvs, so the Mesh read back has the same fields as the one written.
//  * indices uint16/uint32, meshopt triangle codec: the same triangles in the same order,
//    each read back in its lexicographically smallest rotation (winding kept).
// Version 1 files (lossless float32, tangents stored) are still read. Units are metres, y
// is up, right-handed (glTF convention). Files open in glTF tools that implement both
// extensions (three.js GLTFLoader with MeshoptDecoder, glTF-Transform) and pass Khronos'
// gltf-validator.
//
// The Mesh read back: normals unit length, tangents (where written) unit, orthogonal to
// the normal, w = ±1; every coordinate finite with |x| ≤ 1e30 (larger or non-finite
// values are refused by the reader, and are a bug for the writer). Quantisation is
// idempotent: writing a mesh that was read back stores the same values again.
//
// Thread-safe: every function may run concurrently.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <nlohmann/json.hpp>

namespace sylva {

// Mesh file versions (asset.extras.sylva_mesh_format; absent in version 1 files).
inline constexpr int kMeshFormatV1 = 1;  // lossless float32 attributes, tangents stored
inline constexpr int kMeshFormatV2 = 2;  // quantised + meshopt-compressed, tangents derived
inline constexpr int kMeshFormatVersion = kMeshFormatV2;  // what the writer writes

// Precision of version 2 (FORMATS.md): octahedral bits of a normal (and a stored tangent).
inline constexpr int kNormalOctBits = 12;

struct MeshPrimitive {
  std::string material;  // material slot: "bark", "leaf", "terrain", "grass", ...
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;   // unit length; empty = none
  std::vector<glm::vec4> tangents;  // xyz unit, w = ±1; empty = none
  std::vector<glm::vec2> uvs;       // empty = none
  std::vector<uint32_t> indices;    // triangle list
  bool double_sided = false;        // leaves, billboards
  bool alpha_mask = false;          // alpha-tested foliage
};

struct Mesh {
  std::string name;
  std::vector<MeshPrimitive> primitives;
  nlohmann::json extras = nlohmann::json::object();  // stored in the glTF mesh's extras

  size_t vertex_count() const;
  size_t triangle_count() const;
};

// Reorders each primitive for its codecs and the GPU: triangles for the post-transform
// vertex cache (meshopt_optimizeVertexCache), then vertices by first use
// (meshopt_optimizeVertexFetch), dropping vertices no triangle uses. The same triangles
// with the same winding and the same vertex values, in another order; meshopt's codecs then
// find neighbouring values close, which makes tree meshes ~8 % smaller (the default forest's
// mesh/: 120.6 → 110.5 MiB). Deterministic; called by the stages before they write.
void optimize_vertex_order(Mesh& mesh);

// Deterministic bytes for the same mesh (no timestamps; asset.generator = kGenerator).
std::string encode_mesh_glb(const Mesh& mesh);
Mesh decode_mesh_glb(std::string_view bytes, const std::string& name);
// The format version of a mesh file's bytes (1 or 2); InputError when they are not a
// glTF binary or name a version this reader does not know.
int mesh_glb_version(std::string_view bytes, const std::string& name);

// Atomic write / read (IoError when unreadable, InputError when malformed).
void write_mesh_glb(const std::filesystem::path& path, const Mesh& mesh);
Mesh read_mesh_glb(const std::filesystem::path& path);

}  // namespace sylva
