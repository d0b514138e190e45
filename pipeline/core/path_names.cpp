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

InsideCheck::InsideCheck(fs::path root) : root_(std::move(root)) {}

bool InsideCheck::operator()(const fs::path& path) {
  const fs::path p = path.is_absolute() ? path : root_ / path;
  const fs::path name = p.filename();
  std::error_code ec;
  // "." / ".." / a trailing separator, or a link: what it names depends on more than its folder
  if (name.empty() || name == "." || name == ".." || fs::is_symlink(fs::symlink_status(p, ec)))
    return is_inside(root_, path);
  // The folder as given (links and ".." resolved by is_inside): a plain name in a folder inside
  // the root (the root included) is inside it.
  auto [it, fresh] = folder_inside_.emplace(p.parent_path().string(), false);
  if (fresh) it->second = is_inside(root_, p.parent_path());
  return it->second;
}

}  // namespace sylva
