// Mesh .glb version 2 in the renderer: the same test forest stored twice, once as version 2
// (quantised attributes, tangents derived by the reader: what the stages write) and once as
// version 1 (lossless float32 with the tangents the meshes were built with), renders to the
// same frames within the tolerance stated here and in FORMATS.md ("Mesh files").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <glm/common.hpp>
#include <nlohmann/json.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/formats/mesh_glb.h"
#include "render_helpers.h"
#include "tests/support/render_scenes.h"
#include "tests/support/scene_writer.h"

using namespace render_test;
namespace fs = std::filesystem;

namespace {

// A version 1 file as the version 1 writer left it: float32 attributes (tangents stored),
// uint32 indices, no extension and no format key (tests/data/mesh/v1.glb has this layout).
std::string encode_v1(const sylva::Mesh& m) {
  using json = nlohmann::json;
  std::string bin;
  json views = json::array(), accessors = json::array(), materials = json::array(), prims = json::array();
  auto add = [&](const void* data, size_t count, size_t elem, int component, const char* type, int target) {
    while (bin.size() % 4) bin.push_back('\0');
    views.push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", count * elem}, {"target", target}});
    bin.append(static_cast<const char*>(data), count * elem);
    accessors.push_back({{"bufferView", views.size() - 1}, {"componentType", component}, {"count", count}, {"type", type}});
    return accessors.size() - 1;
  };
  for (const auto& p : m.primitives) {
    if (p.positions.empty() || p.indices.empty()) continue;
    json mat = {{"name", p.material}};
    if (p.double_sided) mat["doubleSided"] = true;
    if (p.alpha_mask) mat["alphaMode"] = "MASK";
    materials.push_back(mat);
    json attrs;
    const size_t n = p.positions.size();
    attrs["POSITION"] = add(p.positions.data(), n, 12, 5126, "VEC3", 34962);
    glm::vec3 lo = p.positions[0], hi = p.positions[0];
    for (const auto& v : p.positions) lo = glm::min(lo, v), hi = glm::max(hi, v);
    accessors.back()["min"] = {lo.x, lo.y, lo.z};
    accessors.back()["max"] = {hi.x, hi.y, hi.z};
    if (!p.normals.empty()) attrs["NORMAL"] = add(p.normals.data(), n, 12, 5126, "VEC3", 34962);
    if (!p.tangents.empty()) attrs["TANGENT"] = add(p.tangents.data(), n, 16, 5126, "VEC4", 34962);
    if (!p.uvs.empty()) attrs["TEXCOORD_0"] = add(p.uvs.data(), n, 8, 5126, "VEC2", 34962);
    const size_t idx = add(p.indices.data(), p.indices.size(), 4, 5125, "SCALAR", 34963);
    prims.push_back({{"attributes", attrs}, {"indices", idx}, {"material", materials.size() - 1}, {"mode", 4}});
  }
  while (bin.size() % 4) bin.push_back('\0');
  json doc = {{"asset", {{"version", "2.0"}, {"generator", "sylva (version 1 writer, test)"}}},
              {"buffers", {{{"byteLength", bin.size()}}}},
              {"bufferViews", views},
              {"accessors", accessors},
              {"materials", materials},
              {"meshes", {{{"name", m.name}, {"primitives", prims}, {"extras", m.extras}}}},
              {"nodes", {{{"mesh", 0}, {"name", m.name}}}},
              {"scenes", {{{"nodes", {0}}}}},
              {"scene", 0}};
  std::string text = doc.dump();
  while (text.size() % 4) text.push_back(' ');
  std::string out;
  auto put = [&out](uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
  put(0x46546C67), put(2), put(static_cast<uint32_t>(12 + 8 + text.size() + 8 + bin.size()));
  put(static_cast<uint32_t>(text.size())), put(0x4E4F534A);
  out += text;
  put(static_cast<uint32_t>(bin.size())), put(0x004E4942);
  out += bin;
  return out;
}

// Where write_scene_dataset puts a model's LOD (tests/support/scene_writer.h).
std::string model_path(const sylva::test::TestModel& m, int lod) {
  if (m.kind == sylva::scene::ModelKind::kGroundCover)
    return std::string(sylva::dataset::kTerrainDir) + "/" + sylva::dataset::cover_mesh_name(m.name, lod);
  std::string folder = m.species.empty() ? m.name : m.species;
  std::replace(folder.begin(), folder.end(), '/', '_');
  return sylva::dataset::mesh_species_dir(folder) + "/" + sylva::dataset::lod_mesh_name(m.growth_stage, m.variant, lod);
}

// The scene written as the stages write it (version 2), and again with every mesh replaced
// by its version 1 file.
struct TwoDatasets {
  fs::path v2_scene, v1_scene;
  size_t v1_files = 0;
};

TwoDatasets write_both(const std::string& name, uint64_t seed) {
  const sylva::test::TestScene scene = sylva::test::named_scene(name, seed);
  TwoDatasets d;
  const fs::path a = fresh_dir("mesh_v2_" + name), b = fresh_dir("mesh_v1_" + name);
  d.v2_scene = sylva::test::write_scene_dataset(scene, a);
  d.v1_scene = sylva::test::write_scene_dataset(scene, b);
  auto replace = [&](const std::string& rel, const sylva::Mesh& mesh) {
    EXPECT_EQ(sylva::mesh_glb_version(read_bytes(b / rel), rel), sylva::kMeshFormatV2) << rel;
    sylva::write_file_atomic(b / rel, encode_v1(mesh));
    EXPECT_EQ(sylva::mesh_glb_version(read_bytes(b / rel), rel), sylva::kMeshFormatV1) << rel;
    ++d.v1_files;
  };
  for (const auto& [node, mesh] : scene.tiles) replace(sylva::test::tile_path(scene, node), mesh);
  for (const auto& m : scene.models)
    for (size_t l = 0; l < m.lods.size(); ++l) replace(model_path(m, static_cast<int>(l)), m.lods[l]);
  return d;
}

}  // namespace

// Tolerance (FORMATS.md "Mesh files"): positions move by at most half a grid step (≤ 0.25 mm
// in this scene), normals by ≤ 0.07°, uvs by ≤ 2^-13, tangents follow the uvs. So colour
// differs by little on average and much only where an edge moves across a pixel centre:
// silhouettes, shadow edges and above all the alpha-tested edges of leaves and grass cards,
// where a uv shift moves the cut-out (0.1–0.7 % of the pixels in this scene). Stated: mean
// |ΔRGB| ≤ 0.5 % of the mean value, ≤ 1 % of the pixels beyond 5 % (plus an absolute 0.01),
// ground-truth ids identical on ≥ 99 % of the pixels, and where they agree depth within 1 cm
// on ≥ 99 % of them (a pixel of the same card can see through a moved cut-out).
TEST(render_scene, v2_meshes_render_like_lossless_ones) {
  const TwoDatasets d = write_both("forest-small", 11);
  ASSERT_GT(d.v1_files, 3u);
  const std::string args = " --seed 11 --set render.width=240 --set render.height=136 --frames 1-2 ";
  const fs::path out2 = fresh_dir("mesh_v2_frames"), out1 = fresh_dir("mesh_v1_frames");
  ASSERT_EQ(run_render("--scene " + d.v2_scene.string() + args + "-o " + out2.string(), "", out2 / "log.txt"), 0)
      << read_bytes(out2 / "log.txt");
  ASSERT_EQ(run_render("--scene " + d.v1_scene.string() + args + "-o " + out1.string(), "", out1 / "log.txt"), 0)
      << read_bytes(out1 / "log.txt");
  for (const char* frame : {"frame.0001.exr", "frame.0002.exr"}) {
    SCOPED_TRACE(frame);
    const ExrFrame a = read_exr(out1 / frame), b = read_exr(out2 / frame);
    ASSERT_EQ(a.width, b.width);
    ASSERT_EQ(a.height, b.height);
    const size_t n = static_cast<size_t>(a.width) * static_cast<size_t>(a.height);
    double sum_diff = 0, sum_value = 0, max_depth = 0;
    size_t far = 0, ids = 0, identical = 0, agree = 0, deep = 0;
    for (size_t i = 0; i < n; ++i) {
      bool same = true;
      for (int c = 0; c < 3; ++c) {
        const double x = a.rgba[4 * i + static_cast<size_t>(c)], y = b.rgba[4 * i + static_cast<size_t>(c)];
        sum_diff += std::abs(x - y), sum_value += std::abs(x);
        same = same && x == y;
        if (std::abs(x - y) > 0.05 * std::abs(x) + 0.01) ++far, c = 3;
      }
      identical += same;
      if (a.instance[i] != b.instance[i] || a.cls[i] != b.cls[i]) {
        ++ids;
      } else if (std::isfinite(a.z[i]) && std::isfinite(b.z[i]) && a.z[i] < 1e4f) {
        const double dz = std::abs(a.z[i] - b.z[i]);
        max_depth = std::max(max_depth, dz);
        ++agree, deep += dz > 0.01;
      }
    }
    const double mean_rel = sum_diff / std::max(sum_value, 1e-12);
    std::printf("%s: %zu pixels, %zu identical, mean |ΔRGB| %.4f %% of the mean, %zu beyond 5 %% (%.3f %%), "
                "%zu id changes (%.3f %%), Δdepth > 1 cm on %zu of %zu (max %.3f m)\n",
                frame, n, identical, 100 * mean_rel, far, 100.0 * static_cast<double>(far) / static_cast<double>(n),
                ids, 100.0 * static_cast<double>(ids) / static_cast<double>(n), deep, agree, max_depth);
    EXPECT_LE(mean_rel, 0.005);
    EXPECT_LE(far * 100, n);
    EXPECT_LE(ids * 100, n);
    EXPECT_LE(deep * 100, agree);
  }
}
