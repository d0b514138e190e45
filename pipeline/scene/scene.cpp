#include "pipeline/scene/scene.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <set>
#include <sstream>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/path_names.h"
#include "pipeline/core/text.h"
#include "pipeline/formats/binary_io.h"
#include "pipeline/scene/paged.h"
#include "pipeline/scene/records.h"
#include "pipeline/terrain/quadtree_grid.h"

namespace sylva::scene {

const char* kind_name(ModelKind k) { return k == ModelKind::kTree ? "tree" : "cover"; }

void Aabb::extend(const glm::dvec3& p) {
  min = glm::min(min, p);
  max = glm::max(max, p);
}
void Aabb::extend(const Aabb& b) {
  if (b.empty()) return;
  extend(b.min);
  extend(b.max);
}

void Scene::key(int64_t index, int& level, int& i, int& j) {
  terrain::QuadtreeGrid g(1.0, kMaxSceneDepth);
  terrain::TileKey k = g.key(index);
  level = k.level, i = k.i, j = k.j;
}
int64_t Scene::index(int level, int i, int j) {
  terrain::QuadtreeGrid g(1.0, kMaxSceneDepth);
  return g.index({level, i, j});
}
double Scene::node_width(int level) const { return terrain::QuadtreeGrid(width, depth).node_width(level); }
glm::dvec2 Scene::node_centre(int level, int i, int j) const {
  terrain::Bounds2 b = terrain::QuadtreeGrid(width, depth).bounds({level, i, j});
  return {b.centre_x(), b.centre_z()};
}

uint64_t morton(uint32_t i, uint32_t j) {
  uint64_t m = 0;
  for (int b = 0; b < 32; ++b) {
    m |= static_cast<uint64_t>((i >> b) & 1u) << (2 * b);
    m |= static_cast<uint64_t>((j >> b) & 1u) << (2 * b + 1);
  }
  return m;
}

void leaf_of(const Scene& s, double x, double z, int& i, int& j) {
  terrain::TileKey k = terrain::QuadtreeGrid(s.width, s.depth).leaf_at(x, z);
  i = k.i, j = k.j;
}

namespace {
template <class T>
std::vector<T> sorted_by_leaf(const Scene& s, std::vector<T> items, std::vector<Aabb> bounds,
                              std::vector<Aabb>& bounds_out, std::vector<uint64_t>& codes) {
  std::vector<uint64_t> code(items.size());
  for (size_t k = 0; k < items.size(); ++k) {
    int i, j;
    leaf_of(s, items[k].position.x, items[k].position.z, i, j);
    code[k] = morton(static_cast<uint32_t>(i), static_cast<uint32_t>(j));
  }
  std::vector<size_t> order(items.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return code[a] < code[b]; });
  std::vector<T> out;
  out.reserve(items.size());
  bounds_out.clear();
  codes.clear();
  for (size_t k : order) {
    out.push_back(items[k]);
    bounds_out.push_back(bounds[k]);
    codes.push_back(code[k]);
  }
  return out;
}
}  // namespace

void build_index(Scene& s, const std::vector<Aabb>& tree_bounds,
                 const std::vector<Aabb>& cover_bounds) {
  SYLVA_CHECK_EQ(tree_bounds.size(), s.trees.size());
  SYLVA_CHECK_EQ(cover_bounds.size(), s.cover.size());
  SYLVA_CHECK_EQ(static_cast<int64_t>(s.nodes.size()), Scene::node_count(s.depth));
  std::vector<Aabb> tb, cb;
  std::vector<uint64_t> tcode, ccode;
  s.trees = sorted_by_leaf(s, std::move(s.trees), tree_bounds, tb, tcode);
  s.cover = sorted_by_leaf(s, std::move(s.cover), cover_bounds, cb, ccode);
  terrain::QuadtreeGrid grid(s.width, s.depth);
  for (int64_t n = 0; n < static_cast<int64_t>(s.nodes.size()); ++n) {
    terrain::TileKey k = grid.key(n);
    int shift = 2 * (s.depth - k.level);
    uint64_t lo = morton(static_cast<uint32_t>(k.i), static_cast<uint32_t>(k.j)) << shift;
    uint64_t hi = lo + (uint64_t{1} << shift);
    QuadNode& q = s.nodes[static_cast<size_t>(n)];
    auto range = [&](const std::vector<uint64_t>& codes, uint32_t& first, uint32_t& count) {
      auto a = std::lower_bound(codes.begin(), codes.end(), lo);
      auto b = std::lower_bound(codes.begin(), codes.end(), hi);
      first = static_cast<uint32_t>(a - codes.begin());
      count = static_cast<uint32_t>(b - a);
    };
    range(tcode, q.first_tree, q.tree_count);
    range(ccode, q.first_cover, q.cover_count);
  }
  std::vector<Aabb> base(s.nodes.size());
  for (size_t n = 0; n < s.nodes.size(); ++n) base[n] = s.nodes[n].bounds;
  update_bounds(s, base, tb, cb);
}

void update_bounds(Scene& s, const std::vector<Aabb>& base, const std::vector<Aabb>& tb,
                   const std::vector<Aabb>& cb) {
  SYLVA_CHECK_EQ(base.size(), s.nodes.size());
  SYLVA_CHECK_EQ(tb.size(), s.trees.size());
  SYLVA_CHECK_EQ(cb.size(), s.cover.size());
  terrain::QuadtreeGrid grid(s.width, s.depth);
  for (size_t n = 0; n < s.nodes.size(); ++n) s.nodes[n].bounds = base[n];
  for (int64_t n = Scene::node_count(s.depth - 1); n < static_cast<int64_t>(s.nodes.size()); ++n) {
    QuadNode& q = s.nodes[static_cast<size_t>(n)];
    for (uint32_t t = q.first_tree; t < q.first_tree + q.tree_count; ++t) q.bounds.extend(tb[t]);
    for (uint32_t c = q.first_cover; c < q.first_cover + q.cover_count; ++c) q.bounds.extend(cb[c]);
  }
  // Bottom-up: a node's bounds cover its children's.
  for (int level = s.depth - 1; level >= 0; --level) {
    int64_t side = grid.side(level);
    for (int j = 0; j < side; ++j)
      for (int i = 0; i < side; ++i) {
        QuadNode& q = s.nodes[static_cast<size_t>(grid.index({level, i, j}))];
        for (int b = 0; b < 2; ++b)
          for (int a = 0; a < 2; ++a)
            q.bounds.extend(s.nodes[static_cast<size_t>(grid.index({level + 1, 2 * i + a, 2 * j + b}))].bounds);
      }
  }
}

void validate(const Scene& s, const std::string& name) {
  validate_index(s, s.trees.size(), s.cover.size(), name);
  auto bad = [&](const std::string& what) { throw InputError(SourceLoc{name}, "invalid scene: " + what); };
  for (size_t t = 0; t < s.trees.size(); ++t) {
    uint32_t m = s.trees[t].model;
    if (m >= s.models.size() || s.models[m].kind != ModelKind::kTree)
      bad("tree instance " + std::to_string(t) + " refers to model " + std::to_string(m) +
          ", which is not a tree model");
  }
  for (size_t c = 0; c < s.cover.size(); ++c) {
    uint32_t m = s.cover[c].model;
    if (m >= s.models.size() || s.models[m].kind != ModelKind::kGroundCover)
      bad("cover instance " + std::to_string(c) + " refers to model " + std::to_string(m) +
          ", which is not a ground-cover model");
  }
}

void validate_index(const Scene& s, uint64_t trees, uint64_t cover, const std::string& name) {
  auto bad = [&](const std::string& what) { throw InputError(SourceLoc{name}, "invalid scene: " + what); };
  if (s.depth < 0 || s.depth > kMaxSceneDepth)
    bad("depth " + std::to_string(s.depth) + " outside 0.." + std::to_string(kMaxSceneDepth));
  if (!(s.width > 0) || !std::isfinite(s.width)) bad("width must be positive");
  if (static_cast<int64_t>(s.nodes.size()) != Scene::node_count(s.depth))
    bad(std::to_string(s.nodes.size()) + " nodes, a complete quadtree of depth " +
        std::to_string(s.depth) + " has " + std::to_string(Scene::node_count(s.depth)));
  // Names and paths are single words (the text form separates by whitespace, '-' stands for
  // an empty one): a binary scene holding a tab in a name would read back as another scene.
  auto word = [&](const std::string& w, const std::string& what) {
    for (char c : w)
      if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\0') bad(what + " '" + w + "' contains whitespace");
    if (w == "-") bad(what + " is '-', which the text form reserves for an empty one");
  };
  for (size_t m = 0; m < s.models.size(); ++m) {
    if (s.models[m].lods.empty()) bad("model " + std::to_string(m) + " has no LOD file");
    word(s.models[m].name, "model " + std::to_string(m) + "'s name");
    word(s.models[m].species, "model " + std::to_string(m) + "'s species");
    for (const auto& l : s.models[m].lods) word(l, "model " + std::to_string(m) + "'s mesh path");
  }
  for (size_t n = 0; n < s.nodes.size(); ++n) word(s.nodes[n].tile, "node " + std::to_string(n) + "'s tile path");
  const QuadNode& root = s.nodes[0];
  if (root.first_tree != 0 || root.tree_count != trees || root.first_cover != 0 ||
      root.cover_count != cover)
    bad("the root's instance ranges do not cover every instance");
  terrain::QuadtreeGrid grid(s.width, s.depth);
  for (int64_t n = 0; n < Scene::node_count(s.depth - 1 < 0 ? -1 : s.depth - 1) && s.depth > 0; ++n) {
    terrain::TileKey k = grid.key(n);
    const QuadNode& q = s.nodes[static_cast<size_t>(n)];
    uint64_t t = q.first_tree, c = q.first_cover;  // 64-bit: 32-bit sums wrapped past 2^32
    // Children in Z-order: (0,0), (1,0), (0,1), (1,1).
    for (int b = 0; b < 2; ++b)
      for (int a = 0; a < 2; ++a) {
        const QuadNode& ch = s.nodes[static_cast<size_t>(grid.index({k.level + 1, 2 * k.i + a, 2 * k.j + b}))];
        if (ch.first_tree != t || ch.first_cover != c)
          bad("instance ranges of node " + std::to_string(n) + "'s children are not contiguous");
        t += ch.tree_count;
        c += ch.cover_count;
      }
    if (t != uint64_t{q.first_tree} + q.tree_count || c != uint64_t{q.first_cover} + q.cover_count)
      bad("node " + std::to_string(n) + "'s instance counts differ from its children's sum");
  }
}

// ---- binary ---------------------------------------------------------------------------

using records::get_aabb;
using records::put_aabb;

std::string encode_scene_binary(const Scene& s) {
  validate(s, "scene being written");
  bin::Writer w;
  w.reserve(256 + s.trees.size() * 88 + s.cover.size() * 48 + s.nodes.size() * 80);
  bin::write_header(w, kSceneMagic, kSceneVersion1);
  w.f64(s.width);
  w.u32(static_cast<uint32_t>(s.depth));
  w.u32(static_cast<uint32_t>(s.models.size()));
  for (const auto& m : s.models) {
    records::put_model_head(w, m);
    w.u32(static_cast<uint32_t>(m.lods.size()));
    for (const auto& l : m.lods) w.str(l);
  }
  w.u64(s.nodes.size());
  for (const auto& q : s.nodes) {
    put_aabb(w, q.bounds);
    w.str(q.tile);
    w.u32(q.first_tree), w.u32(q.tree_count), w.u32(q.first_cover), w.u32(q.cover_count);
  }
  w.u64(s.trees.size());
  for (const auto& t : s.trees) records::put_tree(w, t);
  w.u64(s.cover.size());
  for (const auto& c : s.cover) records::put_cover(w, c);
  bin::append_checksum(w);
  return w.take();
}

Scene decode_scene_binary(std::string_view bytes, const std::string& name) {
  std::string_view payload = bin::verify_checksum(bytes, name);
  bin::Reader r(payload, name);
  const bin::Header h = bin::read_header(r, kSceneMagic, "scene", kSceneVersion);
  if (h.version != kSceneVersion1)
    r.fail("scene format version " + std::to_string(h.version) + " is a paged scene index, not a "
           "version-1 single-file scene: read it with read_scene_file or read_scene_index");
  Scene s;
  s.width = r.f64();
  uint32_t depth = r.u32();
  if (depth > static_cast<uint32_t>(kMaxSceneDepth))
    r.fail("depth " + std::to_string(depth) + " exceeds " + std::to_string(kMaxSceneDepth));
  s.depth = static_cast<int>(depth);
  uint32_t nm = r.u32();
  r.need(static_cast<size_t>(nm) * 21);
  s.models.resize(nm);
  for (auto& m : s.models) {
    records::get_model_head(r, m);
    uint32_t nl = r.u32();
    r.need(static_cast<size_t>(nl) * 4);
    for (uint32_t l = 0; l < nl; ++l) m.lods.push_back(r.str());
  }
  uint64_t nn = r.u64();
  if (static_cast<int64_t>(nn) != Scene::node_count(s.depth))
    r.fail("node count " + std::to_string(nn) + " does not match depth " + std::to_string(depth));
  r.need(nn * 68);
  s.nodes.resize(nn);
  for (auto& q : s.nodes) {
    q.bounds = get_aabb(r);
    q.tile = r.str();
    q.first_tree = r.u32(), q.tree_count = r.u32(), q.first_cover = r.u32(), q.cover_count = r.u32();
  }
  uint64_t nt = r.u64();
  if (nt > r.remaining() / records::kTreeBytes)
    r.fail("truncated: " + std::to_string(nt) + " trees do not fit in the " + std::to_string(r.remaining()) + " bytes left");
  s.trees.resize(nt);
  for (auto& t : s.trees) t = records::get_tree(r);
  uint64_t nc = r.u64();
  if (nc > r.remaining() / records::kCoverBytes)
    r.fail("truncated: " + std::to_string(nc) + " cover instances do not fit in the " + std::to_string(r.remaining()) + " bytes left");
  s.cover.resize(nc);
  for (auto& c : s.cover) c = records::get_cover(r);
  if (r.remaining() != 0) r.fail(std::to_string(r.remaining()) + " unexpected trailing bytes");
  validate(s, name);
  return s;
}

// ---- text -----------------------------------------------------------------------------

namespace {
void check_word(const std::string& w, const char* what) {
  for (char c : w)
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r')
      throw InternalError(std::string("scene text: ") + what + " '" + w + "' contains whitespace");
}
std::string word(const std::string& w, const char* what) {
  check_word(w, what);
  return w.empty() ? "-" : w;
}
void num(std::string& out, double v) {
  out += ' ';
  append_double(out, v);
}
}  // namespace

std::string encode_scene_text(const Scene& s) {
  validate(s, "scene being written");
  std::string o = std::string(kSceneTextTag) + " " + std::to_string(kSceneTextVersion) + "\n";
  o += "width";
  num(o, s.width);
  o += "\ndepth " + std::to_string(s.depth) + "\n";
  o += "models " + std::to_string(s.models.size()) + "\n";
  for (const auto& m : s.models) {
    o += std::string("model ") + kind_name(m.kind) + " " + word(m.name, "name") + " " +
         word(m.species, "species") + " " + std::to_string(m.growth_stage) + " " +
         std::to_string(m.variant) + " " + std::to_string(m.lods.size());
    for (const auto& l : m.lods) o += " " + word(l, "path");
    o += "\n";
  }
  o += "nodes " + std::to_string(s.nodes.size()) + "\n";
  for (const auto& q : s.nodes) {
    o += "node";
    for (int a = 0; a < 3; ++a) num(o, q.bounds.min[a]);
    for (int a = 0; a < 3; ++a) num(o, q.bounds.max[a]);
    o += " " + std::to_string(q.first_tree) + " " + std::to_string(q.tree_count) + " " +
         std::to_string(q.first_cover) + " " + std::to_string(q.cover_count) + " " +
         word(q.tile, "tile") + "\n";
  }
  o += "trees " + std::to_string(s.trees.size()) + "\n";
  for (const auto& t : s.trees) {
    o += "tree " + std::to_string(t.model) + " " + std::to_string(t.plant_id);
    for (int a = 0; a < 3; ++a) num(o, t.position[a]);
    num(o, t.rotation.w), num(o, t.rotation.x), num(o, t.rotation.y), num(o, t.rotation.z);
    num(o, t.scale), num(o, t.age), num(o, t.height), num(o, t.crown_radius);
    o += "\n";
  }
  o += "cover " + std::to_string(s.cover.size()) + "\n";
  for (const auto& c : s.cover) {
    o += "instance " + std::to_string(c.model) + " " + std::to_string(c.id);
    for (int a = 0; a < 3; ++a) num(o, c.position[a]);
    for (int a = 0; a < 4; ++a) num(o, c.rotation[a]);
    for (int a = 0; a < 3; ++a) num(o, c.scale[a]);
    o += "\n";
  }
  return o;
}

namespace {
class TextReader {
 public:
  TextReader(std::string_view text, const std::string& name) : name_(name) {
    size_t pos = 0;
    while (pos < text.size()) {
      size_t nl = text.find('\n', pos);
      if (nl == std::string_view::npos) nl = text.size();
      lines_.push_back(text.substr(pos, nl - pos));
      pos = nl + 1;
    }
  }
  // Next line split into words; `tag` must be its first word.
  std::vector<std::string> line(const char* tag, size_t words) {
    if (next_ >= lines_.size()) fail(std::string("unexpected end of file, expected '") + tag + "'");
    std::vector<std::string> w;
    std::string_view l = lines_[next_++];
    size_t p = 0;
    while (p < l.size()) {
      while (p < l.size() && (l[p] == ' ' || l[p] == '\r')) ++p;
      size_t e = p;
      while (e < l.size() && l[e] != ' ' && l[e] != '\r') ++e;
      if (e > p) w.emplace_back(l.substr(p, e - p));
      p = e;
    }
    if (w.empty() || w[0] != tag) fail(std::string("expected a '") + tag + "' line");
    if (words && w.size() != words)
      fail(std::string("'") + tag + "' line needs " + std::to_string(words - 1) + " values, found " +
           std::to_string(w.size() - 1));
    return w;
  }
  double d(const std::string& s) {
    auto v = parse_double(s);
    if (!v) fail("'" + s + "' is not a number");
    return *v;
  }
  uint64_t u(const std::string& s, uint64_t max = UINT32_MAX) {
    auto v = parse_uint(s);
    if (!v || *v > max) fail("'" + s + "' is not a valid count or index");
    return *v;
  }
  int64_t i(const std::string& s) {
    auto v = parse_int(s);
    if (!v || *v < INT32_MIN || *v > INT32_MAX) fail("'" + s + "' is not an integer");
    return *v;
  }
  static std::string str(const std::string& w) { return w == "-" ? "" : w; }
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(SourceLoc{name_, static_cast<int>(next_), 1}, what);
  }
  bool done() const {
    for (size_t k = next_; k < lines_.size(); ++k)
      if (!lines_[k].empty()) return false;
    return true;
  }

 private:
  std::string name_;
  std::vector<std::string_view> lines_;
  size_t next_ = 0;
};
}  // namespace

Scene parse_scene_text(std::string_view text, const std::string& name) {
  TextReader r(text, name);
  auto head = r.line(kSceneTextTag, 2);
  uint64_t version = r.u(head[1]);
  if (version < 1 || version > kSceneTextVersion)
    r.fail("scene text version " + std::to_string(version) + " is not supported (this build reads 1.." +
           std::to_string(kSceneTextVersion) + ")");
  Scene s;
  s.width = r.d(r.line("width", 2)[1]);
  s.depth = static_cast<int>(r.u(r.line("depth", 2)[1], kMaxSceneDepth));
  uint64_t nm = r.u(r.line("models", 2)[1], 1u << 24);
  for (uint64_t k = 0; k < nm; ++k) {
    auto w = r.line("model", 0);
    if (w.size() < 7) r.fail("'model' line needs kind, name, species, stage, variant, LOD count");
    PooledModel m;
    if (w[1] == "tree") m.kind = ModelKind::kTree;
    else if (w[1] == "cover") m.kind = ModelKind::kGroundCover;
    else r.fail("unknown model kind '" + w[1] + "' (tree or cover)");
    m.name = TextReader::str(w[2]);
    m.species = TextReader::str(w[3]);
    m.growth_stage = static_cast<int32_t>(r.i(w[4]));
    m.variant = static_cast<int32_t>(r.i(w[5]));
    uint64_t nl = r.u(w[6], 64);
    if (w.size() != 7 + nl) r.fail("'model' line lists " + std::to_string(w.size() - 7) + " LOD files, expected " + std::to_string(nl));
    for (uint64_t l = 0; l < nl; ++l) m.lods.push_back(w[7 + l]);
    s.models.push_back(std::move(m));
  }
  uint64_t nn = r.u(r.line("nodes", 2)[1]);
  if (static_cast<int64_t>(nn) != Scene::node_count(s.depth))
    r.fail("node count " + std::to_string(nn) + " does not match depth " + std::to_string(s.depth));
  for (uint64_t k = 0; k < nn; ++k) {
    auto w = r.line("node", 12);
    QuadNode q;
    for (int a = 0; a < 3; ++a) q.bounds.min[a] = r.d(w[1 + a]);
    for (int a = 0; a < 3; ++a) q.bounds.max[a] = r.d(w[4 + a]);
    q.first_tree = static_cast<uint32_t>(r.u(w[7]));
    q.tree_count = static_cast<uint32_t>(r.u(w[8]));
    q.first_cover = static_cast<uint32_t>(r.u(w[9]));
    q.cover_count = static_cast<uint32_t>(r.u(w[10]));
    q.tile = TextReader::str(w[11]);
    s.nodes.push_back(std::move(q));
  }
  uint64_t nt = r.u(r.line("trees", 2)[1]);
  for (uint64_t k = 0; k < nt; ++k) {
    auto w = r.line("tree", 14);
    TreeInstance t;
    t.model = static_cast<uint32_t>(r.u(w[1]));
    t.plant_id = static_cast<uint32_t>(r.u(w[2]));
    for (int a = 0; a < 3; ++a) t.position[a] = r.d(w[3 + a]);
    t.rotation = glm::dquat(r.d(w[6]), r.d(w[7]), r.d(w[8]), r.d(w[9]));
    t.scale = r.d(w[10]);
    t.age = static_cast<float>(r.d(w[11]));
    t.height = static_cast<float>(r.d(w[12]));
    t.crown_radius = static_cast<float>(r.d(w[13]));
    s.trees.push_back(t);
  }
  uint64_t nc = r.u(r.line("cover", 2)[1]);
  for (uint64_t k = 0; k < nc; ++k) {
    auto w = r.line("instance", 13);
    CoverInstance c;
    c.model = static_cast<uint32_t>(r.u(w[1]));
    c.id = static_cast<uint32_t>(r.u(w[2]));
    for (int a = 0; a < 3; ++a) c.position[a] = static_cast<float>(r.d(w[3 + a]));
    for (int a = 0; a < 4; ++a) c.rotation[a] = static_cast<float>(r.d(w[6 + a]));
    for (int a = 0; a < 3; ++a) c.scale[a] = static_cast<float>(r.d(w[10 + a]));
    s.cover.push_back(c);
  }
  if (!r.done()) r.fail("unexpected text after the last instance");
  validate(s, name);
  return s;
}

void write_scene_file(const std::filesystem::path& path, const Scene& s, SceneFormat f,
                      const PagedSceneOptions& paged) {
  if (f == SceneFormat::kBinary) {
    write_paged_scene(path, s, paged);
    return;
  }
  write_file_atomic(path, encode_scene_text(s));
  // The text twin holds every instance: pages folders of an index it replaced are orphans.
  remove_pages_folders(path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path(), "");
}

void check_files_inside(const Scene& s, const std::filesystem::path& scene_dir, const std::string& name) {
  const std::filesystem::path root = scene_dir.parent_path();
  InsideCheck inside(root);
  auto check = [&](const std::string& rel, const std::string& what) {
    const std::filesystem::path file = (scene_dir / rel).lexically_normal();
    if (rel.empty() || std::filesystem::path(rel).is_absolute() || file.filename().empty() ||
        file == root.lexically_normal() || !inside(scene_dir / rel))
      throw InputError(SourceLoc{name}, "invalid scene: " + what + " '" + rel + "' is not a file inside the dataset " +
                                            root.string() + " (scene files name their meshes relative to the "
                                            "scene's folder, e.g. '../mesh/oak/s2_v0_lod0.glb')");
  };
  for (size_t m = 0; m < s.models.size(); ++m)
    for (const auto& l : s.models[m].lods) check(l, "model " + std::to_string(m) + "'s mesh");
  for (size_t n = 0; n < s.nodes.size(); ++n)
    if (!s.nodes[n].tile.empty()) check(s.nodes[n].tile, "node " + std::to_string(n) + "'s terrain tile");
}

Scene read_scene_file(const std::filesystem::path& path) {
  std::string bytes = read_file(path);
  Scene s;
  if (bin::has_magic(bytes, kSceneMagic) && bytes.size() >= 12 && bytes[8] == char(kSceneVersion2) &&
      bytes[9] == 0 && bytes[10] == 0 && bytes[11] == 0)
    return read_paged_scene(path, bytes);  // checks its files itself
  if (bin::has_magic(bytes, kSceneMagic)) s = decode_scene_binary(bytes, path.string());
  else if (bytes.rfind(kSceneTextTag, 0) == 0) s = parse_scene_text(bytes, path.string());
  else throw InputError(SourceLoc{path.string()}, "not a Sylva scene (no 'SYLVASCN' magic or 'sylva-scene' line)");
  check_files_inside(s, std::filesystem::absolute(path).parent_path(), path.string());
  return s;
}

uint64_t memory_bytes(const Scene& s) {
  uint64_t b = sizeof(Scene);
  for (const auto& m : s.models) {
    b += sizeof(PooledModel) + m.name.capacity() + m.species.capacity();
    for (const auto& l : m.lods) b += sizeof(std::string) + l.capacity();
  }
  for (const auto& q : s.nodes) b += sizeof(QuadNode) + (q.tile.capacity() > 15 ? q.tile.capacity() : 0);
  b += s.trees.capacity() * sizeof(TreeInstance) + s.cover.capacity() * sizeof(CoverInstance);
  return b;
}

std::string summary(const Scene& s, uint64_t file_bytes) {
  std::ostringstream o;
  char line[200];
  std::snprintf(line, sizeof line, "scene: width %s m, depth %d, %zu nodes\n",
                format_double(s.width).c_str(), s.depth, s.nodes.size());
  o << line;
  o << "level  nodes  node width   tiles  max trees/node  max cover/node   height range (m)\n";
  terrain::QuadtreeGrid grid(s.width, s.depth);
  for (int level = 0; level <= s.depth; ++level) {
    int64_t first = Scene::node_count(level - 1), count = grid.level_count(level);
    uint32_t max_t = 0, max_c = 0;
    int64_t tiles = 0;
    Aabb b;
    for (int64_t n = first; n < first + count; ++n) {
      const QuadNode& q = s.nodes[static_cast<size_t>(n)];
      max_t = std::max(max_t, q.tree_count);
      max_c = std::max(max_c, q.cover_count);
      tiles += !q.tile.empty();
      b.extend(q.bounds);
    }
    std::snprintf(line, sizeof line, "%5d %6lld %11s %7lld %15u %15u   %s\n", level,
                  static_cast<long long>(count), format_double(grid.node_width(level)).c_str(),
                  static_cast<long long>(tiles), max_t, max_c,
                  b.empty() ? "-" : (format_double(std::round(b.min.y * 100) / 100) + " .. " +
                                     format_double(std::round(b.max.y * 100) / 100)).c_str());
    o << line;
  }
  std::set<std::string> files;
  size_t tree_models = 0, cover_models = 0;
  for (const auto& m : s.models) {
    (m.kind == ModelKind::kTree ? tree_models : cover_models)++;
    for (const auto& l : m.lods) files.insert(l);
  }
  o << "unique meshes: " << s.models.size() << " pooled models (" << tree_models << " trees, "
    << cover_models << " ground cover), " << files.size() << " LOD files\n";
  std::map<std::string, size_t> per_species, per_cover;
  for (const auto& t : s.trees) per_species[s.models[t.model].species]++;
  for (const auto& c : s.cover) per_cover[s.models[c.model].name]++;
  o << "instances: " << s.trees.size() << " trees, " << s.cover.size() << " ground cover\n";
  for (const auto& [k, v] : per_species) o << "  tree  " << k << ": " << v << "\n";
  for (const auto& [k, v] : per_cover) o << "  cover " << k << ": " << v << "\n";
  o << "memory: " << memory_bytes(s) << " bytes in RAM";
  if (file_bytes) o << ", " << file_bytes << " bytes on disk";
  o << "\n";
  return o.str();
}

}  // namespace sylva::scene
