#pragma once
// Errors between a mesh and the same mesh read back from its version 2 file, against the
// bounds FORMATS.md declares ("Tree meshes": precision of the compact format).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <string>
#include <tuple>
#include <vector>

#include <glm/geometric.hpp>

#include "pipeline/formats/mesh_glb.h"

namespace sylva::test {

// Declared bounds (FORMATS.md).
inline constexpr double kNormalBoundDeg = 0.07;  // 12-bit octahedral, int16 storage (0.061° measured)

// max(L/65535, 2^-12 m), L the largest bounding-box side of every primitive's positions
// together; for a terrain tile (extras `bounds`) 4·side/65535.
inline double position_bound(const Mesh& m) {
  if (m.extras.is_object() && m.extras.contains("bounds")) {
    const auto& b = m.extras["bounds"];
    return 4 * std::max(b[2].get<double>() - b[0].get<double>(), b[3].get<double>() - b[1].get<double>()) / 65535.0;
  }
  glm::dvec3 lo(1e300), hi(-1e300);
  for (const auto& p : m.primitives)
    for (const auto& v : p.positions) lo = glm::min(lo, glm::dvec3(v)), hi = glm::max(hi, glm::dvec3(v));
  const glm::dvec3 e = hi - lo;
  return std::max(std::max({e.x, e.y, e.z, 0.0}) / 65535.0, std::ldexp(1.0, -12));  // grid ≥ 2^-11 m
}

// max(range/65535, 2^-13) of one uv axis of a primitive (the grid is never finer than 2^-12).
inline double uv_bound(const MeshPrimitive& p, int axis) {
  double lo = 1e300, hi = -1e300;
  for (const auto& v : p.uvs) lo = std::min(lo, double{v[axis]}), hi = std::max(hi, double{v[axis]});
  return p.uvs.empty() ? 0.0 : std::max((hi - lo) / 65535.0, std::ldexp(1.0, -13));
}

inline double angle_deg(const glm::vec3& a, const glm::vec3& b) {
  const double c = glm::dot(glm::normalize(glm::dvec3(a)), glm::normalize(glm::dvec3(b)));
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

// The triangles of `a` and `b` are the same, in the same order, each possibly rotated
// (the meshopt triangle codec keeps the winding).
inline bool same_triangles(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b) {
  if (a.size() != b.size()) return false;
  for (size_t k = 0; k + 2 < a.size(); k += 3) {
    bool ok = false;
    for (int r = 0; r < 3 && !ok; ++r)
      ok = a[k] == b[k + static_cast<size_t>(r)] && a[k + 1] == b[k + static_cast<size_t>((r + 1) % 3)] &&
           a[k + 2] == b[k + static_cast<size_t>((r + 2) % 3)];
    if (!ok) return false;
  }
  return true;
}

struct RoundTripErrors {
  double position = 0;     // max |Δ| of any axis, metres
  double position_bound = 0;
  double normal_deg = 0;   // max angle
  double uv_ratio = 0;     // max |Δuv| / (range/65535) of any axis (≤ 1 within bounds)
  std::vector<double> tangent_deg;  // angle between written and derived tangents, per vertex
  size_t handedness_flips = 0;      // w differs
};

// Compares `in` with `back` = decode(encode(in)); fails the test where a declared bound is
// broken or the structure differs. Tangent differences are returned, not checked.
inline RoundTripErrors expect_within_bounds(const Mesh& in, const Mesh& back, const std::string& what) {
  RoundTripErrors e;
  e.position_bound = position_bound(in);
  EXPECT_EQ(back.name, in.name) << what;
  EXPECT_EQ(back.extras, in.extras) << what;
  std::vector<const MeshPrimitive*> kept;
  for (const auto& p : in.primitives)
    if (!p.positions.empty() && !p.indices.empty()) kept.push_back(&p);
  EXPECT_EQ(back.primitives.size(), kept.size()) << what;
  if (back.primitives.size() != kept.size()) return e;
  for (size_t k = 0; k < kept.size(); ++k) {
    const MeshPrimitive &a = *kept[k], &b = back.primitives[k];
    const std::string w = what + " " + a.material;
    EXPECT_EQ(b.material, a.material) << w;
    EXPECT_EQ(b.double_sided, a.double_sided) << w;
    EXPECT_EQ(b.alpha_mask, a.alpha_mask) << w;
    if (b.positions.size() != a.positions.size()) {
      ADD_FAILURE() << w << ": " << b.positions.size() << " positions read back of " << a.positions.size();
      return e;
    }
    EXPECT_EQ(b.normals.size(), a.normals.size()) << w;
    EXPECT_EQ(b.uvs.size(), a.uvs.size()) << w;
    EXPECT_EQ(b.tangents.size(), a.tangents.size()) << w;
    EXPECT_TRUE(same_triangles(a.indices, b.indices)) << w;
    const double uvb[2] = {uv_bound(a, 0), uv_bound(a, 1)};
    for (size_t i = 0; i < a.positions.size(); ++i) {
      for (int c = 0; c < 3; ++c)
        e.position = std::max(e.position, std::abs(double{a.positions[i][c]} - double{b.positions[i][c]}));
      if (i < a.normals.size() && i < b.normals.size()) {
        e.normal_deg = std::max(e.normal_deg, angle_deg(a.normals[i], b.normals[i]));
        EXPECT_NEAR(glm::length(b.normals[i]), 1.0f, 1e-6f) << w;
      }
      if (i < a.uvs.size() && i < b.uvs.size())
        for (int c = 0; c < 2; ++c) {
          const double bound = uvb[c];
          const double d = std::abs(double{a.uvs[i][c]} - double{b.uvs[i][c]});
          e.uv_ratio = std::max(e.uv_ratio, bound > 0 ? d / bound : (d > 0 ? 1e9 : 0.0));
        }
      if (i < a.tangents.size() && i < b.tangents.size()) {
        const glm::vec4 &ta = a.tangents[i], &tb = b.tangents[i];
        e.tangent_deg.push_back(angle_deg(glm::vec3(ta), glm::vec3(tb)));
        e.handedness_flips += (ta.w < 0) != (tb.w < 0);
        EXPECT_NEAR(glm::length(glm::vec3(tb)), 1.0f, 1e-5f) << w;
        EXPECT_EQ(std::abs(tb.w), 1.0f) << w;
        if (i < b.normals.size()) {
          EXPECT_LT(std::abs(glm::dot(glm::vec3(tb), b.normals[i])), 1e-5f) << w;
        }
      }
    }
  }
  EXPECT_LE(e.position, e.position_bound) << what;
  EXPECT_LE(e.normal_deg, kNormalBoundDeg) << what;
  EXPECT_LE(e.uv_ratio, 1.0) << what;
  return e;
}

// The q-quantile of `v` (0 when empty).
inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5))];
}

// A ground-cover billboard ("grass_lod1"): one double-sided, alpha-masked quad facing +z,
// u along +x and v along +y, with the tangents the reader must derive from them.
inline Mesh billboard_mesh() {
  Mesh m;
  m.name = "grass_lod1";
  MeshPrimitive p;
  p.material = "grass";
  p.double_sided = p.alpha_mask = true;
  p.positions = {{-0.5f, 0, 0}, {0.5f, 0, 0}, {0.5f, 0.6f, 0}, {-0.5f, 0.6f, 0}};
  p.normals.assign(4, {0, 0, 1});
  p.tangents.assign(4, {1, 0, 0, 1});
  p.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  p.indices = {0, 1, 2, 0, 2, 3};
  m.primitives.push_back(p);
  return m;
}

}  // namespace sylva::test
