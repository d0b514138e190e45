#pragma once
// The streamed scene build: what sylva-quadtree does when the ground cover is regenerated
// on demand (terrain.json: instances_stored false). The cover is generated leaf row by leaf
// row and written page row by page row, so memory holds the trees, the nodes and about
// R + 1 leaf rows of cover (R = leaves per page side), never the whole cover; the files are
// those of the in-memory build, byte for byte (tests/quadtree/streamed_scene_test.cpp).
//
// Farm parts (`sylva-quadtree --part K/N`, `sylva farm submit` on a large scene): part K of
// N writes the pages of page rows [K·P/N, (K+1)·P/N) and a record of them (per-leaf cover
// counts and bounds, each page's size and XXH3-64) into <parts>/part-K-of-N/, atomically
// (a temporary folder renamed); the merge (SYLVA_SCENE_PARTS=<parts>:N) checks every
// record against the inputs it was made from (a key over the model pool, the file stamps,
// the node headers, every tree and the cover plan), hard-links the pages into the scene's
// pages folder and writes the index: the same files as one process writes.
//
// Binning: a cover instance belongs to the leaf its (float) position falls in, at most one
// leaf from the leaf that generated it; so page row J takes instances from leaf rows
// J·R − 1 .. (J + 1)·R, and a part generates the one leaf row beyond each of its edges
// again (their instances of other rows are dropped there and kept by the neighbour part).
//
// Thread-safety: a StreamedBuild is used from one thread; rows() runs the leaf generator
// concurrently for the leaves of one row and the sink concurrently for the pages of one row.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/scene/paged.h"
#include "pipeline/scene/scene.h"
#include "stages/quadtree/quadtree_stage.h"

namespace sylva::quadtree {

// World bounds of an instance from its model's local bounds: translate · rotate · scale.
scene::Aabb world_bounds(const scene::Aabb& local, const scene::TreeInstance& t);
scene::Aabb world_bounds(const scene::Aabb& local, const scene::CoverInstance& c);

class StreamedBuild {
 public:
  // `head`: width, depth, models, nodes with their terrain bounds and tiles, the trees in any
  // order, no cover. The trees are sorted into Z-order and the tree ranges filled here.
  StreamedBuild(scene::Scene head, std::vector<scene::Aabb> model_local, int page_level,
                const std::string& name);

  int page_level() const { return page_level_; }
  int64_t page_side() const { return P_; }
  const scene::Scene& head() const { return s_; }

  using PageSink = std::function<void(size_t page, std::span<const scene::TreeInstance> trees,
                                      std::span<const scene::CoverInstance> cover)>;
  // Generates the cover of page rows [row0, row1) and hands every page of them to `sink`
  // (page k = J·P + I); records each leaf's cover count and bounds.
  void rows(int64_t row0, int64_t row1, const LeafCover& leaf_cover, const PageSink& sink);

  // Cover count and bounds of leaf (i, j), as rows() recorded them (or a part record gave).
  uint64_t& leaf_count(int i, int j);
  scene::Aabb& leaf_bounds(int i, int j);

  // Fills every node's cover range and bounds (terrain ∪ instances, bottom-up); the cover
  // total. LimitError beyond the scene's 32-bit ranges.
  uint64_t finish_nodes();

 private:
  scene::Scene s_;
  std::vector<scene::Aabb> model_local_, base_;
  std::string name_;
  int page_level_ = 0, D_ = 0, shift_ = 0;
  int64_t L_ = 1, P_ = 1;
  std::vector<uint64_t> leaf_count_;     // by Morton code
  std::vector<scene::Aabb> leaf_bounds_; // by Morton code
};

// ---- farm parts -------------------------------------------------------------------------

inline constexpr char kPartMagic[] = "SYLVAPRT";
inline constexpr uint32_t kPartVersion1 = 1;  // first release
inline constexpr uint32_t kPartVersion = kPartVersion1;

struct PartRecord {
  uint32_t part = 0, parts = 1;
  uint64_t key = 0;              // part_key() of the inputs it was made from
  int64_t row0 = 0, row1 = 0;    // page rows [row0, row1)
  int64_t leaf_row0 = 0, leaf_row1 = 0, leaf_side = 0;  // its leaves: rows [leaf_row0, leaf_row1)
  std::vector<uint64_t> counts;       // per leaf of its rows, row-major
  std::vector<scene::Aabb> bounds;    // the same leaves' cover bounds
  std::vector<scene::PageRef> pages;  // its pages, in page order
};
std::string encode_part_record(const PartRecord& r);
// InputError naming `name` when malformed (the checksum covers every byte).
PartRecord decode_part_record(std::string_view bytes, const std::string& name);

// "part-3-of-8": the folder of part 3 of 8 inside the parts folder; its record file.
std::string part_dir_name(int part, int parts);
inline constexpr char kPartRecordName[] = "part.sylvapart";

// Page rows [row0, row1) of part K of N over P page rows.
void part_rows(int part, int parts, int64_t page_side, int64_t& row0, int64_t& row1);

// A key over everything the pages and the part records depend on: the sorted head (models,
// their LOD paths and stamps, node tiles, stamps and terrain bounds, every tree), the page
// level, the cover plan's `plan_key` and the part count.
uint64_t part_key(const scene::Scene& head, const scene::PagedSceneOptions& stamps, int page_level,
                  uint64_t plan_key, int parts);

}  // namespace sylva::quadtree
