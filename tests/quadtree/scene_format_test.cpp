// The scene file: round trips (binary and text), rejection of every truncated prefix and
// corrupted bytes, unknown versions, and the Z-order index invariants.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include <glm/gtc/quaternion.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"
#include "pipeline/scene/scene.h"
#include "tests/support/scratch_dir.h"

using namespace sylva;
using namespace sylva::scene;
using fs_path_t = std::filesystem::path;

// A random scene of depth `depth`: flat terrain bounds, `trees` trees and `cover` cover.
static Scene make_scene(int depth, int trees, int cover, uint64_t seed = 7) {
  Scene s;
  s.width = 64;
  s.depth = depth;
  s.models = {{ModelKind::kTree, "oak/s0_v0", "oak", 0, 0, {"../mesh/oak/s0_v0_lod0.glb", "../mesh/oak/s0_v0_lod1.glb"}},
              {ModelKind::kTree, "pine/s2_v1", "pine", 2, 1, {"../mesh/pine/s2_v1_lod0.glb"}},
              {ModelKind::kGroundCover, "grass", "billboard", -1, -1, {"../terrain/ground_cover/grass_lod0.glb"}}};
  s.nodes.resize(static_cast<size_t>(Scene::node_count(depth)));
  for (int64_t k = 0; k < Scene::node_count(depth); ++k) {
    int l, i, j;
    Scene::key(k, l, i, j);
    s.nodes[static_cast<size_t>(k)].tile = "../terrain/tiles/L" + std::to_string(l) + "_" +
                                           std::to_string(i) + "_" + std::to_string(j) + ".glb";
    if (l == depth) {
      glm::dvec2 c = s.node_centre(l, i, j);
      double h = 0.5 * s.node_width(l);
      s.nodes[static_cast<size_t>(k)].bounds.extend({c.x - h, -1, c.y - h});
      s.nodes[static_cast<size_t>(k)].bounds.extend({c.x + h, 1, c.y + h});
    }
  }
  RandomStream rng(seed, {1});
  std::vector<Aabb> tb, cb;
  for (int t = 0; t < trees; ++t) {
    TreeInstance ti;
    ti.model = static_cast<uint32_t>(rng.uniform_int(0, 1));
    ti.plant_id = static_cast<uint32_t>(t);
    ti.position = {rng.uniform(-32, 32), rng.uniform(-1, 1), rng.uniform(-32, 32)};
    ti.rotation = glm::angleAxis(rng.uniform(0, 6.28), glm::dvec3(0, 1, 0));
    ti.scale = rng.uniform(0.7, 1.1);
    ti.age = static_cast<float>(t);
    ti.height = 10.5f;
    ti.crown_radius = 2.25f;
    Aabb b;
    b.extend(ti.position - glm::dvec3(2, 0, 2));
    b.extend(ti.position + glm::dvec3(2, 10, 2));
    tb.push_back(b);
    s.trees.push_back(ti);
  }
  for (int c = 0; c < cover; ++c) {
    CoverInstance ci;
    ci.model = 2;
    ci.id = static_cast<uint32_t>(c);
    ci.position = {float(rng.uniform(-32, 32)), 0.f, float(rng.uniform(-32, 32))};
    ci.scale = glm::vec3(0.8f);
    Aabb b;
    b.extend(glm::dvec3(ci.position));
    cb.push_back(b);
    s.cover.push_back(ci);
  }
  build_index(s, tb, cb);
  return s;
}

TEST(quadtree_format, binary_and_text_round_trip_exactly) {
  for (int depth : {0, 1, 3}) {
    Scene s = make_scene(depth, 57, 131);
    Scene b = decode_scene_binary(encode_scene_binary(s), "mem");
    EXPECT_EQ(b, s) << "depth " << depth;
    Scene t = parse_scene_text(encode_scene_text(s), "mem.txt");
    EXPECT_EQ(t, s) << "depth " << depth;
    // Deterministic bytes.
    EXPECT_EQ(encode_scene_binary(b), encode_scene_binary(s));
  }
}

TEST(quadtree_format, every_truncated_prefix_is_rejected) {
  std::string bytes = encode_scene_binary(make_scene(2, 5, 7));
  for (size_t n = 0; n < bytes.size(); ++n)
    EXPECT_THROW(decode_scene_binary(std::string_view(bytes).substr(0, n), "cut"), InputError) << n;
}

TEST(quadtree_format, corrupted_bytes_and_unknown_version_are_rejected) {
  std::string bytes = encode_scene_binary(make_scene(2, 5, 7));
  for (size_t k = 0; k < bytes.size(); k += 7) {
    std::string bad = bytes;
    bad[k] = static_cast<char>(bad[k] ^ 0x5a);
    EXPECT_THROW(decode_scene_binary(bad, "bad"), InputError) << k;
  }
  std::string text = encode_scene_text(make_scene(1, 2, 2));
  std::string v9 = "sylva-scene 9" + text.substr(text.find('\n'));
  try {
    parse_scene_text(v9, "v9.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("version 9"), std::string::npos) << e.what();
  }
}

TEST(quadtree_format, instances_below_any_node_are_one_range_inside_its_bounds) {
  Scene s = make_scene(3, 400, 300);
  ASSERT_NO_THROW(validate(s, "s"));
  for (int64_t k = 0; k < Scene::node_count(s.depth); ++k) {
    int l, i, j;
    Scene::key(k, l, i, j);
    glm::dvec2 c = s.node_centre(l, i, j);
    double h = 0.5 * s.node_width(l);
    const QuadNode& q = s.nodes[static_cast<size_t>(k)];
    for (uint32_t t = q.first_tree; t < q.first_tree + q.tree_count; ++t) {
      const auto& p = s.trees[t].position;
      EXPECT_GE(p.x, c.x - h - 1e-9);
      EXPECT_LE(p.x, c.x + h + 1e-9);
      EXPECT_GE(p.z, c.y - h - 1e-9);
      EXPECT_LE(p.z, c.y + h + 1e-9);
      EXPECT_LE(q.bounds.max.y, 11.0 + 1e-9);
      EXPECT_GE(q.bounds.max.y, p.y + 10 - 1e-9);  // the tree's top is inside the bounds
    }
  }
  // Leaves partition the instances.
  uint64_t sum = 0;
  for (int64_t k = Scene::node_count(s.depth - 1); k < Scene::node_count(s.depth); ++k)
    sum += s.nodes[static_cast<size_t>(k)].tree_count;
  EXPECT_EQ(sum, 400u);
}

TEST(quadtree_format, inconsistent_scenes_are_rejected) {
  Scene s = make_scene(2, 10, 10);
  Scene bad = s;
  bad.trees[0].model = 2;  // a ground-cover model
  EXPECT_THROW(validate(bad, "x"), InputError);
  bad = s;
  bad.nodes.pop_back();
  EXPECT_THROW(validate(bad, "x"), InputError);
  bad = s;
  bad.nodes[1].tree_count += 1;
  EXPECT_THROW(validate(bad, "x"), InputError);
  // soak findings: a tab in a name made a binary scene that reads back as another scene in
  // text form; ranges whose 32-bit sums wrapped past 2^32 passed the index check
  bad = s;
  bad.models[0].species = "o\tak";
  EXPECT_THROW(validate(bad, "x"), InputError);
  bad = s;
  bad.nodes[3].tile = "-";
  EXPECT_THROW(validate(bad, "x"), InputError);
  // (the wrapped ranges: tests/fuzz/regressions/fuzz_scene/text_ranges_wrap_2_32.sylvascene.txt)
  const fs_path_t wrap = fs_path_t(SYLVA_SOURCE_DIR) / "tests/fuzz/regressions/fuzz_scene/text_ranges_wrap_2_32.sylvascene.txt";
  EXPECT_THROW(read_scene_file(wrap), InputError);
  EXPECT_THROW(read_scene_file(fs_path_t(SYLVA_SOURCE_DIR) / "tests/fuzz/regressions/fuzz_scene/text_tab_in_species.sylvascene.txt"), InputError);
}

TEST(quadtree_format, summary_counts_levels_meshes_and_instances) {
  Scene s = make_scene(2, 12, 30);
  std::string text = summary(s, 1234);
  EXPECT_NE(text.find("depth 2, 21 nodes"), std::string::npos) << text;
  EXPECT_NE(text.find("3 pooled models (2 trees, 1 ground cover), 4 LOD files"), std::string::npos) << text;
  EXPECT_NE(text.find("instances: 12 trees, 30 ground cover"), std::string::npos) << text;
  EXPECT_NE(text.find("1234 bytes on disk"), std::string::npos) << text;
  EXPECT_GT(memory_bytes(s), 12 * sizeof(TreeInstance) + 30 * sizeof(CoverInstance));
}

// Issue "paths escaping the dataset": a scene file names its meshes relative to its folder;
// a mesh or tile outside the dataset (the folder above the scene's) is refused when the
// file is read, so neither sylva-render nor sylva-export opens it.
TEST(quadtree_format, meshes_and_tiles_outside_the_dataset_are_refused) {
  namespace fs = std::filesystem;
  const fs::path ds = sylva::test::scratch_dir("scene_inside");
  fs::create_directories(ds / "quadtree");
  const fs::path file = ds / "quadtree" / "scene.sylvascene";
  const Scene good = make_scene(1, 4, 4);
  write_scene_file(file, good, SceneFormat::kBinary);
  EXPECT_EQ(read_scene_file(file), good);
  auto refused = [&](const Scene& s) {
    for (SceneFormat f : {SceneFormat::kBinary, SceneFormat::kText}) {
      write_scene_file(file, s, f);
      try {
        read_scene_file(file);
        ADD_FAILURE() << "accepted";
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("is not a file inside the dataset"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
      }
    }
  };
  for (const char* escape : {"../../mesh/oak/x.glb", "../../../etc/passwd", "/etc/passwd", "..", ""}) {
    Scene s = good;
    s.models[1].lods[0] = escape;
    if (*escape) refused(s);  // an empty LOD path does not encode; a node's empty tile means "none"
    s = good;
    s.nodes[2].tile = escape;
    if (*escape) refused(s);
  }
  // a symbolic link inside the dataset that leads out of it is followed by the check
  fs::create_directories(ds / "mesh");
  fs::create_symlink("/etc", ds / "mesh" / "out");
  Scene s = good;
  s.models[0].lods[0] = "../mesh/out/passwd";
  refused(s);
}
