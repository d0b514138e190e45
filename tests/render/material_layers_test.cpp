// The material set in the renderer: slot → set material mapping, the maps' effect on the
// content hash, and the leaf translucency colour and HL2 maps read back from EXR values.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pipeline/core/error.h"
#include "render_helpers.h"
#include "stages/render/material_layers.h"
#include "stages/render/render_scene.h"

using namespace sylva::render;
using namespace render_test;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

// An 8×8 constant RGBA PNG (values 0..255).
void write_png(const fs::path& file, int r, int g, int b, int a = 255) {
  std::vector<uint8_t> px(8 * 8 * 4);
  for (size_t i = 0; i < px.size(); i += 4)
    px[i] = static_cast<uint8_t>(r), px[i + 1] = static_cast<uint8_t>(g), px[i + 2] = static_cast<uint8_t>(b),
    px[i + 3] = static_cast<uint8_t>(a);
  auto out = OIIO::ImageOutput::create(file.string());
  ASSERT_TRUE(out);
  OIIO::ImageSpec spec(8, 8, 4, OIIO::TypeDesc::UINT8);
  ASSERT_TRUE(out->open(file.string(), spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
  out->close();
}

nlohmann::json entry(const std::string& name, const std::string& kind, nlohmann::json maps, bool cutout) {
  return {{"name", name}, {"kind", kind}, {"style", ""}, {"width", 8}, {"height", 8},
          {"tileable", !cutout}, {"maps", std::move(maps)}, {"user_maps", nlohmann::json::array()},
          {"base_color_factor", {1, 1, 1, 1}}, {"metallic_factor", 0}, {"roughness_factor", 1},
          {"alpha_mode", cutout ? "MASK" : "OPAQUE"}, {"alpha_cutoff", 0.5}, {"double_sided", cutout},
          {"specular", 0.04}, {"translucency_factor", cutout ? 0.1 : 0.0}};
}

void write_set(const fs::path& dir, const std::vector<nlohmann::json>& materials) {
  nlohmann::json root = {{"sylva_materials", 1}, {"materials", materials}};
  std::ofstream(dir / "materials.json") << root.dump(2);
}

// A leaf set for the leaf test scene (its slot is "leaf", no species): grey albedo, a translucency
// colour map and a constant HL2 map of value `hl2` (0..255).
fs::path leaf_set(const std::string& name, int tr, int tg, int tb, int hl2) {
  fs::path dir = fresh_dir(name);
  write_png(dir / "albedo.png", 128, 128, 128);
  write_png(dir / "translucency.png", tr, tg, tb);
  write_png(dir / "hl2.png", hl2, hl2, hl2);
  write_png(dir / "normal.png", 128, 128, 255);
  write_set(dir, {entry("leaf", "leaf", {{"albedo", "albedo.png"}, {"normal", "normal.png"},
                                         {"translucency", "translucency.png"}, {"hl2", "hl2.png"}}, true)});
  return dir / "materials.json";
}

sylva::MeshPrimitive quad(const std::string& slot) {
  sylva::MeshPrimitive p;
  p.material = slot;
  p.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  p.normals.assign(4, glm::vec3(0, 0, 1));
  p.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  p.indices = {0, 1, 2, 0, 2, 3};
  return p;
}

}  // namespace

TEST(render_material_layers, slots_map_to_species_and_shared_materials) {
  fs::path dir = fresh_dir("layers_mapping");
  write_png(dir / "bark.png", 90, 60, 40);
  write_png(dir / "needle.png", 20, 70, 10, 200);
  write_png(dir / "soil.png", 100, 80, 50);
  write_set(dir, {entry("bark_pine", "bark", {{"albedo", "bark.png"}}, false),
                  entry("leaf_pine", "leaf", {{"albedo", "needle.png"}}, true),
                  entry("terrain", "terrain", {{"albedo", "soil.png"}}, false)});
  RenderScene s;
  RenderMesh tree;
  tree.mesh.name = "pine/s3/lod0";
  tree.species = "pine";
  tree.mesh.primitives = {quad("bark"), quad("needle")};
  RenderMesh oak;  // a species the set does not cover keeps the built-in textures
  oak.mesh.name = "oak/s1/lod0";
  oak.species = "oak";
  oak.mesh.primitives = {quad("bark"), quad("leaf")};
  RenderMesh ground;
  ground.mesh.name = "tile";
  ground.mesh.primitives = {quad("terrain"), quad("grass")};
  s.meshes = {tree, oak, ground};
  DrawBatch b;
  b.lods = {0};
  b.world_from_object = {glm::mat4(1)};
  b.instance_ids = {1};
  s.batches = {b};
  s.finalize();
  const auto before = s.content_hash;

  attach_material_set(s, dir / "materials.json");
  ASSERT_EQ(s.layers.size(), 3u);
  auto layer_name = [&](size_t mesh, size_t prim) -> std::string {
    const int32_t l = s.meshes[mesh].materials[prim].layer;
    return l < 0 ? "" : s.layers[static_cast<size_t>(l)].name;
  };
  EXPECT_EQ(layer_name(0, 0), "bark_pine");
  EXPECT_EQ(layer_name(0, 1), "leaf_pine");
  EXPECT_EQ(layer_name(1, 0), "");
  EXPECT_EQ(layer_name(1, 1), "");
  EXPECT_EQ(layer_name(2, 0), "terrain");
  EXPECT_EQ(layer_name(2, 1), "");
  // classes stay those of the slot; the set's flags and factors apply
  EXPECT_EQ(s.meshes[0].materials[1].cls, SemanticClass::kLeaves);
  EXPECT_TRUE(s.meshes[0].materials[1].alpha_mask);
  EXPECT_TRUE(s.meshes[0].materials[1].double_sided);
  EXPECT_EQ(s.meshes[0].materials[0].albedo, glm::vec3(1));
  EXPECT_EQ(s.meshes[1].materials[0].albedo, glm::vec3(0.30f, 0.22f, 0.16f)) << "built-in bark";
  // maps are resampled to the layer size; colour maps keep their sRGB bytes
  const MaterialLayer& bark = s.layers[static_cast<size_t>(s.meshes[0].materials[0].layer)];
  ASSERT_EQ(bark.albedo.size, kMaterialLayerSize);
  EXPECT_NEAR(bark.albedo.rgba[0], 90, 1);
  EXPECT_NEAR(bark.albedo.rgba[1], 60, 1);
  EXPECT_EQ(bark.normal.rgba[2], 255) << "flat normal where the set has none";
  const MaterialLayer& needle = s.layers[static_cast<size_t>(s.meshes[0].materials[1].layer)];
  EXPECT_NEAR(needle.albedo.rgba[3], 200, 1) << "coverage kept";

  // the maps are part of the content hash (frame fingerprints)
  EXPECT_NE(s.content_hash, before);
  const auto with_set = s.content_hash;
  write_png(dir / "soil.png", 101, 80, 50);
  attach_material_set(s, dir / "materials.json");
  EXPECT_NE(s.content_hash, with_set);
}

TEST(render_material_layers, a_missing_map_is_an_io_error) {
  fs::path dir = fresh_dir("layers_missing");
  write_set(dir, {entry("terrain", "terrain", {{"albedo", "nope.png"}}, false)});
  RenderScene s;
  RenderMesh ground;
  ground.mesh.name = "tile";
  ground.mesh.primitives = {quad("terrain")};
  s.meshes = {ground};
  EXPECT_THROW(attach_material_set(s, dir / "materials.json"), sylva::IoError);
}

// The translucency term takes its colour from the set's translucency map and its weights
// from the HL2 map: a red map brightens only red, a blue one only blue, HL2 = 0 nothing.
TEST(render_material_layers, leaf_translucency_uses_the_colour_and_hl2_maps) {
  const int w = 96, h = 64;
  const std::string args =
      " --scene " + scene_file("leaf") + " --set render.width=96 --set render.height=64 --set render.camera.mode=fixed"
      " --set 'render.camera.start_position=[0, 2, -2.5]' --set render.camera.start_yaw=0"
      " --set render.camera.start_pitch=0 --set 'render.sun_direction=[0, 0.5, 1]'"
      " --set render.ssao.enabled=false --set render.scattering.enabled=false --set render.preview=false";
  auto render = [&](const std::string& name, const fs::path& set, bool on) {
    fs::path dir = fresh_dir(name);
    int rc = run_render(args + " --materials " + set.string() + " --set render.translucency.enabled=" +
                            (on ? "true" : "false") + " -o " + dir.string(),
                        "", dir / "log.txt");
    EXPECT_EQ(rc, 0) << read_bytes(dir / "log.txt");
    return read_exr(dir / "frame.0001.exr");
  };
  auto gain = [&](const ExrFrame& on, const ExrFrame& off, int c) {
    double s = 0;
    for (int y = h / 2 - 3; y < h / 2 + 3; ++y)
      for (int x = w / 2 - 3; x < w / 2 + 3; ++x) s += on.rgba[on.at(x, y) * 4 + c] - off.rgba[off.at(x, y) * 4 + c];
    return s / 36;
  };
  const fs::path red = leaf_set("tl_set_red", 255, 0, 0, 255);
  ExrFrame red_off = render("tl_set_red_off", red, false), red_on = render("tl_set_red_on", red, true);
  ASSERT_EQ(red_on.cls[red_on.at(w / 2, h / 2)], 3u);
  // beta sqrt(3/2pi) tau c_t c_S with tau = hl2 sqrt(3) |l.n|, l.n = -2/sqrt(5), c_t = (1, 0, 0)
  const double tau = std::sqrt(3.0) * 2 / std::sqrt(5.0);
  const double expected_red = 0.1 * std::sqrt(3 / (2 * kPi)) * tau * 3.8;
  EXPECT_NEAR(gain(red_on, red_off, 0), expected_red, 0.1 * expected_red);
  EXPECT_NEAR(gain(red_on, red_off, 1), 0.0, 1e-4);
  EXPECT_NEAR(gain(red_on, red_off, 2), 0.0, 1e-4);

  const fs::path blue = leaf_set("tl_set_blue", 0, 0, 255, 255);
  ExrFrame blue_off = render("tl_set_blue_off", blue, false), blue_on = render("tl_set_blue_on", blue, true);
  EXPECT_NEAR(gain(blue_on, blue_off, 0), 0.0, 1e-4);
  EXPECT_GT(gain(blue_on, blue_off, 2), 0.5 * expected_red * 3.2 / 3.8);

  const fs::path none = leaf_set("tl_set_nohl2", 255, 255, 255, 0);
  ExrFrame none_off = render("tl_set_nohl2_off", none, false), none_on = render("tl_set_nohl2_on", none, true);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(gain(none_on, none_off, c), 0.0, 1e-4) << "HL2 = 0: no transmission";
}
