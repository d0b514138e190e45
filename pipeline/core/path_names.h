#pragma once
// Names that become path components, and paths that must stay inside a folder: the checks
// behind "names that become paths inside the dataset are validated; files a dataset names
// stay inside it" (issue: paths escaping the dataset). In core so that every layer (recipe
// validation, format readers, stages) can use them; pipeline/dataset/layout.h re-exports
// them for the dataset layout.

#include <filesystem>
#include <map>
#include <string>
#include <string_view>

namespace sylva {

// "" when `name` may be one path component of a dataset (a species, shot, model or
// dataset name): 1..128 characters of [A-Za-z0-9._-], not "." or "..", not starting with
// '.' or '-'. Else what is wrong with it, for a message ("contains '/' ...").
std::string component_problem(std::string_view name);
inline bool valid_component(std::string_view name) { return component_problem(name).empty(); }

// True when `path` (relative to `root`, or absolute) stays inside `root` after lexical
// normalisation and after resolving the symbolic links that exist: no ".." out of it, no
// absolute path elsewhere. `root` itself counts as inside.
bool is_inside(const std::filesystem::path& root, const std::filesystem::path& path);

// is_inside for many paths under one root (a scene index names ~10^5 tiles and pages): the
// root and each distinct folder are resolved once, a path's last component only when it is a
// symbolic link itself (one lstat). The same answers as is_inside.
class InsideCheck {
 public:
  explicit InsideCheck(std::filesystem::path root);
  bool operator()(const std::filesystem::path& path);

 private:
  std::filesystem::path root_;
  std::map<std::string, bool> folder_inside_;  // by the folder's path as given
};

}  // namespace sylva
