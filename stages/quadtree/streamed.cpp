#include "stages/quadtree/streamed.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <map>

#include <glm/gtc/quaternion.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "pipeline/formats/binary_io.h"
#include "pipeline/terrain/quadtree_grid.h"

namespace sylva::quadtree {

namespace fs = std::filesystem;
using scene::Aabb;

namespace {

// World bounds of a local box under translate(t) · rotate(q) · scale(s).
Aabb transform_bounds(const Aabb& local, const glm::dvec3& t, const glm::dquat& q, const glm::dvec3& s) {
  Aabb out;
  if (local.empty()) {
    out.extend(t);
    return out;
  }
  for (int k = 0; k < 8; ++k) {
    glm::dvec3 c((k & 1) ? local.max.x : local.min.x, (k & 2) ? local.max.y : local.min.y,
                 (k & 4) ? local.max.z : local.min.z);
    out.extend(t + q * (s * c));
  }
  return out;
}

void put_aabb(bin::Writer& w, const Aabb& b) {
  for (int a = 0; a < 3; ++a) w.f64(b.min[a]);
  for (int a = 0; a < 3; ++a) w.f64(b.max[a]);
}

}  // namespace

Aabb world_bounds(const Aabb& local, const scene::TreeInstance& t) {
  return transform_bounds(local, t.position, t.rotation, glm::dvec3(t.scale));
}

Aabb world_bounds(const Aabb& local, const scene::CoverInstance& c) {
  const glm::dquat q(c.rotation.w, c.rotation.x, c.rotation.y, c.rotation.z);
  return transform_bounds(local, glm::dvec3(c.position), q, glm::dvec3(c.scale));
}

// ---- the build ----------------------------------------------------------------------------

StreamedBuild::StreamedBuild(scene::Scene head, std::vector<Aabb> model_local, int page_level,
                             const std::string& name)
    : s_(std::move(head)), model_local_(std::move(model_local)), name_(name), page_level_(page_level) {
  D_ = s_.depth;
  SYLVA_CHECK(page_level_ >= 0 && page_level_ <= D_);
  SYLVA_CHECK(s_.cover.empty());
  shift_ = D_ - page_level_;
  L_ = int64_t{1} << D_;
  P_ = int64_t{1} << page_level_;
  for (const auto& t : s_.trees)
    if (t.model >= s_.models.size() || s_.models[t.model].kind != scene::ModelKind::kTree)
      throw InputError(SourceLoc{name_}, "invalid scene: a tree refers to model " + std::to_string(t.model) +
                                             ", which is not a tree model");
  // Trees: few enough to sort whole (Z-order, node ranges), as build_index does.
  base_.resize(s_.nodes.size());
  for (size_t n = 0; n < s_.nodes.size(); ++n) base_[n] = s_.nodes[n].bounds;
  std::vector<Aabb> tb;
  tb.reserve(s_.trees.size());
  for (const auto& t : s_.trees) tb.push_back(world_bounds(model_local_[t.model], t));
  scene::build_index(s_, tb, {});
  leaf_count_.assign(static_cast<size_t>(L_ * L_), 0);
  leaf_bounds_.assign(static_cast<size_t>(L_ * L_), Aabb{});
}

uint64_t& StreamedBuild::leaf_count(int i, int j) {
  return leaf_count_[scene::morton(static_cast<uint32_t>(i), static_cast<uint32_t>(j))];
}
Aabb& StreamedBuild::leaf_bounds(int i, int j) {
  return leaf_bounds_[scene::morton(static_cast<uint32_t>(i), static_cast<uint32_t>(j))];
}

void StreamedBuild::rows(int64_t row0, int64_t row1, const LeafCover& leaf_cover, const PageSink& sink) {
  SYLVA_CHECK(0 <= row0 && row0 <= row1 && row1 <= P_);
  if (row0 == row1) return;
  const terrain::QuadtreeGrid grid(s_.width, D_);
  const int64_t R = int64_t{1} << shift_;
  const uint32_t first_page_node = static_cast<uint32_t>(scene::Scene::node_count(page_level_ - 1));
  std::map<int64_t, std::vector<std::vector<scene::CoverInstance>>> buckets;  // page row -> P pages
  auto bucket_row = [&](int64_t J) -> std::vector<std::vector<scene::CoverInstance>>& {
    auto it = buckets.find(J);
    if (it == buckets.end())
      it = buckets.emplace(J, std::vector<std::vector<scene::CoverInstance>>(static_cast<size_t>(P_))).first;
    return it->second;
  };
  auto finish_row = [&](int64_t J) {
    auto& row = bucket_row(J);
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, P_, 1), [&](const tbb::blocked_range<int64_t>& rg) {
      for (int64_t I = rg.begin(); I < rg.end(); ++I) {
        std::vector<scene::CoverInstance>& c = row[static_cast<size_t>(I)];
        // Z-order of the leaf each falls in, stable: build_index's order, within the page
        std::vector<uint64_t> code(c.size());
        for (size_t k = 0; k < c.size(); ++k) {
          const terrain::TileKey leaf = grid.leaf_at(c[k].position.x, c[k].position.z);
          code[k] = scene::morton(static_cast<uint32_t>(leaf.i), static_cast<uint32_t>(leaf.j));
        }
        std::vector<uint32_t> order(c.size());
        for (size_t k = 0; k < order.size(); ++k) order[k] = static_cast<uint32_t>(k);
        std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return code[a] < code[b]; });
        std::vector<scene::CoverInstance> sorted(c.size());
        for (size_t k = 0; k < order.size(); ++k) sorted[k] = c[order[k]];
        std::vector<scene::CoverInstance>().swap(c);
        scene::quantise_page_cover(sorted);
        for (size_t k = 0; k < sorted.size(); ++k) {
          const uint64_t m = code[order[k]];  // each leaf is in one page: no race
          ++leaf_count_[m];
          leaf_bounds_[m].extend(world_bounds(model_local_[sorted[k].model], sorted[k]));
        }
        const scene::QuadNode& pn = s_.nodes[first_page_node + static_cast<size_t>(J * P_ + I)];
        sink(static_cast<size_t>(J * P_ + I),
             std::span<const scene::TreeInstance>(s_.trees.data() + pn.first_tree, pn.tree_count), sorted);
      }
    });
    buckets.erase(J);
  };
  // Leaf rows that can put instances into page rows [row0, row1), generated in order.
  const int64_t r0 = std::max<int64_t>(0, row0 * R - 1), r1 = std::min<int64_t>(L_ - 1, row1 * R);
  std::vector<std::vector<scene::CoverInstance>> generated(static_cast<size_t>(L_));
  int64_t next_row = row0;  // the first page row not yet handed to the sink
  for (int64_t r = r0; r <= r1; ++r) {
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, L_, 1), [&](const tbb::blocked_range<int64_t>& rg) {
      for (int64_t i = rg.begin(); i < rg.end(); ++i)
        generated[static_cast<size_t>(i)] = leaf_cover(static_cast<int>(i), static_cast<int>(r));
    });
    for (int64_t i = 0; i < L_; ++i) {
      for (const scene::CoverInstance& c : generated[static_cast<size_t>(i)]) {
        if (c.model >= s_.models.size() || s_.models[c.model].kind != scene::ModelKind::kGroundCover)
          throw InputError(SourceLoc{name_}, "invalid scene: a cover instance refers to model " +
                                                 std::to_string(c.model) + ", which is not a ground-cover model");
        const terrain::TileKey leaf = grid.leaf_at(c.position.x, c.position.z);
        if (std::abs(leaf.j - r) > 1 || std::abs(leaf.i - i) > 1)
          throw InternalError("ground-cover instance " + std::to_string(c.id) + " of leaf (" + std::to_string(i) +
                              ", " + std::to_string(r) + ") lies in leaf (" + std::to_string(leaf.i) + ", " +
                              std::to_string(leaf.j) + "), more than one leaf away");
        const int64_t J = leaf.j >> shift_;
        if (J < row0 || J >= row1) continue;  // another part's (a leaf row past this part's edge)
        SYLVA_CHECK_GE(J, next_row);
        bucket_row(J)[static_cast<size_t>(leaf.i >> shift_)].push_back(c);
      }
      std::vector<scene::CoverInstance>().swap(generated[static_cast<size_t>(i)]);
    }
    // Page row J takes instances from leaf rows J·R − 1 .. (J + 1)·R only.
    for (; next_row < row1 && ((next_row + 1) * R <= r || r == r1); ++next_row) finish_row(next_row);
  }
  SYLVA_CHECK_EQ(next_row, row1);
}

uint64_t StreamedBuild::finish_nodes() {
  const terrain::QuadtreeGrid grid(s_.width, D_);
  const int64_t leaves = L_ * L_;
  std::vector<uint64_t> first(static_cast<size_t>(leaves) + 1, 0);
  for (int64_t m = 0; m < leaves; ++m)
    first[static_cast<size_t>(m) + 1] = first[static_cast<size_t>(m)] + leaf_count_[static_cast<size_t>(m)];
  const uint64_t total = first.back();
  if (total > UINT32_MAX)
    throw LimitError("the scene has " + std::to_string(total) + " ground-cover instances, more than the " +
                     "scene's 32-bit ranges hold (" + std::to_string(UINT32_MAX) + "); lower the densities");
  for (int64_t n = 0; n < static_cast<int64_t>(s_.nodes.size()); ++n) {
    const terrain::TileKey k = grid.key(n);
    const int sh = 2 * (D_ - k.level);
    const uint64_t lo = scene::morton(static_cast<uint32_t>(k.i), static_cast<uint32_t>(k.j)) << sh;
    const uint64_t hi = lo + (uint64_t{1} << sh);
    scene::QuadNode& q = s_.nodes[static_cast<size_t>(n)];
    q.first_cover = static_cast<uint32_t>(first[lo]);
    q.cover_count = static_cast<uint32_t>(first[hi] - first[lo]);
    q.bounds = base_[static_cast<size_t>(n)];
    if (k.level == D_) {  // update_bounds: leaves take their instances, the rest their children
      for (uint32_t t = q.first_tree; t < q.first_tree + q.tree_count; ++t)
        q.bounds.extend(world_bounds(model_local_[s_.trees[t].model], s_.trees[t]));
      q.bounds.extend(leaf_bounds_[lo]);
    }
  }
  for (int level = D_ - 1; level >= 0; --level)
    for (int j = 0; j < grid.side(level); ++j)
      for (int i = 0; i < grid.side(level); ++i) {
        scene::QuadNode& q = s_.nodes[static_cast<size_t>(grid.index({level, i, j}))];
        for (int b = 0; b < 2; ++b)
          for (int a = 0; a < 2; ++a)
            q.bounds.extend(s_.nodes[static_cast<size_t>(grid.index({level + 1, 2 * i + a, 2 * j + b}))].bounds);
      }
  return total;
}

// ---- the write in one process ---------------------------------------------------------------

StreamedTotals write_streamed(const fs::path& index_file, scene::Scene head, const std::vector<Aabb>& model_local,
                              const LeafCover& leaf_cover, const scene::PagedSceneOptions& options) {
  const int page_level = scene::page_level_for(head.width, head.depth, options.page_width);
  StreamedBuild b(std::move(head), model_local, page_level, index_file.string());
  scene::PagedSceneWriter writer(index_file, page_level);
  b.rows(0, b.page_side(), leaf_cover,
         [&](size_t k, std::span<const scene::TreeInstance> t, std::span<const scene::CoverInstance> c) {
           writer.write_page(k, t, c);
         });
  const uint64_t cover = b.finish_nodes();
  writer.finish(b.head(), b.head().trees.size(), cover, options);
  return {b.head().trees.size(), cover, static_cast<uint64_t>(b.page_side() * b.page_side())};
}

// ---- part records ---------------------------------------------------------------------------

std::string part_dir_name(int part, int parts) {
  return "part-" + std::to_string(part) + "-of-" + std::to_string(parts);
}

void part_rows(int part, int parts, int64_t page_side, int64_t& row0, int64_t& row1) {
  SYLVA_CHECK(parts >= 1 && part >= 0 && part < parts && parts <= page_side);
  row0 = page_side * part / parts;
  row1 = page_side * (part + 1) / parts;
}

uint64_t part_key(const scene::Scene& s, const scene::PagedSceneOptions& o, int page_level, uint64_t plan_key,
                  int parts) {
  bin::Writer w;
  w.f64(s.width);
  w.u32(static_cast<uint32_t>(s.depth));
  w.u32(static_cast<uint32_t>(page_level));
  w.u32(static_cast<uint32_t>(parts));
  w.u64(plan_key);
  w.u64(s.models.size());
  for (size_t m = 0; m < s.models.size(); ++m) {
    w.u8(static_cast<uint8_t>(s.models[m].kind));
    w.str(s.models[m].name);
    for (size_t l = 0; l < s.models[m].lods.size(); ++l) {
      w.str(s.models[m].lods[l]);
      const scene::FileStamp f = m < o.lods.size() && l < o.lods[m].size() ? o.lods[m][l] : scene::FileStamp{};
      w.u64(f.bytes), w.u64(f.hash);
    }
  }
  for (size_t n = 0; n < s.nodes.size(); ++n) {
    w.str(s.nodes[n].tile);
    const scene::FileStamp f = n < o.tiles.size() ? o.tiles[n] : scene::FileStamp{};
    w.u64(f.bytes), w.u64(f.hash);
    put_aabb(w, s.nodes[n].bounds);
  }
  w.u64(hash64(scene::encode_page(0, s.trees, {})));  // every tree, bit for bit
  return hash64(w.take());
}

}  // namespace sylva::quadtree
