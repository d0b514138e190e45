#pragma once
// Helpers of the meshing tests: paths, the sylva-lsystem executable, mesh invariants.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <unistd.h>

#include <glm/geometric.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/formats/module_string.h"
#include "pipeline/recipe/species.h"
#include "tests/support/scratch_dir.h"

namespace sylva::mesh::test {

inline std::filesystem::path source_dir() { return SYLVA_SOURCE_DIR; }
inline std::filesystem::path bin_dir() {
  const char* e = std::getenv("SYLVA_BIN_DIR");
  return e ? std::filesystem::path(e) : std::filesystem::path(SYLVA_BINARY_DIR) / "bin";
}
inline std::filesystem::path species_file(const std::string& name) {
  return source_dir() / "recipes" / "species" / (name + ".yaml");
}
inline std::filesystem::path scratch(const std::string& name) {
  return sylva::test::scratch_dir("mesh_test/" + name);
}

inline int run_command(const std::string& cmd) {
  int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

inline const std::vector<std::string>& all_species() {
  static const std::vector<std::string> s{"aspen", "branching", "oak", "pine", "poplar", "twig"};
  return s;
}

// Expands a species file with the sylva-lsystem executable (seed 1, model = variant).
inline ModuleString expand_species(const std::string& name, int iterations, int variant,
                                   const std::filesystem::path& dir) {
  auto out = dir / (name + "_n" + std::to_string(iterations) + "_v" + std::to_string(variant) + ".mods");
  std::string cmd = (bin_dir() / "sylva-lsystem").string() + " " + species_file(name).string() +
                    " -n " + std::to_string(iterations) + " --seed 1 --model " +
                    std::to_string(variant) + " -q -o " + out.string();
  int rc = run_command(cmd);
  EXPECT_EQ(rc, 0) << cmd;
  return read_module_file(out);
}

// glTF/mesh invariants of every primitive: finite, unit normals, tangents orthogonal to
// normals with w = ±1, indices in range.
inline void expect_valid_mesh(const Mesh& m, const std::string& what) {
  ASSERT_FALSE(m.primitives.empty()) << what;
  for (const auto& p : m.primitives) {
    ASSERT_EQ(p.normals.size(), p.positions.size()) << what;
    ASSERT_EQ(p.tangents.size(), p.positions.size()) << what;
    ASSERT_EQ(p.uvs.size(), p.positions.size()) << what;
    ASSERT_EQ(p.indices.size() % 3, 0u) << what;
    size_t bad = 0;
    for (size_t i = 0; i < p.positions.size(); ++i) {
      const auto& v = p.positions[i];
      const auto& n = p.normals[i];
      const auto& t = p.tangents[i];
      bool ok = std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) &&
                std::isfinite(p.uvs[i].x) && std::isfinite(p.uvs[i].y) &&
                std::abs(glm::length(n) - 1) < 1e-4f &&
                std::abs(glm::length(glm::vec3(t)) - 1) < 1e-4f &&
                std::abs(glm::dot(n, glm::vec3(t))) < 1e-3f && std::abs(std::abs(t.w) - 1) == 0;
      if (!ok && bad++ < 3)
        ADD_FAILURE() << what << " " << p.material << " vertex " << i << ": p=(" << v.x << ","
                      << v.y << "," << v.z << ") |n|=" << glm::length(n)
                      << " n.t=" << glm::dot(n, glm::vec3(t)) << " w=" << t.w;
    }
    EXPECT_EQ(bad, 0u) << what << " " << p.material;
    for (uint32_t i : p.indices) ASSERT_LT(i, p.positions.size()) << what;
  }
}

// gltf-validator over files; fails (with the fix) when node_modules is missing.
inline void expect_gltf_valid(const std::vector<std::filesystem::path>& files) {
  auto dir = source_dir() / "tests" / "validators";
  ASSERT_TRUE(std::filesystem::exists(dir / "node_modules" / "gltf-validator"))
      << "gltf-validator is not installed: run `npm install --prefix tests/validators` "
         "in the repository root";
  std::string cmd = "node " + (dir / "validate.js").string();
  for (const auto& f : files) cmd += " " + f.string();
  auto log = files.front().parent_path() / "validator.log";
  int rc = run_command(cmd + " > " + log.string() + " 2>&1");
  std::string text = read_file(log);
  EXPECT_EQ(rc, 0) << text.substr(0, 4000);
  size_t reports = 0, clean = 0;
  for (size_t at = text.find("errors="); at != std::string::npos; at = text.find("errors=", at + 1)) {
    ++reports;
    clean += text.compare(at, 9, "errors=0 ") == 0;
  }
  EXPECT_EQ(reports, files.size()) << text.substr(0, 4000);
  EXPECT_EQ(clean, files.size()) << text.substr(0, 4000);
}

}  // namespace sylva::mesh::test
