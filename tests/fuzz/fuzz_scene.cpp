// Fuzzes both scene readers (pipeline/scene/scene.h, binary `.sylvascene` and the text
// twin). An accepted scene must be safe to walk the way sylva-render and sylva-export walk
// it: every node's tree and cover range inside the instance arrays (checked in 64 bits, so a
// range that only adds up modulo 2^32 is caught), every instance's model of its kind; and it
// must round-trip byte for byte through both writers.
#include <cstdint>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/scene/scene.h"
#include "tests/fuzz/fuzz_support.h"

using sylva::fuzz::finding;
namespace sc = sylva::scene;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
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
