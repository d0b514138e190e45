#include "pipeline/scene/paged.h"

#include <meshoptimizer.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <span>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "pipeline/core/path_names.h"
#include "pipeline/core/text.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/formats/binary_io.h"
#include "pipeline/scene/records.h"
#include "pipeline/terrain/heightfield.h"
#include "pipeline/terrain/quadtree_grid.h"

namespace sylva::scene {

namespace fs = std::filesystem;

namespace {

// ---- compact ground cover ---------------------------------------------------------------
//
// Record (28 bytes, a multiple of 4 as meshopt_encodeVertexBuffer needs):
//   0  u16 × 3  position: q with p = float((origin + q) · 2^exponent), per axis
//   6  i16 × 4  rotation x, y, z, w: snorm16, v = float(k / 32767)
//  14  u16      scale x: IEEE half
//  16  u16 × 2  scale y, z: their half's bits minus scale x's (mod 2^16): 0 for the usual
//               uniform scale, which the vertex codec then stores almost for free
//  20  u32      model
//  24  u32      id − previous id − 1 (mod 2^32; the first "previous" is 2^32 − 1): 0 for
//               the running ids of one leaf
constexpr size_t kCompactRecord = 28;
constexpr double kSnorm = 32767.0;
constexpr float kHalfMax = 65504.0f;

enum class CoverEncoding : uint8_t { kRaw = 0, kCompact = 1 };

// One axis' lattice: p = (origin + q) · 2^exponent, q ∈ [0, 65535].
struct Lattice {
  int32_t exponent = 0;
  int64_t origin = 0;
};

uint16_t half_from_float(float f) {
  // Round to nearest even (F. Giesen's float_to_half_fast3_rtne); callers keep |f| ≤ 65504.
  uint32_t x = std::bit_cast<uint32_t>(f);
  const uint32_t sign = (x >> 16) & 0x8000u;
  x &= 0x7fffffffu;
  if (x < 0x38800000u) {  // below the smallest normal half: subnormal or zero
    const float a = std::bit_cast<float>(x) * 16777216.0f;  // exact: × 2^24
    return static_cast<uint16_t>(sign | static_cast<uint32_t>(std::nearbyint(a)));
  }
  const uint32_t odd = (x >> 13) & 1u;
  x += 0xc8000fffu + odd;  // rebias the exponent (15 − 127) and round
  return static_cast<uint16_t>(sign | (x >> 13));
}

float float_from_half(uint16_t h) {
  const uint32_t sign = (uint32_t{h} & 0x8000u) << 16;
  const uint32_t e = (h >> 10) & 0x1fu, m = h & 0x3ffu;
  if (e == 0)
    return std::bit_cast<float>(std::bit_cast<uint32_t>(std::ldexp(float(m), -24)) | sign);
  if (e == 31) return std::bit_cast<float>(sign | 0x7f800000u | (m << 13));
  return std::bit_cast<float>(sign | ((e + 112) << 23) | (m << 13));
}

// The finest power-of-two lattice (2^-40 at the finest) that holds every value of axis `a`
// in 65536 points; false for a non-finite value.
bool fit_lattice(std::span<const CoverInstance> c, int a, Lattice& l) {
  l = {};
  if (c.empty()) return true;
  double mn = INFINITY, mx = -INFINITY;
  for (const auto& ci : c) {
    const double v = ci.position[a];
    if (!std::isfinite(v)) return false;
    mn = std::min(mn, v), mx = std::max(mx, v);
  }
  const double mag = std::max(std::abs(mn), std::abs(mx));
  int e = -40;
  if (mag > 0) e = std::max(e, std::ilogb(mag) - 52);  // |v / 2^e| < 2^53: exact integers
  if (mx > mn) e = std::max(e, static_cast<int>(std::ceil(std::log2((mx - mn) / 65535.0))) - 1);
  for (; e < 256; ++e) {
    const double lo = std::nearbyint(std::ldexp(mn, -e)), hi = std::nearbyint(std::ldexp(mx, -e));
    if (hi - lo <= 65535) {
      l.exponent = e;
      l.origin = static_cast<int64_t>(lo);
      return true;
    }
  }
  return false;
}

// Quantised records of `c`; false when a value is outside the encoding's range (non-finite,
// a rotation component beyond ±1, a scale beyond ±65504).
bool encode_compact(std::span<const CoverInstance> c, Lattice lat[3],
                    std::vector<unsigned char>& out) {
  for (int a = 0; a < 3; ++a)
    if (!fit_lattice(c, a, lat[a])) return false;
  out.assign(c.size() * kCompactRecord, 0);
  uint32_t prev = UINT32_MAX;
  for (size_t k = 0; k < c.size(); ++k) {
    const CoverInstance& ci = c[k];
    unsigned char* r = out.data() + k * kCompactRecord;
    uint16_t pos[3];
    for (int a = 0; a < 3; ++a) {
      const int64_t q = static_cast<int64_t>(
                            std::nearbyint(std::ldexp(double(ci.position[a]), -lat[a].exponent))) -
                        lat[a].origin;
      SYLVA_CHECK(q >= 0 && q <= 65535);
      pos[a] = static_cast<uint16_t>(q);
    }
    int16_t rot[4];
    for (int a = 0; a < 4; ++a) {
      const float v = ci.rotation[a];
      if (!(std::abs(v) <= 1.0f)) return false;
      rot[a] = static_cast<int16_t>(std::nearbyint(double(v) * kSnorm));
    }
    uint16_t sc[3];
    for (int a = 0; a < 3; ++a) {
      if (!(std::abs(ci.scale[a]) <= kHalfMax)) return false;
      sc[a] = half_from_float(ci.scale[a]);
    }
    sc[1] = static_cast<uint16_t>(sc[1] - sc[0]);
    sc[2] = static_cast<uint16_t>(sc[2] - sc[0]);
    const uint32_t id_delta = ci.id - prev - 1u;
    prev = ci.id;
    std::memcpy(r + 0, pos, 6);
    std::memcpy(r + 6, rot, 8);
    std::memcpy(r + 14, sc, 6);
    std::memcpy(r + 20, &ci.model, 4);
    std::memcpy(r + 24, &id_delta, 4);
  }
  return true;
}

void decode_compact(const unsigned char* records, size_t n, const Lattice lat[3],
                    CoverInstance* out) {
  uint32_t prev = UINT32_MAX;
  for (size_t k = 0; k < n; ++k) {
    const unsigned char* r = records + k * kCompactRecord;
    uint16_t pos[3], sc[3];
    int16_t rot[4];
    uint32_t id_delta;
    std::memcpy(pos, r + 0, 6);
    std::memcpy(rot, r + 6, 8);
    std::memcpy(sc, r + 14, 6);
    CoverInstance& ci = out[k];
    std::memcpy(&ci.model, r + 20, 4);
    std::memcpy(&id_delta, r + 24, 4);
    for (int a = 0; a < 3; ++a)
      ci.position[a] =
          static_cast<float>(std::ldexp(double(lat[a].origin + pos[a]), lat[a].exponent));
    for (int a = 0; a < 4; ++a) ci.rotation[a] = static_cast<float>(rot[a] / kSnorm);
    ci.scale[0] = float_from_half(sc[0]);
    ci.scale[1] = float_from_half(static_cast<uint16_t>(sc[1] + sc[0]));
    ci.scale[2] = float_from_half(static_cast<uint16_t>(sc[2] + sc[0]));
    ci.id = prev + 1u + id_delta;
    prev = ci.id;
  }
}

bool same_bits(std::span<const CoverInstance> a, std::span<const CoverInstance> b) {
  static_assert(sizeof(CoverInstance) == 48, "CoverInstance has padding: compare fields");
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size_bytes()) == 0);
}

// The cover a page of `c` would decode to when compact, or false when it cannot be.
bool compact_round_trip(std::span<const CoverInstance> c, std::vector<CoverInstance>& out) {
  Lattice lat[3];
  std::vector<unsigned char> rec;
  if (!encode_compact(c, lat, rec)) return false;
  out.resize(c.size());
  decode_compact(rec.data(), c.size(), lat, out.data());
  return true;
}

// A meshopt buffer decodes at best to ~64 bytes per encoded byte (2-bit headers per group
// of 16 unchanged bytes); a count beyond twice that is a malformed page, refused before
// the allocation it would ask for.
bool plausible_compact(uint64_t count, uint64_t encoded_bytes) {
  return count <= (encoded_bytes * 128 + 4096) / kCompactRecord;
}

std::string hex16(uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

bool is_pages_dir_name(const std::string& s) {
  const std::string prefix = dataset::kScenePagesPrefix;
  if (s.size() != prefix.size() + 16 || s.compare(0, prefix.size(), prefix) != 0) return false;
  for (size_t k = prefix.size(); k < s.size(); ++k)
    if (!((s[k] >= '0' && s[k] <= '9') || (s[k] >= 'a' && s[k] <= 'f'))) return false;
  return true;
}

void write_whole_file(const fs::path& p, std::string_view bytes) {
  std::FILE* f = std::fopen(p.c_str(), "wb");
  if (!f) throw IoError("cannot create '" + p.string() + "': " + std::strerror(errno));
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  if (std::fclose(f) != 0 || !ok) throw IoError("cannot write '" + p.string() + "' (disk full?)");
}

// True when `p` is a regular file of `ref.bytes` bytes hashing to `ref.checksum`.
bool page_file_matches(const fs::path& p, const PageRef& ref) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec) || fs::file_size(p, ec) != ref.bytes || ec) return false;
  try {
    return hash64(read_file(p)) == ref.checksum;
  } catch (const Error&) {
    return false;
  }
}

// Removes a folder this writer created, unless released (on success it was renamed).
struct TempDir {
  fs::path path;
  ~TempDir() {
    if (path.empty()) return;
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

fs::path temp_pages_dir(const fs::path& dir) {
  static std::atomic<int> counter{0};
  return dir / (std::string(dataset::kScenePagesTempPrefix) + std::to_string(::getpid()) + "-" +
                std::to_string(counter.fetch_add(1)));
}

fs::path folder_of(const fs::path& file) {
  const fs::path d = file.parent_path();
  return d.empty() ? fs::path(".") : d;
}

[[noreturn]] void page_error(const fs::path& page, const fs::path& index_file,
                             const std::string& what) {
  throw IoError("scene page '" + page.string() + "' (of '" + index_file.string() + "'): " + what +
                "; rerun sylva-quadtree to rewrite the scene");
}

}  // namespace

// ---- page level, pages of a node ---------------------------------------------------------

int page_level_for(double width, int depth, double page_width) {
  int best = 0;
  double best_d = INFINITY;
  for (int l = 0; l <= depth; ++l) {
    const double d = std::abs(std::ldexp(width, -l) - page_width);
    if (d <= best_d) best = l, best_d = d;  // `<=`: a tie goes to the finer level
  }
  return best;
}

std::string page_file_name(uint32_t node) {
  int l, i, j;
  Scene::key(node, l, i, j);
  return "L" + std::to_string(l) + "_" + std::to_string(i) + "_" + std::to_string(j) +
         dataset::kScenePageExtension;
}

std::vector<uint32_t> SceneIndex::pages_of_node(uint32_t node) const {
  SYLVA_CHECK_LT(node, scene.nodes.size());
  if (!paged) return {0};
  int l, i, j;
  Scene::key(node, l, i, j);
  const uint32_t side = 1u << page_level;
  if (l >= page_level) {
    const int s = l - page_level;
    return {(static_cast<uint32_t>(j) >> s) * side + (static_cast<uint32_t>(i) >> s)};
  }
  // Every page below, in Z-order of the page level (the order of their instance ranges).
  const int s = page_level - l;
  const uint32_t n = 1u << s;
  std::vector<uint32_t> out;
  out.reserve(size_t{n} * n);
  for (uint32_t m = 0; m < n * n; ++m) {
    uint32_t a = 0, b = 0;
    for (int bit = 0; bit < s; ++bit) {
      a |= ((m >> (2 * bit)) & 1u) << bit;
      b |= ((m >> (2 * bit + 1)) & 1u) << bit;
    }
    out.push_back(((static_cast<uint32_t>(j) << s) + b) * side + (static_cast<uint32_t>(i) << s) +
                  a);
  }
  return out;
}

// ---- quantisation -----------------------------------------------------------------------

bool quantise_page_cover(std::span<CoverInstance> c) {
  std::vector<CoverInstance> q;
  if (!compact_round_trip(c, q)) return false;
  std::copy(q.begin(), q.end(), c.begin());
  return true;
}

void quantise_cover(Scene& s, int page_level) {
  SYLVA_CHECK(page_level >= 0 && page_level <= s.depth);
  const int64_t first = Scene::node_count(page_level - 1), count = int64_t{1} << (2 * page_level);
  auto quantise_pages = [&](const tbb::blocked_range<int64_t>& r) {
    for (int64_t k = r.begin(); k < r.end(); ++k) {
      const QuadNode& n = s.nodes[static_cast<size_t>(first + k)];
      quantise_page_cover(std::span<CoverInstance>(s.cover.data() + n.first_cover, n.cover_count));
    }
  };
  tbb::parallel_for(tbb::blocked_range<int64_t>(0, count, 16), quantise_pages);
}

// ---- ground grid ------------------------------------------------------------------------

GroundGrid ground_grid(const terrain::Heightfield& hf) {
  const int n = hf.resolution();
  GroundGrid g;
  int stride = 0;
  for (int k = 1; k < n; ++k) {
    const int side = (n - 1) / k + 1;
    if ((n - 1) % k == 0 && side <= kMaxGroundSide) {
      stride = k;
      break;
    }
    if (side <= (kMaxGroundSide + 1) / 2) break;  // coarser strides lose more than bilinear
  }
  if (stride > 0) {
    g.side = (n - 1) / stride + 1;
    g.heights.resize(size_t(g.side) * g.side);
    for (int j = 0; j < g.side; ++j)
      for (int i = 0; i < g.side; ++i)
        g.heights[size_t(j) * g.side + i] = hf.sample(i * stride, j * stride);
    return g;
  }
  // No integer stride fits: bilinear in the samples' index space.
  g.side = kMaxGroundSide;
  g.heights.resize(size_t(g.side) * g.side);
  const double step = double(n - 1) / (g.side - 1);
  for (int j = 0; j < g.side; ++j)
    for (int i = 0; i < g.side; ++i) {
      const double u = i * step, v = j * step;
      const int i0 = std::min(static_cast<int>(u), n - 2),
                j0 = std::min(static_cast<int>(v), n - 2);
      const double fu = u - i0, fv = v - j0;
      const double h = (1 - fv) * ((1 - fu) * hf.sample(i0, j0) + fu * hf.sample(i0 + 1, j0)) +
                       fv * ((1 - fu) * hf.sample(i0, j0 + 1) + fu * hf.sample(i0 + 1, j0 + 1));
      g.heights[size_t(j) * g.side + i] = static_cast<float>(h);
    }
  return g;
}

// ---- referenced files -------------------------------------------------------------------

void stamp_files(const Scene& s, const fs::path& scene_dir, PagedSceneOptions& o, bool require) {
  std::map<std::string, FileStamp> stamps;
  for (const auto& m : s.models)
    for (const auto& l : m.lods) stamps[l];
  for (const auto& n : s.nodes)
    if (!n.tile.empty()) stamps[n.tile];
  std::vector<std::pair<const std::string, FileStamp>*> items;
  for (auto& kv : stamps) items.push_back(&kv);
  auto stamp = [&](const tbb::blocked_range<size_t>& r) {
    for (size_t k = r.begin(); k < r.end(); ++k) {
      // Lexically: the scene's folder need not exist yet ("quadtree/../mesh/…").
      const fs::path f = (scene_dir / items[k]->first).lexically_normal();
      std::error_code ec;
      if (!fs::is_regular_file(f, ec)) {
        if (require)
          throw IoError("cannot stamp '" + f.string() +
                        "', which the scene references: not a readable file");
        continue;
      }
      const std::string bytes = read_file(f);
      items[k]->second = {bytes.size(), hash64(bytes)};
    }
  };
  tbb::parallel_for(tbb::blocked_range<size_t>(0, items.size(), 4), stamp);
  o.lods.assign(s.models.size(), {});
  for (size_t m = 0; m < s.models.size(); ++m)
    for (const auto& l : s.models[m].lods) o.lods[m].push_back(stamps[l]);
  o.tiles.assign(s.nodes.size(), {});
  for (size_t n = 0; n < s.nodes.size(); ++n)
    if (!s.nodes[n].tile.empty()) o.tiles[n] = stamps[s.nodes[n].tile];
}

// ---- page codec -------------------------------------------------------------------------

namespace {
std::string encode_page_records(uint32_t node, std::span<const TreeInstance> trees,
                                std::span<const CoverInstance> cover) {
  bin::Writer w;
  w.reserve(64 + trees.size() * records::kTreeBytes + cover.size() * 16);
  bin::write_header(w, kPageMagic, kPageVersion);
  w.u32(node);
  w.u64(trees.size());
  for (const auto& t : trees) records::put_tree(w, t);
  w.u64(cover.size());
  // Compact only when it gives this cover back bit for bit (quantise_cover makes it so).
  Lattice lat[3];
  std::vector<unsigned char> rec;
  std::vector<CoverInstance> back;
  bool compact = encode_compact(cover, lat, rec);
  if (compact) {
    back.resize(cover.size());
    decode_compact(rec.data(), cover.size(), lat, back.data());
    compact = same_bits(back, cover);
  }
  if (!compact) {
    w.u8(static_cast<uint8_t>(CoverEncoding::kRaw));
    for (const auto& c : cover) records::put_cover(w, c);
  } else {
    w.u8(static_cast<uint8_t>(CoverEncoding::kCompact));
    for (const auto& l : lat) {
      w.u32(static_cast<uint32_t>(l.exponent));
      w.u64(static_cast<uint64_t>(l.origin));
    }
    std::vector<unsigned char> packed;
    if (!cover.empty()) {
      packed.resize(meshopt_encodeVertexBufferBound(cover.size(), kCompactRecord));
      packed.resize(meshopt_encodeVertexBuffer(packed.data(), packed.size(), rec.data(),
                                               cover.size(), kCompactRecord));
      SYLVA_CHECK(!packed.empty());
    }
    w.u64(packed.size());
    w.raw(packed.data(), packed.size());
  }
  bin::append_checksum(w);
  return w.take();
}
}  // namespace

std::string encode_page(uint32_t node, std::span<const TreeInstance> trees, std::span<const CoverInstance> cover) {
  return encode_page_records(node, trees, cover);
}

std::string encode_page(const Scene& s, uint32_t node) {
  SYLVA_CHECK_LT(node, s.nodes.size());
  const QuadNode& n = s.nodes[node];
  return encode_page_records(node, std::span<const TreeInstance>(s.trees.data() + n.first_tree, n.tree_count),
                             std::span<const CoverInstance>(s.cover.data() + n.first_cover, n.cover_count));
}

Page decode_page(std::string_view bytes, const std::string& name, uint64_t* cover_bytes,
                 bool* compact) {
  std::string_view payload = bin::verify_checksum(bytes, name);
  bin::Reader r(payload, name);
  bin::read_header(r, kPageMagic, "scene page", kPageVersion);
  Page p;
  p.node = r.u32();
  const uint64_t nt = r.u64();
  if (nt > r.remaining() / records::kTreeBytes)
    r.fail("truncated: " + std::to_string(nt) + " trees do not fit in the " +
           std::to_string(r.remaining()) + " bytes left");
  p.trees.resize(nt);
  for (auto& t : p.trees) t = records::get_tree(r);
  const size_t cover_start = r.pos();
  const uint64_t nc = r.u64();
  const uint8_t enc = r.u8();
  if (enc == static_cast<uint8_t>(CoverEncoding::kRaw)) {
    if (nc > r.remaining() / records::kCoverBytes)
      r.fail("truncated: " + std::to_string(nc) + " cover instances do not fit in the " +
             std::to_string(r.remaining()) + " bytes left");
    p.cover.resize(nc);
    for (auto& c : p.cover) c = records::get_cover(r);
  } else if (enc == static_cast<uint8_t>(CoverEncoding::kCompact)) {
    Lattice lat[3];
    for (auto& l : lat) {
      l.exponent = static_cast<int32_t>(r.u32());
      l.origin = static_cast<int64_t>(r.u64());
      if (l.exponent < -64 || l.exponent > 256)
        r.fail("cover lattice exponent " + std::to_string(l.exponent) + " out of range");
      if (l.origin < -(int64_t{1} << 62) || l.origin > (int64_t{1} << 62))
        r.fail("cover lattice origin " + std::to_string(l.origin) + " out of range");
    }
    const uint64_t packed = r.u64();
    std::string_view data = r.bytes(packed);  // throws when truncated
    if (!plausible_compact(nc, packed))
      r.fail(std::to_string(nc) + " cover instances cannot come from " + std::to_string(packed) +
             " encoded bytes");
    std::vector<unsigned char> rec(nc * kCompactRecord);
    if (nc > 0 && meshopt_decodeVertexBuffer(rec.data(), nc, kCompactRecord,
                                             reinterpret_cast<const unsigned char*>(data.data()),
                                             data.size()) != 0)
      r.fail("the compact ground cover does not decode (corrupted)");
    p.cover.resize(nc);
    decode_compact(rec.data(), nc, lat, p.cover.data());
  } else {
    r.fail("unknown ground-cover encoding " + std::to_string(enc));
  }
  if (cover_bytes) *cover_bytes = r.pos() - cover_start;
  if (compact) *compact = enc == static_cast<uint8_t>(CoverEncoding::kCompact);
  if (r.remaining() != 0) r.fail(std::to_string(r.remaining()) + " unexpected trailing bytes");
  return p;
}

// ---- index codec ------------------------------------------------------------------------

std::string encode_scene_index(const SceneIndex& x) {
  const Scene& s = x.scene;
  validate_index(s, x.trees_total, x.cover_total, "scene index being written");
  SYLVA_CHECK_EQ(x.lod_hashes.size(), s.models.size());
  SYLVA_CHECK_EQ(x.lod_bytes.size(), s.models.size());
  SYLVA_CHECK_EQ(x.tile_hashes.size(), s.nodes.size());
  SYLVA_CHECK_EQ(x.ground.size(), size_t(x.ground_side) * size_t(x.ground_side));
  bin::Writer w;
  w.reserve(1024 + s.nodes.size() * 96 + x.ground.size() * 4 + x.pages.size() * 48);
  bin::write_header(w, kSceneMagic, kSceneVersion2);
  w.f64(s.width);
  w.u32(static_cast<uint32_t>(s.depth));
  w.u32(static_cast<uint32_t>(x.page_level));
  w.u32(static_cast<uint32_t>(s.models.size()));
  for (size_t m = 0; m < s.models.size(); ++m) {
    records::put_model_head(w, s.models[m]);
    SYLVA_CHECK_EQ(x.lod_hashes[m].size(), s.models[m].lods.size());
    SYLVA_CHECK_EQ(x.lod_bytes[m].size(), s.models[m].lods.size());
    w.u32(static_cast<uint32_t>(s.models[m].lods.size()));
    for (size_t l = 0; l < s.models[m].lods.size(); ++l) {
      w.str(s.models[m].lods[l]);
      w.u64(x.lod_bytes[m][l]);
      w.u64(x.lod_hashes[m][l]);
    }
  }
  w.u64(s.nodes.size());
  for (size_t n = 0; n < s.nodes.size(); ++n) {
    const QuadNode& q = s.nodes[n];
    records::put_aabb(w, q.bounds);
    w.str(q.tile);
    w.u64(x.tile_hashes[n]);
    w.u32(q.first_tree), w.u32(q.tree_count), w.u32(q.first_cover), w.u32(q.cover_count);
  }
  w.u32(static_cast<uint32_t>(x.ground_side));
  for (float h : x.ground) w.f32(h);
  w.str(x.pages_dir);
  w.u64(x.pages.size());
  for (const auto& p : x.pages) {
    w.u32(p.node);
    w.str(p.file);
    w.u64(p.bytes);
    w.u64(p.checksum);
  }
  w.u64(x.trees_total);
  w.u64(x.cover_total);
  bin::append_checksum(w);
  return w.take();
}

SceneIndex decode_scene_index(std::string_view bytes, const std::string& name) {
  std::string_view payload = bin::verify_checksum(bytes, name);
  bin::Reader r(payload, name);
  const bin::Header h = bin::read_header(r, kSceneMagic, "scene", kSceneVersion);
  if (h.version != kSceneVersion2)
    r.fail("scene format version " + std::to_string(h.version) +
           " is not a paged scene index (version " + std::to_string(kSceneVersion2) +
           "): read it with read_scene_file or read_scene_index");
  SceneIndex x;
  x.paged = true;
  Scene& s = x.scene;
  s.width = r.f64();
  if (!(s.width > 0) || !std::isfinite(s.width)) r.fail("width must be positive");
  const uint32_t depth = r.u32();
  if (depth > static_cast<uint32_t>(kMaxSceneDepth))
    r.fail("depth " + std::to_string(depth) + " exceeds " + std::to_string(kMaxSceneDepth));
  s.depth = static_cast<int>(depth);
  const uint32_t page_level = r.u32();
  if (page_level > depth)
    r.fail("page level " + std::to_string(page_level) + " is below the leaves (depth " +
           std::to_string(depth) + ")");
  x.page_level = static_cast<int>(page_level);
  const uint32_t nm = r.u32();
  r.need(static_cast<size_t>(nm) * 21);
  s.models.resize(nm);
  x.lod_hashes.resize(nm);
  x.lod_bytes.resize(nm);
  for (uint32_t m = 0; m < nm; ++m) {
    records::get_model_head(r, s.models[m]);
    const uint32_t nl = r.u32();
    r.need(static_cast<size_t>(nl) * 20);
    for (uint32_t l = 0; l < nl; ++l) {
      s.models[m].lods.push_back(r.str());
      x.lod_bytes[m].push_back(r.u64());
      x.lod_hashes[m].push_back(r.u64());
    }
  }
  const uint64_t nn = r.u64();
  if (static_cast<int64_t>(nn) != Scene::node_count(s.depth))
    r.fail("node count " + std::to_string(nn) + " does not match depth " + std::to_string(depth));
  r.need(nn * 76);
  s.nodes.resize(nn);
  x.tile_hashes.resize(nn);
  for (uint64_t n = 0; n < nn; ++n) {
    QuadNode& q = s.nodes[n];
    q.bounds = records::get_aabb(r);
    q.tile = r.str();
    x.tile_hashes[n] = r.u64();
    q.first_tree = r.u32(), q.tree_count = r.u32(), q.first_cover = r.u32(),
    q.cover_count = r.u32();
  }
  const uint32_t side = r.u32();
  if (side == 1 || side > static_cast<uint32_t>(kMaxGroundSide))
    r.fail("ground grid of " + std::to_string(side) + " samples per side (0, or 2 to " +
           std::to_string(kMaxGroundSide) + ")");
  x.ground_side = static_cast<int>(side);
  r.need(size_t(side) * side * 4);
  x.ground.resize(size_t(side) * side);
  for (float& g : x.ground) g = r.f32();
  x.pages_dir = r.str(256);
  if (!is_pages_dir_name(x.pages_dir))
    r.fail("pages folder '" + x.pages_dir + "' is not a name '" + dataset::kScenePagesPrefix +
           "<16 hex digits>' beside the index");
  const uint64_t np = r.u64();
  const uint64_t expected = uint64_t{1} << (2 * page_level);
  if (np != expected)
    r.fail(std::to_string(np) + " pages, level " + std::to_string(page_level) + " has " +
           std::to_string(expected) + " nodes");
  r.need(np * 24);
  x.pages.resize(np);
  const uint32_t first = static_cast<uint32_t>(Scene::node_count(x.page_level - 1));
  for (uint64_t k = 0; k < np; ++k) {
    PageRef& p = x.pages[k];
    p.node = r.u32();
    p.file = r.str(256);
    p.bytes = r.u64();
    p.checksum = r.u64();
    if (p.node != first + k)
      r.fail("page " + std::to_string(k) + " is of node " + std::to_string(p.node) +
             ", expected node " + std::to_string(first + k) + " (pages are in node order)");
    if (p.file != page_file_name(p.node))
      r.fail("page " + std::to_string(k) + " is named '" + p.file + "', expected '" +
             page_file_name(p.node) + "'");
  }
  x.trees_total = r.u64();
  x.cover_total = r.u64();
  if (r.remaining() != 0) r.fail(std::to_string(r.remaining()) + " unexpected trailing bytes");
  validate_index(s, x.trees_total, x.cover_total, name);
  for (const PageRef& p : x.pages) {
    // Refuse, before any allocation, counts that the page cannot hold.
    const QuadNode& q = s.nodes[p.node];
    if (q.tree_count > p.bytes / records::kTreeBytes || !plausible_compact(q.cover_count, p.bytes))
      r.fail("page '" + p.file + "' of " + std::to_string(p.bytes) +
             " bytes cannot hold its node's " + std::to_string(q.tree_count) + " trees and " +
             std::to_string(q.cover_count) + " cover instances");
  }
  x.checksum = hash64(bytes);
  return x;
}

// ---- reading ----------------------------------------------------------------------------

namespace {
// The page folder and files stay inside the scene's folder (a single name each, checked by
// the decoder) and a symbolic link cannot lead them out of it.
void check_pages_inside(const SceneIndex& x, const fs::path& scene_dir, const std::string& name) {
  const fs::path dir = scene_dir / x.pages_dir;
  auto refuse = [&](const fs::path& p) {
    throw InputError(SourceLoc{name}, "invalid scene: page path '" + p.string() +
                                          "' is not inside the scene's folder " +
                                          scene_dir.string());
  };
  if (!is_inside(scene_dir, dir) || dir.lexically_normal() == scene_dir.lexically_normal())
    refuse(dir);
  InsideCheck inside(dir);
  for (const PageRef& p : x.pages)
    if (!inside(dir / p.file)) refuse(dir / p.file);
}

SceneIndex index_from_bytes(const fs::path& file, std::string_view bytes) {
  const fs::path scene_dir = fs::absolute(file).parent_path();
  if (bin::has_magic(bytes, kSceneMagic) && bytes.size() >= 12 &&
      bytes[8] == char(kSceneVersion2) && bytes[9] == 0 && bytes[10] == 0 && bytes[11] == 0) {
    SceneIndex x = decode_scene_index(bytes, file.string());
    check_files_inside(x.scene, scene_dir, file.string());
    check_pages_inside(x, scene_dir, file.string());
    return x;
  }
  // Version 1 or the text twin: the whole scene, one "page" holding every instance.
  SceneIndex x;
  x.scene = read_scene_file(file);
  x.paged = false;
  x.pages = {PageRef{0, "", bytes.size(), hash64(bytes)}};
  x.tile_hashes.assign(x.scene.nodes.size(), 0);
  x.trees_total = x.scene.trees.size();
  x.cover_total = x.scene.cover.size();
  x.checksum = hash64(bytes);
  return x;
}
}  // namespace

SceneIndex read_scene_index(const fs::path& file) {
  return index_from_bytes(file, read_file(file));
}

Page read_page(const SceneIndex& x, const fs::path& index_file, size_t k) {
  if (!x.paged) {
    SYLVA_CHECK_EQ(k, 0u);
    return Page{0, x.scene.trees, x.scene.cover};
  }
  SYLVA_CHECK_LT(k, x.pages.size());
  const PageRef& ref = x.pages[k];
  const fs::path path = folder_of(index_file) / x.pages_dir / ref.file;
  std::error_code ec;
  if (!fs::exists(path, ec))
    page_error(path, index_file, "missing (the pages folder was removed or replaced)");
  const uint64_t size = fs::file_size(path, ec);
  if (!ec && size != ref.bytes)
    page_error(path, index_file,
               std::to_string(size) + " bytes, the index says " + std::to_string(ref.bytes));
  std::string bytes;
  try {
    bytes = read_file(path);
  } catch (const IoError& e) {
    page_error(path, index_file, std::string("unreadable: ") + e.what());
  }
  if (bytes.size() != ref.bytes)
    page_error(
        path, index_file,
        std::to_string(bytes.size()) + " bytes, the index says " + std::to_string(ref.bytes));
  if (hash64(bytes) != ref.checksum)
    page_error(path, index_file, "its XXH3-64 differs from the index's (corrupted or replaced)");
  Page p;
  try {
    p = decode_page(bytes, path.string());
  } catch (const InputError& e) {
    page_error(path, index_file, std::string("malformed: ") + e.what());
  }
  const QuadNode& q = x.scene.nodes[ref.node];
  if (p.node != ref.node)
    page_error(path, index_file,
               "holds node " + std::to_string(p.node) + ", the index says node " +
                   std::to_string(ref.node));
  if (p.trees.size() != q.tree_count || p.cover.size() != q.cover_count)
    page_error(path, index_file,
               "holds " + std::to_string(p.trees.size()) + " trees and " +
                   std::to_string(p.cover.size()) + " cover instances, the index says " +
                   std::to_string(q.tree_count) + " and " + std::to_string(q.cover_count));
  const auto& models = x.scene.models;
  for (const auto& t : p.trees)
    if (t.model >= models.size() || models[t.model].kind != ModelKind::kTree)
      page_error(
          path, index_file,
          "a tree refers to model " + std::to_string(t.model) + ", which is not a tree model");
  for (const auto& c : p.cover)
    if (c.model >= models.size() || models[c.model].kind != ModelKind::kGroundCover)
      page_error(path, index_file,
                 "a cover instance refers to model " + std::to_string(c.model) +
                     ", which is not a ground-cover model");
  return p;
}

Scene read_paged_scene(const fs::path& index_file, std::string_view index_bytes) {
  const SceneIndex x = index_from_bytes(index_file, index_bytes);
  Scene s = x.scene;  // width, depth, models, nodes: the instances come from the pages
  // Every page's size first: the totals are allocated only for pages that can hold them.
  for (size_t k = 0; k < x.pages.size(); ++k) {
    std::error_code ec;
    const fs::path p = folder_of(index_file) / x.pages_dir / x.pages[k].file;
    if (fs::file_size(p, ec) != x.pages[k].bytes || ec)
      read_page(x, index_file, k);  // throws, naming it
  }
  s.trees.resize(x.trees_total);
  s.cover.resize(x.cover_total);
  auto read_pages = [&](const tbb::blocked_range<size_t>& r) {
    for (size_t k = r.begin(); k < r.end(); ++k) {
      Page p = read_page(x, index_file, k);
      const QuadNode& q = s.nodes[x.pages[k].node];
      std::copy(p.trees.begin(), p.trees.end(), s.trees.begin() + q.first_tree);
      std::copy(p.cover.begin(), p.cover.end(), s.cover.begin() + q.first_cover);
    }
  };
  tbb::parallel_for(tbb::blocked_range<size_t>(0, x.pages.size(), 1), read_pages);
  return s;
}

// ---- writing ----------------------------------------------------------------------------

void remove_pages_folders(const fs::path& dir, const std::string& keep) {
  std::error_code ec;
  std::vector<fs::path> doomed;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n == keep || !it->is_directory(ec)) continue;
    if (n.rfind(dataset::kScenePagesPrefix, 0) == 0 ||
        n.rfind(dataset::kScenePagesTempPrefix, 0) == 0)
      doomed.push_back(it->path());
  }
  for (const auto& d : doomed) fs::remove_all(d, ec);  // best effort: an orphan costs only space
}

PagedSceneWriter::PagedSceneWriter(const fs::path& index_file, int page_level)
    : index_file_(index_file), dir_(folder_of(index_file)), page_level_(page_level) {
  SYLVA_CHECK(page_level >= 0 && page_level <= kMaxSceneDepth);
  std::error_code ec;
  fs::create_directories(dir_, ec);
  temp_ = temp_pages_dir(dir_);
  if (!fs::create_directory(temp_, ec))
    throw IoError("cannot create the pages folder '" + temp_.string() + "': " + ec.message());
  pages_.resize(size_t{1} << (2 * page_level));
}

PagedSceneWriter::~PagedSceneWriter() {
  TempDir cleanup{temp_};  // empty once finish() renamed it
}

void PagedSceneWriter::write_page(size_t k, std::span<const TreeInstance> trees,
                                  std::span<const CoverInstance> cover) {
  SYLVA_CHECK_LT(k, pages_.size());
  SYLVA_CHECK(!temp_.empty());
  const uint32_t node = static_cast<uint32_t>(Scene::node_count(page_level_ - 1)) + static_cast<uint32_t>(k);
  const std::string bytes = encode_page_records(node, trees, cover);
  PageRef& p = pages_[k];
  p = {node, page_file_name(node), bytes.size(), hash64(bytes)};
  write_whole_file(temp_ / p.file, bytes);
}

void PagedSceneWriter::adopt_page(size_t k, const fs::path& file, const PageRef& ref) {
  SYLVA_CHECK_LT(k, pages_.size());
  SYLVA_CHECK(!temp_.empty());
  const uint32_t node = static_cast<uint32_t>(Scene::node_count(page_level_ - 1)) + static_cast<uint32_t>(k);
  if (ref.node != node || ref.file != page_file_name(node))
    throw IoError("scene page '" + file.string() + "' is recorded as " + ref.file + " (node " +
                  std::to_string(ref.node) + "), expected " + page_file_name(node));
  if (!page_file_matches(file, ref))
    throw IoError("scene page '" + file.string() + "' is missing or differs from its record (size " +
                  std::to_string(ref.bytes) + ", XXH3-64); rerun the task that wrote it");
  std::error_code ec;
  fs::create_hard_link(file, temp_ / ref.file, ec);
  if (ec) {
    fs::copy_file(file, temp_ / ref.file, fs::copy_options::overwrite_existing, ec);
    if (ec) throw IoError("cannot copy '" + file.string() + "' into '" + temp_.string() + "': " + ec.message());
  }
  pages_[k] = ref;
}

void PagedSceneWriter::finish(const Scene& head, uint64_t trees_total, uint64_t cover_total,
                              const PagedSceneOptions& o) {
  SYLVA_CHECK(!temp_.empty());
  SYLVA_CHECK_EQ(page_level_, page_level_for(head.width, head.depth, o.page_width));
  PagedSceneOptions stamps = o;
  if (stamps.lods.empty() && stamps.tiles.empty()) stamp_files(head, dir_, stamps, false);
  SYLVA_CHECK_EQ(stamps.lods.size(), head.models.size());
  SYLVA_CHECK_EQ(stamps.tiles.size(), head.nodes.size());
  const GroundGrid& g = o.ground;
  SYLVA_CHECK(g.side == 0 || (g.side >= 2 && g.side <= kMaxGroundSide));
  SYLVA_CHECK_EQ(g.heights.size(), size_t(g.side) * size_t(g.side));
  const uint32_t first = static_cast<uint32_t>(Scene::node_count(page_level_ - 1));
  for (size_t k = 0; k < pages_.size(); ++k) SYLVA_CHECK_EQ(pages_[k].node, first + k);  // all written

  SceneIndex x;
  x.paged = true;
  x.scene.width = head.width;
  x.scene.depth = head.depth;
  x.scene.models = head.models;
  x.scene.nodes = head.nodes;
  x.page_level = page_level_;
  for (size_t m = 0; m < head.models.size(); ++m) {
    SYLVA_CHECK_EQ(stamps.lods[m].size(), head.models[m].lods.size());
    x.lod_bytes.emplace_back();
    x.lod_hashes.emplace_back();
    for (const FileStamp& f : stamps.lods[m])
      x.lod_bytes.back().push_back(f.bytes), x.lod_hashes.back().push_back(f.hash);
  }
  for (const FileStamp& f : stamps.tiles) x.tile_hashes.push_back(f.hash);
  x.ground_side = g.side;
  x.ground = g.heights;
  x.trees_total = trees_total;
  x.cover_total = cover_total;
  x.pages = pages_;
  // The ranges checked against the totals before anything is renamed.
  validate_index(x.scene, trees_total, cover_total, "scene index being written");

  // ---- the folder's content name: a hash of every page's checksum, in page order
  std::string sums;
  for (const PageRef& p : x.pages) sums.append(reinterpret_cast<const char*>(&p.checksum), 8);
  x.pages_dir = std::string(dataset::kScenePagesPrefix) + hex16(hash64(sums));
  const fs::path final_dir = dir_ / x.pages_dir;
  std::error_code ec;
  TempDir temp{temp_};
  temp_.clear();
  if (fs::exists(final_dir, ec)) {
    // The same content was written before (a rerun): keep it when every page is intact,
    // else move the damaged folder aside first (an index naming it is damaged already).
    bool intact = true;
    for (const PageRef& p : x.pages) intact = intact && page_file_matches(final_dir / p.file, p);
    if (!intact) {
      TempDir aside{temp_pages_dir(dir_)};
      fs::rename(final_dir, aside.path, ec);
      if (ec)
        throw IoError("cannot move the damaged pages folder '" + final_dir.string() +
                      "' aside: " + ec.message());
      fs::rename(temp.path, final_dir, ec);
      if (ec)
        throw IoError("cannot rename '" + temp.path.string() + "' to '" + final_dir.string() +
                      "': " + ec.message());
      temp.path.clear();
    }
  } else {
    fs::rename(temp.path, final_dir, ec);
    if (ec)
      throw IoError("cannot rename '" + temp.path.string() + "' to '" + final_dir.string() +
                    "': " + ec.message());
    temp.path.clear();
  }
  // ---- then the index, atomically; only now may older pages go
  write_file_atomic(index_file_, encode_scene_index(x));
  remove_pages_folders(dir_, x.pages_dir);
}

void write_paged_scene(const fs::path& index_file, const Scene& s, const PagedSceneOptions& o) {
  validate(s, "scene being written");
  if (!(o.page_width > 0) || !std::isfinite(o.page_width))
    throw InputError(SourceLoc{"quadtree.page_width"},
                     "page width must be positive, not " + format_double(o.page_width));
  PagedSceneWriter w(index_file, page_level_for(s.width, s.depth, o.page_width));
  const uint32_t first = static_cast<uint32_t>(Scene::node_count(w.page_level() - 1));
  auto write_pages = [&](const tbb::blocked_range<size_t>& r) {
    for (size_t k = r.begin(); k < r.end(); ++k) {
      const QuadNode& n = s.nodes[first + k];
      w.write_page(k, std::span<const TreeInstance>(s.trees.data() + n.first_tree, n.tree_count),
                   std::span<const CoverInstance>(s.cover.data() + n.first_cover, n.cover_count));
    }
  };
  tbb::parallel_for(tbb::blocked_range<size_t>(0, w.page_count(), 1), write_pages);
  w.finish(s, s.trees.size(), s.cover.size(), o);
}

// ---- summary ----------------------------------------------------------------------------

std::string paged_summary(const SceneIndex& x, const fs::path& index_file) {
  std::error_code ec;
  const uint64_t index_bytes = fs::file_size(index_file, ec);
  if (!x.paged)
    return "single-file scene (version 1 or text): " + std::to_string(index_bytes) + " bytes\n";
  uint64_t pages_bytes = 0, cover_bytes = 0, compact = 0;
  for (size_t k = 0; k < x.pages.size(); ++k) {
    read_page(x, index_file, k);  // checks it
    const std::string bytes = read_file(folder_of(index_file) / x.pages_dir / x.pages[k].file);
    uint64_t cb = 0;
    bool c = false;
    decode_page(bytes, x.pages[k].file, &cb, &c);
    pages_bytes += bytes.size();
    cover_bytes += cb;
    compact += c;
  }
  char line[400];
  std::snprintf(line, sizeof line,
                "paged scene (version 2): page level %d (node width %s m), %zu pages in %s/\n"
                "index: %llu bytes (ground grid %d x %d); pages: %llu bytes, %llu of them compact\n"
                "ground cover on disk: %llu bytes, %.2f bytes per instance\n",
                x.page_level, format_double(x.scene.node_width(x.page_level)).c_str(),
                x.pages.size(), x.pages_dir.c_str(), static_cast<unsigned long long>(index_bytes),
                x.ground_side, x.ground_side, static_cast<unsigned long long>(pages_bytes),
                static_cast<unsigned long long>(compact),
                static_cast<unsigned long long>(cover_bytes),
                x.cover_total ? double(cover_bytes) / double(x.cover_total) : 0.0);
  return line;
}

}  // namespace sylva::scene
