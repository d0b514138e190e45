#pragma once
// YAML loading that keeps source locations.
//
// yaml-cpp marks are 0-based and missing keys carry no mark at all, so every error here is
// built by us with the file name, a 1-based line:column, and the key path.

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <string>

#include "pipeline/core/error.h"

namespace sylva {

struct YamlFile {
  std::string name;  // the path as the user gave it (used in messages)
  std::filesystem::path path;
  YAML::Node root;
};

// Reads and parses a YAML file. Unreadable → IoError; syntax error → InputError at the mark.
YamlFile load_yaml_file(const std::filesystem::path& path);
// Parses YAML text; `name` is used in messages.
YamlFile parse_yaml_text(const std::string& text, const std::string& name);

// 1-based location of a node; line 0 when the node has no mark (created in code).
SourceLoc yaml_loc(const std::string& file, const YAML::Node& node);
// Location of character `offset` of a single-line scalar (skips an opening quote).
SourceLoc yaml_scalar_loc(const std::string& file, const YAML::Node& node, size_t offset);

// Human name of a node type for "expected X, found Y" messages.
const char* yaml_type_name(const YAML::Node& node);

}  // namespace sylva
