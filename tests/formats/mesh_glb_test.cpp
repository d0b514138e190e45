#include <gtest/gtest.h>

#include "pipeline/core/error.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/formats/sizes_table.h"

using namespace sylva;

static Mesh quad() {
  Mesh m;
  m.name = "quad";
  MeshPrimitive p;
  p.material = "leaf";
  p.double_sided = true;
  p.alpha_mask = true;
  p.positions = {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1.0f / 3}};
  p.normals.assign(4, {0, 1, 0});
  p.tangents.assign(4, {1, 0, 0, 1});
  p.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  p.indices = {0, 2, 1, 0, 3, 2};
  m.primitives.push_back(p);
  m.extras = {{"species", "oak"}, {"growth_stage", 3}};
  return m;
}

TEST(mesh_glb, lossless_round_trip) {
  Mesh m = quad();
  Mesh back = decode_mesh_glb(encode_mesh_glb(m), "q.glb");
  ASSERT_EQ(back.primitives.size(), 1u);
  const auto& p = back.primitives[0];
  EXPECT_EQ(p.material, "leaf");
  EXPECT_TRUE(p.double_sided);
  EXPECT_TRUE(p.alpha_mask);
  EXPECT_EQ(p.positions, m.primitives[0].positions);  // bit-exact floats
  EXPECT_EQ(p.normals, m.primitives[0].normals);
  EXPECT_EQ(p.tangents, m.primitives[0].tangents);
  EXPECT_EQ(p.uvs, m.primitives[0].uvs);
  EXPECT_EQ(p.indices, m.primitives[0].indices);
  EXPECT_EQ(back.extras["species"], "oak");
  EXPECT_EQ(back.extras["growth_stage"], 3);
}

TEST(mesh_glb, deterministic_bytes_and_garbage_rejected) {
  EXPECT_EQ(encode_mesh_glb(quad()), encode_mesh_glb(quad()));
  std::string b = encode_mesh_glb(quad());
  EXPECT_THROW(decode_mesh_glb(b.substr(0, b.size() / 2), "half.glb"), InputError);
  EXPECT_THROW(decode_mesh_glb("not a glb", "x.glb"), InputError);
}

TEST(sizes_table, round_trip_and_errors) {
  SizesTable t{"oak", {{0, 8, 0.1, 1.5, 2.0, 1.5, 4.0, 4.2}, {1, 9, 0.15, 2.0, 2.5, 2.0, 5.5, 5.6}}};
  SizesTable back = decode_sizes_csv(encode_sizes_csv(t), "s.csv", "oak");
  ASSERT_EQ(back.stages.size(), 2u);
  EXPECT_EQ(back.stages[1].canopy_top, 5.5);
  EXPECT_EQ(back.stages[0].iterations, 8);
  std::string bad = encode_sizes_csv(t);
  bad.replace(bad.find("0.15"), 4, "nan!");
  try {
    decode_sizes_csv(bad, "s.csv", "oak");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.diagnostics()[0].loc.line, 3);
  }
}
