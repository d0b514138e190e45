#pragma once
// The paged scene (FORMATS.md "Scene", version 2): an index file and one page file per
// quadtree node of the page level, so that a reader (sylva-render streaming a large
// forest) loads the index — models, nodes, bounds, a ground grid — and then only the pages
// a view needs.
//
//   quadtree/scene.sylvascene                               the index (magic SYLVASCN, v2)
//   quadtree/pages-<16 hex>/L<l>_<i>_<j>.sylvapage           a page (magic SYLVAPAG, v1)
//
// The page level is the level (0..D) whose node width w/2^l is nearest to
// quadtree.page_width (ties: the finer level). A page holds the node's trees (full
// precision) and its ground cover in a compact encoding: position quantised on a
// power-of-two lattice fitted to the page (error ≤ the page's extent / 65534 per axis,
// ≈ 0.5 mm for a 62.5 m page), rotation as snorm16 (≤ 1/65534 per component), scale as
// IEEE half (relative error ≤ 2^-11), model and id exact; the records are packed with
// meshoptimizer's vertex codec. A page whose cover the encoding would not reproduce bit
// for bit is stored at full precision instead, so read(write(s)) == s for every scene;
// quantise_cover() snaps the cover to the encoding first, which makes every page compact
// and the in-memory scene equal to what readers see.
//
// Atomicity: pages are written into a temporary folder renamed to its content name (a
// hash of every page's checksum), then the index atomically; only then are older pages
// folders beside the index removed. A killed writer leaves the previous index with its
// pages, or the new index with its pages, never an index naming missing pages.
//
// Errors: a malformed index is an InputError; a page that is missing, unreadable, or
// differs from the index (size, XXH3-64, node, counts, content) is an IoError (exit code 3)
// naming the page file. Thread-safety: the functions keep no state; reading different pages
// of one SceneIndex from several threads is safe.

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/scene/scene.h"

namespace sylva::terrain {
class Heightfield;
}

namespace sylva::scene {

inline constexpr char kPageMagic[] = "SYLVAPAG";
// Version 1: first release (trees as the v1 record, cover raw or compact).
inline constexpr uint32_t kPageVersion1 = 1;
inline constexpr uint32_t kPageVersion = kPageVersion1;

struct PageRef {
  uint32_t node = 0;
  std::string file;       // page file name inside pages_dir ("L4_3_11.sylvapage"); "" for v1
  uint64_t bytes = 0;     // its size
  uint64_t checksum = 0;  // XXH3-64 of its bytes
  bool operator==(const PageRef&) const = default;
};

struct SceneIndex {
  // width, depth, models, nodes; trees/cover EMPTY for v2; for a v1 file: the whole scene
  Scene scene;
  bool paged = false;  // false for a v1 file
  int page_level = 0;
  std::string pages_dir;  // relative to the index's folder ("pages-0123abcd...")
  // v2: one per node of page_level, node order; v1: one entry for node 0 with file ""
  std::vector<PageRef> pages;
  std::vector<std::vector<uint64_t>> lod_hashes;  // per model, per LOD (v2; empty for v1)
  std::vector<std::vector<uint64_t>> lod_bytes;   // per model, per LOD: sizes (v2; empty for v1)
  std::vector<uint64_t> tile_hashes;              // per node (v2; 0 where no tile / v1)
  int ground_side = 0;                            // n (v2; 0 when none, and for v1)
  std::vector<float> ground;                      // n×n heights, m (v2); empty for v1
  uint64_t trees_total = 0, cover_total = 0;
  // XXH3-64 of the index file's bytes (covers pages' and meshes' hashes): a content id
  uint64_t checksum = 0;
  // The page holding the instances of `node` when node's level >= page_level, else every
  // page below it, in Z-order (so their instances, concatenated, are the node's ranges).
  std::vector<uint32_t> pages_of_node(uint32_t node) const;  // indices into pages
};

struct Page {
  uint32_t node = 0;
  std::vector<TreeInstance> trees;   // the node's tree range, in order
  std::vector<CoverInstance> cover;  // the node's cover range, in order
};

// Reads and checks the index (InputError when malformed, IoError when unreadable); for v1
// files the whole scene. Checks that every mesh, tile and page it names stays inside the
// dataset / the scene's folder (check_files_inside).
SceneIndex read_scene_index(const std::filesystem::path& file);
// Reads page k. Throws IoError (exit code 3) naming the page file when it is missing,
// unreadable, its size or checksum differs from the index, or its content disagrees with
// the index (node, counts, models). For v1: the whole scene's instances.
Page read_page(const SceneIndex& index, const std::filesystem::path& index_file, size_t k);

// ---- writing --------------------------------------------------------------------------

// The level (0..depth) whose node width width/2^l is nearest to page_width (ties: finer).
int page_level_for(double width, int depth, double page_width);
// Snaps the ground cover of every page of `page_level` to the compact page encoding, so
// that writing the scene and reading it back gives it bit for bit with every page compact.
// Idempotent. Needs the scene's node ranges (after build_index).
void quantise_cover(Scene& scene, int page_level);
// The index's ground grid from the heightmap: exact samples at the smallest integer stride
// that leaves at most kMaxGroundSide (and at least (kMaxGroundSide + 1) / 2) per side, else
// kMaxGroundSide samples bilinear in the heightmap's samples.
GroundGrid ground_grid(const terrain::Heightfield& heightmap);
// Stamps (size, XXH3-64) of every LOD file and node tile of `scene`, relative to
// `scene_dir`, hashed in parallel. A missing file: {0, 0}, or IoError naming it when
// `require`.
void stamp_files(const Scene& scene, const std::filesystem::path& scene_dir,
                 PagedSceneOptions& options, bool require);
// The version-2 write (write_scene_file's kBinary): pages (in parallel; the bytes do not
// depend on the thread count) into a fresh content-named folder, the index atomically,
// then older pages folders removed. IoError on failure; nothing partial is left visible.
// Built on PagedSceneWriter.
void write_paged_scene(const std::filesystem::path& index_file, const Scene& scene,
                       const PagedSceneOptions& options);

// Snaps one page's cover to the compact page encoding in place (quantise_cover, one page);
// false, and the cover unchanged, when the encoding cannot hold it (it is then stored at
// full precision).
bool quantise_page_cover(std::span<CoverInstance> cover);

// Writes a version-2 scene one page at a time, so a writer needs only the pages it is
// assembling in memory (sylva-quadtree on a region: pages in rows, never the whole cover).
// The files are those write_paged_scene writes for the same scene, byte for byte.
//   PagedSceneWriter w(index, level);      // a temporary pages folder beside the index
//   w.write_page(k, trees, cover);         // any order, from several threads
//   w.finish(head, trees, cover, options); // folder renamed to its content name, index
//                                          // written atomically, older folders removed
// Destroyed before finish() (an exception): the temporary folder is removed and the
// previous index and its pages are untouched.
class PagedSceneWriter {
 public:
  PagedSceneWriter(const std::filesystem::path& index_file, int page_level);
  ~PagedSceneWriter();
  PagedSceneWriter(const PagedSceneWriter&) = delete;
  PagedSceneWriter& operator=(const PagedSceneWriter&) = delete;

  int page_level() const { return page_level_; }
  size_t page_count() const { return pages_.size(); }
  // Page k (node node_count(page_level − 1) + k) holding the node's trees and cover in
  // order. Thread-safe for distinct k; each page is written once.
  void write_page(size_t k, std::span<const TreeInstance> trees, std::span<const CoverInstance> cover);
  // Takes page k from a page file written earlier (a farm task's part of the scene): the
  // file is hard-linked (copied where links are not possible) into the pages folder after
  // its size and XXH3-64 are checked against `ref` (IoError naming it when they differ).
  void adopt_page(size_t k, const std::filesystem::path& file, const PageRef& ref);
  // `head`: width, depth, models and nodes with their final ranges and bounds (its trees
  // and cover are not read); every page written. Stamps the LOD files and tiles when
  // `options` has none (stamp_files). IoError on failure.
  void finish(const Scene& head, uint64_t trees_total, uint64_t cover_total,
              const PagedSceneOptions& options);

 private:
  std::filesystem::path index_file_, dir_, temp_;
  int page_level_ = 0;
  std::vector<PageRef> pages_;
};
// Removes every "pages-*" folder (and a killed writer's "pages.tmp-*") in `dir` except
// `keep`.
void remove_pages_folders(const std::filesystem::path& dir, const std::string& keep);

// ---- codecs (tests, fuzzing) ------------------------------------------------------------

// A page file's bytes for node `node` of `scene` (its tree and cover ranges).
std::string encode_page(const Scene& scene, uint32_t node);
// The same from the node's instances.
std::string encode_page(uint32_t node, std::span<const TreeInstance> trees, std::span<const CoverInstance> cover);
// Decodes a page; InputError naming `name` when malformed. `cover_bytes` (optional): the
// size of its cover section; `compact`: whether the cover is in the compact encoding.
Page decode_page(std::string_view bytes, const std::string& name, uint64_t* cover_bytes = nullptr,
                 bool* compact = nullptr);
std::string encode_scene_index(const SceneIndex& index);
SceneIndex decode_scene_index(std::string_view bytes, const std::string& name);
// Page file name of a node: "L<l>_<i>_<j>.sylvapage".
std::string page_file_name(uint32_t node);
// read_scene_file for a v2 index whose bytes were already read.
Scene read_paged_scene(const std::filesystem::path& index_file, std::string_view index_bytes);
// Lines for `sylva-quadtree --summary`: page level and width, folder, bytes of the index and
// the pages, the cover's bytes per instance, how many pages are compact.
std::string paged_summary(const SceneIndex& index, const std::filesystem::path& index_file);

}  // namespace sylva::scene
