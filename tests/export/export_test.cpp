// sylva-export: structure, exact counts, codec round trips, determinism, tiles, errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include <draco/compression/decode.h>
#include <meshoptimizer.h>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/formats/mesh_quantize.h"
#include "pipeline/scene/scene.h"
#include "stages/export/codecs.h"
#include "stages/export/export.h"
#include "stages/export/stage.h"
#include "sylva/version.h"
#include "tests/support/demo_forest.h"
#include "tests/support/scratch_dir.h"

namespace sylva::exporter {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using test::DemoSpec;
using test::make_demo_scene;
using test::tiny_demo;

// ---- helpers -----------------------------------------------------------------------------

struct Glb {
  json doc;
  std::string bin;
};

Glb parse_glb(const std::string& bytes) {
  auto u32 = [&](size_t at) {
    uint32_t v;
    std::memcpy(&v, bytes.data() + at, 4);
    return v;
  };
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  EXPECT_EQ(u32(4), 2u);
  EXPECT_EQ(u32(8), bytes.size());
  const uint32_t json_len = u32(12);
  EXPECT_EQ(bytes.substr(16, 4), "JSON");
  EXPECT_EQ(json_len % 4, 0u);
  Glb g;
  g.doc = json::parse(bytes.substr(20, json_len));
  const size_t bin_at = 20 + json_len;
  if (bin_at < bytes.size()) {
    EXPECT_EQ(bytes.substr(bin_at + 4, 4), std::string("BIN\0", 4));
    g.bin = bytes.substr(bin_at + 8, u32(bin_at));
  }
  return g;
}

std::string_view view_bytes(const Glb& g, int view) {
  const json& v = g.doc["bufferViews"][static_cast<size_t>(view)];
  EXPECT_EQ(v["buffer"], 0);
  return std::string_view(g.bin).substr(v.value("byteOffset", size_t(0)), v["byteLength"].get<size_t>());
}

// Float data of an uncompressed accessor.
std::vector<float> float_accessor(const Glb& g, int index) {
  const json& a = g.doc["accessors"][static_cast<size_t>(index)];
  EXPECT_EQ(a["componentType"], 5126);
  const std::string_view b = view_bytes(g, a["bufferView"].get<int>());
  std::vector<float> out(b.size() / 4);
  std::memcpy(out.data(), b.data(), out.size() * 4);
  return out;
}

// Any float or normalized-short accessor, decoding EXT_meshopt_compression (with its
// EXPONENTIAL / QUATERNION filters) when the view is compressed.
std::vector<float> decoded_accessor(const Glb& g, int index) {
  const json& a = g.doc["accessors"][static_cast<size_t>(index)];
  const json& v = g.doc["bufferViews"][a["bufferView"].get<size_t>()];
  const size_t count = a["count"];
  const int comps = a["type"] == "SCALAR" ? 1 : a["type"] == "VEC3" ? 3 : 4;
  std::vector<uint8_t> raw;
  if (v.contains("extensions")) {
    // the whole view (instance streams of several groups share one), then this accessor's part
    const json& ext = v["extensions"]["EXT_meshopt_compression"];
    const size_t stride = ext["byteStride"], all = ext["count"];
    raw.resize(all * stride);
    const std::string_view src = std::string_view(g.bin).substr(ext["byteOffset"], ext["byteLength"]);
    EXPECT_EQ(meshopt_decodeVertexBuffer(raw.data(), all, stride,
                                         reinterpret_cast<const unsigned char*>(src.data()), src.size()), 0);
    const std::string filter = ext.value("filter", "NONE");
    if (filter == "EXPONENTIAL") meshopt_decodeFilterExp(raw.data(), all, stride);
    if (filter == "QUATERNION") meshopt_decodeFilterQuat(raw.data(), all, stride);
    const size_t at = a.value("byteOffset", size_t(0));
    EXPECT_LE(at + count * stride, raw.size());
    raw = std::vector<uint8_t>(raw.begin() + static_cast<std::ptrdiff_t>(at),
                               raw.begin() + static_cast<std::ptrdiff_t>(at + count * stride));
  } else {
    const std::string_view b = view_bytes(g, a["bufferView"].get<int>());
    raw.assign(b.begin(), b.end());
  }
  std::vector<float> out(count * static_cast<size_t>(comps));
  if (a["componentType"] == 5126) {
    std::memcpy(out.data(), raw.data(), out.size() * 4);
  } else {
    EXPECT_EQ(a["componentType"], 5122);
    EXPECT_TRUE(a.value("normalized", false));
    for (size_t i = 0; i < out.size(); ++i) {
      int16_t h;
      std::memcpy(&h, raw.data() + 2 * i, 2);
      out[i] = std::max(static_cast<float>(h) / 32767.0f, -1.0f);
    }
  }
  return out;
}

std::filesystem::path temp_dir(const std::string& name) {
  return sylva::test::scratch_dir("export_test_" + name);
}

const ExportScene& tiny_scene() {
  static const ExportScene scene = make_demo_scene(tiny_demo(), temp_dir("textures"));
  return scene;
}

ExportParams params_with(const std::string& compression, bool instancing = true) {
  ExportParams p;
  p.compression = compression;
  p.instancing = instancing;
  return p;
}

// Nodes of the scene graph (reachable from scenes[0]).
std::vector<int> scene_nodes(const json& doc) {
  std::vector<int> out, stack;
  for (int n : doc["scenes"][0]["nodes"]) stack.push_back(n);
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    out.push_back(n);
    const json& node = doc["nodes"][static_cast<size_t>(n)];
    if (node.contains("children"))
      for (int c : node["children"]) stack.push_back(c);
  }
  return out;
}

// Mesh name → source mesh of the scene (model LODs are named "<model>#lod<k>").
std::map<std::string, const Mesh*> meshes_by_name(const ExportScene& s) {
  std::map<std::string, const Mesh*> m;
  for (const PooledModel& pm : s.models)
    for (size_t l = 0; l < pm.lods.size(); ++l)
      m[pm.lods.size() > 1 ? pm.name + "#lod" + std::to_string(l) : pm.name] = &pm.lods[l];
  for (const TerrainTile& t : s.terrain) m[t.name] = &t.mesh;
  return m;
}

// ---- structure -----------------------------------------------------------------------------

TEST(export_structure, ExtensionsAssetAndMaterials) {
  ExportStats stats;
  const Glb g = parse_glb(export_glb(tiny_scene(), params_with("draco"), &stats));
  const json& d = g.doc;
  EXPECT_EQ(d["asset"]["version"], "2.0");
  const std::string gen = d["asset"]["generator"];
  EXPECT_NE(gen.find(kVersion), std::string::npos) << gen;
  EXPECT_NE(gen.find("recipe " + tiny_scene().recipe_hash), std::string::npos) << gen;
  const std::set<std::string> used(d["extensionsUsed"].begin(), d["extensionsUsed"].end());
  const std::set<std::string> required(d["extensionsRequired"].begin(), d["extensionsRequired"].end());
  EXPECT_TRUE(used.count("EXT_mesh_gpu_instancing"));
  EXPECT_TRUE(used.count("MSFT_lod"));
  EXPECT_TRUE(used.count("EXT_instance_features"));
  EXPECT_TRUE(used.count("EXT_structural_metadata"));
  EXPECT_EQ(required, (std::set<std::string>{"EXT_meshopt_compression", "KHR_draco_mesh_compression"}));

  std::map<std::string, json> mats;
  for (const json& m : d["materials"]) mats[m["name"]] = m;
  ASSERT_EQ(mats.size(), 4u);
  for (const char* foliage : {"leaf", "grass"}) {
    EXPECT_EQ(mats[foliage]["alphaMode"], "MASK") << foliage;
    EXPECT_EQ(mats[foliage]["doubleSided"], true) << foliage;
  }
  EXPECT_FALSE(mats["bark"].contains("alphaMode"));
  // Every material's texture is embedded as a PNG in the BIN chunk.
  for (auto& [name, m] : mats) {
    ASSERT_TRUE(m["pbrMetallicRoughness"].contains("baseColorTexture")) << name;
    const int tex = m["pbrMetallicRoughness"]["baseColorTexture"]["index"];
    const json& img = d["images"][d["textures"][static_cast<size_t>(tex)]["source"].get<size_t>()];
    EXPECT_EQ(img["mimeType"], "image/png");
    EXPECT_FALSE(img.contains("uri"));
    EXPECT_EQ(view_bytes(g, img["bufferView"]).substr(0, 4), "\x89PNG");
  }
  EXPECT_EQ(stats.meshes, 2u * 3u + 1u + 4u);  // 2 species × 3 LODs, grass, 4 terrain tiles
}

TEST(export_structure, InstancingLodsAndExactCounts) {
  const ExportScene& s = tiny_scene();
  const Glb g = parse_glb(export_glb(s, params_with("draco")));
  const json& d = g.doc;
  size_t instances = 0, tree_instances = 0;
  std::multiset<uint32_t> plant_rows;
  const json& table = d["extensions"]["EXT_structural_metadata"]["propertyTables"][0];
  for (int n : scene_nodes(d)) {
    const json& node = d["nodes"][static_cast<size_t>(n)];
    if (!node.contains("extensions") || !node["extensions"].contains("EXT_mesh_gpu_instancing"))
      continue;
    const json& attrs = node["extensions"]["EXT_mesh_gpu_instancing"]["attributes"];
    const size_t count = d["accessors"][attrs["TRANSLATION"].get<size_t>()]["count"];
    for (const char* a : {"ROTATION", "SCALE"})
      EXPECT_EQ(d["accessors"][attrs[a].get<size_t>()]["count"], count);
    instances += count;
    if (attrs.contains("_FEATURE_ID_0")) {
      tree_instances += count;
      for (float f : decoded_accessor(g, attrs["_FEATURE_ID_0"])) plant_rows.insert(static_cast<uint32_t>(f));
      // A tree group carries its LOD chain; LOD nodes share the instance accessors and stay
      // out of the scene graph.
      ASSERT_TRUE(node["extensions"].contains("MSFT_lod"));
      const json ids = node["extensions"]["MSFT_lod"]["ids"];
      EXPECT_EQ(ids.size(), 2u);
      EXPECT_EQ(node["extras"]["MSFT_screencoverage"].size(), 3u);
      const std::vector<int> in_scene = scene_nodes(d);
      for (int id : ids) {
        EXPECT_EQ(std::count(in_scene.begin(), in_scene.end(), id), 0);
        EXPECT_EQ(d["nodes"][static_cast<size_t>(id)]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"], attrs);
      }
    }
  }
  EXPECT_EQ(instances, s.instance_count());
  EXPECT_EQ(tree_instances, s.plant_count());
  // Every row of the plant table is referenced exactly once.
  ASSERT_EQ(table["count"], s.plant_count());
  for (uint32_t r = 0; r < s.plant_count(); ++r) EXPECT_EQ(plant_rows.count(r), 1u) << r;
  // The plant_id column holds every plant id of the scene once.
  const std::string_view ids = view_bytes(g, table["properties"]["plant_id"]["values"]);
  std::set<uint32_t> got;
  for (size_t i = 0; i < ids.size() / 4; ++i) {
    uint32_t v;
    std::memcpy(&v, ids.data() + 4 * i, 4);
    got.insert(v);
  }
  std::set<uint32_t> want;
  for (const InstanceGroup& gr : s.groups)
    for (const PlantInfo& p : gr.plants) want.insert(p.plant_id);
  EXPECT_EQ(got, want);
}

TEST(export_structure, InstanceTransformsAndSpeciesAreExact) {
  const ExportScene& s = tiny_scene();
  const Glb g = parse_glb(export_glb(s, params_with("none")));
  const json& d = g.doc;
  std::map<std::string, int> node_by_name;
  for (size_t i = 0; i < d["nodes"].size(); ++i)
    if (d["nodes"][i].contains("name")) node_by_name[d["nodes"][i]["name"]] = static_cast<int>(i);
  const json& props = d["extensions"]["EXT_structural_metadata"]["propertyTables"][0]["properties"];
  const std::string_view species = view_bytes(g, props["species"]["values"]);
  const std::string_view offsets = view_bytes(g, props["species"]["stringOffsets"]);
  auto species_of = [&](uint32_t row) {
    uint32_t a, b;
    std::memcpy(&a, offsets.data() + 4 * row, 4);
    std::memcpy(&b, offsets.data() + 4 * row + 4, 4);
    return std::string(species.substr(a, b - a));
  };
  for (const InstanceGroup& gr : s.groups) {
    const json& attrs = d["nodes"][static_cast<size_t>(node_by_name.at(gr.name))]["extensions"]
                         ["EXT_mesh_gpu_instancing"]["attributes"];
    const std::vector<float> t = float_accessor(g, attrs["TRANSLATION"]);
    const std::vector<float> r = float_accessor(g, attrs["ROTATION"]);
    ASSERT_EQ(t.size(), 3 * gr.instances.size());
    for (size_t i = 0; i < gr.instances.size(); ++i) {
      EXPECT_EQ(t[3 * i + 1], gr.instances[i].translation.y);
      EXPECT_EQ(r[4 * i + 3], gr.instances[i].rotation.w);  // glTF order x, y, z, w
      EXPECT_EQ(r[4 * i + 1], gr.instances[i].rotation.y);
    }
    if (gr.plants.empty()) continue;
    const std::vector<float> f = float_accessor(g, attrs["_FEATURE_ID_0"]);
    for (size_t i = 0; i < gr.plants.size(); ++i)
      EXPECT_EQ(species_of(static_cast<uint32_t>(f[i])), gr.plants[i].species);
  }
}

TEST(export_structure, CompressedInstanceStreamsWithinFilterError) {
  const ExportScene& s = tiny_scene();
  const ExportParams params = params_with("draco");
  const Glb g = parse_glb(export_glb(s, params));
  const json& d = g.doc;
  const std::set<std::string> required(d["extensionsRequired"].begin(), d["extensionsRequired"].end());
  EXPECT_EQ(required, (std::set<std::string>{"EXT_meshopt_compression", "KHR_draco_mesh_compression"}));
  std::map<std::string, int> node_by_name;
  for (size_t i = 0; i < d["nodes"].size(); ++i)
    if (d["nodes"][i].contains("name")) node_by_name[d["nodes"][i]["name"]] = static_cast<int>(i);
  const float t_tol = 64.0f / static_cast<float>(1 << params.instances.translation_bits);
  const float q_tol = 2.0f / static_cast<float>(1 << params.instances.rotation_bits);
  const float s_tol = 2.0f / static_cast<float>(1 << params.instances.scale_bits);
  for (const InstanceGroup& gr : s.groups) {
    const json& attrs = d["nodes"][static_cast<size_t>(node_by_name.at(gr.name))]["extensions"]
                         ["EXT_mesh_gpu_instancing"]["attributes"];
    const std::vector<float> t = decoded_accessor(g, attrs["TRANSLATION"]);
    const std::vector<float> r = decoded_accessor(g, attrs["ROTATION"]);
    const std::vector<float> sc = decoded_accessor(g, attrs["SCALE"]);
    ASSERT_EQ(t.size(), 3 * gr.instances.size());
    for (size_t i = 0; i < gr.instances.size(); ++i) {
      const InstanceTransform& x = gr.instances[i];
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(t[3 * i + static_cast<size_t>(c)], x.translation[c], t_tol);
        EXPECT_NEAR(sc[3 * i + static_cast<size_t>(c)], x.scale[c], s_tol);
      }
      // q and -q are the same rotation.
      const float dot = r[4 * i] * x.rotation.x + r[4 * i + 1] * x.rotation.y +
                        r[4 * i + 2] * x.rotation.z + r[4 * i + 3] * x.rotation.w;
      EXPECT_GT(std::abs(dot), 1.0f - q_tol) << gr.name << " " << i;
    }
  }
  // Without instance compression only Draco is required and the streams are exact floats.
  ExportParams raw = params;
  raw.instances.compress = false;
  const Glb g2 = parse_glb(export_glb(s, raw));
  EXPECT_EQ(g2.doc["extensionsRequired"], json::array({"KHR_draco_mesh_compression"}));
}

TEST(export_structure, NoInstancingExpandsEveryInstanceWithExtras) {
  const ExportScene& s = tiny_scene();
  const Glb g = parse_glb(export_glb(s, params_with("draco", false)));
  const json& d = g.doc;
  const std::set<std::string> used(d["extensionsUsed"].begin(), d["extensionsUsed"].end());
  EXPECT_FALSE(used.count("EXT_mesh_gpu_instancing"));
  size_t mesh_nodes = 0;
  std::multiset<uint32_t> plant_ids;
  for (int n : scene_nodes(d)) {
    const json& node = d["nodes"][static_cast<size_t>(n)];
    if (!node.contains("mesh")) continue;
    ++mesh_nodes;
    if (node.contains("extras") && node["extras"].contains("plant_id")) {
      plant_ids.insert(node["extras"]["plant_id"].get<uint32_t>());
      EXPECT_TRUE(node["extras"].contains("species"));
      EXPECT_TRUE(node["extensions"].contains("MSFT_lod"));
    }
  }
  EXPECT_EQ(mesh_nodes, s.instance_count() + s.terrain.size());
  EXPECT_EQ(plant_ids.size(), s.plant_count());
  EXPECT_EQ(std::set<uint32_t>(plant_ids.begin(), plant_ids.end()).size(), s.plant_count());
}

// ---- codecs ------------------------------------------------------------------------------

// Every decoded vertex must match an original vertex (position, normal, uv) within the
// quantisation error; Draco's edgebreaker reorders vertices, so match through a grid.
void expect_draco_matches(const draco::Mesh& dm, const json& ext, const MeshPrimitive& p,
                          const DracoParams& q, bool with_tangents) {
  glm::vec3 lo(1e30f), hi(-1e30f);
  for (const glm::vec3& v : p.positions) lo = glm::min(lo, v), hi = glm::max(hi, v);
  const float range = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  // the stated bound: half of Draco's step at the primitive's bits, and within
  // q.position_error whenever fewer bits than position_bits were enough
  const int bits = draco_position_bits(p, q);
  const float pos_tol = 0.5f * range / static_cast<float>((1 << bits) - 1) * 1.0001f + 1e-6f;
  if (bits < q.position_bits) {
    EXPECT_LE(pos_tol, q.position_error * 1.0001 + 1e-6);
  }
  float uv_range = 0;
  glm::vec2 ulo(1e30f), uhi(-1e30f);
  for (const glm::vec2& u : p.uvs) ulo = glm::min(ulo, u), uhi = glm::max(uhi, u);
  uv_range = std::max(uhi.x - ulo.x, uhi.y - ulo.y);
  const float uv_tol = uv_range / static_cast<float>((1 << q.texcoord_bits) - 1);
  const float normal_tol = 4.0f / static_cast<float>((1 << q.normal_bits) - 1);

  const float cell = std::max(pos_tol * 4, 1e-6f);
  std::map<std::tuple<int, int, int>, std::vector<uint32_t>> grid;
  auto key = [&](const glm::vec3& v) {
    return std::make_tuple(static_cast<int>(std::floor(v.x / cell)), static_cast<int>(std::floor(v.y / cell)),
                           static_cast<int>(std::floor(v.z / cell)));
  };
  for (uint32_t i = 0; i < p.positions.size(); ++i) grid[key(p.positions[i])].push_back(i);
  auto attr = [&](const char* name) -> const draco::PointAttribute* {
    if (!ext["attributes"].contains(name)) return nullptr;
    return dm.GetAttributeByUniqueId(ext["attributes"][name].get<uint32_t>());
  };
  const draco::PointAttribute* pos = attr("POSITION");
  const draco::PointAttribute* nrm = attr("NORMAL");
  const draco::PointAttribute* uv = attr("TEXCOORD_0");
  const draco::PointAttribute* tan = attr("TANGENT");
  ASSERT_TRUE(pos && nrm && uv);
  ASSERT_EQ(tan != nullptr, with_tangents);
  size_t bad = 0;
  for (draco::PointIndex i(0); i < dm.num_points(); ++i) {
    glm::vec3 v, n;
    glm::vec2 t;
    glm::vec4 tg;
    pos->GetMappedValue(i, &v.x);
    nrm->GetMappedValue(i, &n.x);
    uv->GetMappedValue(i, &t.x);
    if (tan) tan->GetMappedValue(i, &tg.x);
    const auto [kx, ky, kz] = key(v);
    bool found = false;
    for (int dx = -1; dx <= 1 && !found; ++dx)
      for (int dy = -1; dy <= 1 && !found; ++dy)
        for (int dz = -1; dz <= 1 && !found; ++dz) {
          auto it = grid.find({kx + dx, ky + dy, kz + dz});
          if (it == grid.end()) continue;
          for (uint32_t o : it->second) {
            const glm::vec3 dp = glm::abs(p.positions[o] - v);
            if (std::max({dp.x, dp.y, dp.z}) > pos_tol) continue;
            if (glm::length(p.normals[o] - n) > normal_tol) continue;
            const glm::vec2 du = glm::abs(p.uvs[o] - t);
            if (std::max(du.x, du.y) > uv_tol) continue;
            if (tan && std::abs(p.tangents[o].w - tg.w) > 0.01f) continue;
            found = true;
            break;
          }
        }
    bad += !found;
  }
  EXPECT_EQ(bad, 0u) << "of " << dm.num_points() << " decoded vertices (pos tol " << pos_tol << ")";
}

TEST(export_codec, DracoRoundTripWithinQuantisation) {
  // export.tangents: false (the default) leaves TANGENT out; true stores it
  for (const bool tangents : {false, true}) {
  const ExportScene& s = tiny_scene();
  ExportParams params = params_with("draco");
  params.tangents = tangents;
  const Glb g = parse_glb(export_glb(s, params));
  const auto sources = meshes_by_name(s);
  size_t checked = 0, fewer_bits = 0;
  for (const json& mesh : g.doc["meshes"]) {
    const Mesh& src = *sources.at(mesh["name"]);
    ASSERT_EQ(mesh["primitives"].size(), src.primitives.size());
    for (size_t k = 0; k < src.primitives.size(); ++k) {
      const json& prim = mesh["primitives"][k];
      const json& ext = prim["extensions"]["KHR_draco_mesh_compression"];
      const std::string_view bytes = view_bytes(g, ext["bufferView"]);
      draco::DecoderBuffer buffer;
      buffer.Init(bytes.data(), bytes.size());
      draco::Decoder decoder;
      auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
      ASSERT_TRUE(decoded.ok()) << decoded.status().error_msg_string();
      const draco::Mesh& dm = *decoded.value();
      const MeshPrimitive& p = src.primitives[k];
      // Accessor counts are the decoded counts; no triangle is lost.
      EXPECT_EQ(g.doc["accessors"][prim["attributes"]["POSITION"].get<size_t>()]["count"], dm.num_points());
      EXPECT_EQ(g.doc["accessors"][prim["indices"].get<size_t>()]["count"], 3 * dm.num_faces());
      EXPECT_EQ(dm.num_faces(), p.indices.size() / 3);
      expect_draco_matches(dm, ext, p, params.draco, tangents);
      fewer_bits += draco_position_bits(p, params.draco) < params.draco.position_bits;
      EXPECT_EQ(prim["attributes"].contains("TANGENT"), tangents);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 2u * 3u * 2u + 1u + 4u);
  EXPECT_GT(fewer_bits, 0u) << "the 1 mm bound gives small primitives fewer bits";
  }
}

// ---- quantised meshopt (KHR_mesh_quantization) --------------------------------------------

// The raw elements of a meshopt-compressed view (filters decoded in place).
std::vector<uint8_t> meshopt_view(const Glb& g, int accessor, size_t* stride_out = nullptr) {
  const json& a = g.doc["accessors"][static_cast<size_t>(accessor)];
  const json& ext = g.doc["bufferViews"][a["bufferView"].get<size_t>()]["extensions"]["EXT_meshopt_compression"];
  const size_t count = ext["count"], stride = ext["byteStride"];
  const std::string_view src = std::string_view(g.bin).substr(ext["byteOffset"], ext["byteLength"]);
  std::vector<uint8_t> out(count * stride);
  const auto* in = reinterpret_cast<const unsigned char*>(src.data());
  const int rc = ext["mode"] == "TRIANGLES"
                     ? meshopt_decodeIndexBuffer(out.data(), count, stride, in, src.size())
                     : meshopt_decodeVertexBuffer(out.data(), count, stride, in, src.size());
  EXPECT_EQ(rc, 0);
  if (ext.value("filter", "") == "OCTAHEDRAL") meshopt_decodeFilterOct(out.data(), count, stride);
  if (stride_out) *stride_out = stride;
  return out;
}

template <class T> T element(const std::vector<uint8_t>& raw, size_t stride, size_t i, size_t c) {
  T v;
  std::memcpy(&v, raw.data() + i * stride + c * sizeof(T), sizeof(T));
  return v;
}

// The demo scene with every position on the mesh files' grid 2^-11 m and every uv on
// 2^-12, as a dataset's meshes are (pipeline/formats/mesh_quantize.h).
ExportScene snapped(ExportScene s) {
  auto snap_mesh = [](Mesh& m) {
    for (MeshPrimitive& p : m.primitives) {
      for (glm::vec3& v : p.positions)
        for (int c = 0; c < 3; ++c) v[c] = static_cast<float>(quant::snap(v[c], -11));
      for (glm::vec2& u : p.uvs)
        for (int c = 0; c < 2; ++c) u[c] = static_cast<float>(quant::snap(u[c], -12));
    }
  };
  for (PooledModel& m : s.models)
    for (Mesh& l : m.lods) snap_mesh(l);
  for (TerrainTile& t : s.terrain) snap_mesh(t.mesh);
  return s;
}

struct QuantErrors {
  double position = 0;  // metres, world space, per component
  double normal_deg = 0;
  double uv = 0;        // texture units, per component
  size_t vertices = 0;
};

// Decodes every mesh node of a quantised meshopt export made without instancing and
// compares each vertex in world space (node TRS over the uint16 positions) with the source
// instance's vertex; normals and uvs (through the material's KHR_texture_transform) with
// the source's. Checks the triangles as well (up to rotation, same winding).
QuantErrors quantized_errors(const ExportScene& s, const Glb& g) {
  const json& d = g.doc;
  QuantErrors err;
  const auto sources = meshes_by_name(s);
  std::map<std::string, const InstanceGroup*> groups;
  for (const InstanceGroup& gr : s.groups) groups[gr.name] = &gr;
  auto check_node = [&](const json& node, const Mesh& src, const InstanceTransform* x) {
    const glm::dvec3 t = node.contains("translation")
                             ? glm::dvec3(node["translation"][0], node["translation"][1], node["translation"][2])
                             : glm::dvec3(0.0);
    const glm::dvec3 sc = node.contains("scale") ? glm::dvec3(node["scale"][0], node["scale"][1], node["scale"][2])
                                                 : glm::dvec3(1.0);
    const glm::dquat r = node.contains("rotation")
                             ? glm::dquat(node["rotation"][3], node["rotation"][0], node["rotation"][1], node["rotation"][2])
                             : glm::dquat(1, 0, 0, 0);
    const json& mesh = d["meshes"][node["mesh"].get<size_t>()];
    EXPECT_EQ(mesh["primitives"].size(), src.primitives.size());
    for (size_t k = 0; k < src.primitives.size(); ++k) {
      const MeshPrimitive& p = src.primitives[k];
      const json& prim = mesh["primitives"][k];
      const json& pa = d["accessors"][prim["attributes"]["POSITION"].get<size_t>()];
      EXPECT_EQ(pa["componentType"], 5123);
      EXPECT_FALSE(pa.value("normalized", false));
      size_t ps = 0, ns = 0, us = 0, is = 0;
      const auto pos = meshopt_view(g, prim["attributes"]["POSITION"], &ps);
      const auto nrm = meshopt_view(g, prim["attributes"]["NORMAL"], &ns);
      const auto uvs = meshopt_view(g, prim["attributes"]["TEXCOORD_0"], &us);
      const auto idx = meshopt_view(g, prim["indices"], &is);
      EXPECT_EQ(ps, 8u);
      EXPECT_FALSE(prim["attributes"].contains("TANGENT"));  // export.tangents: false
      const json& mat = d["materials"][prim["material"].get<size_t>()];
      const json& tt = mat["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"];
      if (mat.contains("normalTexture")) {  // one transform for every texture of the material
        EXPECT_EQ(mat["normalTexture"]["extensions"]["KHR_texture_transform"], tt);
      }
      std::array<int64_t, 3> lo{65535, 65535, 65535}, hi{0, 0, 0};
      for (size_t i = 0; i < p.positions.size(); ++i) {
        glm::dvec3 q, v = glm::dvec3(p.positions[i]);
        for (size_t c = 0; c < 3; ++c) {
          const uint16_t e = element<uint16_t>(pos, ps, i, c);
          q[static_cast<int>(c)] = e;
          lo[c] = std::min<int64_t>(lo[c], e), hi[c] = std::max<int64_t>(hi[c], e);
        }
        const glm::dvec3 got = t + r * (sc * q);
        const glm::dvec3 want = x ? glm::dvec3(x->translation) + glm::dquat(x->rotation) * (glm::dvec3(x->scale) * v) : v;
        const glm::dvec3 dp = glm::abs(got - want);
        err.position = std::max({err.position, dp.x, dp.y, dp.z});
        glm::dvec3 n;
        for (size_t c = 0; c < 3; ++c) n[static_cast<int>(c)] = element<int8_t>(nrm, ns, i, c) / 127.0;
        const double cosine = std::clamp(glm::dot(glm::normalize(n), glm::dvec3(p.normals[i])), -1.0, 1.0);
        err.normal_deg = std::max(err.normal_deg, std::acos(cosine) * 180.0 / M_PI);
        for (size_t c = 0; c < 2; ++c) {
          const double u = tt["offset"][c].get<double>() + tt["scale"][c].get<double>() * element<uint16_t>(uvs, us, i, c);
          err.uv = std::max(err.uv, std::abs(u - p.uvs[i][static_cast<int>(c)]));
        }
        ++err.vertices;
      }
      EXPECT_EQ(pa["min"], json(lo));
      EXPECT_EQ(pa["max"], json(hi));
      for (size_t tri = 0; tri < p.indices.size() / 3; ++tri) {
        uint32_t a[3];
        for (size_t c = 0; c < 3; ++c)
          a[c] = is == 2 ? element<uint16_t>(idx, 2, 3 * tri + c, 0) : element<uint32_t>(idx, 4, 3 * tri + c, 0);
        const uint32_t* o = &p.indices[3 * tri];
        EXPECT_TRUE((a[0] == o[0] && a[1] == o[1] && a[2] == o[2]) ||
                    (a[0] == o[1] && a[1] == o[2] && a[2] == o[0]) ||
                    (a[0] == o[2] && a[1] == o[0] && a[2] == o[1])) << "triangle " << tri;
      }
    }
  };
  size_t nodes = 0;
  for (int n : scene_nodes(d)) {
    const json& node = d["nodes"][static_cast<size_t>(n)];
    if (!node.contains("mesh")) continue;
    const std::string name = node["name"];
    const size_t slash = name.rfind('/');
    if (slash == std::string::npos) {  // a terrain tile, in world coordinates
      check_node(node, *sources.at(name), nullptr);
      ++nodes;
      continue;
    }
    const InstanceGroup& gr = *groups.at(name.substr(0, slash));
    const InstanceTransform& x = gr.instances[std::stoul(name.substr(slash + 1))];
    const PooledModel& model = s.models[gr.model];
    check_node(node, model.lods[0], &x);
    ++nodes;
    if (node.contains("extensions") && node["extensions"].contains("MSFT_lod"))
      for (size_t l = 0; l < node["extensions"]["MSFT_lod"]["ids"].size(); ++l)
        check_node(d["nodes"][node["extensions"]["MSFT_lod"]["ids"][l].get<size_t>()], model.lods[l + 1], &x);
  }
  EXPECT_EQ(nodes, s.instance_count() + s.terrain.size());
  return err;
}

TEST(export_codec, QuantizedMeshoptKeepsTheMeshFilesGridsExactly) {
  // On the mesh files' grids (a dataset's meshes) positions and uvs come back exactly: the
  // only error left is float rounding of the folded node translation (≪ the 0.24 mm a
  // second quantisation on 2^-11 would add).
  const ExportScene s = snapped(tiny_scene());
  ExportParams exact = params_with("meshopt", false);
  exact.meshopt.position_grid = -11, exact.meshopt.texcoord_grid = -12;
  const Glb g = parse_glb(export_glb(s, exact));
  const std::set<std::string> required(g.doc["extensionsRequired"].begin(), g.doc["extensionsRequired"].end());
  EXPECT_TRUE(required.count("KHR_mesh_quantization"));
  EXPECT_TRUE(required.count("EXT_meshopt_compression"));
  const QuantErrors e = quantized_errors(s, g);
  EXPECT_GT(e.vertices, 1000u);
  EXPECT_LT(e.position, 2e-5);
  EXPECT_LT(e.uv, 1e-6);
  EXPECT_LT(e.normal_deg, 1.5);  // int8 octahedral (8 bits): ≤ 1.5° (FORMATS.md)
}

TEST(export_codec, QuantizedMeshoptWithinTheStatedBounds) {
  // The default grids (positions 2^-9 m, uvs 2^-10) over off-grid floats (the demo scene
  // as built): half a grid step per model-space component at most, so ≤ √3 · S · 2^-10 m
  // in world space (any rotation, instance scale S ≤ 2); uvs ≤ 2^-11.
  const ExportScene& s = tiny_scene();
  const Glb g = parse_glb(export_glb(s, params_with("meshopt", false)));
  const QuantErrors e = quantized_errors(s, g);
  double max_scale = 1;
  for (const InstanceGroup& gr : s.groups)
    for (const InstanceTransform& x : gr.instances)
      max_scale = std::max({max_scale, double(x.scale.x), double(x.scale.y), double(x.scale.z)});
  ASSERT_LE(max_scale, 2.0);
  EXPECT_LE(e.position, std::sqrt(3.0) * max_scale * std::ldexp(1.0, -10) + 2e-5);
  EXPECT_GT(e.position, std::ldexp(1.0, -12));  // coarser than the mesh files' grid: not vacuous
  EXPECT_LE(e.uv, std::ldexp(1.0, -11) + 1e-7);
  EXPECT_GT(e.uv, std::ldexp(1.0, -13));
  EXPECT_LT(e.normal_deg, 1.5);
  // A coarser grid (export.meshopt.position_grid = -7): within half its step.
  ExportParams coarse = params_with("meshopt", false);
  coarse.meshopt.position_grid = -7;
  const QuantErrors c = quantized_errors(s, parse_glb(export_glb(s, coarse)));
  EXPECT_LE(c.position, std::sqrt(3.0) * max_scale * std::ldexp(1.0, -8) + 2e-5);
  EXPECT_GT(c.position, e.position);
}

TEST(export_codec, QuantizedMeshoptInstancesCarryTheDequantisation) {
  // Instanced: T' = T + R·(S ⊙ o), S' = S·2^e per instance, the same streams for every
  // LOD node; a vertex placed through the decoded streams lands where the source puts it,
  // within the instance filters' error.
  const ExportScene s = snapped(tiny_scene());
  const ExportParams params = params_with("meshopt");
  const Glb g = parse_glb(export_glb(s, params));
  const Glb flat = parse_glb(export_glb(s, params_with("meshopt", false)));
  const json& d = g.doc;
  std::map<std::string, int> node_by_name, flat_by_name;
  for (size_t i = 0; i < d["nodes"].size(); ++i)
    if (d["nodes"][i].contains("name")) node_by_name[d["nodes"][i]["name"]] = static_cast<int>(i);
  for (size_t i = 0; i < flat.doc["nodes"].size(); ++i)
    if (flat.doc["nodes"][i].contains("name")) flat_by_name[flat.doc["nodes"][i]["name"]] = static_cast<int>(i);
  const float t_tol = 64.0f / static_cast<float>(1 << params.instances.translation_bits);
  const float s_rel = 2.0f / static_cast<float>(1 << params.instances.scale_bits);
  for (const InstanceGroup& gr : s.groups) {
    const json& node = d["nodes"][static_cast<size_t>(node_by_name.at(gr.name))];
    EXPECT_FALSE(node.contains("translation") || node.contains("scale"));  // all in the streams
    const json& attrs = node["extensions"]["EXT_mesh_gpu_instancing"]["attributes"];
    const std::vector<float> t = decoded_accessor(g, attrs["TRANSLATION"]);
    const std::vector<float> sc = decoded_accessor(g, attrs["SCALE"]);
    for (size_t i = 0; i < gr.instances.size(); ++i) {
      // the expanded node of the same instance holds the exact fold
      const json& e = flat.doc["nodes"][static_cast<size_t>(flat_by_name.at(gr.name + "/" + std::to_string(i)))];
      for (size_t c = 0; c < 3; ++c) {
        EXPECT_NEAR(t[3 * i + c], e["translation"][c].get<float>(), t_tol);
        EXPECT_NEAR(sc[3 * i + c], e["scale"][c].get<float>(), s_rel * e["scale"][c].get<float>());
        EXPECT_LT(e["scale"][c].get<float>(), gr.instances[i].scale[static_cast<int>(c)] * 0.01f);
      }
    }
  }
}

TEST(export_codec, DracoIsMuchSmallerThanUncompressed) {
  // A tree of ~50k vertices: geometry dominates the file.
  DemoSpec spec = tiny_demo();
  spec.lod0_vertices = 50000;
  spec.lods = 1;
  spec.grass = 0;
  const ExportScene s = make_demo_scene(spec, {});
  const size_t none = export_glb(s, params_with("none")).size();
  const size_t draco = export_glb(s, params_with("draco")).size();
  const size_t meshopt = export_glb(s, params_with("meshopt")).size();
  EXPECT_LT(draco * 10, none) << draco << " vs " << none;
  EXPECT_LT(meshopt, none);
}

// ---- determinism -----------------------------------------------------------------------

TEST(export_determinism, SameBytesForOneAndTwoThreads) {
  const ExportScene& s = tiny_scene();
  for (const char* c : {"draco", "meshopt", "none"}) {
    std::string one, two;
    {
      tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
      one = export_glb(s, params_with(c));
    }
    {
      tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 2);
      two = export_glb(s, params_with(c));
    }
    EXPECT_EQ(one, two) << c;
    EXPECT_EQ(one, export_glb(s, params_with(c))) << c;
  }
}

// ---- tiles -------------------------------------------------------------------------------

TEST(export_tiles, EveryInstanceInExactlyOneTile) {
  const ExportScene& s = tiny_scene();
  ExportParams p = params_with("draco");
  p.tiles = 1;
  const TiledExport t = export_tiles(s, p);
  ASSERT_FALSE(t.tiles.empty());
  EXPECT_LE(t.tiles.size(), 4u);
  size_t instances = 0;
  std::multiset<uint32_t> plant_ids;
  std::set<std::string> uris;
  for (const TileFile& f : t.tiles) {
    instances += f.instances;
    uris.insert(f.path);
    const Glb g = parse_glb(f.bytes);
    if (!g.doc.contains("extensions")) continue;
    const json& table = g.doc["extensions"]["EXT_structural_metadata"]["propertyTables"][0];
    const std::string_view ids = view_bytes(g, table["properties"]["plant_id"]["values"]);
    for (size_t i = 0; i < ids.size() / 4; ++i) {
      uint32_t v;
      std::memcpy(&v, ids.data() + 4 * i, 4);
      plant_ids.insert(v);
    }
  }
  EXPECT_EQ(instances, s.instance_count());
  EXPECT_EQ(plant_ids.size(), s.plant_count());
  EXPECT_EQ(std::set<uint32_t>(plant_ids.begin(), plant_ids.end()).size(), s.plant_count());
  // The tileset's leaves point at exactly the tile files.
  const json ts = json::parse(t.tileset_json);
  EXPECT_EQ(ts["asset"]["version"], "1.1");
  std::set<std::string> content;
  std::vector<json> stack = {ts["root"]};
  while (!stack.empty()) {
    json n = stack.back();
    stack.pop_back();
    EXPECT_EQ(n["boundingVolume"]["box"].size(), 12u);
    if (n.contains("content")) content.insert(n["content"]["uri"]);
    if (n.contains("children"))
      for (const json& c : n["children"]) stack.push_back(c);
  }
  EXPECT_EQ(content, uris);
}

// ---- scene file and errors ---------------------------------------------------------------

// The demo forest written as a real dataset (scene file, .glb meshes, materials.json) and
// read back through the scene adapter: the same forest, every mesh lossless.
TEST(export_scene_file, TheDemoThroughTheRealSceneFileIsTheSameForest) {
  const fs::path dir = temp_dir("scenefile");
  RunOptions o;
  o.scene = test::write_demo_dataset(tiny_demo(), dir);
  const ExportScene back = load_scene(o);  // materials found at ../materials/materials.json
  const ExportScene& a = tiny_scene();
  EXPECT_EQ(back.instance_count(), a.instance_count());
  EXPECT_EQ(back.plant_count(), a.plant_count());
  EXPECT_EQ(back.terrain.size(), a.terrain.size());
  ASSERT_EQ(back.models.size(), a.models.size());
  for (size_t m = 0; m < a.models.size(); ++m) {
    ASSERT_EQ(back.models[m].lods.size(), a.models[m].lods.size());
    for (size_t l = 0; l < a.models[m].lods.size(); ++l) {
      // The dataset stores meshes as .glb version 2 (quantised, FORMATS.md "Mesh files"): the
      // scene must hold exactly what that file holds.
      const Mesh stored = decode_mesh_glb(encode_mesh_glb(a.models[m].lods[l]), "stored.glb");
      ASSERT_EQ(back.models[m].lods[l].primitives.size(), stored.primitives.size());
      for (size_t p = 0; p < stored.primitives.size(); ++p) {
        const MeshPrimitive& x = stored.primitives[p];
        const MeshPrimitive& y = back.models[m].lods[l].primitives[p];
        EXPECT_TRUE(x.positions == y.positions && x.normals == y.normals && x.uvs == y.uvs &&
                    x.tangents == y.tangents && x.indices == y.indices)
            << "model " << m << " LOD " << l << " primitive " << p << " differs from its mesh file";
      }
    }
  }
  std::multiset<uint32_t> ids_a, ids_b;
  for (const InstanceGroup& g : a.groups)
    for (const PlantInfo& p : g.plants) ids_a.insert(p.plant_id);
  for (const InstanceGroup& g : back.groups)
    for (const PlantInfo& p : g.plants) ids_b.insert(p.plant_id);
  EXPECT_EQ(ids_a, ids_b);
  for (const char* slot : {"bark", "leaf", "grass", "terrain"}) {
    ASSERT_TRUE(back.materials.count(slot)) << slot;
    EXPECT_EQ(back.materials.at(slot).alpha_mask, a.materials.at(slot).alpha_mask) << slot;
    EXPECT_EQ(read_file(back.materials.at(slot).base_color_texture),
              read_file(a.materials.at(slot).base_color_texture)) << slot;
  }
  // and it exports: every plant once, the textures embedded
  const Glb g = parse_glb(export_glb(back, params_with("draco")));
  EXPECT_EQ(g.doc["asset"]["extras"]["plants"], a.plant_count());
  EXPECT_EQ(g.doc["images"].size(), 4u);
}

TEST(export_scene_file, DamagedSceneOrMissingMeshNamesTheFile) {
  const fs::path dir = temp_dir("badscene");
  RunOptions o;
  o.scene = test::write_demo_dataset(tiny_demo(), dir);
  const std::string bytes = read_file(o.scene);
  write_file_atomic(o.scene, bytes.substr(0, bytes.size() / 2));
  try {
    load_scene(o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.sylvascene"), std::string::npos) << e.what();
  }
  write_file_atomic(o.scene, bytes);
  const scene::Scene s = scene::read_scene_file(o.scene);
  const fs::path mesh = o.scene.parent_path() / s.models[0].lods[0];
  fs::remove(mesh);
  try {
    load_scene(o);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(mesh.filename().string()), std::string::npos) << e.what();
  }
  // the scene.yaml stopgap is gone: a file that is not a quadtree scene is invalid input
  write_file_atomic(dir / "scene.yaml", "sylva_export_scene: 1\n");
  o.scene = dir / "scene.yaml";
  EXPECT_THROW(load_scene(o), InputError);
}

TEST(export_errors, InvalidSceneAndParametersAndLimits) {
  ExportScene s = tiny_scene();
  s.groups[0].model = 99;
  EXPECT_THROW(export_glb(s, ExportParams{}), InputError);
  s = tiny_scene();
  s.groups[0].plants.pop_back();
  EXPECT_THROW(export_glb(s, ExportParams{}), InputError);
  s = tiny_scene();
  s.models[0].lods[0].primitives[0].indices[0] = 1u << 30;
  EXPECT_THROW(export_glb(s, ExportParams{}), InputError);

  ExportParams p;
  p.lod_screen_coverage = {0.1, 0.2};
  EXPECT_THROW(export_glb(tiny_scene(), p), InputError);
  p = ExportParams{};
  p.max_instances = 10;
  try {
    export_glb(tiny_scene(), p);
    FAIL() << "expected LimitError";
  } catch (const LimitError& e) {
    EXPECT_NE(std::string(e.what()).find("export.max_instances"), std::string::npos);
  }
  RunOptions o;
  o.sets = {"export.compression=zstd"};
  EXPECT_THROW(resolve_params(o), InputError);
  o.sets = {"export.draco.position_bits=40"};
  EXPECT_THROW(resolve_params(o), InputError);
  o.sets = {"export.draco.position_bits=11"};
  EXPECT_EQ(resolve_params(o).draco.position_bits, 11);
}

TEST(export_errors, MissingTextureIsAnIoErrorAndNothingIsWritten) {
  ExportScene s = tiny_scene();
  s.materials["bark"].base_color_texture = "/nonexistent/bark.png";
  const fs::path dir = temp_dir("notex");
  EXPECT_THROW(write_export(s, ExportParams{}, dir / "forest.glb"), IoError);
  EXPECT_FALSE(fs::exists(dir / "forest.glb"));
}

// ---- the executable ----------------------------------------------------------------------

std::string exe_path() {
  const char* bin = std::getenv("SYLVA_BIN_DIR");
  return std::string(bin ? bin : SYLVA_BINARY_DIR "/bin") + "/sylva-export";
}

int run_exe(const std::string& args) {
  const int rc = std::system((exe_path() + " " + args + " -q 2>/dev/null >/dev/null").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(export_cli, ExportsASceneFileAndMapsErrorsToExitCodes) {
  const fs::path dir = temp_dir("cli");
  const std::string scene = test::write_demo_dataset(tiny_demo(), dir / "dataset").string();
  EXPECT_EQ(run_exe("--scene " + scene + " -o " + (dir / "a/forest.glb").string() + " --threads 1"), 0);
  EXPECT_EQ(run_exe("--scene " + scene + " -o " + (dir / "b/forest.glb").string() + " --threads 2"), 0);
  EXPECT_EQ(read_file(dir / "a/forest.glb"), read_file(dir / "b/forest.glb"));
  EXPECT_EQ(parse_glb(read_file(dir / "a/forest.glb")).doc["asset"]["extras"]["plants"],
            tiny_scene().plant_count());
  // Bad codec → 2, nothing written; unreadable scene → 3; not a scene → 2.
  EXPECT_EQ(run_exe("--scene " + scene + " -o " + (dir / "c/forest.glb").string() + " --compression zip"), 2);
  EXPECT_FALSE(fs::exists(dir / "c/forest.glb"));
  EXPECT_EQ(run_exe("--scene " + (dir / "missing.sylvascene").string() + " -o " + (dir / "d.glb").string()), 3);
  write_file_atomic(dir / "scene.yaml", "sylva_export_scene: 1\n");
  EXPECT_EQ(run_exe("--scene " + (dir / "scene.yaml").string() + " -o " + (dir / "e.glb").string()), 2);
  EXPECT_FALSE(fs::exists(dir / "e.glb"));
  // the demo subcommand left the production exporter
  EXPECT_EQ(run_exe("demo " + (dir / "demo").string()), 2);
  // --tiles writes tileset.json and tiles beside forest.glb.
  EXPECT_EQ(run_exe("--scene " + scene + " -o " + (dir / "t/forest.glb").string() + " --tiles 1"), 0);
  EXPECT_TRUE(fs::exists(dir / "t/tileset.json"));
  EXPECT_TRUE(fs::exists(dir / "t/tiles/1"));
}

// A materials.json naming a map outside its folder (../../../etc/passwd, an absolute path)
// is invalid input (issue 15, defect 6): exit 2 naming the file and the entry, no output.
TEST(export_cli, MaterialMapsOutsideTheDatasetAreRefused) {
  const fs::path dir = temp_dir("escape");
  const std::string scene = test::write_demo_dataset(tiny_demo(), dir / "dataset").string();
  const fs::path set = dir / "dataset/materials/materials.json";
  const std::string good = read_file(set);
  for (const std::string& evil : {"../../../etc/passwd", "/etc/passwd", "../../escape.png"}) {
    std::string bad = good;
    const std::string from = "\"bark_albedo.png\"";
    bad.replace(bad.find(from), from.size(), "\"" + evil + "\"");
    write_file_atomic(set, bad);
    std::string log;
    const std::string cmd = exe_path() + " --scene " + scene + " -o " + (dir / "out/forest.glb").string() + " 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    char buf[4096];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) log.append(buf, n);
    const int st = ::pclose(p);
    EXPECT_EQ(WIFEXITED(st) ? WEXITSTATUS(st) : -1, 2) << evil << "\n" << log;
    EXPECT_NE(log.find("materials.json"), std::string::npos) << log;
    EXPECT_NE(log.find("'bark'"), std::string::npos) << "the entry is named: " << log;
    EXPECT_FALSE(fs::exists(dir / "out/forest.glb")) << evil;
  }
}

// The same recipe and scene in two datasets at different depths (the recipe naming its sky
// by a relative path that differs, as lock files the driver rebased do) give the same
// forest.glb, which names no folder of this machine (issue 15, defect 9).
TEST(export_cli, TheSameInputsAnywhereGiveTheSameBytes) {
  const fs::path root = temp_dir("relocation");
  fs::create_directories(root / "skies");
  fs::copy_file(fs::path(SYLVA_SOURCE_DIR) / "recipes/hdri/forest.exr", root / "skies/forest.exr");
  std::vector<std::string> glbs;
  for (const auto& [sub, sky] : {std::pair<std::string, std::string>{"ref", "../skies/forest.exr"},
                                 {"b/c/X", "../../../skies/forest.exr"}}) {
    const fs::path d = root / sub;
    test::write_demo_dataset(tiny_demo(), d);
    write_file_atomic(d / "recipe.lock.yaml", "sylva_recipe: 1\nname: " + fs::path(sub).filename().string() +
                                                  "\nseed: 4\nrender:\n  hdri: " + sky + "\n");
    const std::string cmd = "cd " + d.string() + " && " + exe_path() +
                            " --recipe recipe.lock.yaml --scene quadtree/scene.sylvascene -o export/forest.glb -q";
    const int st = std::system(cmd.c_str());
    ASSERT_EQ(WIFEXITED(st) ? WEXITSTATUS(st) : -1, 0) << cmd;
    glbs.push_back(read_file(d / "export/forest.glb"));
  }
  EXPECT_TRUE(glbs[0] == glbs[1]) << "forest.glb depends on where the dataset is";
  const json doc = parse_glb(glbs[0]).doc;
  EXPECT_EQ(doc["asset"]["extras"]["recipe_hash"].get<std::string>().size(), 32u);
  for (const std::string& abs : {root.string(), std::string(SYLVA_SOURCE_DIR), fs::temp_directory_path().string() + "/"})
    EXPECT_EQ(glbs[0].find(abs), std::string::npos) << "forest.glb holds " << abs;
}

}  // namespace
}  // namespace sylva::exporter
