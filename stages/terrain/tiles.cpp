#include "stages/terrain/tiles.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#if defined(__x86_64__)
#include <immintrin.h>
#define SYLVA_TILES_X86 1
#endif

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
  std::vector<double> xs(static_cast<size_t>(n));
  for (int i = 0; i < ni; ++i) xs[static_cast<size_t>(i)] = hf.grid_coord(i);
  tbb::parallel_for(tbb::blocked_range<int>(0, ni, 8), [&](const tbb::blocked_range<int>& r) {
    for (int j = r.begin(); j < r.end(); ++j)
      noise.heights_row(xs.data(), hf.grid_coord(j), xs.size(), &hf.at(0, j));
  });
  return hf;
}

namespace {

// The triangles of a tile with n vertices per side: grid quads, then the skirt strips
// (south, east, north, west edges; see build()).
std::vector<uint32_t> tile_indices(int n) {
  std::vector<uint32_t> idx;
  auto vid = [n](int a, int b) { return static_cast<uint32_t>(b * n + a); };
  idx.reserve(static_cast<size_t>(n - 1) * (n - 1) * 6 + 4u * (n - 1) * 6);
  for (int b = 0; b + 1 < n; ++b)
    for (int a = 0; a + 1 < n; ++a) {
      // Counter-clockwise seen from +y; diagonal (a+1, b)–(a, b+1) as Heightfield::height().
      const uint32_t v00 = vid(a, b), v10 = vid(a + 1, b), v01 = vid(a, b + 1), v11 = vid(a + 1, b + 1);
      idx.insert(idx.end(), {v00, v01, v10, v10, v01, v11});
    }
  uint32_t first = static_cast<uint32_t>(n) * static_cast<uint32_t>(n);
  auto edge = [&](auto border) {
    for (int k = 0; k + 1 < n; ++k) {
      const uint32_t v0 = border(k), v1 = border(k + 1);
      const uint32_t s0 = first + static_cast<uint32_t>(k), s1 = s0 + 1;
      idx.insert(idx.end(), {v0, v1, s0, v1, s1, s0});
    }
    first += static_cast<uint32_t>(n);
  };
  edge([&](int k) { return vid(k, 0); });              // south, +x
  edge([&](int k) { return vid(n - 1, k); });          // east, +z
  edge([&](int k) { return vid(n - 1 - k, n - 1); });  // north, −x
  edge([&](int k) { return vid(0, n - 1 - k); });      // west, −z
  return idx;
}

// Central-difference normal and tangent of one vertex from its four neighbours' heights
// (left/right along x, down/up along z) at grid spacing g: the reference formula, which
// the AVX2 version below repeats operation for operation.
struct RowShading {
  std::vector<float> nx, ny, nz, tx, ty;
  explicit RowShading(size_t n) : nx(n), ny(n), nz(n), tx(n), ty(n) {}
};

inline void shade_vertex(double hl, double hr, double hd, double hu, double g, RowShading& o, size_t a) {
  glm::dvec3 nn((hl - hr) / (2 * g), 1.0, (hd - hu) / (2 * g));
  nn /= std::sqrt(nn.x * nn.x + nn.y * nn.y + nn.z * nn.z);
  glm::dvec3 t(2 * g, hr - hl, 0.0);
  t /= std::sqrt(t.x * t.x + t.y * t.y);
  o.nx[a] = static_cast<float>(nn.x);
  o.ny[a] = static_cast<float>(nn.y);
  o.nz[a] = static_cast<float>(nn.z);
  o.tx[a] = static_cast<float>(t.x);
  o.ty[a] = static_cast<float>(t.y);
}

void shade_row_portable(const float* l, const float* r, const float* d, const float* u, size_t n,
                        double g, RowShading& o, size_t from = 0) {
  for (size_t a = from; a < n; ++a) shade_vertex(l[a], r[a], d[a], u[a], g, o, a);
}

#if SYLVA_TILES_X86
#pragma GCC push_options
#pragma GCC target("avx2")
void shade_row_avx2(const float* l, const float* r, const float* d, const float* u, size_t n,
                    double g, RowShading& o) {
  const __m256d two_g = _mm256_set1_pd(2 * g), one = _mm256_set1_pd(1.0);
  size_t a = 0;
  for (; a + 4 <= n; a += 4) {
    const __m256d hl = _mm256_cvtps_pd(_mm_loadu_ps(l + a)), hr = _mm256_cvtps_pd(_mm_loadu_ps(r + a));
    const __m256d hd = _mm256_cvtps_pd(_mm_loadu_ps(d + a)), hu = _mm256_cvtps_pd(_mm_loadu_ps(u + a));
    const __m256d nx = _mm256_div_pd(_mm256_sub_pd(hl, hr), two_g);
    const __m256d nz = _mm256_div_pd(_mm256_sub_pd(hd, hu), two_g);
    // nx² + 1·1 + nz², in that order (1·1 = 1 exactly).
    const __m256d nlen = _mm256_sqrt_pd(_mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(nx, nx), one),
                                                      _mm256_mul_pd(nz, nz)));
    const __m256d dy = _mm256_sub_pd(hr, hl);
    const __m256d tlen = _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(two_g, two_g), _mm256_mul_pd(dy, dy)));
    _mm_storeu_ps(&o.nx[a], _mm256_cvtpd_ps(_mm256_div_pd(nx, nlen)));
    _mm_storeu_ps(&o.ny[a], _mm256_cvtpd_ps(_mm256_div_pd(one, nlen)));
    _mm_storeu_ps(&o.nz[a], _mm256_cvtpd_ps(_mm256_div_pd(nz, nlen)));
    _mm_storeu_ps(&o.tx[a], _mm256_cvtpd_ps(_mm256_div_pd(two_g, tlen)));
    _mm_storeu_ps(&o.ty[a], _mm256_cvtpd_ps(_mm256_div_pd(dy, tlen)));
  }
  shade_row_portable(l, r, d, u, n, g, o, a);
}
#pragma GCC pop_options

#endif

void shade_row(const float* l, const float* r, const float* d, const float* u, size_t n, double g,
               RowShading& o) {
#if SYLVA_TILES_X86
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2) return shade_row_avx2(l, r, d, u, n, g, o);
#endif
  shade_row_portable(l, r, d, u, n, g, o);
}

}  // namespace

TileBuilder::TileBuilder(const TerrainLayout& layout, const Heightfield& hf,
                         const FractalNoise& noise)
    : layout_(layout), hf_(hf), noise_(noise), grid_(layout.width, layout.depth) {
  SYLVA_CHECK_EQ(static_cast<int64_t>(hf.resolution()), layout.leaf_steps() + 1);
  skirt_depth_ = compute_skirt_depth() + layout.skirt_margin;
  const int64_t N = layout.leaf_steps();
  for (int d = 0; d <= layout.depth; ++d) {
    const int64_t st = layout.stride(d);
    const size_t m = static_cast<size_t>(N / st + 1);
    std::vector<double> along(m), at(m), h(m);
    for (size_t k = 0; k < m; ++k) along[k] = hf.grid_coord(static_cast<int64_t>(k) * st);
    auto side = [&](int64_t g, bool fixed_x) {
      std::fill(at.begin(), at.end(), hf.grid_coord(g));
      if (fixed_x)
        noise.heights(at.data(), along.data(), m, h.data());
      else
        noise.heights(along.data(), at.data(), m, h.data());
      return std::vector<float>(h.begin(), h.end());
    };
    Ring r;
    r.west = side(-st, true);
    r.east = side(N + st, true);
    r.south = side(-st, false);
    r.north = side(N + st, false);
    rings_.push_back(std::move(r));
    indices_.push_back(tile_indices(layout.vertices.at(static_cast<size_t>(d))));
  }
}

inline float TileBuilder::level_height(int level, int64_t gi, int64_t gj) const {
  const int64_t N = layout_.leaf_steps();
  if (gi >= 0 && gj >= 0 && gi <= N && gj <= N)
    return hf_.sample(static_cast<int>(gi), static_cast<int>(gj));
  const Ring& r = rings_[static_cast<size_t>(level)];
  const int64_t st = layout_.stride(level);
  if (gi < 0) return r.west[static_cast<size_t>(gj / st)];
  if (gi > N) return r.east[static_cast<size_t>(gj / st)];
  if (gj < 0) return r.south[static_cast<size_t>(gi / st)];
  return r.north[static_cast<size_t>(gi / st)];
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
  const size_t un = static_cast<size_t>(n);

  Mesh mesh;
  mesh.name = "terrain_" + key.name();
  MeshPrimitive p;
  p.material = "terrain";
  const size_t nv = un * un + 4 * un;
  p.positions.resize(nv);
  p.normals.resize(nv);
  p.tangents.resize(nv);
  p.uvs.resize(nv);

  // Heights of the tile's vertices with a one-vertex border (corners unused): block
  // (a + 1, b + 1) = grid_height(gi0 + a·st, gj0 + b·st), −1 ≤ a, b ≤ n.
  const size_t w = un + 2;
  std::vector<float> block(w * w, 0.0f);
  for (int b = -1; b <= n; ++b)
    for (int a = -1; a <= n; ++a) {
      if ((a < 0 || a == n) && (b < 0 || b == n)) continue;
      block[static_cast<size_t>(b + 1) * w + static_cast<size_t>(a + 1)] =
          level_height(key.level, gi0 + a * st, gj0 + b * st);
    }
  // Per column and per row: x, z and texture coordinates.
  std::vector<float> xs(un), us(un);
  for (size_t a = 0; a < un; ++a) {
    const int64_t gi = gi0 + static_cast<int64_t>(a) * st;
    xs[a] = static_cast<float>(hf_.grid_coord(gi));
    us[a] = static_cast<float>(static_cast<double>(gi) * uv_scale);
  }

  // ---- grid vertices
  RowShading sh(un);
  for (size_t b = 0; b < un; ++b) {
    const int64_t gj = gj0 + static_cast<int64_t>(b) * st;
    const float z = static_cast<float>(hf_.grid_coord(gj));
    const float v = static_cast<float>(static_cast<double>(gj) * uv_scale);
    const float* c = &block[(b + 1) * w + 1];  // this row's heights
    shade_row(c - 1, c + 1, c - w, c + w, un, g, sh);
    glm::vec3* pos = &p.positions[b * un];
    glm::vec3* nor = &p.normals[b * un];
    glm::vec4* tan = &p.tangents[b * un];
    glm::vec2* uv = &p.uvs[b * un];
    for (size_t a = 0; a < un; ++a) {
      pos[a] = glm::vec3(xs[a], c[a], z);
      nor[a] = glm::vec3(sh.nx[a], sh.ny[a], sh.nz[a]);
      // Bitangent cross(n, t)·w must point along +v (= +z): w = -1.
      tan[a] = glm::vec4(sh.tx[a], sh.ty[a], 0.0f, -1.0f);
      uv[a] = glm::vec2(us[a], v);
    }
  }
  p.indices = indices_[static_cast<size_t>(key.level)];

  // ---- skirts: each edge walked with the outside on its right seen from above
  // (south +x, east +z, north −x, west −z), so the strips face outwards; their triangles
  // are in indices_ (tile_indices()).
  const float drop = static_cast<float>(skirt_depth_);
  size_t next = un * un;
  auto vid = [n](int a, int b) { return static_cast<size_t>(b * n + a); };
  auto edge = [&](auto border) {
    for (int k = 0; k < n; ++k, ++next) {
      const size_t s = border(k);
      p.positions[next] = p.positions[s];
      p.positions[next].y -= drop;
      p.normals[next] = p.normals[s];
      p.tangents[next] = p.tangents[s];
      p.uvs[next] = p.uvs[s];
    }
  };
  edge([&](int k) { return vid(k, 0); });              // south, +x
  edge([&](int k) { return vid(n - 1, k); });          // east, +z
  edge([&](int k) { return vid(n - 1 - k, n - 1); });  // north, −x
  edge([&](int k) { return vid(0, n - 1 - k); });      // west, −z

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
