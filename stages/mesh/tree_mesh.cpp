#include "stages/mesh/tree_mesh.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include <glm/geometric.hpp>

#include "pipeline/core/error.h"

namespace sylva::mesh {

namespace {

glm::vec3 unit_or(const glm::vec3& v, const glm::vec3& fallback) {
  float len = glm::length(v);
  return len > 1e-20f && std::isfinite(len) ? v / len : fallback;
}
glm::dvec3 unit_or(const glm::dvec3& v, const glm::dvec3& fallback) {
  double len = glm::length(v);
  return len > 1e-300 && std::isfinite(len) ? v / len : fallback;
}

// Any unit vector orthogonal to unit n.
glm::vec3 orthogonal(const glm::vec3& n) {
  glm::vec3 a = std::abs(n.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
  return glm::normalize(glm::cross(n, a));
}

// Tangent from a preferred direction, orthogonalised against the normal, with the
// handedness that makes cross(N, T)·w point along `along` (the v direction).
glm::vec4 tangent_frame(const glm::vec3& n, const glm::vec3& pref, const glm::vec3& along) {
  glm::vec3 t = pref - n * glm::dot(n, pref);
  t = unit_or(t, orthogonal(n));
  float w = glm::dot(glm::cross(n, t), along) >= 0 ? 1.0f : -1.0f;
  return {t, w};
}

// Direction of a ribbon's cross-section at a ring (see build_bark).
glm::dvec3 ribbon_dir(const CrossSection& r, uint8_t twist) { return twist ? r.axis_b : r.axis_a; }

// A sub-model shape prepared for instancing: outline points (x along, z across) and fan
// triangles wound so that their geometric normal is the shape's +y.
struct PreparedShape {
  std::vector<glm::vec2> points;  // (x, z)
  std::vector<uint32_t> tris;
  uint32_t primitive = 0;
  double length = 0, width = 0;
};

PreparedShape prepare(const SubModelShape& s, bool quad) {
  PreparedShape p;
  p.length = s.length;
  p.width = s.width;
  std::vector<glm::vec2> pts;
  for (size_t i = 0; i + 1 < s.outline.size(); i += 2)
    pts.emplace_back(static_cast<float>(s.outline[i]), static_cast<float>(s.outline[i + 1]));
  if (quad || pts.size() < 3) {
    glm::vec2 lo(0, -0.5f), hi(1, 0.5f);
    if (pts.size() >= 3) {
      lo = hi = pts[0];
      for (auto& q : pts) lo = glm::min(lo, q), hi = glm::max(hi, q);
    }
    pts = {{lo.x, lo.y}, {hi.x, lo.y}, {hi.x, hi.y}, {lo.x, hi.y}};
  }
  // Signed area in (x, z): the y component of (p1-p0)×(p2-p0) is z1·x2 − x1·z2 per edge.
  double ny = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    const auto& a = pts[i];
    const auto& b = pts[(i + 1) % pts.size()];
    ny += static_cast<double>(a.y) * b.x - static_cast<double>(a.x) * b.y;
  }
  bool flip = ny < 0;
  for (uint32_t k = 1; k + 1 < pts.size(); ++k) {
    p.tris.push_back(0);
    p.tris.push_back(flip ? k + 1 : k);
    p.tris.push_back(flip ? k : k + 1);
  }
  p.points = std::move(pts);
  return p;
}

std::vector<SubModelInstance> cluster(const std::vector<SubModelInstance>& in, size_t k,
                                      bool pairs) {
  std::vector<SubModelInstance> out;
  out.reserve(in.size() / std::max<size_t>(k, 1) + 1);
  size_t i = 0;
  while (i < in.size()) {
    size_t j = i + 1;
    while (j < in.size() && j - i < k && in[j].model == in[i].model) ++j;
    size_t c = j - i;
    if (c == 1) {
      out.push_back(in[i]);
    } else {
      glm::dvec3 p(0), h(0), u(0);
      double ls = 0, ws = 0;
      for (size_t q = i; q < j; ++q) {
        p += in[q].position, h += in[q].heading, u += in[q].up;
        ls += in[q].length_scale, ws += in[q].width_scale;
      }
      double n = static_cast<double>(c);
      SubModelInstance m;
      m.model = in[i].model;
      m.position = p / n;
      m.heading = unit_or(h, in[i].heading);
      m.up = unit_or(u - m.heading * glm::dot(u, m.heading), glm::dvec3(0));
      if (m.up == glm::dvec3(0)) {
        m.up = unit_or(in[i].up - m.heading * glm::dot(in[i].up, m.heading), glm::dvec3(0));
        if (m.up == glm::dvec3(0)) m.up = glm::dvec3(orthogonal(glm::vec3(m.heading)));
      }
      double size = std::sqrt(n);
      m.length_scale = ls / n * (pairs ? 1.1 : size);
      m.width_scale = ws / n * (pairs ? 2.0 : size);
      out.push_back(m);
    }
    i = j;
  }
  return out;
}

}  // namespace

MeshPrimitive build_bark(const Skeleton& skel, int edges, double scale,
                         const SpeciesGeometry& g) {
  MeshPrimitive p;
  p.material = "bark";
  const bool ribbon = edges == 2;
  p.double_sided = ribbon;
  const uint32_t n = static_cast<uint32_t>(edges);
  const uint32_t ring_verts = ribbon ? 2 : n + 1;
  const uint32_t tip_verts = ribbon ? 1 : n;

  // ---- vertex layout: one block per ring
  std::vector<uint32_t> base(skel.rings.size());
  uint32_t total = 0;
  for (size_t i = 0; i < skel.rings.size(); ++i) {
    base[i] = total;
    total += skel.rings[i].radius == 0 ? tip_verts : ring_verts;
  }
  p.positions.resize(total);
  p.uvs.resize(total);
  // Ribbons turn by 90° at every ring of a strip (alternately along axis a and axis b), so
  // that a branch never vanishes edge-on (the reference's flat ribbons do, §10.15).
  std::vector<uint8_t> twist(ribbon ? skel.rings.size() : 0, 0);
  for (size_t i = 0; ribbon && i < skel.rings.size(); ++i)
    if (skel.rings[i].prev >= 0) twist[i] = twist[static_cast<size_t>(skel.rings[i].prev)] ^ 1;
  std::vector<double> cs(n + 1), sn(n + 1), cs_mid(n), sn_mid(n);
  for (uint32_t j = 0; j <= n; ++j) {
    double a = 2 * std::numbers::pi * j / n;
    cs[j] = std::cos(a), sn[j] = std::sin(a);
    if (j < n) cs_mid[j] = std::cos(a + std::numbers::pi / n), sn_mid[j] = std::sin(a + std::numbers::pi / n);
  }
  cs[n] = 1, sn[n] = 0;  // the seam closes exactly
  const double v_scale = scale / g.bark_texture_length;
  const float rep = static_cast<float>(g.bark_texture_repeats);
  for (size_t i = 0; i < skel.rings.size(); ++i) {
    const CrossSection& r = skel.rings[i];
    const glm::dvec3 c = r.center * scale;
    const double rad = r.radius * scale;
    const float v = static_cast<float>(r.length * v_scale);
    uint32_t b = base[i];
    if (r.radius == 0) {
      for (uint32_t j = 0; j < tip_verts; ++j) {
        p.positions[b + j] = glm::vec3(c);
        p.uvs[b + j] = {ribbon ? 0.5f : rep * (static_cast<float>(j) + 0.5f) / static_cast<float>(n), v};
      }
    } else if (ribbon) {
      const glm::dvec3 d = ribbon_dir(r, twist[i]);
      p.positions[b] = glm::vec3(c - d * rad);
      p.positions[b + 1] = glm::vec3(c + d * rad);
      p.uvs[b] = {0, v};
      p.uvs[b + 1] = {1, v};
    } else {
      for (uint32_t j = 0; j <= n; ++j) {
        p.positions[b + j] = glm::vec3(c + (r.axis_a * cs[j] + r.axis_b * sn[j]) * rad);
        p.uvs[b + j] = {rep * static_cast<float>(j) / static_cast<float>(n), v};
      }
    }
  }

  // ---- faces: quads between consecutive rings of a strip, fans into `%` tips
  size_t segs = skel.segment_count(), tips = skel.closed_count();
  p.indices.reserve(((segs - tips) * 2 + tips) * (ribbon ? 1 : n) * 3);
  auto tri = [&p](uint32_t a, uint32_t b, uint32_t c) {
    p.indices.push_back(a);
    p.indices.push_back(b);
    p.indices.push_back(c);
  };
  std::vector<int32_t> next(skel.rings.size(), -1);
  for (size_t k = 0; k < skel.rings.size(); ++k) {
    const CrossSection& r = skel.rings[k];
    if (r.prev < 0) continue;
    next[static_cast<size_t>(r.prev)] = static_cast<int32_t>(k);
    uint32_t lo = base[static_cast<size_t>(r.prev)], hi = base[k];
    if (ribbon) {
      if (r.radius == 0) {
        tri(lo, lo + 1, hi);
      } else {
        tri(lo, lo + 1, hi + 1);
        tri(hi + 1, hi, lo);
      }
      continue;
    }
    for (uint32_t j = 0; j < n; ++j) {
      if (r.radius == 0) {
        tri(lo + j, lo + j + 1, hi + j);
      } else {
        tri(lo + j, lo + j + 1, hi + j + 1);
        tri(hi + j + 1, hi + j, lo + j);
      }
    }
  }

  // ---- smooth normals: at a ring, the exact normal of a frustum (radial − heading·dr/ds)
  // with dr/ds averaged over the two frusta that share the ring, so seams and joints are
  // continuous and a normal never points inwards, whatever the segment lengths. A `%` cap
  // (zero length) contributes the heading instead, rounding the rim. The tangent is the
  // ring direction (−a sin θ + b cos θ): orthogonal to both radial and heading, hence to
  // the normal, with handedness +1 (cross(radial, tangent) = heading, the v direction).
  p.normals.resize(total);
  p.tangents.resize(total);
  auto slope = [&](const CrossSection& from, const CrossSection& to, bool& cap) {
    double len = glm::length(to.center - from.center);
    cap = !(len > 1e-12 * std::max(1.0, std::abs(to.radius - from.radius)));
    return cap ? 0.0 : (to.radius - from.radius) / len;
  };
  std::vector<float> csf(n + 1), snf(n + 1), csm(n), snm(n);
  for (uint32_t j = 0; j <= n; ++j) {
    csf[j] = static_cast<float>(cs[j]), snf[j] = static_cast<float>(sn[j]);
    if (j < n) csm[j] = static_cast<float>(cs_mid[j]), snm[j] = static_cast<float>(sn_mid[j]);
  }
  for (size_t i = 0; i < skel.rings.size(); ++i) {
    const CrossSection& r = skel.rings[i];
    const uint32_t b = base[i];
    const glm::vec3 h(r.heading);
    if (ribbon) {
      const glm::vec3 d(ribbon_dir(r, twist[i]));
      const glm::vec3 nn = glm::normalize(glm::cross(d, h));
      const glm::vec4 tt = tangent_frame(nn, d, h);
      for (uint32_t j = 0; j < (r.radius == 0 ? 1u : 2u); ++j) p.normals[b + j] = nn, p.tangents[b + j] = tt;
      continue;
    }
    if (r.radius == 0) {  // a `%` cap: faces along the heading
      const CrossSection& q = skel.rings[static_cast<size_t>(r.prev)];
      const glm::vec3 qa(q.axis_a), qb(q.axis_b), qh(q.heading);
      bool cap = false;
      float k = static_cast<float>(slope(q, r, cap));
      for (uint32_t j = 0; j < n; ++j) {
        glm::vec3 radial = qa * csm[j] + qb * snm[j];
        glm::vec3 nn = cap ? qh : glm::normalize(radial - qh * k);
        p.normals[b + j] = nn;
        p.tangents[b + j] = tangent_frame(nn, -qa * snm[j] + qb * csm[j], qh);
      }
      continue;
    }
    const bool has_in = r.prev >= 0, has_out = next[i] >= 0;
    bool cap_in = false, cap_out = false;
    double k_in = has_in ? slope(skel.rings[static_cast<size_t>(r.prev)], r, cap_in) : 0;
    double k_out = has_out ? slope(r, skel.rings[static_cast<size_t>(next[i])], cap_out) : 0;
    const glm::vec3 a(r.axis_a), bb(r.axis_b);
    if (cap_out || cap_in) {  // rim of a cap: mean of the wall normal and the cap normal
      const float k = static_cast<float>(cap_out ? k_in : k_out);
      const glm::vec3 capn = cap_out ? h : -h;
      for (uint32_t j = 0; j <= n; ++j) {
        glm::vec3 radial = a * csf[j] + bb * snf[j];
        glm::vec3 nn = glm::normalize(glm::normalize(radial - h * k) + capn);
        p.normals[b + j] = nn;
        p.tangents[b + j] = tangent_frame(nn, -a * snf[j] + bb * csf[j], h);
      }
      continue;
    }
    const float k = static_cast<float>(has_in && has_out ? 0.5 * (k_in + k_out) : has_in ? k_in : k_out);
    const glm::vec3 hk = h * k;
    for (uint32_t j = 0; j <= n; ++j) {
      glm::vec3 radial = a * csf[j] + bb * snf[j];
      p.normals[b + j] = glm::normalize(radial - hk);
      p.tangents[b + j] = glm::vec4(-a * snf[j] + bb * csf[j], 1.0f);
    }
  }
  return p;
}

namespace {
// The rings of `skel` that satisfy `keep` (whole strips: a strip never changes depth).
template <class Keep> Skeleton select_rings(const Skeleton& skel, Keep keep) {
  Skeleton out;
  std::vector<int32_t> remap(skel.rings.size(), -1);
  for (size_t i = 0; i < skel.rings.size(); ++i) {
    if (!keep(skel.rings[i])) continue;
    CrossSection r = skel.rings[i];
    if (r.prev >= 0) r.prev = remap[static_cast<size_t>(r.prev)];
    remap[i] = static_cast<int32_t>(out.rings.size());
    out.rings.push_back(r);
  }
  return out;
}

void append(MeshPrimitive& to, const MeshPrimitive& from) {
  uint32_t base = static_cast<uint32_t>(to.positions.size());
  to.positions.insert(to.positions.end(), from.positions.begin(), from.positions.end());
  to.normals.insert(to.normals.end(), from.normals.begin(), from.normals.end());
  to.tangents.insert(to.tangents.end(), from.tangents.begin(), from.tangents.end());
  to.uvs.insert(to.uvs.end(), from.uvs.begin(), from.uvs.end());
  to.indices.reserve(to.indices.size() + from.indices.size());
  for (uint32_t i : from.indices) to.indices.push_back(base + i);
}
}  // namespace

MeshPrimitive build_low_bark(const Skeleton& skel, int trunk_edges, int edges, double scale,
                             const SpeciesGeometry& g) {
  if (edges >= trunk_edges) return build_bark(skel, edges, scale, g);
  MeshPrimitive p = build_bark(select_rings(skel, [](const CrossSection& r) { return r.depth == 0; }),
                               trunk_edges, scale, g);
  append(p, build_bark(select_rings(skel, [](const CrossSection& r) { return r.depth > 0; }), edges,
                       scale, g));
  p.double_sided = p.double_sided || edges == 2;
  return p;
}

std::vector<MeshPrimitive> build_sub_models(const std::vector<SubModelInstance>& instances,
                                            double scale, const SpeciesGeometry& g, bool quads) {
  std::vector<MeshPrimitive> prims;
  std::map<std::string, uint32_t> by_material;
  std::vector<PreparedShape> shapes;
  for (const auto& s : g.sub_models) {
    PreparedShape ps = prepare(s, quads);
    auto [it, inserted] = by_material.try_emplace(s.material, static_cast<uint32_t>(prims.size()));
    if (inserted) {
      MeshPrimitive mp;
      mp.material = s.material;
      mp.double_sided = true;
      prims.push_back(std::move(mp));
    }
    ps.primitive = it->second;
    shapes.push_back(std::move(ps));
  }
  // Sizes exactly, then fills (float math: positions are metres, well inside float range).
  std::vector<size_t> nv(prims.size(), 0), ni(prims.size(), 0);
  for (const auto& in : instances) {
    const auto& s = shapes[in.model];
    nv[s.primitive] += s.points.size();
    ni[s.primitive] += s.tris.size();
  }
  for (size_t i = 0; i < prims.size(); ++i) {
    prims[i].positions.resize(nv[i]);
    prims[i].normals.resize(nv[i]);
    prims[i].tangents.resize(nv[i]);
    prims[i].uvs.resize(nv[i]);
    prims[i].indices.resize(ni[i]);
  }
  std::vector<size_t> at_v(prims.size(), 0), at_i(prims.size(), 0);
  const float fscale = static_cast<float>(scale);
  for (const auto& in : instances) {
    const auto& s = shapes[in.model];
    MeshPrimitive& mp = prims[s.primitive];
    const glm::vec3 o = glm::vec3(in.position) * fscale;
    const glm::vec3 hx(in.heading), up(in.up);
    const glm::vec3 x = hx * static_cast<float>(s.length * in.length_scale);
    const glm::vec3 z = glm::cross(hx, up) * static_cast<float>(s.width * in.width_scale);
    const glm::vec3 nn = glm::normalize(up);
    const glm::vec4 tt(glm::normalize(hx - nn * glm::dot(nn, hx)), -1.0f);  // cross(N, T) = −side; v runs along +side
    size_t vb = at_v[s.primitive], ib = at_i[s.primitive];
    for (size_t q = 0; q < s.points.size(); ++q) {
      const glm::vec2 pt = s.points[q];
      mp.positions[vb + q] = o + x * pt.x + z * pt.y;
      mp.normals[vb + q] = nn;
      mp.tangents[vb + q] = tt;
      mp.uvs[vb + q] = {pt.x, pt.y + 0.5f};
    }
    for (size_t q = 0; q < s.tris.size(); ++q) mp.indices[ib + q] = static_cast<uint32_t>(vb) + s.tris[q];
    at_v[s.primitive] += s.points.size();
    at_i[s.primitive] += s.tris.size();
  }
  return prims;
}

std::vector<SubModelInstance> merge_leaf_pairs(const std::vector<SubModelInstance>& in) {
  return cluster(in, 2, true);
}

std::vector<SubModelInstance> cluster_leaves(const std::vector<SubModelInstance>& in, size_t k) {
  return cluster(in, std::max<size_t>(k, 1), false);
}

namespace {
// LOD 2 branches: the skeleton's strips as flat ribbons (2 vertices per ring) keeping every
// `step`-th ring (and each strip's last), the most important strips first (start radius ×
// arc length), as many as the vertex budget allows; the first strip always, reduced to its
// two end rings if need be. O(rings), deterministic.
MeshPrimitive far_branches(const Skeleton& skel, size_t max_vertices, double scale,
                           const SpeciesGeometry& g) {
  constexpr size_t step = 3;
  std::vector<int32_t> next(skel.rings.size(), -1);
  for (size_t k = 0; k < skel.rings.size(); ++k)
    if (skel.rings[k].prev >= 0) next[static_cast<size_t>(skel.rings[k].prev)] = static_cast<int32_t>(k);
  struct Strip {
    size_t first;
    size_t rings;  // excluding a closing tip
    double weight;
  };
  std::vector<Strip> strips;
  for (size_t k = 0; k < skel.rings.size(); ++k) {
    if (skel.rings[k].prev >= 0) continue;
    size_t e = k, count = 1;
    while (next[e] >= 0 && skel.rings[static_cast<size_t>(next[e])].radius > 0)
      e = static_cast<size_t>(next[e]), ++count;
    if (count < 2) continue;
    strips.push_back({k, count, skel.rings[k].radius * skel.rings[e].length});
  }
  std::stable_sort(strips.begin(), strips.end(),
                   [](const Strip& a, const Strip& b) { return a.weight > b.weight; });
  Skeleton mini;
  size_t used = 0;
  const int trunk_edges = std::min(g.edges, 4);
  bool trunk_tube = false;
  for (const auto& st : strips) {
    size_t kept = (st.rings - 1 + step - 1) / step + 1;
    bool first = mini.rings.empty();
    // The trunk axis stays a (coarse) tube when it fits, so that it never vanishes.
    size_t per_ring = 2;
    if (skel.rings[st.first].depth == 0 &&
        used + kept * static_cast<size_t>(trunk_edges + 1) <= max_vertices) {
      per_ring = static_cast<size_t>(trunk_edges + 1);
      trunk_tube = true;
    }
    if (used + per_ring * kept > max_vertices) {
      if (!first) continue;  // a smaller strip may still fit
      kept = 2;              // the main axis, end to end
    }
    size_t stride = kept == 2 ? st.rings - 1 : step;
    size_t r = st.first;
    int32_t prev = -1;
    for (size_t q = 0; q < st.rings; ++q) {
      bool last = q + 1 == st.rings;
      if (q % stride == 0 || last) {
        CrossSection c = skel.rings[r];
        c.prev = prev;
        prev = static_cast<int32_t>(mini.rings.size());
        mini.rings.push_back(c);
      }
      if (!last) r = static_cast<size_t>(next[r]);
    }
    used += per_ring * kept;
  }
  return trunk_tube ? build_low_bark(mini, trunk_edges, 2, scale, g) : build_bark(mini, 2, scale, g);
}
}  // namespace

LodCounts count(const Mesh& m) {
  LodCounts c;
  for (const auto& p : m.primitives) {
    if (p.material == "bark") {
      c.branch_vertices += p.positions.size();
      c.branch_triangles += p.indices.size() / 3;
    } else {
      c.canopy_vertices += p.positions.size();
      c.canopy_triangles += p.indices.size() / 3;
    }
  }
  return c;
}

void rotate_about_x(Mesh& mesh, double degrees) {
  double a = degrees * std::numbers::pi / 180;
  float c = static_cast<float>(std::cos(a)), s = static_cast<float>(std::sin(a));
  auto rot = [&](glm::vec3 v) { return glm::vec3(v.x, c * v.y - s * v.z, s * v.y + c * v.z); };
  for (auto& p : mesh.primitives) {
    for (auto& v : p.positions) v = rot(v);
    for (auto& v : p.normals) v = glm::normalize(rot(v));
    for (auto& v : p.tangents) v = glm::vec4(glm::normalize(rot(glm::vec3(v))), v.w);
  }
}

std::array<Mesh, kLodCount> build_lods(const Skeleton& skel, const SpeciesGeometry& g,
                                       double scale, std::array<LodCounts, kLodCount>* counts) {
  if (skel.segment_count() == 0 && skel.instances.empty())
    throw InputError(SourceLoc{}, "the module string draws nothing (no F with a length, no ~)");
  for (const auto& r : skel.rings)
    if (!std::isfinite(r.center.x + r.center.y + r.center.z + r.radius))
      throw InputError(SourceLoc{}, "the module string produces non-finite geometry");

  std::array<Mesh, kLodCount> lods;
  // LOD 0
  MeshPrimitive bark0 = build_bark(skel, g.edges, scale, g);
  auto subs0 = build_sub_models(skel.instances, scale, g, false);
  // LOD 1
  MeshPrimitive bark1 = build_low_bark(skel, g.edges, std::min(g.low_lod_edges, g.edges), scale, g);
  std::vector<SubModelInstance> merged = skel.instances;
  for (int i = 0; i < g.low_lod_leaf_merges; ++i) merged = merge_leaf_pairs(merged);
  auto subs1 = build_sub_models(merged, scale, g, true);
  // LOD 2: budgets split between bark and canopy in proportion to LOD 0.
  size_t canopy0 = 0;
  for (const auto& p : subs0) canopy0 += p.positions.size();
  const double ratio = g.far_lod_vertex_ratio;
  size_t bark_budget = static_cast<size_t>(std::floor(ratio * static_cast<double>(bark0.positions.size())));
  size_t canopy_budget = static_cast<size_t>(std::floor(ratio * static_cast<double>(canopy0)));
  MeshPrimitive bark2 = far_branches(skel, bark_budget, scale, g);
  std::vector<MeshPrimitive> subs2;
  if (!skel.instances.empty()) {
    size_t k = std::max<size_t>(2, static_cast<size_t>(std::ceil(1.0 / std::max(ratio, 1e-3))));
    for (int attempt = 0; attempt < 64; ++attempt) {
      subs2 = build_sub_models(cluster_leaves(skel.instances, k), scale, g, true);
      size_t v = 0;
      for (const auto& p : subs2) v += p.positions.size();
      if (v <= canopy_budget || k >= skel.instances.size()) break;
      k = k + std::max<size_t>(1, k / 4);
    }
    size_t v = 0;
    for (const auto& p : subs2) v += p.positions.size();
    // Too few leaves to cluster within budget: drop them, unless nothing else is left.
    if (v > canopy_budget && !bark2.indices.empty()) subs2.clear();
  }
  auto assemble = [](Mesh& m, MeshPrimitive&& bark, std::vector<MeshPrimitive>&& subs) {
    if (!bark.indices.empty()) m.primitives.push_back(std::move(bark));
    for (auto& s : subs)
      if (!s.indices.empty()) m.primitives.push_back(std::move(s));
  };
  assemble(lods[0], std::move(bark0), std::move(subs0));
  assemble(lods[1], std::move(bark1), std::move(subs1));
  assemble(lods[2], std::move(bark2), std::move(subs2));
  for (int l = 0; l < kLodCount; ++l) {
    if (g.ground_rotation != 0) rotate_about_x(lods[static_cast<size_t>(l)], g.ground_rotation);
    if (counts) (*counts)[static_cast<size_t>(l)] = count(lods[static_cast<size_t>(l)]);
  }
  return lods;
}

}  // namespace sylva::mesh
