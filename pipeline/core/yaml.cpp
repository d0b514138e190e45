#include "pipeline/core/yaml.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace sylva {

static YamlFile parse(const std::string& text, const std::string& name,
                      const std::filesystem::path& path) {
  YamlFile f;
  f.name = name;
  f.path = path;
  try {
    f.root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw InputError(SourceLoc{name, e.mark.line + 1, e.mark.column + 1},
                     "YAML syntax error: " + e.msg);
  }
  return f;
}

YamlFile load_yaml_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read '" + path.string() + "': " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw IoError("error while reading '" + path.string() + "'");
  return parse(ss.str(), path.string(), path);
}

YamlFile parse_yaml_text(const std::string& text, const std::string& name) {
  return parse(text, name, {});
}

SourceLoc yaml_loc(const std::string& file, const YAML::Node& node) {
  SourceLoc loc{file, 0, 0};
  if (node.IsDefined()) {
    auto m = node.Mark();
    if (m.line >= 0) {
      loc.line = m.line + 1;
      loc.column = m.column + 1;
    }
  }
  return loc;
}

SourceLoc yaml_scalar_loc(const std::string& file, const YAML::Node& node, size_t offset) {
  SourceLoc loc = yaml_loc(file, node);
  if (!loc.known()) return loc;
  // yaml-cpp tags quoted (non-plain) scalars "!"; their text starts one column later.
  int quote = (node.Tag() == "!") ? 1 : 0;
  loc.column += quote + static_cast<int>(offset);
  return loc;
}

const char* yaml_type_name(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null: return "nothing";
    case YAML::NodeType::Scalar: return "a scalar";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Map: return "a mapping";
    default: return "nothing";
  }
}

}  // namespace sylva
