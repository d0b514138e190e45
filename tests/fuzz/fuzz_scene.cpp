// Fuzzes the scene readers (pipeline/scene/scene.h, binary `.sylvascene` version 1 and the
// text twin; pipeline/scene/paged.h, the version-2 index and a `.sylvapage`). An accepted
// scene must be safe to walk the way sylva-render and sylva-export walk it: every node's
// tree and cover range inside the instance arrays (checked in 64 bits, so a range that only
// adds up modulo 2^32 is caught), every instance's model of its kind; and it must round-trip
// byte for byte through both writers. An accepted index must name 4^P pages of the page
// level and pass its own checks again after re-encoding; an accepted page must re-encode to
// a page that decodes to the same instances.
#include <cstdint>
#include <string>

#include <cstring>

#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "pipeline/scene/paged.h"
#include "pipeline/scene/scene.h"
#include "tests/fuzz/fuzz_support.h"

using sylva::fuzz::finding;
namespace sc = sylva::scene;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  // Paged formats: the trailing XXH3-64 is recomputed, so that mutations reach the payload's
  // decoder instead of stopping at the checksum (the checksum's own check is tested elsewhere).
  std::string fixed;
  if (size >= 20 && (bytes.substr(0, 8) == std::string_view(sc::kPageMagic, 8) ||
                     bytes.substr(0, 8) == std::string_view(sc::kSceneMagic, 8))) {
    fixed.assign(bytes);
    const uint64_t h = sylva::hash64(std::string_view(fixed).substr(0, size - 8));
    std::memcpy(fixed.data() + size - 8, &h, 8);
    if (data[8] == sc::kSceneVersion2 || bytes.substr(0, 8) == std::string_view(sc::kPageMagic, 8)) bytes = fixed;
  }
  if (bytes.substr(0, 8) == std::string_view(sc::kPageMagic, 8)) {
    sc::Page p;
    try {
      p = sc::decode_page(bytes, "fuzz.sylvapage");
    } catch (const sylva::InputError&) {
      return 0;
    }
    // The page's instances as a one-leaf scene, encoded again: the same instances back.
    sc::Scene s;
    s.nodes.resize(1);
    s.nodes[0].tree_count = static_cast<uint32_t>(p.trees.size());
    s.nodes[0].cover_count = static_cast<uint32_t>(p.cover.size());
    s.trees = p.trees;
    s.cover = p.cover;
    const sc::Page q = sc::decode_page(sc::encode_page(s, 0), "again.sylvapage");
    if (q.trees.size() != p.trees.size() || q.cover.size() != p.cover.size() ||
        (!p.trees.empty() && std::memcmp(q.trees.data(), p.trees.data(), p.trees.size() * sizeof(sc::TreeInstance))) ||
        (!p.cover.empty() && std::memcmp(q.cover.data(), p.cover.data(), p.cover.size() * sizeof(sc::CoverInstance))))
      finding("page round trip differs");
    return 0;
  }
  if (size >= 12 && bytes.substr(0, 8) == std::string_view(sc::kSceneMagic, 8) && data[8] == sc::kSceneVersion2 &&
      data[9] == 0 && data[10] == 0 && data[11] == 0) {
    sc::SceneIndex x;
    try {
      x = sc::decode_scene_index(bytes, "fuzz.sylvascene");
    } catch (const sylva::InputError&) {
      return 0;
    }
    if (x.pages.size() != (size_t{1} << (2 * x.page_level))) finding("index with a wrong page count");
    for (const auto& q : x.scene.nodes)
      if (uint64_t{q.first_tree} + q.tree_count > x.trees_total || uint64_t{q.first_cover} + q.cover_count > x.cover_total)
        finding("index node range beyond the totals");
    try {
      const std::string b = sc::encode_scene_index(x);
      if (sc::encode_scene_index(sc::decode_scene_index(b, "again.sylvascene")) != b) finding("index round trip differs");
    } catch (const sylva::Error& e) {
      std::fprintf(stderr, "%s\n", e.what());
      finding("an accepted index does not round-trip");
    }
    return 0;
  }
  sc::Scene s;
  try {
    if (bytes.substr(0, 8) == std::string_view(sc::kSceneMagic, 8))
      s = sc::decode_scene_binary(bytes, "fuzz.sylvascene");
    else
      s = sc::parse_scene_text(bytes, "fuzz.sylvascene");
  } catch (const sylva::InputError&) {
    return 0;
  }
  if (static_cast<int64_t>(s.nodes.size()) != sc::Scene::node_count(s.depth))
    finding("accepted an incomplete quadtree");
  for (const auto& q : s.nodes) {
    if (uint64_t{q.first_tree} + q.tree_count > s.trees.size()) finding("node tree range out of bounds");
    if (uint64_t{q.first_cover} + q.cover_count > s.cover.size()) finding("node cover range out of bounds");
  }
  for (const auto& t : s.trees)
    if (t.model >= s.models.size() || s.models[t.model].kind != sc::ModelKind::kTree)
      finding("tree of a non-tree model");
  for (const auto& c : s.cover)
    if (c.model >= s.models.size() || s.models[c.model].kind != sc::ModelKind::kGroundCover)
      finding("cover instance of a non-cover model");
  try {
    const std::string b = sc::encode_scene_binary(s);
    if (sc::encode_scene_binary(sc::decode_scene_binary(b, "again.sylvascene")) != b)
      finding("binary round trip differs");
    const std::string t = sc::encode_scene_text(s);
    if (sc::encode_scene_text(sc::parse_scene_text(t, "again.txt")) != t)
      finding("text round trip differs");
  } catch (const sylva::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    finding("an accepted scene does not round-trip through its writers");
  }
  return 0;
}
