#pragma once
// Helpers of the terrain tests: scratch folders, small recipes, running the executable.

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

namespace sylva::terrain::testing {

namespace fs = std::filesystem;

inline fs::path scratch(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("sylva_terrain_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

inline void write_text(const fs::path& p, const std::string& s) {
  std::ofstream f(p, std::ios::binary);
  f << s;
}

inline std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// A small recipe: w = 8, D = 2, 9 vertices per leaf tile; `terrain_extra` is appended
// inside the terrain section (two-space indented YAML).
inline std::string small_recipe(const std::string& terrain_extra = "") {
  return "sylva_recipe: 1\nname: terrain-test\nseed: 7\nterrain:\n  width: 8\n  depth: 2\n"
         "  tiles:\n    leaf_vertices: 9\n" + terrain_extra;
}

// Every regular file under `dir`, relative path → bytes.
inline std::map<std::string, std::string> tree(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out[fs::relative(e.path(), dir).generic_string()] = slurp(e.path());
  return out;
}

struct RunResult {
  int code = -1;
  std::string output;  // stdout + stderr
};

inline RunResult run_tool(const std::string& args, const fs::path& scratch_dir) {
  const char* bin = std::getenv("SYLVA_BIN_DIR");
  std::string exe = std::string(bin ? bin : SYLVA_BINARY_DIR "/bin") + "/sylva-terrain";
  fs::path log = scratch_dir / "tool_output.txt";
  std::string cmd = "'" + exe + "' -q " + args + " > '" + log.string() + "' 2>&1";
  int status = std::system(cmd.c_str());
  RunResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.output = slurp(log);
  return r;
}

}  // namespace sylva::terrain::testing
