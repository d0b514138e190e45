#pragma once
// YAML loading that keeps source locations.
//
// yaml-cpp marks are 0-based and missing keys carry no mark at all, so every error here is
// built by us with the file name, a 1-based line:column, and the key path.
//
// Before yaml-cpp builds its node tree, every text goes through one checking pass over the
// parser's events (YAML::Parser with our EventHandler), because the tree loses what it
// shows: a key given twice (yaml-cpp keeps the first silently), more than one document
// (yaml-cpp reads the first), an alias inside the collection it names (a cycle every
// recursive reader would follow forever). The same pass bounds the nesting: yaml-cpp's
// parser recurses once per nested collection, so the pass stops at kMaxYamlDepth, before
// the recursion is deep (100 000 '[' is an error at the 65th, not a stack overflow).

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <filesystem>
#include <string>

#include "pipeline/core/error.h"

namespace sylva {

// Deepest nesting of collections (mappings and lists) in a YAML file. A recipe nests about
// 6 deep and a grammar file about 5; 64 leaves room for hand-written structure while every
// recursive reader stays far from the stack's end.
inline constexpr int kMaxYamlDepth = 64;
// Largest YAML file read (recipes, includes, species and grammar files, camera files): a
// generous recipe is a few KiB, a long camera path a few MiB.
inline constexpr uint64_t kMaxYamlFileBytes = uint64_t{16} << 20;

struct YamlFile {
  std::string name;  // the path as the user gave it (used in messages)
  std::filesystem::path path;
  YAML::Node root;
};

// Reads and parses a YAML file. Unreadable or not a regular file (a directory, a FIFO) →
// IoError (NotRegularFileError) without blocking; larger than kMaxYamlFileBytes, a syntax
// error, a duplicate key, a second document or nesting deeper than kMaxYamlDepth →
// InputError listing every such problem at its mark.
YamlFile load_yaml_file(const std::filesystem::path& path);
// Parses YAML text with the same checks; `name` is used in messages.
YamlFile parse_yaml_text(const std::string& text, const std::string& name);

// 1-based location of a node; line 0 when the node has no mark (created in code).
SourceLoc yaml_loc(const std::string& file, const YAML::Node& node);
// Location of character `offset` of a single-line scalar (skips an opening quote).
SourceLoc yaml_scalar_loc(const std::string& file, const YAML::Node& node, size_t offset);

// Human name of a node type for "expected X, found Y" messages.
const char* yaml_type_name(const YAML::Node& node);

}  // namespace sylva
