// The compact mesh format (mesh .glb version 2) on what Sylva really stores: every shipped
// species meshed by the real chain (the sylva-lsystem executable, then the mesh library, as
// tests/mesh does) and real terrain tiles (the terrain stage's TileBuilder). Checks the
// declared precision per attribute, measures the derived tangents against the meshing and
// terrain stages' own, and that neighbouring tiles still share their edge vertices bitwise.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include "pipeline/core/atomic_file.h"
#include "stages/mesh/mesh_stage.h"
#include "stages/terrain/terrain_stage.h"
#include "stages/terrain/tiles.h"
#include "tests/formats/mesh_metrics.h"
#include "tests/support/scratch_dir.h"

using namespace sylva;
using namespace sylva::test;
namespace fs = std::filesystem;

namespace {

fs::path source_dir() { return SYLVA_SOURCE_DIR; }
fs::path bin_dir() {
  const char* e = std::getenv("SYLVA_BIN_DIR");
  return e ? fs::path(e) : fs::path(SYLVA_BINARY_DIR) / "bin";
}
fs::path scratch(const std::string& name) {
  return sylva::test::scratch_dir("formats_mesh/" + name);
}

// The module string of a species at `iterations` from the sylva-lsystem executable (seed 1,
// model = variant), as tests/mesh/mesh_test_util.h expands it.
ModuleString expand(const std::string& species, int iterations, int variant, const fs::path& dir) {
  const fs::path out = dir / (species + "_n" + std::to_string(iterations) + ".mods");
  const std::string cmd = (bin_dir() / "sylva-lsystem").string() + " " +
                          (source_dir() / "recipes/species" / (species + ".yaml")).string() + " -n " +
                          std::to_string(iterations) + " --seed 1 --model " + std::to_string(variant) +
                          " -q -o " + out.string();
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return read_module_file(out);
}

// Bytes of the same mesh as version 1 stored it (float32 everything, uint32 indices).
size_t float_bytes(const Mesh& m) {
  size_t b = 0;
  for (const auto& p : m.primitives)
    b += p.positions.size() * 12 + p.normals.size() * 12 + p.tangents.size() * 16 + p.uvs.size() * 8 +
         p.indices.size() * 4;
  return b;
}

struct TangentStats {
  std::vector<double> deg;
  size_t flips = 0;
};

void report(const std::string& what, const TangentStats& t) {
  std::printf("%-28s tangents: %7zu vertices, mean %.3f°, p99 %.2f°, p99.9 %.2f°, max %.2f°, %zu w flips\n",
              what.c_str(), t.deg.size(), [&] {
                double s = 0;
                for (double d : t.deg) s += d;
                return t.deg.empty() ? 0.0 : s / static_cast<double>(t.deg.size());
              }(), quantile(t.deg, 0.99), quantile(t.deg, 0.999), quantile(t.deg, 1.0), t.flips);
}

}  // namespace

// Declared in FORMATS.md ("Mesh files", tangents derived): derived tangents against the
// meshing stage's own, over every LOD of the youngest and oldest growth stage of every
// shipped species. Leaves and needles are planar quads whose uvs follow the stage's frame:
// the derivation must reproduce it. On bark the stage's frame is the ring direction with
// w = +1, which is not the uv gradient where rings twist against each other or the uvs run
// against the heading (aspen, poplar): there the two differ by design and the bound is only
// a guard against regressions.
inline constexpr double kFoliageP99Deg = 0.5, kFoliageP999Deg = 1.0;
inline constexpr double kBarkP99Deg = 40.0, kBarkFlipShare = 0.08;

class formats_mesh_species : public ::testing::TestWithParam<std::string> {};

TEST_P(formats_mesh_species, round_trip_within_declared_precision) {
  const std::string name = GetParam();
  const fs::path dir = scratch(name);
  const Species sp = load_species(source_dir() / "recipes/species" / (name + ".yaml"));
  const int stages = sp.params.growth.max_iterations - sp.params.growth.min_iterations + 1;
  std::map<int, TangentStats> by_lod;
  std::map<std::string, TangentStats> by_material;
  size_t raw = 0, packed = 0;
  for (int s : {0, stages - 1}) {
    const ModuleString mods = expand(name, sp.params.growth.min_iterations + s, 0, dir);
    const mesh::TreeModel t = mesh::make_tree(sp, mods, 1, s, 0, name);
    for (int l = 0; l < mesh::kLodCount; ++l) {
      const Mesh& m = t.lods[static_cast<size_t>(l)];
      const std::string bytes = encode_mesh_glb(m);
      const Mesh back = decode_mesh_glb(bytes, m.name);
      const std::string what = name + " stage " + std::to_string(s) + " lod " + std::to_string(l);
      const RoundTripErrors e = expect_within_bounds(m, back, what);
      std::printf("%-28s %8zu vertices: position %.3g m (bound %.3g), normal %.4f°, uv %.2f of bound, %zu → %zu bytes (%.1f×)\n",
                  what.c_str(), m.vertex_count(), e.position, e.position_bound, e.normal_deg, e.uv_ratio,
                  float_bytes(m), bytes.size(), static_cast<double>(float_bytes(m)) / static_cast<double>(bytes.size()));
      for (size_t k = 0; k < m.primitives.size() && k < back.primitives.size(); ++k) {
        const MeshPrimitive &a = m.primitives[k], &b = back.primitives[k];
        auto& mt = by_material[a.material];
        for (size_t i = 0; i < a.tangents.size() && i < b.tangents.size(); ++i) {
          mt.deg.push_back(angle_deg(glm::vec3(a.tangents[i]), glm::vec3(b.tangents[i])));
          mt.flips += (a.tangents[i].w < 0) != (b.tangents[i].w < 0);
        }
      }
      auto& st = by_lod[l];
      st.deg.insert(st.deg.end(), e.tangent_deg.begin(), e.tangent_deg.end());
      st.flips += e.handedness_flips;
      raw += float_bytes(m), packed += bytes.size();
    }
  }
  TangentStats all;
  for (const auto& [lod, st] : by_lod) {
    report(name + " lod " + std::to_string(lod), st);
    all.deg.insert(all.deg.end(), st.deg.begin(), st.deg.end());
    all.flips += st.flips;
  }
  for (const auto& [material, st] : by_material) report(name + " " + material, st);
  report(name + " all", all);
  std::printf("%-28s %zu float bytes → %zu (%.1f×)\n", name.c_str(), raw, packed,
              static_cast<double>(raw) / static_cast<double>(packed));
  for (const auto& [material, st] : by_material) {
    if (material == "bark") {
      EXPECT_LE(quantile(st.deg, 0.99), kBarkP99Deg) << name << " " << material;
      EXPECT_LE(static_cast<double>(st.flips), kBarkFlipShare * static_cast<double>(st.deg.size())) << name;
    } else {
      EXPECT_LE(quantile(st.deg, 0.99), kFoliageP99Deg) << name << " " << material;
      EXPECT_LE(quantile(st.deg, 0.999), kFoliageP999Deg) << name << " " << material;
      EXPECT_EQ(st.flips, 0u) << name << " " << material;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(all, formats_mesh_species,
                         ::testing::Values("aspen", "branching", "oak", "pine", "poplar", "twig"),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });

namespace {

// A terrain as the terrain stage builds it (tests/terrain/terrain_tiles_test.cpp).
struct Terrain {
  TerrainParams params;
  terrain::TerrainLayout layout;
  std::unique_ptr<terrain::FractalNoise> noise;
  terrain::Heightfield hf;
  std::unique_ptr<terrain::TileBuilder> tiles;

  // The tile builder refers to the members: a Terrain is never copied or moved.
  Terrain(double width, int depth, int leaf, double frequency) {
    params.width = width;
    params.depth = depth;
    if (leaf > 0) params.tiles.leaf_vertices = leaf;
    if (frequency > 0) params.noise.frequency = frequency;  // else the recipe default
    layout = terrain::make_layout(params);
    noise = std::make_unique<terrain::FractalNoise>(terrain::make_noise_settings(params, 3));
    hf = terrain::build_heightfield(layout, *noise);
    tiles = std::make_unique<terrain::TileBuilder>(layout, hf, *noise);
  }
};

}  // namespace

// Every pair of neighbouring tiles of every level shares its edge vertices bitwise after
// writing and reading (positions, normals, uvs), on a rough terrain and on the default
// recipe's (100 m, depth 4). Also: each tile within the declared bounds, and the derived
// tangents against the terrain stage's central differences, at the seams too.
TEST(formats_mesh_terrain, neighbouring_tiles_share_edge_vertices_bitwise) {
  for (const auto& [width, depth, leaf, freq] :
       {std::tuple{20.0, 3, 9, 0.08}, std::tuple{100.0, 4, 0, 0.0}}) {
    const Terrain t(width, depth, leaf, freq);
    TangentStats stored, seam;
    size_t pairs = 0, edge_vertices = 0, raw = 0, packed = 0;
    for (int d = 0; d <= depth; ++d) {
      const int n = t.layout.vertices[static_cast<size_t>(d)];
      const int side = 1 << d;
      std::vector<Mesh> in, back;
      for (int j = 0; j < side; ++j)
        for (int i = 0; i < side; ++i) {
          in.push_back(t.tiles->build({d, i, j}));
          const std::string bytes = encode_mesh_glb(in.back());
          back.push_back(decode_mesh_glb(bytes, in.back().name));
          raw += float_bytes(in.back()), packed += bytes.size();
          const RoundTripErrors e = expect_within_bounds(in.back(), back.back(), in.back().name);
          stored.deg.insert(stored.deg.end(), e.tangent_deg.begin(), e.tangent_deg.end());
          stored.flips += e.handedness_flips;
        }
      auto at = [&](int i, int j) -> size_t { return static_cast<size_t>(j * side + i); };
      for (int j = 0; j < side; ++j)
        for (int i = 0; i < side; ++i)
          for (int dir = 0; dir < 2; ++dir) {  // east neighbour, north neighbour
            const int i2 = i + (dir == 0), j2 = j + (dir == 1);
            if (i2 >= side || j2 >= side) continue;
            const MeshPrimitive &a = in[at(i, j)].primitives[0], &b = in[at(i2, j2)].primitives[0];
            const MeshPrimitive &ra = back[at(i, j)].primitives[0], &rb = back[at(i2, j2)].primitives[0];
            ++pairs;
            for (int k = 0; k < n; ++k) {
              // a's east (north) edge meets b's west (south) edge
              const size_t va = dir == 0 ? static_cast<size_t>(k * n + n - 1) : static_cast<size_t>((n - 1) * n + k);
              const size_t vb = dir == 0 ? static_cast<size_t>(k * n) : static_cast<size_t>(k);
              ASSERT_EQ(std::memcmp(&a.positions[va], &b.positions[vb], 12), 0) << "input tiles differ";
              EXPECT_EQ(std::memcmp(&ra.positions[va], &rb.positions[vb], 12), 0)
                  << "level " << d << " tiles (" << i << "," << j << ")-(" << i2 << "," << j2 << ") vertex " << k;
              EXPECT_EQ(std::memcmp(&ra.normals[va], &rb.normals[vb], 12), 0) << "level " << d;
              EXPECT_EQ(std::memcmp(&ra.uvs[va], &rb.uvs[vb], 8), 0) << "level " << d;
              seam.deg.push_back(angle_deg(glm::vec3(ra.tangents[va]), glm::vec3(rb.tangents[vb])));
              seam.flips += ra.tangents[va].w != rb.tangents[vb].w;
              ++edge_vertices;
            }
          }
    }
    const std::string what = std::to_string(static_cast<int>(width)) + " m depth " + std::to_string(depth);
    std::printf("%s: %zu neighbour pairs, %zu shared edge vertices bitwise; %zu float bytes → %zu (%.1f×)\n",
                what.c_str(), pairs, edge_vertices, raw, packed, static_cast<double>(raw) / static_cast<double>(packed));
    report(what + " vs stored", stored);
    report(what + " across seams", seam);
    EXPECT_GT(pairs, 0u);
  }
}

// Real clients open version 2 files and see what Sylva's reader sees: gltf-validator
// without errors, three.js (GLTFLoader + MeshoptDecoder) positions bitwise equal,
// gltf-transform inspect decodes them (tests/formats/mesh_clients.mjs). Tree LODs of two
// species, a terrain tile, a ground-cover billboard.
TEST(formats_mesh_clients, three_js_gltf_transform_and_validator_read_v2) {
  const fs::path nm = source_dir() / "tests/export/node_modules";
  if (!fs::exists(nm / "three") || !fs::exists(nm / "gltf-validator"))
    GTEST_SKIP() << "npm packages missing: npm install --prefix tests/export";
  const fs::path dir = scratch("clients");
  std::vector<std::pair<fs::path, Mesh>> files;
  for (const std::string name : {"oak", "pine"}) {
    const Species sp = load_species(source_dir() / "recipes/species" / (name + ".yaml"));
    const int last = sp.params.growth.max_iterations - sp.params.growth.min_iterations;
    const mesh::TreeModel t = mesh::make_tree(sp, expand(name, sp.params.growth.min_iterations + last, 0, dir), 1, last, 0, name);
    for (int l : {0, 2}) files.emplace_back(dir / (name + "_lod" + std::to_string(l) + ".glb"), t.lods[static_cast<size_t>(l)]);
  }
  const Terrain terrain(100, 4, 0, 0);
  files.emplace_back(dir / "L2_1_2.glb", terrain.tiles->build({2, 1, 2}));
  files.emplace_back(dir / "grass_lod1.glb", billboard_mesh());

  nlohmann::json expected = nlohmann::json::array();
  for (const auto& [path, m] : files) {
    write_mesh_glb(path, m);
    const Mesh back = read_mesh_glb(path);
    nlohmann::json prims = nlohmann::json::array();
    for (const auto& q : back.primitives) {
      std::vector<double> pos, nor;
      for (const auto& v : q.positions) pos.insert(pos.end(), {v.x, v.y, v.z});
      for (const auto& v : q.normals) nor.insert(nor.end(), {v.x, v.y, v.z});
      prims.push_back({{"positions", pos}, {"normals", nor}, {"indices", q.indices}, {"uvs", q.uvs.size()}});
    }
    expected.push_back({{"file", path.string()}, {"name", back.name}, {"primitives", prims}});
  }
  write_file_atomic(dir / "expected.json", expected.dump());
  const std::string cmd = "node " + (source_dir() / "tests/formats/mesh_clients.mjs").string() + " " +
                          nm.string() + " " + (dir / "expected.json").string() + " > " +
                          (dir / "clients.log").string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  const std::string log = read_file(dir / "clients.log");
  std::printf("%s", log.c_str());
  ASSERT_TRUE(WIFEXITED(rc)) << log;
  if (WEXITSTATUS(rc) == 77) GTEST_SKIP() << log;
  EXPECT_EQ(WEXITSTATUS(rc), 0) << log;
  EXPECT_EQ(log.find("FAIL"), std::string::npos) << log;
}
