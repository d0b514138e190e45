#include "pipeline/scene/far_lod.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <vector>

#include <glm/geometric.hpp>

namespace sylva::scene {
namespace {

// Directions with fewer leaf vertices than this take their radius from their neighbours.
constexpr size_t kMinCellSamples = 3;
constexpr double kPi = 3.14159265358979323846;

struct Icosphere {
  std::vector<glm::dvec3> dirs;               // unit
  std::vector<std::array<uint32_t, 3>> tris;  // counter-clockwise from outside
  std::vector<std::vector<uint32_t>> adj;     // neighbours, ascending
};

Icosphere make_icosphere(int subdivisions) {
  Icosphere s;
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  for (const glm::dvec3& v : {glm::dvec3(-1, t, 0), glm::dvec3(1, t, 0), glm::dvec3(-1, -t, 0),
                              glm::dvec3(1, -t, 0), glm::dvec3(0, -1, t), glm::dvec3(0, 1, t),
                              glm::dvec3(0, -1, -t), glm::dvec3(0, 1, -t), glm::dvec3(t, 0, -1),
                              glm::dvec3(t, 0, 1), glm::dvec3(-t, 0, -1), glm::dvec3(-t, 0, 1)})
    s.dirs.push_back(glm::normalize(v));
  s.tris = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
            {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
            {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int k = 0; k < subdivisions; ++k) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      const auto key = std::minmax(a, b);
      auto [it, fresh] = mid.emplace(key, static_cast<uint32_t>(s.dirs.size()));
      if (fresh) s.dirs.push_back(glm::normalize(s.dirs[a] + s.dirs[b]));
      return it->second;
    };
    std::vector<std::array<uint32_t, 3>> next;
    for (const auto& [a, b, c] : s.tris) {
      const uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      next.push_back({a, ab, ca});
      next.push_back({b, bc, ab});
      next.push_back({c, ca, bc});
      next.push_back({ab, bc, ca});
    }
    s.tris = std::move(next);
  }
  std::vector<std::set<uint32_t>> adj(s.dirs.size());
  for (const auto& t3 : s.tris)
    for (int e = 0; e < 3; ++e) {
      adj[t3[e]].insert(t3[(e + 1) % 3]);
      adj[t3[(e + 1) % 3]].insert(t3[e]);
    }
  for (const auto& a : adj) s.adj.emplace_back(a.begin(), a.end());
  return s;
}

const Icosphere& icosphere() {
  static const Icosphere s = make_icosphere(kCrownSubdivisions);
  return s;
}

// The icosphere vertex nearest to the unit direction d: a greedy walk from `from`, exact on
// a convex hull of points on the sphere (its Delaunay triangulation).
uint32_t nearest_dir(const Icosphere& s, const glm::dvec3& d, uint32_t from) {
  uint32_t at = from;
  for (;;) {
    uint32_t best = at;
    double best_dot = glm::dot(d, s.dirs[at]);
    for (uint32_t n : s.adj[at])
      if (const double k = glm::dot(d, s.dirs[n]); k > best_dot) best = n, best_dot = k;
    if (best == at) return at;
    at = best;
  }
}

struct Box {
  glm::dvec3 min{std::numeric_limits<double>::max()}, max{-std::numeric_limits<double>::max()};
  void add(const glm::dvec3& p) { min = glm::min(min, p), max = glm::max(max, p); }
  bool empty() const { return min.x > max.x; }
  glm::dvec3 centre() const { return (min + max) * 0.5; }
};

// Distance from c (inside the box) along the unit direction d to the box's surface.
double exit_distance(const Box& b, const glm::dvec3& c, const glm::dvec3& d) {
  double t = std::numeric_limits<double>::max();
  for (int a = 0; a < 3; ++a) {
    if (d[a] > 1e-12) t = std::min(t, (b.max[a] - c[a]) / d[a]);
    if (d[a] < -1e-12) t = std::min(t, (b.min[a] - c[a]) / d[a]);
  }
  return std::max(t, 0.0);
}

// Area-weighted vertex normals: outward wherever every face is (see far_lod.h).
void add_normals(MeshPrimitive& p, const std::vector<glm::dvec3>& pos,
                 const std::vector<glm::dvec3>& fallback) {
  std::vector<glm::dvec3> n(pos.size(), glm::dvec3(0));
  for (size_t k = 0; k + 2 < p.indices.size(); k += 3) {
    const uint32_t a = p.indices[k], b = p.indices[k + 1], c = p.indices[k + 2];
    const glm::dvec3 f = glm::cross(pos[b] - pos[a], pos[c] - pos[a]);  // 2 × area
    n[a] += f, n[b] += f, n[c] += f;
  }
  for (size_t v = 0; v < pos.size(); ++v) {
    const double len = glm::length(n[v]);
    p.positions.push_back(glm::vec3(pos[v]));
    p.normals.push_back(glm::vec3(len > 1e-20 ? n[v] / len : fallback[v]));
  }
}

// The crown envelope of the leaf vertices `leaves` (see far_lod.h).
MeshPrimitive crown_part(const std::vector<glm::dvec3>& leaves, const Box& box) {
  const Icosphere& s = icosphere();
  const glm::dvec3 c = box.centre();
  std::vector<std::vector<double>> cell(s.dirs.size());
  uint32_t at = 0;
  for (const glm::dvec3& p : leaves) {
    const double r = glm::length(p - c);
    if (!(r > 1e-9)) continue;
    at = nearest_dir(s, (p - c) / r, at);
    cell[at].push_back(r);
  }
  // ---- a radius per direction where there are leaves enough
  std::vector<double> radius(s.dirs.size(), 0.0);
  std::vector<bool> known(s.dirs.size(), false);
  size_t need = kMinCellSamples;
  if (std::none_of(cell.begin(), cell.end(), [&](const auto& v) { return v.size() >= need; }))
    need = 1;  // a tiny leaf cloud: every sample counts
  for (size_t k = 0; k < cell.size(); ++k) {
    std::vector<double>& v = cell[k];
    if (v.size() < need) continue;
    const auto q = v.begin() + static_cast<ptrdiff_t>(kCrownPercentile * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), q, v.end());
    radius[k] = *q, known[k] = true;
  }
  // ---- directions without leaves: the mean of their known neighbours, front by front (so
  // that the result does not depend on the visiting order)
  for (bool missing = true; missing;) {
    missing = false;
    std::vector<double> next = radius;
    std::vector<bool> next_known = known;
    bool progress = false;
    for (size_t k = 0; k < radius.size(); ++k) {
      if (known[k]) continue;
      double sum = 0;
      int n = 0;
      for (uint32_t j : s.adj[k])
        if (known[j]) sum += radius[j], ++n;
      if (n > 0) next[k] = sum / n, next_known[k] = true, progress = true;
      else missing = true;
    }
    radius = std::move(next), known = std::move(next_known);
    if (!progress) break;  // no leaf at all (cannot happen: the caller has leaves)
  }
  // ---- one smoothing pass that only fills pits (a direction between two leaf clusters
  // would otherwise notch the crown: a leaf cloud's envelope is what the eye sees from far),
  // then inside the leaves' box and away from the centre
  std::vector<double> smooth(radius.size());
  double largest = 0;
  for (size_t k = 0; k < radius.size(); ++k) {
    double sum = 0;
    for (uint32_t j : s.adj[k]) sum += radius[j];
    smooth[k] = std::max(radius[k], 0.5 * radius[k] + 0.5 * sum / static_cast<double>(s.adj[k].size()));
    smooth[k] = std::min(smooth[k], exit_distance(box, c, s.dirs[k]));
    largest = std::max(largest, smooth[k]);
  }
  std::vector<glm::dvec3> pos(s.dirs.size());
  for (size_t k = 0; k < pos.size(); ++k)
    pos[k] = c + std::max(smooth[k], 0.05 * largest) * s.dirs[k];
  MeshPrimitive p;
  for (const auto& t3 : s.tris) p.indices.insert(p.indices.end(), t3.begin(), t3.end());
  add_normals(p, pos, s.dirs);
  return p;
}

// A tapered prism from the bark's lowest ring to `top` (see far_lod.h).
MeshPrimitive trunk_part(const std::vector<glm::dvec3>& bark, const Box& bark_box,
                         const Box& mesh_box, const std::optional<glm::dvec3>& crown_centre) {
  const double y0 = bark_box.min.y, height = mesh_box.max.y - y0;
  // the base: bark vertices in a thin slice above the lowest point
  const double slice = y0 + std::max(0.02 * height, 0.05);
  Box base;
  for (const glm::dvec3& p : bark)
    if (p.y <= slice) base.add(p);
  const glm::dvec3 bc = base.centre();
  std::vector<double> dist;
  for (const glm::dvec3& p : bark)
    if (p.y <= slice) dist.push_back(std::hypot(p.x - bc.x, p.z - bc.z));
  std::nth_element(dist.begin(), dist.begin() + static_cast<ptrdiff_t>(dist.size() / 2), dist.end());
  const double r0 = std::clamp(dist[dist.size() / 2], 0.005 * height, 0.1 * height);
  // the top: the crown centre, hidden in the crown; without a crown, the bark's top
  glm::dvec3 top(bc.x, bark_box.max.y, bc.z);
  if (crown_centre && crown_centre->y > y0 + 0.1 * height) top = *crown_centre;
  const double r1 = 0.5 * r0;
  std::vector<glm::dvec3> pos;
  for (int ring = 0; ring < 2; ++ring)
    for (int k = 0; k < kTrunkSides; ++k) {
      const double a = 2.0 * kPi * k / kTrunkSides;
      const glm::dvec3 centre = ring == 0 ? glm::dvec3(bc.x, y0, bc.z) : top;
      const double r = ring == 0 ? r0 : r1;
      pos.push_back(glm::clamp(centre + r * glm::dvec3(std::cos(a), 0.0, std::sin(a)),
                               mesh_box.min, mesh_box.max));
    }
  // the caps have vertices of their own (the same positions), so that the side's smooth
  // normals and the caps' flat ones meet at a hard edge
  MeshPrimitive side, caps;
  const uint32_t n = kTrunkSides;
  for (uint32_t k = 0; k < n; ++k) {
    const uint32_t b0 = k, b1 = (k + 1) % n, t0 = n + k, t1 = n + (k + 1) % n;
    side.indices.insert(side.indices.end(), {b0, t0, b1, b1, t0, t1});
  }
  for (uint32_t k = 1; k + 1 < n; ++k) {
    caps.indices.insert(caps.indices.end(), {0, k, k + 1});          // bottom, facing −y
    caps.indices.insert(caps.indices.end(), {n, n + k + 1, n + k});  // top, facing +y
  }
  std::vector<glm::dvec3> radial, flat;
  for (size_t v = 0; v < pos.size(); ++v) {
    const glm::dvec3 axis = v < n ? glm::dvec3(bc.x, y0, bc.z) : top;
    radial.push_back(glm::normalize(glm::dvec3(pos[v].x - axis.x, 0.0, pos[v].z - axis.z) +
                                    glm::dvec3(0, 1e-9, 0)));
    flat.push_back(glm::dvec3(0, v < n ? -1 : 1, 0));
  }
  add_normals(side, pos, radial);
  add_normals(caps, pos, flat);
  for (uint32_t& i : caps.indices) i += static_cast<uint32_t>(side.positions.size());
  side.positions.insert(side.positions.end(), caps.positions.begin(), caps.positions.end());
  side.normals.insert(side.normals.end(), caps.normals.begin(), caps.normals.end());
  side.indices.insert(side.indices.end(), caps.indices.begin(), caps.indices.end());
  return side;
}

}  // namespace

Mesh tree_far_lod(const Mesh& lod0, const std::function<bool(const MeshPrimitive&)>& is_crown) {
  Mesh out;
  out.name = lod0.name + std::string(kFarLodSuffix);
  std::vector<glm::dvec3> leaves, bark;
  Box leaf_box, bark_box, mesh_box;
  std::string leaf_slot, bark_slot;
  bool any_leaf = false, any_bark = false;
  for (const MeshPrimitive& p : lod0.primitives) {
    if (p.indices.size() < 3 || p.positions.empty()) continue;
    const bool crown = is_crown(p);
    if (crown && !any_leaf) leaf_slot = p.material, any_leaf = true;
    if (!crown && !any_bark) bark_slot = p.material, any_bark = true;
    for (const glm::vec3& v : p.positions) {
      const glm::dvec3 d(v);
      mesh_box.add(d);
      (crown ? leaf_box : bark_box).add(d);
      (crown ? leaves : bark).push_back(d);
    }
  }
  if (mesh_box.empty()) return out;
  std::optional<glm::dvec3> crown_centre;
  if (!leaves.empty()) {
    MeshPrimitive crown = crown_part(leaves, leaf_box);
    crown.material = far_lod_slot(leaf_slot);
    out.primitives.push_back(std::move(crown));
    crown_centre = leaf_box.centre();
  }
  if (!bark.empty()) {
    MeshPrimitive trunk = trunk_part(bark, bark_box, mesh_box, crown_centre);
    trunk.material = far_lod_slot(bark_slot);
    out.primitives.push_back(std::move(trunk));
  }
  return out;
}

}  // namespace sylva::scene
