#pragma once
// Helpers of the terrain tests: scratch folders, small recipes, running the executable,
// synthetic twig and rock models.

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "pipeline/formats/mesh_glb.h"
#include "tests/support/scratch_dir.h"

namespace sylva::terrain::testing {

namespace fs = std::filesystem;

inline fs::path scratch(const std::string& name) { return sylva::test::scratch_dir("terrain_" + name); }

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

// A vertical "twig": a thin square tube along +y, as sylva-mesh would write it.
inline Mesh synth_twig() {
  Mesh m;
  m.name = "twig";
  MeshPrimitive p;
  p.material = "bark";
  const float r = 0.2f, len = 6.0f;
  for (int ring = 0; ring < 2; ++ring)
    for (int k = 0; k < 4; ++k) {
      const float a = static_cast<float>(k) * 1.5707964f;
      p.positions.emplace_back(r * std::cos(a), ring * len, r * std::sin(a));
      p.normals.emplace_back(std::cos(a), 0.0f, std::sin(a));
      p.tangents.emplace_back(0.0f, 1.0f, 0.0f, 1.0f);
      p.uvs.emplace_back(k / 4.0f, static_cast<float>(ring));
    }
  for (uint32_t k = 0; k < 4; ++k) {
    uint32_t a = k, b = (k + 1) % 4;
    p.indices.insert(p.indices.end(), {a, b + 4, b, a, a + 4, b + 4});
  }
  m.primitives.push_back(p);
  return m;
}

// A unit cube OBJ with a material and a texture file beside it.
inline void write_rock_obj(const fs::path& dir) {
  write_text(dir / "rock.obj",
             "mtllib rock.mtl\n"
             "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nv -1 2 -1\nv 1 2 -1\nv 1 2 1\nv -1 2 1\n"
             "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
             "usemtl stone\n"
             "f 1/1 2/2 3/3 4/4\nf 5/1 8/2 7/3 6/4\nf 1/1 5/2 6/3 2/4\nf 2/1 6/2 7/3 3/4\n"
             "f 3/1 7/2 8/3 4/4\nf 4/1 8/2 5/3 1/4\n");
  write_text(dir / "rock.mtl", "newmtl stone\nKd 0.5 0.5 0.5\nmap_Kd textures/stone.png\n");
  fs::create_directories(dir / "textures");
  write_text(dir / "textures" / "stone.png", "\x89PNG fake texture bytes");
}


}  // namespace sylva::terrain::testing
