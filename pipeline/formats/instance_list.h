#pragma once
// Instance lists (`.inst`): placed copies of meshes, one file per group (a quadtree tile).
// Written by sylva-terrain for ground cover (one list per leaf tile) and reused for tree
// instances; read by sylva-quadtree / sylva-export / sylva-render.
//
// A list holds a table of kinds ("billboard", "twig", "tree", …), a table of models (each
// of one kind, with a name and its mesh files per LOD, paths relative to the list's output
// folder root, LOD 0 = most detailed), optional per-instance float attribute names, and the
// instances: kind, model, 32-bit id, position (m, world frame, y up), rotation quaternion
// (x, y, z, w; world_from_model), scale (x, y, z), then the attributes.
//
// Binary form (FORMATS.md "Instance list"): magic "SYLVAINS", version, producer, payload,
// XXH3-64. Text twin: line-oriented, floats shortest-round-trip, locale-independent; names
// and paths must not contain whitespace. read_instance_file() accepts either form.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

namespace sylva {

inline constexpr char kInstanceListMagic[] = "SYLVAINS";
// Version 1: first release.
inline constexpr uint32_t kInstanceListVersion1 = 1;
inline constexpr uint32_t kInstanceListVersion = kInstanceListVersion1;
// Text twin first line: "sylva-instances <version>".
inline constexpr char kInstanceListTextTag[] = "sylva-instances";

struct InstanceModel {
  uint16_t kind = 0;               // index into InstanceList::kinds
  std::string name;                // "grass", "rock1", "oak_s3_v1"
  std::vector<std::string> lods;   // mesh files, LOD 0 first (relative paths)
  bool operator==(const InstanceModel&) const = default;
};

struct Instance {
  uint16_t kind = 0;    // index into InstanceList::kinds (= its model's kind)
  uint32_t model = 0;   // index into InstanceList::models
  uint32_t id = 0;      // unique within the dataset's instances of this producer
  glm::vec3 position{0.0f};
  glm::vec4 rotation{0.0f, 0.0f, 0.0f, 1.0f};  // unit quaternion (x, y, z, w)
  glm::vec3 scale{1.0f};
  bool operator==(const Instance&) const = default;
};

struct InstanceList {
  // The group this list belongs to: quadtree node (level, i, j); level -1 = no tile.
  int32_t tile_level = -1, tile_i = 0, tile_j = 0;
  std::vector<std::string> kinds;
  std::vector<InstanceModel> models;
  std::vector<std::string> attribute_names;
  std::vector<Instance> instances;
  std::vector<float> attributes;  // instances.size() × attribute_names.size(), row-major

  bool operator==(const InstanceList&) const = default;
};

// Throws InternalError when the list is inconsistent (indices out of range, names with
// whitespace, attribute count mismatch): a producer bug.
std::string encode_instance_binary(const InstanceList& list);
std::string encode_instance_text(const InstanceList& list);
// InputError naming the file and what is wrong.
InstanceList decode_instance_binary(std::string_view bytes, const std::string& name);
InstanceList parse_instance_text(std::string_view text, const std::string& name);
bool is_instance_binary(std::string_view bytes);

enum class InstanceFormat { kBinary, kText };
void write_instance_file(const std::filesystem::path& path, const InstanceList& list,
                         InstanceFormat format);
InstanceList read_instance_file(const std::filesystem::path& path);

}  // namespace sylva
