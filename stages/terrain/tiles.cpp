#include "stages/terrain/tiles.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "pipeline/core/error.h"

namespace sylva::terrain {

int64_t TerrainLayout::leaf_steps() const {
  return (int64_t{1} << depth) * (vertices.at(static_cast<size_t>(depth)) - 1);
}

int64_t TerrainLayout::tile_steps(int level) const { return leaf_steps() >> level; }

int64_t TerrainLayout::stride(int level) const {
  return tile_steps(level) / (vertices.at(static_cast<size_t>(level)) - 1);
}

int64_t TerrainLayout::tile_vertex_count(int level) const {
  const int64_t n = vertices.at(static_cast<size_t>(level));
  return n * n + 4 * n;
}

int64_t TerrainLayout::total_vertices() const {
  int64_t total = 0;
  for (int d = 0; d <= depth; ++d) total += (int64_t{1} << (2 * d)) * tile_vertex_count(d);
  return total;
}

Heightfield build_heightfield(const TerrainLayout& layout, const FractalNoise& noise) {
  const int64_t n = layout.leaf_steps() + 1;
  SYLVA_CHECK_LE(n, int64_t{1} << 30);
  Heightfield hf(layout.width, static_cast<int>(n));
  const int ni = static_cast<int>(n);
  tbb::parallel_for(tbb::blocked_range<int>(0, ni, 8), [&](const tbb::blocked_range<int>& r) {
    for (int j = r.begin(); j < r.end(); ++j) {
      const double z = hf.grid_coord(j);
      for (int i = 0; i < ni; ++i) hf.at(i, j) = static_cast<float>(noise.height(hf.grid_coord(i), z));
    }
  });
  return hf;
}

TileBuilder::TileBuilder(const TerrainLayout& layout, const Heightfield& hf,
                         const FractalNoise& noise)
    : layout_(layout), hf_(hf), noise_(noise), grid_(layout.width, layout.depth) {
  SYLVA_CHECK_EQ(static_cast<int64_t>(hf.resolution()), layout.leaf_steps() + 1);
  skirt_depth_ = compute_skirt_depth() + layout.skirt_margin;
}

float TileBuilder::grid_height(int64_t gi, int64_t gj) const {
  const int64_t n = hf_.resolution();
  if (gi >= 0 && gj >= 0 && gi < n && gj < n)
    return hf_.sample(static_cast<int>(gi), static_cast<int>(gj));
  return static_cast<float>(noise_.height(hf_.grid_coord(gi), hf_.grid_coord(gj)));
}

double TileBuilder::compute_skirt_depth() const {
  // Largest distance between a level's edge polyline and the leaf samples on it; every
  // edge of a level-d tile lies on a grid line that is a multiple of tile_steps(d).
  const int64_t N = layout_.leaf_steps();
  double max_dev = 0;
  for (int d = 0; d < layout_.depth; ++d) {
    const int64_t ts = layout_.tile_steps(d), st = layout_.stride(d);
    for (int64_t line = 0; line <= N; line += ts) {
      for (int axis = 0; axis < 2; ++axis) {
        auto h = [&](int64_t along) {
          return axis == 0 ? static_cast<double>(hf_.sample(static_cast<int>(line), static_cast<int>(along)))
                           : static_cast<double>(hf_.sample(static_cast<int>(along), static_cast<int>(line)));
        };
        for (int64_t a = 0; a < N; a += st) {
          const double h0 = h(a), h1 = h(a + st);
          for (int64_t k = 1; k < st; ++k) {
            const double t = static_cast<double>(k) / static_cast<double>(st);
            max_dev = std::max(max_dev, std::abs(h0 + t * (h1 - h0) - h(a + k)));
          }
        }
      }
    }
  }
  return 2.0 * max_dev;
}

Mesh TileBuilder::build(const TileKey& key) const {
  const int n = layout_.vertices.at(static_cast<size_t>(key.level));
  const int64_t st = layout_.stride(key.level);
  const int64_t gi0 = key.i * layout_.tile_steps(key.level);
  const int64_t gj0 = key.j * layout_.tile_steps(key.level);
  const double g = static_cast<double>(st) * hf_.spacing();
  const double uv_scale =
      static_cast<double>(int64_t{1} << (layout_.depth + layout_.texture_scale)) /
      static_cast<double>(layout_.leaf_steps());

  Mesh mesh;
  mesh.name = "terrain_" + key.name();
  MeshPrimitive p;
  p.material = "terrain";
  const size_t nv = static_cast<size_t>(n) * n + 4u * static_cast<size_t>(n);
  p.positions.reserve(nv);
  p.normals.reserve(nv);
  p.tangents.reserve(nv);
  p.uvs.reserve(nv);

  // ---- grid vertices
  for (int b = 0; b < n; ++b) {
    const int64_t gj = gj0 + b * st;
    const float z = static_cast<float>(hf_.grid_coord(gj));
    for (int a = 0; a < n; ++a) {
      const int64_t gi = gi0 + a * st;
      const double hl = grid_height(gi - st, gj), hr = grid_height(gi + st, gj);
      const double hd = grid_height(gi, gj - st), hu = grid_height(gi, gj + st);
      glm::dvec3 nn((hl - hr) / (2 * g), 1.0, (hd - hu) / (2 * g));
      nn /= std::sqrt(nn.x * nn.x + nn.y * nn.y + nn.z * nn.z);
      glm::dvec3 t(2 * g, hr - hl, 0.0);
      t /= std::sqrt(t.x * t.x + t.y * t.y);
      p.positions.emplace_back(static_cast<float>(hf_.grid_coord(gi)), grid_height(gi, gj), z);
      p.normals.emplace_back(nn);
      // Bitangent cross(n, t)·w must point along +v (= +z): w = -1.
      p.tangents.emplace_back(static_cast<float>(t.x), static_cast<float>(t.y), 0.0f, -1.0f);
      p.uvs.emplace_back(static_cast<float>(static_cast<double>(gi) * uv_scale),
                         static_cast<float>(static_cast<double>(gj) * uv_scale));
    }
  }
  auto vid = [n](int a, int b) { return static_cast<uint32_t>(b * n + a); };
  p.indices.reserve(static_cast<size_t>(n - 1) * (n - 1) * 6 + 4u * (n - 1) * 6);
  for (int b = 0; b + 1 < n; ++b)
    for (int a = 0; a + 1 < n; ++a) {
      // Counter-clockwise seen from +y; diagonal (a+1, b)–(a, b+1) as Heightfield::height().
      const uint32_t v00 = vid(a, b), v10 = vid(a + 1, b), v01 = vid(a, b + 1), v11 = vid(a + 1, b + 1);
      p.indices.insert(p.indices.end(), {v00, v01, v10, v10, v01, v11});
    }

  // ---- skirts: each edge walked with the outside on its right seen from above
  // (south +x, east +z, north −x, west −z), so the strips face outwards.
  const float drop = static_cast<float>(skirt_depth_);
  auto edge = [&](auto border) {
    const uint32_t first = static_cast<uint32_t>(p.positions.size());
    for (int k = 0; k < n; ++k) {
      const uint32_t v = border(k);
      glm::vec3 pos = p.positions[v];
      pos.y -= drop;
      p.positions.push_back(pos);
      p.normals.push_back(p.normals[v]);
      p.tangents.push_back(p.tangents[v]);
      p.uvs.push_back(p.uvs[v]);
    }
    for (int k = 0; k + 1 < n; ++k) {
      const uint32_t v0 = border(k), v1 = border(k + 1);
      const uint32_t s0 = first + static_cast<uint32_t>(k), s1 = s0 + 1;
      p.indices.insert(p.indices.end(), {v0, v1, s0, v1, s1, s0});
    }
  };
  edge([&](int k) { return vid(k, 0); });                  // south, +x
  edge([&](int k) { return vid(n - 1, k); });              // east, +z
  edge([&](int k) { return vid(n - 1 - k, n - 1); });      // north, −x
  edge([&](int k) { return vid(0, n - 1 - k); });          // west, −z

  mesh.extras = {
      {"tile", {{"level", key.level}, {"i", key.i}, {"j", key.j}}},
      {"bounds", {hf_.grid_coord(gi0), hf_.grid_coord(gj0),
                  hf_.grid_coord(gi0 + layout_.tile_steps(key.level)),
                  hf_.grid_coord(gj0 + layout_.tile_steps(key.level))}},
      {"grid_vertices_per_side", n},
      {"skirt_depth", skirt_depth_},
      {"texture_scale", layout_.texture_scale},
  };
  mesh.primitives.push_back(std::move(p));
  return mesh;
}

}  // namespace sylva::terrain
