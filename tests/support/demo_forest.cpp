#include "tests/support/demo_forest.h"

#include <bit>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <zlib.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/materials/material_set.h"

namespace sylva::test {

using namespace sylva::exporter;

namespace {

constexpr float kPi = std::numbers::pi_v<float>;
const char* const kSpeciesNames[] = {"oak", "aspen", "pine", "birch", "beech", "poplar", "fir"};

// ---- PNG ---------------------------------------------------------------------------------

void put_u32be(std::string& s, uint32_t v) {
  for (int i = 3; i >= 0; --i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void chunk(std::string& png, const char* type, const std::string& data) {
  put_u32be(png, static_cast<uint32_t>(data.size()));
  std::string body = std::string(type, 4) + data;
  png += body;
  put_u32be(png, static_cast<uint32_t>(
                     crc32(0, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size()))));
}

// ---- mesh pieces -------------------------------------------------------------------------

// A tapered tube from `a` to `b` with `rings` × `segments` vertices (seam duplicated).
void add_tube(MeshPrimitive& p, glm::vec3 a, glm::vec3 b, float r0, float r1, int rings,
              int segments) {
  const glm::vec3 axis = glm::normalize(b - a);
  const glm::vec3 helper = std::abs(axis.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
  const glm::vec3 u = glm::normalize(glm::cross(axis, helper));
  const glm::vec3 v = glm::cross(axis, u);
  const float length = glm::length(b - a);
  const uint32_t base = static_cast<uint32_t>(p.positions.size());
  for (int i = 0; i < rings; ++i) {
    const float t = static_cast<float>(i) / static_cast<float>(rings - 1);
    const float r = r0 + (r1 - r0) * t;
    const glm::vec3 c = a + (b - a) * t;
    for (int j = 0; j <= segments; ++j) {
      const float phi = 2.0f * kPi * static_cast<float>(j) / static_cast<float>(segments);
      const glm::vec3 n = std::cos(phi) * u + std::sin(phi) * v;
      p.positions.push_back(c + r * n);
      p.normals.push_back(n);
      p.tangents.emplace_back(glm::cross(axis, n), 1.0f);
      p.uvs.emplace_back(static_cast<float>(j) / static_cast<float>(segments),
                         t * length / (2.0f * kPi * std::max(r0, 1e-3f)));
    }
  }
  const uint32_t row = static_cast<uint32_t>(segments + 1);
  for (uint32_t i = 0; i + 1 < static_cast<uint32_t>(rings); ++i)
    for (uint32_t j = 0; j < static_cast<uint32_t>(segments); ++j) {
      const uint32_t q = base + i * row + j;
      p.indices.insert(p.indices.end(), {q, q + 1, q + row, q + 1, q + row + 1, q + row});
    }
}

// A quad centred at c spanning ±ex, ±ey (normal = ex × ey).
void add_quad(MeshPrimitive& p, glm::vec3 c, glm::vec3 ex, glm::vec3 ey) {
  const glm::vec3 n = glm::normalize(glm::cross(ex, ey));
  const glm::vec4 t(glm::normalize(ex), 1.0f);
  const uint32_t base = static_cast<uint32_t>(p.positions.size());
  const glm::vec2 uv[4] = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
  const glm::vec3 corner[4] = {c - ex - ey, c + ex - ey, c + ex + ey, c - ex + ey};
  for (int k = 0; k < 4; ++k) {
    p.positions.push_back(corner[k]);
    p.normals.push_back(n);
    p.tangents.push_back(t);
    p.uvs.push_back(uv[k]);
  }
  p.indices.insert(p.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
}

struct TreeShape {
  float height, trunk_radius, crown_radius;
};

Mesh tree_mesh(const std::string& name, const TreeShape& s, uint64_t seed, int species, int lod,
               int vertices) {
  Mesh mesh;
  mesh.name = name;
  MeshPrimitive bark, leaf;
  bark.material = "bark";
  leaf.material = "leaf";
  leaf.double_sided = leaf.alpha_mask = true;
  const int bark_budget = vertices * 6 / 10, leaf_quads = std::max(4, vertices * 4 / 10 / 4);
  const int branches = 8;
  const int segments = std::max(3, static_cast<int>(std::sqrt(bark_budget / (branches + 4)) / 2));
  const int trunk_rings = std::max(2, bark_budget / 2 / (segments + 1));
  const int branch_rings = std::max(2, bark_budget / 2 / branches / (segments + 1));
  add_tube(bark, {0, -0.2f, 0}, {0, s.height, 0}, s.trunk_radius, s.trunk_radius * 0.15f,
           trunk_rings, segments);
  // Branches and leaves depend only on (seed, species): every LOD has the same silhouette.
  RandomStream rb(seed, {1, static_cast<uint64_t>(species)});
  for (int k = 0; k < branches; ++k) {
    const float h = s.height * static_cast<float>(rb.uniform(0.35, 0.85));
    const float az = static_cast<float>(rb.uniform(0, 2 * kPi));
    const glm::vec3 dir = glm::normalize(glm::vec3(std::cos(az), 0.6f, std::sin(az)));
    add_tube(bark, {0, h, 0}, glm::vec3(0, h, 0) + dir * s.crown_radius * 0.9f,
             s.trunk_radius * 0.35f, s.trunk_radius * 0.05f, branch_rings,
             std::max(3, segments / 2));
  }
  RandomStream rl(seed, {2, static_cast<uint64_t>(species), static_cast<uint64_t>(lod)});
  const float leaf_size = 0.12f * std::sqrt(static_cast<float>(1 << (2 * lod)));
  const glm::vec3 crown(0, s.height * 0.7f, 0);
  for (int k = 0; k < leaf_quads; ++k) {
    glm::vec3 d;
    do {
      d = {static_cast<float>(rl.uniform(-1, 1)), static_cast<float>(rl.uniform(-1, 1)),
           static_cast<float>(rl.uniform(-1, 1))};
    } while (glm::dot(d, d) > 1.0f);
    const glm::vec3 c = crown + d * glm::vec3(s.crown_radius, s.height * 0.3f, s.crown_radius);
    const float a = static_cast<float>(rl.uniform(0, 2 * kPi));
    const float tilt = static_cast<float>(rl.uniform(-0.8, 0.8));
    const glm::vec3 ex = leaf_size * glm::vec3(std::cos(a), 0, std::sin(a));
    const glm::vec3 ey = leaf_size * glm::normalize(glm::vec3(-std::sin(a) * tilt, 1.0f, std::cos(a) * tilt));
    add_quad(leaf, c, ex, ey);
  }
  mesh.primitives = {std::move(bark), std::move(leaf)};
  return mesh;
}

Mesh grass_mesh() {
  Mesh mesh;
  mesh.name = "grass";
  MeshPrimitive p;
  p.material = "grass";
  p.double_sided = p.alpha_mask = true;
  for (int k = 0; k < 3; ++k) {
    const float a = kPi * static_cast<float>(k) / 3.0f;
    add_quad(p, {0, 0.2f, 0}, 0.25f * glm::vec3(std::cos(a), 0, std::sin(a)), {0, 0.2f, 0});
  }
  mesh.primitives = {std::move(p)};
  return mesh;
}

glm::vec3 terrain_normal(float x, float z) {
  const float e = 0.05f;
  const float dx = (demo_height(x + e, z) - demo_height(x - e, z)) / (2 * e);
  const float dz = (demo_height(x, z + e) - demo_height(x, z - e)) / (2 * e);
  return glm::normalize(glm::vec3(-dx, 1.0f, -dz));
}

Mesh terrain_tile(const std::string& name, float x0, float z0, float size, int res) {
  Mesh mesh;
  mesh.name = name;
  MeshPrimitive p;
  p.material = "terrain";
  for (int j = 0; j <= res; ++j)
    for (int i = 0; i <= res; ++i) {
      const float x = x0 + size * static_cast<float>(i) / static_cast<float>(res);
      const float z = z0 + size * static_cast<float>(j) / static_cast<float>(res);
      const glm::vec3 n = terrain_normal(x, z);
      p.positions.emplace_back(x, demo_height(x, z), z);
      p.normals.push_back(n);
      const glm::vec3 t = glm::normalize(glm::vec3(1, 0, 0) - n * n.x);
      p.tangents.emplace_back(t, 1.0f);
      p.uvs.emplace_back(x / 4.0f, z / 4.0f);
    }
  const uint32_t row = static_cast<uint32_t>(res + 1);
  for (uint32_t j = 0; j < static_cast<uint32_t>(res); ++j)
    for (uint32_t i = 0; i < static_cast<uint32_t>(res); ++i) {
      const uint32_t q = j * row + i;
      p.indices.insert(p.indices.end(), {q, q + row, q + 1, q + 1, q + row, q + row + 1});
    }
  mesh.primitives = {std::move(p)};
  return mesh;
}

// ---- textures ----------------------------------------------------------------------------

void make_textures(const std::filesystem::path& dir, ExportScene& scene) {
  std::filesystem::create_directories(dir);
  const int n = 128;
  std::vector<uint8_t> bark(n * n * 3), leaf(n * n * 4), grass(n * n * 4), ground(n * n * 3);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const size_t i = static_cast<size_t>(y * n + x);
      const float fx = static_cast<float>(x) / n, fy = static_cast<float>(y) / n;
      const float ridge = 0.5f + 0.5f * std::sin(fx * 2 * kPi * 9 + 1.5f * std::sin(fy * 2 * kPi * 3));
      bark[3 * i + 0] = static_cast<uint8_t>(70 + 50 * ridge);
      bark[3 * i + 1] = static_cast<uint8_t>(52 + 35 * ridge);
      bark[3 * i + 2] = static_cast<uint8_t>(36 + 20 * ridge);
      // Leaf: an ellipse with a central vein; transparent outside.
      const float lx = (fx - 0.5f) / 0.32f, ly = (fy - 0.5f) / 0.48f;
      const bool inside = lx * lx + ly * ly < 1.0f;
      const bool vein = std::abs(fx - 0.5f) < 0.015f;
      leaf[4 * i + 0] = static_cast<uint8_t>(vein ? 120 : 60 + 40 * fy);
      leaf[4 * i + 1] = static_cast<uint8_t>(vein ? 160 : 110 + 60 * fy);
      leaf[4 * i + 2] = static_cast<uint8_t>(vein ? 70 : 35);
      leaf[4 * i + 3] = inside ? 255 : 0;
      // Grass billboard: blades whose height varies across the board.
      const float blade = 0.55f + 0.45f * std::abs(std::sin(fx * kPi * 7));
      const bool g = (1.0f - fy) < blade && std::abs(std::sin(fx * kPi * 21)) > 0.35f;
      grass[4 * i + 0] = static_cast<uint8_t>(70 + 60 * (1 - fy));
      grass[4 * i + 1] = static_cast<uint8_t>(120 + 70 * (1 - fy));
      grass[4 * i + 2] = 40;
      grass[4 * i + 3] = g ? 255 : 0;
      const float spot = 0.5f + 0.25f * std::sin(fx * 2 * kPi * 5) * std::sin(fy * 2 * kPi * 7);
      ground[3 * i + 0] = static_cast<uint8_t>(80 + 40 * spot);
      ground[3 * i + 1] = static_cast<uint8_t>(95 + 45 * spot);
      ground[3 * i + 2] = static_cast<uint8_t>(50 + 20 * spot);
    }
  auto write = [&](const char* material, int channels, const std::vector<uint8_t>& px) {
    const std::filesystem::path file = dir / dataset::material_map_name(material, "albedo");
    write_png(file, n, n, channels, px.data());
    scene.materials[material].base_color_texture = file;
  };
  write("bark", 3, bark);
  write("leaf", 4, leaf);
  write("grass", 4, grass);
  write("terrain", 3, ground);
}

}  // namespace

float demo_height(float x, float z) {
  return 2.5f * std::sin(0.045f * x) * std::cos(0.06f * z) + 0.6f * std::sin(0.21f * x + 0.13f * z);
}

void write_png(const std::filesystem::path& path, int width, int height, int channels,
               const uint8_t* pixels) {
  SYLVA_CHECK(channels == 3 || channels == 4);
  std::string raw;
  const size_t row = static_cast<size_t>(width) * static_cast<size_t>(channels);
  for (int y = 0; y < height; ++y) {
    raw.push_back('\0');  // filter: none
    raw.append(reinterpret_cast<const char*>(pixels) + static_cast<size_t>(y) * row, row);
  }
  uLongf zsize = compressBound(static_cast<uLong>(raw.size()));
  std::string z(zsize, '\0');
  SYLVA_CHECK(compress2(reinterpret_cast<Bytef*>(z.data()), &zsize,
                        reinterpret_cast<const Bytef*>(raw.data()), static_cast<uLong>(raw.size()),
                        9) == Z_OK);
  z.resize(zsize);
  std::string png = "\x89PNG\r\n\x1a\n";
  std::string ihdr;
  put_u32be(ihdr, static_cast<uint32_t>(width));
  put_u32be(ihdr, static_cast<uint32_t>(height));
  ihdr += std::string{8, static_cast<char>(channels == 4 ? 6 : 2), 0, 0, 0};
  chunk(png, "IHDR", ihdr);
  chunk(png, "IDAT", z);
  chunk(png, "IEND", "");
  write_file_atomic(path, png);
}

ExportScene make_demo_scene(const DemoSpec& spec, const std::filesystem::path& texture_dir) {
  ExportScene scene;
  scene.recipe_hash = "demo-" + std::to_string(spec.seed);
  auto material = [&](const char* name, float roughness, bool foliage) {
    MaterialDef& m = scene.materials[name];
    m.roughness = roughness;
    m.alpha_mask = m.double_sided = foliage;
  };
  material("bark", 0.95f, false);
  material("leaf", 0.7f, true);
  material("grass", 0.8f, true);
  material("terrain", 1.0f, false);
  if (!texture_dir.empty()) make_textures(texture_dir, scene);

  // ---- tree models: one per species, LOD k ~ 1/3^k of the vertices
  std::vector<TreeShape> shapes;
  for (int s = 0; s < spec.species; ++s) {
    RandomStream r(spec.seed, {0, static_cast<uint64_t>(s)});
    TreeShape shape{static_cast<float>(r.uniform(9, 18)), static_cast<float>(r.uniform(0.2, 0.4)),
                    static_cast<float>(r.uniform(2.0, 3.8))};
    shapes.push_back(shape);
    PooledModel m;
    m.name = std::string(kSpeciesNames[s % 7]) + (s >= 7 ? std::to_string(s / 7) : "") + "/stage2/v0";
    m.kind = ModelKind::kTree;
    int v = spec.lod0_vertices;
    for (int l = 0; l < spec.lods; ++l, v /= 3)
      m.lods.push_back(tree_mesh(m.name + "#lod" + std::to_string(l), shape, spec.seed, s, l, v));
    scene.models.push_back(std::move(m));
  }
  const uint32_t grass_model = static_cast<uint32_t>(scene.models.size());
  scene.models.push_back({"grass", ModelKind::kGroundCover, {grass_mesh()}});

  // ---- terrain tiles
  const float half = spec.world_size / 2, tile = spec.world_size / static_cast<float>(spec.tiles_per_side);
  for (int j = 0; j < spec.tiles_per_side; ++j)
    for (int i = 0; i < spec.tiles_per_side; ++i) {
      const std::string name = "tile_" + std::to_string(i) + "_" + std::to_string(j);
      scene.terrain.push_back({name, terrain_tile(name, -half + static_cast<float>(i) * tile,
                                                  -half + static_cast<float>(j) * tile, tile,
                                                  spec.tile_resolution)});
    }

  // ---- trees: one group per species
  std::vector<InstanceGroup> tree_groups(static_cast<size_t>(spec.species));
  for (int s = 0; s < spec.species; ++s) {
    tree_groups[static_cast<size_t>(s)].name = scene.models[static_cast<size_t>(s)].name;
    tree_groups[static_cast<size_t>(s)].model = static_cast<uint32_t>(s);
  }
  for (int t = 0; t < spec.trees; ++t) {
    RandomStream r(spec.seed, {3, static_cast<uint64_t>(t)});
    const int s = static_cast<int>(r.uniform_int(0, spec.species - 1));
    const float x = static_cast<float>(r.uniform(-half * 0.95, half * 0.95));
    const float z = static_cast<float>(r.uniform(-half * 0.95, half * 0.95));
    const float scale = static_cast<float>(r.uniform(0.8, 1.2));
    const float yaw = static_cast<float>(r.uniform(0, 2 * kPi));
    InstanceGroup& g = tree_groups[static_cast<size_t>(s)];
    g.instances.push_back({{x, demo_height(x, z), z}, glm::angleAxis(yaw, glm::vec3(0, 1, 0)),
                           glm::vec3(scale)});
    const TreeShape& shape = shapes[static_cast<size_t>(s)];
    g.plants.push_back({static_cast<uint32_t>(t + 1), kSpeciesNames[s % 7],
                        static_cast<float>(r.uniform(20, 90)), 2u, shape.height * scale,
                        shape.crown_radius * scale});
  }
  for (InstanceGroup& g : tree_groups)
    if (!g.instances.empty()) scene.groups.push_back(std::move(g));

  // ---- grass: one group per terrain tile
  const int tiles = spec.tiles_per_side * spec.tiles_per_side;
  for (int k = 0; k < tiles; ++k) {
    const int count = spec.grass / tiles + (k < spec.grass % tiles ? 1 : 0);
    if (count == 0) continue;
    InstanceGroup g;
    g.name = "grass@" + scene.terrain[static_cast<size_t>(k)].name;
    g.model = grass_model;
    const float x0 = -half + static_cast<float>(k % spec.tiles_per_side) * tile;
    const float z0 = -half + static_cast<float>(k / spec.tiles_per_side) * tile;
    for (int i = 0; i < count; ++i) {
      RandomStream r(spec.seed, {4, static_cast<uint64_t>(k), static_cast<uint64_t>(i)});
      const float x = x0 + static_cast<float>(r.uniform(0, tile));
      const float z = z0 + static_cast<float>(r.uniform(0, tile));
      g.instances.push_back({{x, demo_height(x, z), z},
                             glm::angleAxis(static_cast<float>(r.uniform(0, 2 * kPi)), glm::vec3(0, 1, 0)),
                             glm::vec3(static_cast<float>(r.uniform(0.7, 1.3)))});
    }
    scene.groups.push_back(std::move(g));
  }
  return scene;
}

namespace {
TestScene to_test_scene(const DemoSpec& spec, const ExportScene& e) {
  const int side = spec.tiles_per_side;
  SYLVA_CHECK(side >= 1 && std::has_single_bit(static_cast<unsigned>(side)));
  TestScene s;
  s.width = spec.world_size;
  s.depth = std::countr_zero(static_cast<unsigned>(side));
  const int64_t first_leaf = scene::Scene::node_count(s.depth - 1);
  for (size_t k = 0; k < e.terrain.size(); ++k) s.tiles[first_leaf + static_cast<int64_t>(k)] = e.terrain[k].mesh;
  for (const PooledModel& m : e.models) {
    TestModel t;
    t.name = m.name;
    t.lods = m.lods;
    if (m.kind == ModelKind::kTree) {
      t.kind = scene::ModelKind::kTree;
      t.species = m.name.substr(0, m.name.find('/'));
      t.growth_stage = 2;
    } else {
      t.kind = scene::ModelKind::kGroundCover;
      t.species = m.name;
    }
    s.models.push_back(std::move(t));
  }
  uint32_t cover_id = 0;
  for (const InstanceGroup& g : e.groups)
    for (size_t i = 0; i < g.instances.size(); ++i) {
      const InstanceTransform& x = g.instances[i];
      if (!g.plants.empty()) {
        const PlantInfo& p = g.plants[i];
        scene::TreeInstance t;
        t.model = g.model;
        t.plant_id = p.plant_id;
        t.position = glm::dvec3(x.translation);
        t.rotation = glm::dquat(x.rotation);
        t.scale = x.scale.x;
        t.age = p.age;
        t.height = p.height;
        t.crown_radius = p.crown_radius;
        s.trees.push_back(t);
      } else {
        scene::CoverInstance c;
        c.model = g.model;
        c.id = cover_id++;
        c.position = x.translation;
        c.rotation = glm::vec4(x.rotation.x, x.rotation.y, x.rotation.z, x.rotation.w);
        c.scale = x.scale;
        s.cover.push_back(c);
      }
    }
  return s;
}
}  // namespace

TestScene demo_test_scene(const DemoSpec& spec) { return to_test_scene(spec, make_demo_scene(spec, {})); }

std::filesystem::path write_demo_dataset(const DemoSpec& spec, const std::filesystem::path& dir) {
  const std::filesystem::path materials_dir = dir / dataset::kMaterialsDir;
  const ExportScene e = make_demo_scene(spec, materials_dir);
  materials::MaterialSet set;
  for (const auto& [name, def] : e.materials) {  // std::map: sorted by name, as the set is
    materials::MaterialEntry m;
    m.name = m.kind = name;
    m.width = m.height = 128;
    m.tileable = !def.alpha_mask;
    if (!def.base_color_texture.empty()) m.maps["albedo"] = def.base_color_texture.filename().string();
    m.roughness_factor = def.roughness;
    m.metallic_factor = def.metallic;
    m.alpha_mode = def.alpha_mask ? "MASK" : "OPAQUE";
    m.alpha_cutoff = def.alpha_cutoff;
    m.double_sided = def.double_sided;
    set.materials.push_back(std::move(m));
  }
  write_file_atomic(dir / dataset::material_set_path(), materials::material_set_json(set));
  return write_scene_dataset(to_test_scene(spec, e), dir);
}

}  // namespace sylva::test
