// The paged scene (version 2, pipeline/scene/paged.h): exact round trip after
// quantise_cover, the quantisation's error bound per field, the page level choice, the
// pages of a node, v1 files and unknown versions, damaged pages refused naming the page
// file, thread-count independence and the atomic rewrite.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <glm/gtc/quaternion.hpp>
#include <map>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "pipeline/core/rng.h"
#include "pipeline/scene/paged.h"
#include "pipeline/scene/scene.h"
#include "pipeline/terrain/heightfield.h"
#include "tests/support/scratch_dir.h"

using namespace sylva;
using namespace sylva::scene;
namespace fs = std::filesystem;

namespace {

// A forest-like scene: depth `depth` over `width` m, trees and ground cover with the
// terrain stage's kind of values (random yaw and a small tilt, uniform scale, heights on a
// slope, ids running per leaf).
Scene forest(int depth, int trees, int cover, double width = 64, uint64_t seed = 11) {
  Scene s;
  s.width = width;
  s.depth = depth;
  s.models = {{ModelKind::kTree,
               "oak/s0_v0",
               "oak",
               0,
               0,
               {"../mesh/oak/s0_v0_lod0.glb", "../mesh/oak/s0_v0_lod1.glb"}},
              {ModelKind::kGroundCover,
               "grass",
               "billboard",
               -1,
               -1,
               {"../terrain/ground_cover/grass_lod0.glb"}},
              {ModelKind::kGroundCover,
               "fern1",
               "billboard",
               -1,
               -1,
               {"../terrain/ground_cover/fern1_lod0.glb"}}};
  s.nodes.resize(static_cast<size_t>(Scene::node_count(depth)));
  for (int64_t k = 0; k < Scene::node_count(depth); ++k) {
    int l, i, j;
    Scene::key(k, l, i, j);
    s.nodes[static_cast<size_t>(k)].tile = "../terrain/tiles/L" + std::to_string(l) + "_" +
                                           std::to_string(i) + "_" + std::to_string(j) + ".glb";
  }
  RandomStream rng(seed, {3});
  std::vector<Aabb> tb, cb;
  for (int t = 0; t < trees; ++t) {
    TreeInstance ti;
    ti.plant_id = static_cast<uint32_t>(t);
    ti.position = {rng.uniform(-width / 2, width / 2), rng.uniform(-2, 2),
                   rng.uniform(-width / 2, width / 2)};
    ti.rotation = glm::angleAxis(rng.uniform(0, 6.28), glm::dvec3(0, 1, 0));
    ti.scale = rng.uniform(0.7, 1.1);
    ti.height = 9.25f;
    Aabb b;
    b.extend(ti.position);
    tb.push_back(b);
    s.trees.push_back(ti);
  }
  uint32_t id = 1u << 30;
  for (int c = 0; c < cover; ++c) {
    CoverInstance ci;
    ci.model = 1 + static_cast<uint32_t>(rng.uniform_int(0, 1));
    ci.id = id++;
    if (c % 97 == 0) id += 3;  // an excluded instance leaves its id unused
    const double x = rng.uniform(-width / 2, width / 2), z = rng.uniform(-width / 2, width / 2);
    ci.position = {float(x), float(0.05 * x + 0.3 * std::sin(z) + 0.02), float(z)};
    const glm::dquat q = glm::normalize(
        glm::angleAxis(rng.uniform(0, 0.3), glm::dvec3(std::cos(c), 0, std::sin(c))) *
        glm::angleAxis(rng.uniform(0, 6.283), glm::dvec3(0, 1, 0)));
    ci.rotation = {float(q.x), float(q.y), float(q.z), float(q.w)};
    ci.scale = glm::vec3(float(rng.uniform(0.6, 1.4)));
    Aabb b;
    b.extend(glm::dvec3(ci.position));
    cb.push_back(b);
    s.cover.push_back(ci);
  }
  build_index(s, tb, cb);
  return s;
}

struct Dataset {
  fs::path root;
  explicit Dataset(const std::string& name) {
    root = sylva::test::scratch_dir("paged_" + name);
    fs::create_directories(root / "quadtree");
  }
  fs::path index() const { return root / "quadtree/scene.sylvascene"; }
  std::vector<std::string> pages_folders() const {
    std::vector<std::string> out;
    for (auto& e : fs::directory_iterator(root / "quadtree"))
      if (e.is_directory()) out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
  }
};

PagedSceneOptions options(double page_width) {
  PagedSceneOptions o;
  o.page_width = page_width;
  o.ground.side = 3;
  o.ground.heights = {0, 1, 2, 3, 4, 5, 6, 7, 8.5f};
  return o;
}

fs::path page_path(const SceneIndex& x, const fs::path& index, size_t k) {
  return index.parent_path() / x.pages_dir / x.pages[k].file;
}

// The IoError a read of page k throws, which must name the page file.
void expect_page_error(const Dataset& d, size_t k, const std::string& what) {
  const SceneIndex x = read_scene_index(d.index());
  const std::string file = page_path(x, d.index(), k).string();
  try {
    read_page(x, d.index(), k);
    ADD_FAILURE() << what << ": accepted";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << what << ": " << e.what();
  }
  try {
    read_scene_file(d.index());
    ADD_FAILURE() << what << ": read_scene_file accepted";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << what << ": " << e.what();
  }
}

bool same_bits(const std::vector<CoverInstance>& a, const std::vector<CoverInstance>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(CoverInstance)) == 0);
}

}  // namespace

TEST(quadtree_paged, page_level_is_the_level_nearest_to_the_page_width) {
  EXPECT_EQ(page_level_for(100, 4, 64), 1);    // 100, 50, 25, …: 50 m
  EXPECT_EQ(page_level_for(1000, 6, 64), 4);   // 62.5 m
  EXPECT_EQ(page_level_for(10000, 8, 64), 7);  // 78.125 m (39.06 m is farther)
  EXPECT_EQ(page_level_for(128, 3, 48), 2);    // 64 and 32 m tie: the finer
  EXPECT_EQ(page_level_for(64, 2, 1000), 0);   // at least the root
  EXPECT_EQ(page_level_for(64, 2, 0.01), 2);   // at most the leaves
}

TEST(quadtree_paged, round_trip_is_exact_after_quantise_cover_and_every_page_is_compact) {
  Dataset d("round_trip");
  Scene s = forest(3, 200, 6000);
  const int level = page_level_for(s.width, s.depth, 16);
  ASSERT_EQ(level, 2);
  quantise_cover(s, level);
  const PagedSceneOptions o = options(16);
  write_scene_file(d.index(), s, SceneFormat::kBinary, o);
  const Scene back = read_scene_file(d.index());
  EXPECT_EQ(back.nodes, s.nodes);
  EXPECT_EQ(back.models, s.models);
  EXPECT_EQ(back.trees, s.trees);
  EXPECT_TRUE(same_bits(back.cover, s.cover));

  const SceneIndex x = read_scene_index(d.index());
  EXPECT_TRUE(x.paged);
  EXPECT_EQ(x.page_level, 2);
  ASSERT_EQ(x.pages.size(), 16u);
  EXPECT_TRUE(x.scene.trees.empty() && x.scene.cover.empty());
  EXPECT_EQ(x.trees_total, 200u);
  EXPECT_EQ(x.cover_total, 6000u);
  EXPECT_EQ(x.ground_side, 3);
  EXPECT_EQ(x.ground, o.ground.heights);
  EXPECT_EQ(x.checksum, hash64(read_file(d.index())));
  EXPECT_EQ(d.pages_folders(), std::vector<std::string>{x.pages_dir});
  uint64_t cover_bytes = 0;
  for (size_t k = 0; k < x.pages.size(); ++k) {
    EXPECT_EQ(x.pages[k].node, Scene::node_count(1) + k);
    EXPECT_EQ(x.pages[k].file, page_file_name(x.pages[k].node));
    bool compact = false;
    uint64_t cb = 0;
    decode_page(read_file(page_path(x, d.index(), k)), "p", &cb, &compact);
    EXPECT_TRUE(compact) << k;
    cover_bytes += cb;
  }
  // The compact encoding: well under the 48 bytes of the full-precision record.
  EXPECT_LT(double(cover_bytes) / 6000, 20.0) << cover_bytes;
  // Without quantise_cover the pages keep full precision, still exactly.
  Scene raw = forest(3, 20, 500);
  write_scene_file(d.index(), raw, SceneFormat::kBinary, options(16));
  EXPECT_TRUE(same_bits(read_scene_file(d.index()).cover, raw.cover));
  EXPECT_EQ(read_scene_file(d.index()), raw);
}

TEST(quadtree_paged, quantisation_error_is_bounded_per_field_and_idempotent) {
  const Scene original = forest(3, 0, 8000, 500);
  Scene q = original;
  const int level = 1;
  quantise_cover(q, level);
  const int64_t first = Scene::node_count(level - 1);
  for (int64_t n = first; n < first + 4; ++n) {
    const QuadNode& node = original.nodes[static_cast<size_t>(n)];
    glm::dvec3 lo(INFINITY), hi(-INFINITY);
    for (uint32_t c = node.first_cover; c < node.first_cover + node.cover_count; ++c) {
      lo = glm::min(lo, glm::dvec3(original.cover[c].position));
      hi = glm::max(hi, glm::dvec3(original.cover[c].position));
    }
    for (uint32_t c = node.first_cover; c < node.first_cover + node.cover_count; ++c) {
      const CoverInstance &a = original.cover[c], &b = q.cover[c];
      EXPECT_EQ(a.model, b.model);
      EXPECT_EQ(a.id, b.id);
      for (int k = 0; k < 3; ++k) {
        // The page's extent / 65534 on each axis (a 250 m page: 3.8 mm; its slope: finer).
        EXPECT_LE(std::abs(double(a.position[k]) - b.position[k]), (hi[k] - lo[k]) / 65534)
            << c << " " << k;
        EXPECT_LE(std::abs(double(a.scale[k]) - b.scale[k]),
                  std::abs(a.scale[k]) * std::ldexp(1.0, -11));
      }
      for (int k = 0; k < 4; ++k)
        EXPECT_LE(std::abs(double(a.rotation[k]) - b.rotation[k]), 1.0 / 65534 + 1e-7);
    }
  }
  Scene again = q;
  quantise_cover(again, level);
  EXPECT_TRUE(same_bits(again.cover, q.cover));
  // A scene quantised for one level is not necessarily compact at another: still exact.
  Dataset d("quantised_other_level");
  write_scene_file(d.index(), q, SceneFormat::kBinary, options(16));
  EXPECT_TRUE(same_bits(read_scene_file(d.index()).cover, q.cover));
}

TEST(quadtree_paged, identical_instances_decode_from_a_tiny_page) {
  // Every byte column constant: the vertex codec's best case, which the decoder's
  // plausibility bound must still accept.
  Scene s = forest(1, 0, 0);
  s.cover.assign(20000, CoverInstance{1, 5, glm::vec3(1.5f, 0.25f, -3.0f), glm::vec4(0, 0, 0, 1),
                                      glm::vec3(1)});
  for (auto& c : s.cover) c.id = 7;  // the id delta is then −1 each time: also constant
  std::vector<Aabb> tb, cb(s.cover.size());
  for (auto& b : cb) b.extend(glm::dvec3(1.5, 0.25, -3));
  build_index(s, tb, cb);
  Dataset d("identical");
  write_scene_file(d.index(), s, SceneFormat::kBinary, options(32));
  EXPECT_EQ(read_scene_file(d.index()), s);
}

TEST(quadtree_paged, pages_of_a_node_cover_exactly_its_instance_ranges) {
  Dataset d("pages_of_node");
  Scene s = forest(3, 300, 3000);
  quantise_cover(s, 2);
  write_scene_file(d.index(), s, SceneFormat::kBinary, options(16));
  const SceneIndex x = read_scene_index(d.index());
  ASSERT_EQ(x.page_level, 2);
  std::vector<Page> pages;
  for (size_t k = 0; k < x.pages.size(); ++k) pages.push_back(read_page(x, d.index(), k));
  for (uint32_t n = 0; n < x.scene.nodes.size(); ++n) {
    int l, i, j;
    Scene::key(n, l, i, j);
    const QuadNode& q = x.scene.nodes[n];
    const std::vector<uint32_t> ks = x.pages_of_node(n);
    if (l >= x.page_level) {
      ASSERT_EQ(ks.size(), 1u) << n;
      const QuadNode& p = x.scene.nodes[x.pages[ks[0]].node];
      EXPECT_GE(q.first_tree, p.first_tree);
      EXPECT_LE(q.first_tree + q.tree_count, p.first_tree + p.tree_count);
      EXPECT_GE(q.first_cover, p.first_cover);
      EXPECT_LE(q.first_cover + q.cover_count, p.first_cover + p.cover_count);
      // The node's instances are that slice of the page.
      for (uint32_t c = 0; c < q.cover_count; ++c)
        ASSERT_EQ(pages[ks[0]].cover[q.first_cover - p.first_cover + c].id,
                  s.cover[q.first_cover + c].id);
    } else {
      ASSERT_EQ(ks.size(), size_t{1} << (2 * (x.page_level - l))) << n;
      // Concatenated in the order given, the pages are exactly the node's ranges.
      std::vector<TreeInstance> trees;
      std::vector<CoverInstance> cover;
      for (uint32_t k : ks) {
        trees.insert(trees.end(), pages[k].trees.begin(), pages[k].trees.end());
        cover.insert(cover.end(), pages[k].cover.begin(), pages[k].cover.end());
      }
      EXPECT_EQ(trees, std::vector<TreeInstance>(s.trees.begin() + q.first_tree,
                                                 s.trees.begin() + q.first_tree + q.tree_count));
      EXPECT_TRUE(same_bits(
          cover, std::vector<CoverInstance>(s.cover.begin() + q.first_cover,
                                            s.cover.begin() + q.first_cover + q.cover_count)));
    }
  }
}

TEST(quadtree_paged, a_version_1_file_still_loads_as_one_page) {
  const fs::path golden = fs::path(SYLVA_SOURCE_DIR) / "tests/data/scene/v1.sylvascene";
  const SceneIndex x = read_scene_index(golden);
  EXPECT_FALSE(x.paged);
  ASSERT_EQ(x.pages.size(), 1u);
  EXPECT_EQ(x.pages[0].file, "");
  EXPECT_EQ(x.pages_of_node(0), std::vector<uint32_t>{0});
  const Scene whole = read_scene_file(golden);
  EXPECT_EQ(x.scene, whole);
  const Page p = read_page(x, golden, 0);
  EXPECT_EQ(p.trees, whole.trees);
  EXPECT_EQ(p.cover, whole.cover);
  // A v1 file written today (encode_scene_binary) reads back too.
  Dataset d("v1");
  const Scene s = forest(2, 10, 100);
  write_file_atomic(d.index(), encode_scene_binary(s));
  EXPECT_EQ(read_scene_file(d.index()), s);
}

TEST(quadtree_paged, unknown_versions_are_refused_naming_both_numbers) {
  Dataset d("versions");
  Scene s = forest(2, 5, 50);
  write_scene_file(d.index(), s, SceneFormat::kBinary, options(16));
  auto with_version = [](std::string b, uint32_t v) {
    std::memcpy(b.data() + 8, &v, 4);
    const uint64_t h = hash64(std::string_view(b).substr(0, b.size() - 8));
    std::memcpy(b.data() + b.size() - 8, &h, 8);
    return b;
  };
  write_file_atomic(d.index(), with_version(read_file(d.index()), 3));
  try {
    read_scene_file(d.index());
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("version 3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1 to 2"), std::string::npos) << e.what();
  }
  try {
    decode_page(with_version(encode_page(s, 5), 2), "p.sylvapage");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("version 2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1 to 1"), std::string::npos) << e.what();
  }
  // decode_scene_binary is the version-1 reader: an index is named as such.
  write_scene_file(d.index(), s, SceneFormat::kBinary, options(16));
  try {
    decode_scene_binary(read_file(d.index()), "i");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("paged scene index"), std::string::npos) << e.what();
  }
}

TEST(quadtree_paged, damaged_pages_are_io_errors_naming_the_page_file) {
  Dataset d("damaged");
  Scene s = forest(2, 40, 800);
  quantise_cover(s, 1);
  write_scene_file(d.index(), s, SceneFormat::kBinary, options(32));
  const SceneIndex x = read_scene_index(d.index());
  ASSERT_EQ(x.pages.size(), 4u);
  const fs::path p2 = page_path(x, d.index(), 2);
  const std::string good = read_file(p2);
  // missing
  fs::remove(p2);
  expect_page_error(d, 2, "missing");
  // truncated
  write_file_atomic(p2, good.substr(0, good.size() - 1));
  expect_page_error(d, 2, "truncated");
  // one flipped byte (size unchanged)
  for (size_t at : {size_t{0}, size_t{20}, good.size() / 2, good.size() - 1}) {
    std::string bad = good;
    bad[at] = static_cast<char>(bad[at] ^ 0x10);
    write_file_atomic(p2, bad);
    expect_page_error(d, 2, "flipped byte " + std::to_string(at));
  }
  // a well-formed page of another node, with an index that agrees on its size and hash
  const std::string other = encode_page(s, x.pages[1].node);
  write_file_atomic(p2, other);
  SceneIndex forged = decode_scene_index(read_file(d.index()), "i");
  forged.pages[2].bytes = other.size();
  forged.pages[2].checksum = hash64(other);
  write_file_atomic(d.index(), encode_scene_index(forged));
  expect_page_error(d, 2, "wrong node");
  // the pages are fine again once restored: only that page was at fault
  write_file_atomic(p2, good);
  forged.pages[2].bytes = good.size();
  forged.pages[2].checksum = hash64(good);
  write_file_atomic(d.index(), encode_scene_index(forged));
  EXPECT_EQ(read_scene_file(d.index()), s);
}

TEST(quadtree_paged, every_truncated_or_corrupted_page_is_an_input_error_of_the_codec) {
  Scene s = forest(1, 3, 60);
  const std::string compact_bytes = [&] {
    Scene q = s;
    quantise_cover(q, 0);
    return encode_page(q, 0);
  }();
  for (const std::string& page : {compact_bytes, encode_page(s, 0)}) {
    for (size_t n = 0; n < page.size(); ++n)
      EXPECT_THROW(decode_page(page.substr(0, n), "cut"), InputError) << n;
    for (size_t k = 0; k < page.size(); ++k) {
      std::string bad = page;
      bad[k] = static_cast<char>(bad[k] ^ 0x5a);
      EXPECT_THROW(decode_page(bad, "bad"), InputError) << k;
    }
  }
}

TEST(quadtree_paged, index_naming_pages_outside_the_scene_folder_is_refused) {
  Dataset d("outside");
  Scene s = forest(1, 2, 20);
  write_scene_file(d.index(), s, SceneFormat::kBinary, options(32));
  SceneIndex x = decode_scene_index(read_file(d.index()), "i");
  for (const char* dir :
       {"..", "../quadtree", "/tmp", "pages-0123", "pages-0123456789ABCDEF", ""}) {
    SceneIndex bad = x;
    bad.pages_dir = dir;
    write_file_atomic(d.index(), encode_scene_index(bad));
    EXPECT_THROW(read_scene_index(d.index()), InputError) << dir;
  }
  SceneIndex bad = x;
  bad.pages[0].file = "../../etc/passwd";
  write_file_atomic(d.index(), encode_scene_index(bad));
  EXPECT_THROW(read_scene_index(d.index()), InputError);
  bad = x;
  bad.scene.models[1].lods[0] = "../../outside.glb";
  write_file_atomic(d.index(), encode_scene_index(bad));
  EXPECT_THROW(read_scene_index(d.index()), InputError);
  // every truncated prefix of the index is an InputError, never a crash
  const std::string bytes = encode_scene_index(x);
  for (size_t n = 0; n < bytes.size(); n += 7)
    EXPECT_THROW(decode_scene_index(bytes.substr(0, n), "cut"), InputError) << n;
}

TEST(quadtree_paged, bytes_do_not_depend_on_the_thread_count) {
  Scene s = forest(3, 100, 4000);
  quantise_cover(s, 2);
  auto write_with = [&](int threads, const std::string& name) {
    auto d = std::make_unique<Dataset>(name);
    tbb::task_arena arena(threads);
    arena.execute([&] { write_scene_file(d->index(), s, SceneFormat::kBinary, options(16)); });
    return d;
  };
  auto a = write_with(1, "threads1");
  auto b = write_with(2, "threads2");
  EXPECT_EQ(read_file(a->index()), read_file(b->index()));
  const SceneIndex x = read_scene_index(a->index());
  ASSERT_EQ(a->pages_folders(), b->pages_folders());
  for (size_t k = 0; k < x.pages.size(); ++k)
    EXPECT_EQ(read_file(page_path(x, a->index(), k)), read_file(page_path(x, b->index(), k))) << k;
}

TEST(quadtree_paged, rewriting_replaces_the_pages_folder_and_removes_older_ones) {
  Dataset d("rewrite");
  Scene s1 = forest(2, 10, 300, 64, 1), s2 = forest(2, 10, 300, 64, 2);
  write_scene_file(d.index(), s1, SceneFormat::kBinary, options(16));
  const std::string dir1 = read_scene_index(d.index()).pages_dir;
  // leftovers of a killed writer and of an older scene
  fs::create_directories(d.root / "quadtree/pages.tmp-1-0");
  fs::create_directories(d.root / "quadtree/pages-00000000deadbeef");
  fs::create_directories(d.root / "quadtree/keep-me");
  write_scene_file(d.index(), s2, SceneFormat::kBinary, options(16));
  const std::string dir2 = read_scene_index(d.index()).pages_dir;
  EXPECT_NE(dir1, dir2);
  EXPECT_EQ(d.pages_folders(), (std::vector<std::string>{"keep-me", dir2}));
  EXPECT_EQ(read_scene_file(d.index()), s2);
  // The same scene again: the same content name; a damaged page in it is replaced.
  const SceneIndex x = read_scene_index(d.index());
  write_file_atomic(page_path(x, d.index(), 0), "junk");
  write_scene_file(d.index(), s2, SceneFormat::kBinary, options(16));
  EXPECT_EQ(read_scene_index(d.index()).pages_dir, dir2);
  EXPECT_EQ(read_scene_file(d.index()), s2);
  // The text twin replaces the index and its pages.
  write_scene_file(d.index(), s2, SceneFormat::kText);
  EXPECT_EQ(d.pages_folders(), std::vector<std::string>{"keep-me"});
  EXPECT_EQ(read_scene_file(d.index()), s2);
}

TEST(quadtree_paged, ground_grid_takes_exact_samples_at_an_integer_stride) {
  auto field = [](int n) {
    terrain::Heightfield hf(100, n);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) hf.samples()[size_t(j) * n + i] = float(i) + 1000.0f * float(j);
    return hf;
  };
  GroundGrid g = ground_grid(field(33));
  EXPECT_EQ(g.side, 33);
  EXPECT_EQ(g.heights[33 * 2 + 5], 5.0f + 2000.0f);
  g = ground_grid(field(2049));  // a depth-6 heightmap of 32-cell leaves: stride 2
  ASSERT_EQ(g.side, 1025);
  EXPECT_EQ(g.heights[size_t(1025) * 3 + 7], 14.0f + 6000.0f);
  g = ground_grid(field(1500));  // 1499 is prime: bilinear, exact at the corners
  ASSERT_EQ(g.side, kMaxGroundSide);
  EXPECT_EQ(g.heights.front(), 0.0f);
  EXPECT_EQ(g.heights.back(), 1499.0f + 1499000.0f);
  EXPECT_NEAR(g.heights[1], 1499.0 / 1024, 1e-3);
}
