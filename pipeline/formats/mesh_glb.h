#pragma once
// Lossless meshes as glTF 2.0 binary (.glb): the format of every intermediate mesh (tree
// models per species × growth stage × variant × LOD, terrain tiles, ground-cover models).
//
// Float32 POSITION, NORMAL, TANGENT (xyz + handedness w = ±1) and TEXCOORD_0; uint32
// triangle indices; one glTF primitive per material slot. Units are metres, y is up,
// right-handed (glTF convention). Only sylva-export quantises or compresses.
//
// Files open in any glTF viewer and pass Khronos' gltf-validator: normals and tangents
// must be unit length, POSITION carries exact min/max bounds.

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

// Deterministic bytes for the same mesh (no timestamps; asset.generator = kGenerator).
std::string encode_mesh_glb(const Mesh& mesh);
Mesh decode_mesh_glb(std::string_view bytes, const std::string& name);

// Atomic write / read (IoError when unreadable, InputError when malformed).
void write_mesh_glb(const std::filesystem::path& path, const Mesh& mesh);
Mesh read_mesh_glb(const std::filesystem::path& path);

}  // namespace sylva
