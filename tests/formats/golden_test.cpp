// Golden files (tests/data/, tests/data/README.md): the current readers must keep reading
// every released format version, with exact values. A format change either stays
// compatible with these files or bumps the version, and then the old version must still be
// read or refused with a message naming both versions (the `next_version_*` tests show what
// that message looks like for a version this build does not know).
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <string>

#include <unistd.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "tests/formats/golden_values.h"
#include "tests/support/scratch_dir.h"

using namespace sylva;
namespace fs = std::filesystem;

namespace {

const fs::path kData = fs::path(SYLVA_SOURCE_DIR) / "tests" / "data";

std::string golden_bytes(const std::string& rel) { return read_file(kData / rel); }

uint32_t binary_version(const std::string& bytes) {
  uint32_t v = 0;
  std::memcpy(&v, bytes.data() + 8, 4);
  return v;
}

// The bytes of a binary golden file as a writer of `version` would leave them: the version
// field changed and the checksum recomputed, so that only the version is wrong.
std::string with_binary_version(std::string bytes, uint32_t version) {
  std::memcpy(bytes.data() + 8, &version, 4);
  uint64_t h = hash64(std::string_view(bytes).substr(0, bytes.size() - 8));
  std::memcpy(bytes.data() + bytes.size() - 8, &h, 8);
  return bytes;
}

fs::path scratch(const std::string& name) {
  static const fs::path d = sylva::test::scratch_dir("golden");
  return d / name;
}

template <class F> std::string input_error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

void expect_names_versions(const std::string& message, const std::string& newer) {
  EXPECT_NE(message.find("version " + newer), std::string::npos) << message;
  EXPECT_NE(message.find('1'), std::string::npos) << message;
}

}  // namespace

// ---- module string ----------------------------------------------------------------------

TEST(formats_golden, module_string_v1_binary) {
  const std::string b = golden_bytes("module_string/v1.mods");
  ASSERT_EQ(binary_version(b), kModuleStringVersion1);
  EXPECT_EQ(read_module_file(kData / "module_string/v1.mods"), golden::module_string_v1());
}

TEST(formats_golden, module_string_v1_text) {
  EXPECT_EQ(golden_bytes("module_string/v1.txt"),
            "B(0)[+(22.5)F(0.30000000000000004,-1e-300)]A(2,1)%\n");
  EXPECT_EQ(read_module_file(kData / "module_string/v1.txt"), golden::module_string_v1());
}

TEST(formats_golden, module_string_next_version_is_refused_naming_both) {
  const std::string b = with_binary_version(golden_bytes("module_string/v1.mods"), 2);
  expect_names_versions(input_error_of([&] { decode_module_binary(b, "v2.mods"); }), "2");
}

// ---- instance list ----------------------------------------------------------------------

TEST(formats_golden, instance_list_v1_binary) {
  ASSERT_EQ(binary_version(golden_bytes("instance_list/v1.inst")), kInstanceListVersion1);
  EXPECT_EQ(read_instance_file(kData / "instance_list/v1.inst"), golden::instance_list_v1());
}

TEST(formats_golden, instance_list_v1_text) {
  const std::string t = golden_bytes("instance_list/v1.inst.txt");
  ASSERT_EQ(t.substr(0, t.find('\n')), "sylva-instances 1");
  EXPECT_EQ(read_instance_file(kData / "instance_list/v1.inst.txt"), golden::instance_list_v1());
}

TEST(formats_golden, instance_list_next_version_is_refused_naming_both) {
  const std::string b = with_binary_version(golden_bytes("instance_list/v1.inst"), 2);
  expect_names_versions(input_error_of([&] { decode_instance_binary(b, "v2.inst"); }), "2");
  std::string t = golden_bytes("instance_list/v1.inst.txt");
  t.replace(0, t.find('\n'), "sylva-instances 2");
  expect_names_versions(input_error_of([&] { parse_instance_text(t, "v2.inst.txt"); }), "2");
}

// ---- mesh (.glb) ------------------------------------------------------------------------

TEST(formats_golden, mesh_v1) {
  const Mesh m = read_mesh_glb(kData / "mesh/v1.glb");
  const Mesh g = golden::mesh_v1();
  EXPECT_EQ(m.name, g.name);
  EXPECT_EQ(m.extras, g.extras);
  ASSERT_EQ(m.primitives.size(), g.primitives.size());
  for (size_t k = 0; k < g.primitives.size(); ++k) {
    const MeshPrimitive &a = m.primitives[k], &b = g.primitives[k];
    SCOPED_TRACE(b.material);
    EXPECT_EQ(a.material, b.material);
    EXPECT_EQ(a.double_sided, b.double_sided);
    EXPECT_EQ(a.alpha_mask, b.alpha_mask);
    EXPECT_EQ(a.positions, b.positions);  // bit-exact floats
    EXPECT_EQ(a.normals, b.normals);
    EXPECT_EQ(a.tangents, b.tangents);
    EXPECT_EQ(a.uvs, b.uvs);
    EXPECT_EQ(a.indices, b.indices);
  }
  EXPECT_EQ(mesh_glb_version(golden_bytes("mesh/v1.glb"), "v1.glb"), kMeshFormatV1);
}

// Version 2 (quantised, meshopt-compressed, tangents derived): values on their grids read
// back exactly, the bark's tangents derived, the leaf without tangents, extras beyond 32
// bits kept.
TEST(formats_golden, mesh_v2) {
  const Mesh m = read_mesh_glb(kData / "mesh/v2.glb");
  const Mesh g = golden::mesh_v2();
  EXPECT_EQ(mesh_glb_version(golden_bytes("mesh/v2.glb"), "v2.glb"), kMeshFormatV2);
  EXPECT_EQ(m.name, g.name);
  EXPECT_EQ(m.extras, g.extras);
  EXPECT_EQ(m.extras["counts"]["beyond_32_bits"].get<int64_t>(), 5000000000LL);
  ASSERT_EQ(m.primitives.size(), g.primitives.size());
  for (size_t k = 0; k < g.primitives.size(); ++k) {
    const MeshPrimitive &a = m.primitives[k], &b = g.primitives[k];
    SCOPED_TRACE(b.material);
    EXPECT_EQ(a.material, b.material);
    EXPECT_EQ(a.double_sided, b.double_sided);
    EXPECT_EQ(a.alpha_mask, b.alpha_mask);
    EXPECT_EQ(a.positions, b.positions);  // bit-exact floats: on their grids
    EXPECT_EQ(a.normals, b.normals);
    EXPECT_EQ(a.tangents, b.tangents);
    EXPECT_EQ(a.uvs, b.uvs);
    EXPECT_EQ(a.indices, b.indices);
  }
  // The writer of today still writes these bytes (a change of the writer is a new version).
  EXPECT_EQ(encode_mesh_glb(g), golden_bytes("mesh/v2.glb"));
}

// A mesh file of a newer version: refused, naming its version and the ones this reader knows.
TEST(formats_golden, mesh_next_version_is_refused_naming_both) {
  std::string b = golden_bytes("mesh/v2.glb");
  const std::string key = "\"sylva_mesh_format\":2";
  const size_t at = b.find(key);
  ASSERT_NE(at, std::string::npos);
  b[at + key.size() - 1] = '3';
  const std::string message = input_error_of([&] { decode_mesh_glb(b, "v3.glb"); });
  expect_names_versions(message, "3");
  EXPECT_NE(message.find('2'), std::string::npos) << message;
  EXPECT_THROW(mesh_glb_version(b, "v3.glb"), InputError);
}

// ---- sizes table ------------------------------------------------------------------------

TEST(formats_golden, sizes_table_v1) {
  const SizesTable t = read_sizes_csv(kData / "sizes_table/v1.csv", "oak");
  const SizesTable g = golden::sizes_table_v1();
  EXPECT_EQ(t.species, "oak");
  ASSERT_EQ(t.stages.size(), g.stages.size());
  for (size_t k = 0; k < g.stages.size(); ++k) {
    const GrowthStageSize &a = t.stages[k], &b = g.stages[k];
    EXPECT_EQ(a.growth_stage, b.growth_stage);
    EXPECT_EQ(a.iterations, b.iterations);
    EXPECT_EQ(a.trunk_radius, b.trunk_radius);
    EXPECT_EQ(a.trunk_height, b.trunk_height);
    EXPECT_EQ(a.canopy_radius, b.canopy_radius);
    EXPECT_EQ(a.canopy_bottom, b.canopy_bottom);
    EXPECT_EQ(a.canopy_top, b.canopy_top);
    EXPECT_EQ(a.height, b.height);
  }
}

// ---- plants.csv -------------------------------------------------------------------------

TEST(formats_golden, plants_v1) {
  const std::string t = golden_bytes("plants/v1.csv");
  ASSERT_EQ(t.substr(0, t.find('\n')), "# sylva plants.csv 1");
  EXPECT_EQ(read_plants_csv(kData / "plants/v1.csv"), golden::plants_v1());
  PlantsCheck strict;
  strict.terrain_width = 20;
  strict.species = std::vector<std::string>{"oak", "pine"};
  EXPECT_EQ(read_plants_csv(kData / "plants/v1.csv", strict), golden::plants_v1());
}

TEST(formats_golden, plants_next_version_is_refused_naming_both) {
  std::string t = golden_bytes("plants/v1.csv");
  t.replace(0, t.find('\n'), "# sylva plants.csv 2");
  expect_names_versions(input_error_of([&] { parse_plants_csv(t, "v2.csv"); }), "2");
}

// ---- scene ------------------------------------------------------------------------------
#ifdef SYLVA_HAVE_SCENE
TEST(formats_golden, scene_v1_binary) {
  ASSERT_EQ(binary_version(golden_bytes("scene/v1.sylvascene")), scene::kSceneVersion1);
  EXPECT_EQ(scene::read_scene_file(kData / "scene/v1.sylvascene"), golden::scene_v1());
}

TEST(formats_golden, scene_v1_text) {
  const std::string t = golden_bytes("scene/v1.sylvascene.txt");
  ASSERT_EQ(t.substr(0, t.find('\n')), "sylva-scene 1");
  EXPECT_EQ(scene::read_scene_file(kData / "scene/v1.sylvascene.txt"), golden::scene_v1());
}

TEST(formats_golden, scene_v2_paged) {
  const fs::path index = kData / "scene/v2/quadtree/scene.sylvascene";
  ASSERT_EQ(binary_version(golden_bytes("scene/v2/quadtree/scene.sylvascene")), scene::kSceneVersion2);
  const scene::Scene expected = golden::scene_v2();
  EXPECT_EQ(scene::read_scene_file(index), expected);
  const scene::SceneIndex x = scene::read_scene_index(index);
  const scene::PagedSceneOptions o = golden::scene_v2_options();
  EXPECT_EQ(x.page_level, 1);
  ASSERT_EQ(x.pages.size(), 4u);
  EXPECT_EQ(x.pages[3].file, "L1_1_1.sylvapage");
  EXPECT_EQ(x.ground_side, 3);
  EXPECT_EQ(x.ground, o.ground.heights);
  EXPECT_EQ(x.lod_hashes, (std::vector<std::vector<uint64_t>>{{0x0123456789abcdefull, 0xfedcba9876543210ull}, {42}}));
  EXPECT_EQ(x.lod_bytes, (std::vector<std::vector<uint64_t>>{{1234, 567}, {89}}));
  EXPECT_EQ(x.tile_hashes, (std::vector<uint64_t>{1, 2, 3, 0, 5}));
  EXPECT_EQ(x.trees_total, 2u);
  EXPECT_EQ(x.cover_total, 1u);
  // Written today, the same bytes: index and every page.
  const fs::path d = scratch("scene_v2") / "quadtree/scene.sylvascene";
  scene::write_scene_file(d, expected, scene::SceneFormat::kBinary, o);
  EXPECT_EQ(read_file(d), golden_bytes("scene/v2/quadtree/scene.sylvascene"));
  const scene::SceneIndex y = scene::read_scene_index(d);
  EXPECT_EQ(y.pages_dir, x.pages_dir);
  for (size_t k = 0; k < x.pages.size(); ++k)
    EXPECT_EQ(read_file(d.parent_path() / y.pages_dir / y.pages[k].file),
              read_file(index.parent_path() / x.pages_dir / x.pages[k].file)) << k;
}

TEST(formats_golden, scene_next_version_is_refused_naming_both) {
  // Version 2 is the paged scene (tests/quadtree/paged_scene_test.cpp): the next is 3.
  const std::string b = with_binary_version(golden_bytes("scene/v1.sylvascene"), 3);
  expect_names_versions(input_error_of([&] { scene::decode_scene_binary(b, "v3.sylvascene"); }), "3");
  std::string t = golden_bytes("scene/v1.sylvascene.txt");
  t.replace(0, t.find('\n'), "sylva-scene 2");
  expect_names_versions(input_error_of([&] { scene::parse_scene_text(t, "v2.txt"); }), "2");
}
#endif

// ---- heightmap (EXR) --------------------------------------------------------------------
#ifdef SYLVA_HAVE_TERRAIN
TEST(formats_golden, heightmap_v1) {
  const terrain::Heightfield h = terrain::read_heightmap_exr(kData / "heightmap/v1.exr");
  const terrain::Heightfield g = golden::heightmap_v1();
  EXPECT_EQ(h.width(), g.width());
  EXPECT_EQ(h.resolution(), g.resolution());
  EXPECT_EQ(h.samples(), g.samples());
  EXPECT_EQ(h.noise_description, g.noise_description);
  EXPECT_EQ(h.seed, g.seed);
  EXPECT_EQ(h.height(0, 0), 2.0);  // the centre sample
}
#endif

// ---- materials.json ---------------------------------------------------------------------
#ifdef SYLVA_HAVE_MATERIALS
TEST(formats_golden, materials_v1) {
  const materials::MaterialSet s = materials::read_material_set(kData / "materials/v1.json");
  const materials::MaterialSet g = golden::material_set_v1();
  ASSERT_EQ(s.materials.size(), g.materials.size());
  for (size_t k = 0; k < g.materials.size(); ++k) {
    const materials::MaterialEntry &a = s.materials[k], &b = g.materials[k];
    SCOPED_TRACE(b.name);
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.kind, b.kind);
    EXPECT_EQ(a.style, b.style);
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    EXPECT_EQ(a.tileable, b.tileable);
    EXPECT_EQ(a.maps, b.maps);
    EXPECT_EQ(a.user_maps, b.user_maps);
    for (int c = 0; c < 4; ++c) EXPECT_EQ(a.base_color_factor[c], b.base_color_factor[c]);
    EXPECT_EQ(a.metallic_factor, b.metallic_factor);
    EXPECT_EQ(a.roughness_factor, b.roughness_factor);
    EXPECT_EQ(a.alpha_mode, b.alpha_mode);
    EXPECT_EQ(a.alpha_cutoff, b.alpha_cutoff);
    EXPECT_EQ(a.double_sided, b.double_sided);
    EXPECT_EQ(a.specular, b.specular);
    EXPECT_EQ(a.translucency_factor, b.translucency_factor);
  }
}

TEST(formats_golden, materials_next_version_is_refused_naming_both) {
  std::string t = golden_bytes("materials/v1.json");
  t.replace(t.find("\"sylva_materials\": 1"), 20, "\"sylva_materials\": 2");
  const fs::path p = scratch("materials.json");
  write_file_atomic(p, t);
  expect_names_versions(input_error_of([&] { materials::read_material_set(p); }), "2");
}
#endif
