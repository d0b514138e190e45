#include "pipeline/core/path_names.h"

namespace sylva {

namespace fs = std::filesystem;

std::string component_problem(std::string_view name) {
  if (name.empty()) return "is empty";
  if (name.size() > 128) return "is longer than 128 characters";
  if (name == "." || name == "..") return "is '" + std::string(name) + "'";
  for (char c : name) {
    if (c == '/' || c == '\\') return std::string("contains '") + c + "' (it names one folder or file, not a path)";
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
          c == '_' || c == '.'))
      return "contains a character other than letters, digits, '-', '_' or '.'";
  }
  if (name.front() == '.') return "starts with '.' (hidden or relative name)";
  if (name.front() == '-') return "starts with '-' (it would read as an option)";
  return "";
}

bool is_inside(const fs::path& root, const fs::path& path) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(root, ec);
  if (ec) r = root.lexically_normal();
  fs::path p = path.is_absolute() ? path : root / path;
  fs::path c = fs::weakly_canonical(p, ec);
  if (ec) c = p.lexically_normal();
  fs::path rel = c.lexically_relative(r);
  if (rel.empty()) return false;
  auto first = rel.begin();
  return first == rel.end() || (first->string() != ".." && !rel.is_absolute());
}

}  // namespace sylva
