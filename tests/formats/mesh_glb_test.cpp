// Mesh .glb version 2 (quantised, meshopt-compressed, tangents derived): round trip within
// the declared precision, determinism, idempotence, the stored-tangent and wide-index
// cases, crack-free neighbouring tiles, writer and reader refusals. Real species meshes and
// real terrain tiles: mesh_precision_test.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <numeric>
#include <algorithm>
#include <array>

#include <unistd.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/formats/mesh_quantize.h"
#include "pipeline/formats/sizes_table.h"
#include "pipeline/formats/tangents.h"
#include "tests/formats/mesh_metrics.h"

using namespace sylva;
using namespace sylva::test;

namespace {

Mesh quad() {
  Mesh m;
  m.name = "quad";
  MeshPrimitive p;
  p.material = "leaf";
  p.double_sided = true;
  p.alpha_mask = true;
  p.positions = {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1.0f / 3}};
  p.normals.assign(4, {0, 1, 0});
  p.tangents.assign(4, {1, 0, 0, -1});  // u along +x, v along +z: cross(N, T) = -z
  p.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1.0f / 3}};  // planar: the tangents are exact
  p.indices = {0, 2, 1, 0, 3, 2};
  m.primitives.push_back(p);
  m.extras = {{"species", "oak"}, {"growth_stage", 3}};
  return m;
}

// A bark-like tube: a ring of 9 vertices (seam duplicated) per level, normals radial with
// a slope, uvs beyond [0, 1] (u up to 2 around, v along 13 m), tangents around the ring.
Mesh tube(int rings = 40, float height = 13.0f, float radius = 0.3f) {
  Mesh m;
  m.name = "tube";
  MeshPrimitive p;
  p.material = "bark";
  const int n = 8;
  for (int r = 0; r < rings; ++r)
    for (int j = 0; j <= n; ++j) {
      const double a = 2 * std::numbers::pi * j / n, y = height * r / (rings - 1);
      const double rad = radius * (1 - 0.5 * r / rings);
      p.positions.emplace_back(rad * std::cos(a) + 0.01 * r, y, rad * std::sin(a));
      p.normals.push_back(glm::normalize(glm::vec3(std::cos(a), 0.02f, std::sin(a))));
      p.tangents.emplace_back(-std::sin(a), 0, std::cos(a), -1.0f);  // cross(N, T) = -y, v along +y
      p.uvs.emplace_back(2.0f * static_cast<float>(j) / n, static_cast<float>(y / 1.5));
    }
  for (int r = 0; r + 1 < rings; ++r)
    for (int j = 0; j < n; ++j) {
      const uint32_t lo = static_cast<uint32_t>(r * (n + 1) + j), hi = lo + n + 1;
      p.indices.insert(p.indices.end(), {lo, lo + 1, hi + 1, hi + 1, hi, lo});
    }
  m.primitives.push_back(p);
  m.extras = {{"lod", 0}, {"units", "metres"}};
  return m;
}

// A terrain-tile-like grid of n × n vertices over [x0, x0 + side] × [z0, z0 + side] (the
// extras `bounds` of a tile) with heights h(x, z) evaluated at global coordinates, so that
// two neighbouring grids share their edge vertices bitwise, as terrain tiles do.
template <class H> Mesh grid_tile(double x0, double z0, double side, int n, H h) {
  Mesh m;
  m.name = "tile";
  MeshPrimitive p;
  p.material = "terrain";
  for (int b = 0; b < n; ++b)
    for (int a = 0; a < n; ++a) {
      const double x = x0 + side * a / (n - 1), z = z0 + side * b / (n - 1);
      const float fx = static_cast<float>(x), fz = static_cast<float>(z);
      const float y = h(fx, fz);
      p.positions.emplace_back(fx, y, fz);
      const float e = 1e-3f;
      const float hx = (h(fx + e, fz) - h(fx - e, fz)) / (2 * e), hz = (h(fx, fz + e) - h(fx, fz - e)) / (2 * e);
      p.normals.push_back(glm::normalize(glm::vec3(-hx, 1, -hz)));
      p.tangents.emplace_back(glm::normalize(glm::vec3(1, hx, 0)), -1.0f);
      p.uvs.emplace_back(fx * 0.25f, fz * 0.25f);
    }
  for (int b = 0; b + 1 < n; ++b)
    for (int a = 0; a + 1 < n; ++a) {
      const uint32_t i = static_cast<uint32_t>(b * n + a);
      const uint32_t u = static_cast<uint32_t>(n);
      p.indices.insert(p.indices.end(), {i, i + u, i + 1, i + 1, i + u, i + u + 1});
    }
  m.primitives.push_back(p);
  m.extras = {{"bounds", {x0, z0, x0 + side, z0 + side}}, {"grid_vertices_per_side", n}};
  return m;
}

Mesh round_trip(const Mesh& m) { return decode_mesh_glb(encode_mesh_glb(m), m.name + ".glb"); }

uint32_t u32_at(const std::string& b, size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}
nlohmann::json glb_json(const std::string& b) { return nlohmann::json::parse(b.substr(20, u32_at(b, 12))); }

}  // namespace

TEST(mesh_glb, quantised_round_trip_within_declared_precision) {
  for (const Mesh& m : {quad(), tube()}) {
    const Mesh back = round_trip(m);
    const RoundTripErrors e = expect_within_bounds(m, back, m.name);
    EXPECT_EQ(back.extras, m.extras);
    // These tangents are exactly what the derivation gives back.
    EXPECT_LT(quantile(e.tangent_deg, 1.0), 0.5) << m.name;
    EXPECT_EQ(e.handedness_flips, 0u) << m.name;
  }
}

// Positions on the 16-bit grid of a 30 m tree are within a quarter millimetre.
TEST(mesh_glb, a_30_m_tree_is_exact_to_half_a_millimetre) {
  Mesh m = tube(200, 30.0f, 0.6f);
  const RoundTripErrors e = expect_within_bounds(m, round_trip(m), "30 m");
  EXPECT_LE(e.position, 0.25e-3);
  EXPECT_LE(e.position_bound, 0.5e-3);
}

TEST(mesh_glb, deterministic_bytes_and_garbage_rejected) {
  EXPECT_EQ(encode_mesh_glb(quad()), encode_mesh_glb(quad()));
  std::string b = encode_mesh_glb(quad());
  EXPECT_THROW(decode_mesh_glb(b.substr(0, b.size() / 2), "half.glb"), InputError);
  EXPECT_THROW(decode_mesh_glb("not a glb", "x.glb"), InputError);
  EXPECT_EQ(mesh_glb_version(b, "q.glb"), kMeshFormatVersion);
}

// A mesh read back is on its grids: writing it again stores the same values, so rereading
// and rewriting a dataset never drifts. (Not always the same bytes: two octahedral codes
// can decode to the same normal.)
TEST(mesh_glb, writing_what_was_read_keeps_every_value) {
  for (const Mesh& m : {quad(), tube(), grid_tile(-50, 25, 12.5, 17, [](float x, float z) {
                          return 3 * std::sin(0.3f * x) * std::cos(0.2f * z);
                        })}) {
    const std::string once = encode_mesh_glb(m);
    const Mesh a = decode_mesh_glb(once, "a.glb");
    const std::string twice = encode_mesh_glb(a);
    const Mesh b = decode_mesh_glb(twice, "b.glb");
    EXPECT_EQ(mesh_glb_version(twice, "b.glb"), kMeshFormatV2);
    ASSERT_EQ(a.primitives.size(), b.primitives.size());
    for (size_t k = 0; k < a.primitives.size(); ++k) {
      EXPECT_EQ(a.primitives[k].positions, b.primitives[k].positions) << m.name;
      EXPECT_EQ(a.primitives[k].normals, b.primitives[k].normals) << m.name;
      EXPECT_EQ(a.primitives[k].uvs, b.primitives[k].uvs) << m.name;
      EXPECT_EQ(a.primitives[k].tangents, b.primitives[k].tangents) << m.name;
      EXPECT_EQ(a.primitives[k].indices, b.primitives[k].indices) << m.name;
    }
  }
}

// The file is standard glTF: both extensions required, POSITION uint16 with its
// dequantisation in the node (uniform scale), no TANGENT, normals octahedral int16.
TEST(mesh_glb, file_layout_is_quantised_gltf) {
  const nlohmann::json j = glb_json(encode_mesh_glb(tube()));
  EXPECT_EQ(j["asset"]["extras"]["sylva_mesh_format"], 2);
  EXPECT_EQ(j["extensionsRequired"], nlohmann::json({"EXT_meshopt_compression", "KHR_mesh_quantization"}));
  const auto& prim = j["meshes"][0]["primitives"][0];
  EXPECT_FALSE(prim["attributes"].contains("TANGENT"));
  EXPECT_EQ(prim["extras"]["tangents"], "derived");
  EXPECT_EQ(j["accessors"][prim["attributes"]["POSITION"].get<size_t>()]["componentType"], 5123);
  EXPECT_EQ(j["accessors"][prim["attributes"]["NORMAL"].get<size_t>()]["componentType"], 5122);
  const auto& s = j["nodes"][0]["scale"];
  EXPECT_EQ(s[0], s[1]);
  EXPECT_EQ(s[1], s[2]);
  EXPECT_EQ(std::exp2(std::round(std::log2(s[0].get<double>()))), s[0].get<double>());  // a power of two
  for (const auto& v : j["bufferViews"]) EXPECT_TRUE(v["extensions"].contains("EXT_meshopt_compression"));
}

// Without uvs (or normals) a tangent cannot be derived: it is stored, octahedral + w.
TEST(mesh_glb, tangents_that_cannot_be_derived_are_stored) {
  Mesh m = quad();
  m.primitives[0].uvs.clear();
  m.primitives[0].tangents = {{1, 0, 0, -1}, {0.6f, 0, 0.8f, 1}, {0, 0, 1, 1}, {-1, 0, 0, -1}};
  const Mesh back = round_trip(m);
  const auto& t = back.primitives.at(0).tangents;
  ASSERT_EQ(t.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_LE(angle_deg(glm::vec3(t[i]), glm::vec3(m.primitives[0].tangents[i])), kNormalBoundDeg);
    EXPECT_EQ(t[i].w, m.primitives[0].tangents[i].w);
  }
  EXPECT_TRUE(glb_json(encode_mesh_glb(m))["meshes"][0]["primitives"][0]["attributes"].contains("TANGENT"));
}

// Over 65535 vertices the indices are uint32 (65535 is uint16's primitive restart).
TEST(mesh_glb, wide_meshes_keep_every_index) {
  const Mesh m = tube(8000, 20.0f, 0.5f);
  ASSERT_GT(m.primitives[0].positions.size(), 65535u);
  const Mesh back = round_trip(m);
  expect_within_bounds(m, back, "wide");
  const nlohmann::json j = glb_json(encode_mesh_glb(m));
  EXPECT_EQ(j["accessors"][j["meshes"][0]["primitives"][0]["indices"].get<size_t>()]["componentType"], 5125);
}

// A billboard (ground cover): four vertices, u along +x, v along +z; the derived tangents
// are the stored ones.
TEST(mesh_glb, billboard_tangents_are_derived_exactly) {
  const Mesh m = billboard_mesh();
  const Mesh back = round_trip(m);
  const RoundTripErrors e = expect_within_bounds(m, back, "billboard");
  EXPECT_EQ(quantile(e.tangent_deg, 1.0), 0.0);
  EXPECT_EQ(back.primitives[0].tangents, m.primitives[0].tangents);
}

// Two neighbouring tiles of one level (same size, heights evaluated at global coordinates)
// share their edge vertices bitwise in float; after writing and reading they still do,
// whatever their height spans, including a tile too steep for uint16 (stored as floats on
// the same grid) beside a flat one.
TEST(mesh_glb, neighbouring_tiles_keep_shared_edges_bitwise) {
  const int n = 33;
  auto check_pair = [&](double side, auto h, const char* what) {
    const Mesh a = grid_tile(0, 0, side, n, h), b = grid_tile(side, 0, side, n, h);
    const Mesh ra = round_trip(a), rb = round_trip(b);
    expect_within_bounds(a, ra, what);
    expect_within_bounds(b, rb, what);
    for (int k = 0; k < n; ++k) {
      const size_t ea = static_cast<size_t>(k * n + n - 1), eb = static_cast<size_t>(k * n);  // a's east, b's west
      ASSERT_EQ(std::memcmp(&a.primitives[0].positions[ea], &b.primitives[0].positions[eb], 12), 0) << what;
      EXPECT_EQ(std::memcmp(&ra.primitives[0].positions[ea], &rb.primitives[0].positions[eb], 12), 0)
          << what << " edge vertex " << k;
      EXPECT_EQ(std::memcmp(&ra.primitives[0].normals[ea], &rb.primitives[0].normals[eb], 12), 0) << what;
      EXPECT_EQ(std::memcmp(&ra.primitives[0].uvs[ea], &rb.primitives[0].uvs[eb], 8), 0) << what;
    }
  };
  // Height spans of 7.9 m and 8.3 m on 6.25 m tiles straddle 2^13 grid steps of 2^-13 m: a
  // grid from each bounding box would differ (and crack); the grid from the tile size does not.
  auto straddle = [](float x, float) { return x < 6.25f ? 1.264f * x : 7.9f + 1.328f * (x - 6.25f); };
  {
    const Mesh a = grid_tile(0, 0, 6.25, n, straddle), b = grid_tile(6.25, 0, 6.25, n, straddle);
    std::array<quant::Range, 3> ra, rb;
    for (const auto& v : a.primitives[0].positions) for (int c = 0; c < 3; ++c) ra[static_cast<size_t>(c)].add(v[c]);
    for (const auto& v : b.primitives[0].positions) for (int c = 0; c < 3; ++c) rb[static_cast<size_t>(c)].add(v[c]);
    EXPECT_NE(quant::finest_grid(ra), quant::finest_grid(rb));  // what a bounding-box grid would do
  }
  check_pair(6.25, straddle, "straddling");
  check_pair(12.5, [](float x, float z) { return 2 * std::sin(0.7f * x + 0.3f * z) + 0.1f * z; }, "rolling");
  // A cliff: 80 m of height on a 12.5 m tile (more than 4 sides) beside a gentle slope.
  check_pair(12.5, [](float x, float) { return x < 12.5f ? 6.4f * x : 80 + 0.01f * (x - 12.5f); }, "cliff");
  const Mesh cliff = grid_tile(0, 0, 12.5, n, [](float x, float) { return 6.4f * x; });
  const nlohmann::json j = glb_json(encode_mesh_glb(cliff));
  EXPECT_EQ(j["accessors"][j["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<size_t>()]["componentType"], 5126);
}

// The grid rules themselves: one value, one grid, one result; finer grids hold coarser ones.
TEST(mesh_glb, grids_are_powers_of_two_and_idempotent) {
  std::array<quant::Range, 1> r;
  r[0].add(-3.25), r[0].add(26.75);
  const int e = quant::finest_grid(r);
  EXPECT_EQ(e, -11);  // 30 m over 65535 steps: 2^-11 m
  EXPECT_TRUE(quant::fits(r, e));
  EXPECT_FALSE(quant::fits(r, e - 1));
  std::array<quant::Range, 1> snapped;
  snapped[0].add(quant::snap(-3.25, e)), snapped[0].add(quant::snap(26.75, e));
  EXPECT_LE(quant::finest_grid(snapped), e);
  EXPECT_EQ(quant::tile_grid(12.5, r), quant::tile_grid(12.5, snapped));
  EXPECT_EQ(quant::tile_grid(6.25, {}), -11);  // 4·6.25/65535 → 2^-11
}

// Non-finite or absurd values are a meshing bug: the writer refuses them (exit 1).
TEST(mesh_glb, non_finite_values_are_refused_by_the_writer) {
  for (int k = 0; k < 4; ++k) {
    Mesh m = quad();
    auto& p = m.primitives[0];
    if (k == 0) p.positions[1].y = std::numeric_limits<float>::quiet_NaN();
    if (k == 1) p.uvs[2].x = std::numeric_limits<float>::infinity();
    if (k == 2) p.normals[0] = glm::vec3(0);
    if (k == 3) p.positions[0].x = 1e31f;
    EXPECT_THROW(encode_mesh_glb(m), InternalError) << k;
  }
}

// A version 1 file holding a non-finite coordinate is refused by the reader (the writer of
// version 2 could not store it).
TEST(mesh_glb, v1_file_with_a_nan_is_refused) {
  std::string b = read_file(std::filesystem::path(SYLVA_SOURCE_DIR) / "tests/data/mesh/v1.glb");
  const float one_and_half = 1.5f, nan = std::numeric_limits<float>::quiet_NaN();
  const size_t bin = 28 + u32_at(b, 12);
  const size_t at = b.find(std::string(reinterpret_cast<const char*>(&one_and_half), 4), bin);
  ASSERT_NE(at, std::string::npos);
  std::memcpy(b.data() + at, &nan, 4);
  EXPECT_THROW(decode_mesh_glb(b, "nan.glb"), InputError);
}

// Reading a version 1 file and writing it again gives a version 2 file within the bounds.
TEST(mesh_glb, v1_files_convert_to_v2_within_bounds) {
  const Mesh v1 = read_mesh_glb(std::filesystem::path(SYLVA_SOURCE_DIR) / "tests/data/mesh/v1.glb");
  const std::string b = encode_mesh_glb(v1);
  EXPECT_EQ(mesh_glb_version(b, "v2.glb"), kMeshFormatV2);
  const Mesh back = decode_mesh_glb(b, "v2.glb");
  expect_within_bounds(v1, back, "v1 → v2");
  EXPECT_TRUE(back.primitives[1].tangents.empty());  // the leaf had none
  EXPECT_EQ(back.primitives[0].tangents.size(), 3u);
}

// The v2 reader refuses what it does not implement instead of guessing.
TEST(mesh_glb, v2_reader_refuses_unknown_required_extensions_and_codecs) {
  const std::string b = encode_mesh_glb(quad());
  auto with_json = [&](const nlohmann::json& j) {
    std::string js = j.dump();
    while (js.size() % 4) js += ' ';
    const size_t bin = 20 + u32_at(b, 12);
    std::string out = b.substr(0, 20) + js + b.substr(bin);
    const uint32_t total = static_cast<uint32_t>(out.size()), jl = static_cast<uint32_t>(js.size());
    std::memcpy(out.data() + 8, &total, 4);
    std::memcpy(out.data() + 12, &jl, 4);
    return out;
  };
  nlohmann::json j = glb_json(b);
  EXPECT_NO_THROW(decode_mesh_glb(with_json(j), "same.glb"));
  nlohmann::json x = j;
  x["extensionsRequired"].push_back("KHR_draco_mesh_compression");
  EXPECT_THROW(decode_mesh_glb(with_json(x), "draco.glb"), InputError);
  x = j;
  x["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["filter"] = "EXPONENTIAL";
  EXPECT_THROW(decode_mesh_glb(with_json(x), "exp.glb"), InputError);
  x = j;
  x["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["count"] = 1u << 30;
  EXPECT_THROW(decode_mesh_glb(with_json(x), "huge.glb"), InputError);
  x = j;
  x["nodes"][0]["rotation"] = {0, 0, 0, 1};
  EXPECT_THROW(decode_mesh_glb(with_json(x), "rotated.glb"), InputError);
  x = j;
  x["buffers"][0]["uri"] = "/etc/passwd";
  EXPECT_THROW(decode_mesh_glb(with_json(x), "uri.glb"), InputError);
  nlohmann::json deep = 0;
  for (int k = 0; k < 100; ++k) deep = nlohmann::json::array({deep});
  x = j;
  x["meshes"][0]["extras"]["deep"] = deep;
  EXPECT_THROW(decode_mesh_glb(with_json(x), "deep.glb"), InputError);
}

TEST(sizes_table, round_trip_and_errors) {
  SizesTable t{"oak", {{0, 8, 0.1, 1.5, 2.0, 1.5, 4.0, 4.2}, {1, 9, 0.15, 2.0, 2.5, 2.0, 5.5, 5.6}}};
  SizesTable back = decode_sizes_csv(encode_sizes_csv(t), "s.csv", "oak");
  ASSERT_EQ(back.stages.size(), 2u);
  EXPECT_EQ(back.stages[1].canopy_top, 5.5);
  EXPECT_EQ(back.stages[0].iterations, 8);
  std::string bad = encode_sizes_csv(t);
  bad.replace(bad.find("0.15"), 4, "nan!");
  try {
    decode_sizes_csv(bad, "s.csv", "oak");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.diagnostics()[0].loc.line, 3);
  }
}

// optimize_vertex_order: the same triangles (vertex values and winding), fewer bytes. The
// leaves of a canopy scattered in a shuffled vertex order (as merged leaf cards may come)
// are what the vertex codec compresses badly until vertices follow the triangles.
TEST(mesh_glb, optimised_vertex_order_keeps_every_triangle_and_shrinks_the_file) {
  Mesh m = tube(60);
  MeshPrimitive& p = m.primitives[0];
  // Shuffle the vertices deterministically and add one no triangle uses.
  const size_t n = p.positions.size();
  std::vector<uint32_t> perm(n);
  for (size_t i = 0; i < n; ++i) perm[i] = static_cast<uint32_t>((i * 7919) % n);
  ASSERT_EQ(std::gcd(size_t{7919}, n), 1u);
  MeshPrimitive s = p;
  for (size_t i = 0; i < n; ++i) {
    s.positions[perm[i]] = p.positions[i];
    s.normals[perm[i]] = p.normals[i];
    s.tangents[perm[i]] = p.tangents[i];
    s.uvs[perm[i]] = p.uvs[i];
  }
  for (auto& i : s.indices) i = perm[i];
  s.positions.push_back({5, 5, 5});
  s.normals.push_back({0, 1, 0});
  s.tangents.push_back({1, 0, 0, 1});
  s.uvs.push_back({0, 0});
  p = s;
  Mesh o = m;
  optimize_vertex_order(o);
  // Every triangle as its three corners (position, normal, uv), rotated to start at its
  // smallest corner: a multiset that must not change.
  auto corners = [](const MeshPrimitive& q) {
    using Corner = std::array<float, 8>;
    std::vector<std::array<Corner, 3>> tris;
    for (size_t t = 0; t < q.indices.size(); t += 3) {
      std::array<Corner, 3> c;
      for (int k = 0; k < 3; ++k) {
        const uint32_t v = q.indices[t + static_cast<size_t>(k)];
        c[static_cast<size_t>(k)] = {q.positions[v].x, q.positions[v].y, q.positions[v].z, q.normals[v].x,
                                     q.normals[v].y,   q.normals[v].z,   q.uvs[v].x,       q.uvs[v].y};
      }
      std::rotate(c.begin(), std::min_element(c.begin(), c.end()), c.end());
      tris.push_back(c);
    }
    std::sort(tris.begin(), tris.end());
    return tris;
  };
  const MeshPrimitive& q = o.primitives[0];
  EXPECT_EQ(corners(q), corners(p));
  EXPECT_EQ(q.positions.size(), n);  // the unused vertex is gone
  EXPECT_EQ(q.normals.size(), n);
  EXPECT_EQ(q.tangents.size(), n);
  EXPECT_EQ(q.uvs.size(), n);
  // Vertices in order of first use.
  uint32_t next = 0;
  for (uint32_t i : q.indices) {
    ASSERT_LE(i, next);
    if (i == next) ++next;
  }
  const size_t before = encode_mesh_glb(m).size(), after = encode_mesh_glb(o).size();
  EXPECT_LT(after, before * 9 / 10) << before << " -> " << after;
  // Idempotent in content: optimising again keeps the triangles.
  Mesh twice = o;
  optimize_vertex_order(twice);
  EXPECT_EQ(corners(twice.primitives[0]), corners(q));
}
