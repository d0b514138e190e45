#include "tests/support/render_scenes.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "pipeline/core/rng.h"

namespace sylva::test {

namespace {

constexpr double kPi = 3.14159265358979323846;

void add_quad(MeshPrimitive& p, glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 d, glm::vec3 n,
              glm::vec3 t) {
  uint32_t base = static_cast<uint32_t>(p.positions.size());
  for (glm::vec3 v : {a, b, c, d}) p.positions.push_back(v), p.normals.push_back(n);
  for (int i = 0; i < 4; ++i) p.tangents.emplace_back(t, 1.0f);
  p.uvs.insert(p.uvs.end(), {{0, 0}, {1, 0}, {1, 1}, {0, 1}});
  p.indices.insert(p.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
}

// Open tapered cylinder along +y (outward normals, CCW from outside).
void add_cylinder(MeshPrimitive& p, const glm::mat4& m, double r0, double r1, double h, int sides,
                  int rings = 1) {
  uint32_t base = static_cast<uint32_t>(p.positions.size());
  glm::mat3 nm(m);
  for (int j = 0; j <= rings; ++j) {
    double v = double(j) / rings, r = r0 + (r1 - r0) * v;
    for (int i = 0; i <= sides; ++i) {
      double a = 2 * kPi * i / sides;
      glm::vec3 dir(std::sin(a), 0, std::cos(a));
      glm::vec3 pos(glm::vec3(r * dir.x, h * v, r * dir.z));
      p.positions.push_back(glm::vec3(m * glm::vec4(pos, 1)));
      glm::vec3 n = glm::normalize(nm * glm::vec3(dir.x, (r0 - r1) / h, dir.z));
      p.normals.push_back(n);
      glm::vec3 t = glm::normalize(nm * glm::vec3(std::cos(a), 0, -std::sin(a)));
      t = glm::normalize(t - n * glm::dot(n, t));
      p.tangents.emplace_back(t, 1.0f);
      p.uvs.emplace_back(float(i) / sides * 2.0f, float(h * v / (2 * kPi * std::max(r0, 0.05)) * 2.0));
    }
  }
  const uint32_t row = static_cast<uint32_t>(sides + 1);
  for (int j = 0; j < rings; ++j)
    for (int i = 0; i < sides; ++i) {
      uint32_t a = base + j * row + i, b = a + 1, c = a + row, d = c + 1;
      p.indices.insert(p.indices.end(), {a, b, d, a, d, c});
    }
}

MeshPrimitive primitive(const std::string& material) {
  MeshPrimitive p;
  p.material = material;
  return p;
}

Mesh single(const std::string& name, MeshPrimitive p) {
  Mesh m;
  m.name = name;
  m.primitives.push_back(std::move(p));
  return m;
}

Mesh plane_mesh(double half, double y, const std::string& material) {
  MeshPrimitive p = primitive(material);
  float h = static_cast<float>(half), yy = static_cast<float>(y);
  add_quad(p, {-h, yy, h}, {h, yy, h}, {h, yy, -h}, {-h, yy, -h}, {0, 1, 0}, {1, 0, 0});
  return single("plane", std::move(p));
}

glm::vec3 forest_normal(double x, double z) {
  const double e = 0.05;
  double dx = (forest_height(x + e, z) - forest_height(x - e, z)) / (2 * e);
  double dz = (forest_height(x, z + e) - forest_height(x, z - e)) / (2 * e);
  return glm::normalize(glm::vec3(-dx, 1, -dz));
}

Mesh terrain_tile(double x0, double z0, double w, int nv, const std::string& name) {
  MeshPrimitive p = primitive("terrain");
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nv; ++i) {
      double x = x0 + w * i / (nv - 1), z = z0 + w * j / (nv - 1);
      p.positions.emplace_back(x, forest_height(x, z), z);
      glm::vec3 n = forest_normal(x, z);
      p.normals.push_back(n);
      glm::vec3 t = glm::normalize(glm::vec3(1, 0, 0) - n * n.x);
      p.tangents.emplace_back(t, 1.0f);
      p.uvs.emplace_back(x * 0.25, z * 0.25);
    }
  for (int j = 0; j + 1 < nv; ++j)
    for (int i = 0; i + 1 < nv; ++i) {
      uint32_t a = j * nv + i, b = a + 1, c = a + nv, d = c + 1;
      // CCW seen from above (+y): a(x,z) → c(x,z+1) → b(x+1,z)
      p.indices.insert(p.indices.end(), {a, c, b, b, c, d});
    }
  Mesh m = single(name, std::move(p));
  // As the terrain stage writes its tiles: the bounds give every tile of a level the same
  // quantisation grid (mesh .glb version 2), so neighbours keep their shared edges bitwise.
  m.extras["bounds"] = {x0, z0, x0 + w, z0 + w};
  return m;
}

// A synthetic tree: tapered trunk, a few branches, leaf cards in an ellipsoidal crown.
Mesh tree_mesh(uint64_t seed, int variant, bool high) {
  RandomStream rs(seed, {hash64("render.builtin.tree"), static_cast<uint64_t>(variant)});
  Mesh mesh;
  mesh.name = "tree_" + std::to_string(variant) + (high ? "_lod0" : "_lod1");
  MeshPrimitive bark = primitive("bark"), leaves = primitive("leaf");
  const double height = 9 + 5 * rs.next_double(), radius = 0.22 + 0.1 * rs.next_double();
  const int sides = high ? 16 : 6;
  add_cylinder(bark, glm::mat4(1), radius, radius * 0.25, height, sides, high ? 6 : 2);
  const double crown_y = height * 0.62, crown_h = height * 0.5, crown_r = 2.2 + 1.3 * rs.next_double();
  const int branches = 7;
  for (int b = 0; b < branches; ++b) {
    double y = height * (0.4 + 0.45 * b / branches), yaw = 2 * kPi * rs.next_double();
    glm::mat4 m = glm::translate(glm::mat4(1), glm::vec3(0, y, 0));
    m = glm::rotate(m, float(yaw), glm::vec3(0, 1, 0));
    m = glm::rotate(m, float(0.9 + 0.4 * rs.next_double()), glm::vec3(1, 0, 0));
    add_cylinder(bark, m, radius * 0.35, radius * 0.08, crown_r * 0.9, high ? 8 : 4, 1);
  }
  const int leaf_count = high ? 5000 : 1600;
  const float leaf_size = high ? 0.22f : 0.36f;
  for (int i = 0; i < leaf_count; ++i) {
    // uniform in the crown ellipsoid
    glm::dvec3 q;
    do q = {rs.uniform(-1, 1), rs.uniform(-1, 1), rs.uniform(-1, 1)};
    while (glm::dot(q, q) > 1);
    glm::vec3 c(q.x * crown_r, crown_y + q.y * crown_h * 0.5, q.z * crown_r);
    double a = 2 * kPi * rs.next_double(), e = rs.uniform(-0.8, 0.8);
    glm::vec3 n(std::cos(e) * std::sin(a), std::sin(e), std::cos(e) * std::cos(a));
    glm::vec3 t = glm::normalize(glm::cross(glm::vec3(0, 1, 0), n) + glm::vec3(0.001f, 0, 0));
    t = glm::normalize(t - n * glm::dot(n, t));  // unit tangent ⟂ normal (glTF)
    glm::vec3 bt = glm::cross(n, t);
    float s = leaf_size * static_cast<float>(0.8 + 0.4 * rs.next_double());
    add_quad(leaves, c - t * s * 0.5f, c + t * s * 0.5f, c + t * s * 0.5f + bt * s * 1.6f,
             c - t * s * 0.5f + bt * s * 1.6f, n, t);
  }
  leaves.double_sided = leaves.alpha_mask = true;
  mesh.primitives.push_back(std::move(bark));
  mesh.primitives.push_back(std::move(leaves));
  return mesh;
}

// Crossed billboards: `boards` upright quads rotated about y (the seed's grass/ferns).
Mesh crossed_board(const std::string& material, int boards, float w, float h) {
  MeshPrimitive p = primitive(material);
  for (int i = 0; i < boards; ++i) {
    double a = kPi * i / boards;
    glm::vec3 t(std::cos(a), 0, -std::sin(a)), n(std::sin(a), 0, std::cos(a));
    add_quad(p, -t * w * 0.5f, t * w * 0.5f, t * w * 0.5f + glm::vec3(0, h, 0),
             -t * w * 0.5f + glm::vec3(0, h, 0), n, t);
  }
  p.double_sided = p.alpha_mask = true;
  return single(material + "_boards", std::move(p));
}

Mesh rock_mesh() {
  MeshPrimitive p = primitive("rock");
  const int rings = 6, sides = 10;
  for (int j = 0; j <= rings; ++j)
    for (int i = 0; i <= sides; ++i) {
      double th = kPi * 0.5 * j / rings, ph = 2 * kPi * i / sides;
      glm::vec3 n(std::cos(th) * std::sin(ph), std::sin(th), std::cos(th) * std::cos(ph));
      p.positions.push_back(n * glm::vec3(0.5f, 0.35f, 0.4f));
      p.normals.push_back(glm::normalize(n / glm::vec3(0.5f, 0.35f, 0.4f)));
      glm::vec3 t(std::cos(ph), 0, -std::sin(ph));
      glm::vec3 nn = p.normals.back();
      p.tangents.emplace_back(glm::normalize(t - nn * glm::dot(nn, t) + glm::vec3(1e-4f)), 1.0f);
      p.uvs.emplace_back(float(i) / sides * 2, float(j) / rings);
    }
  for (int j = 0; j < rings; ++j)
    for (int i = 0; i < sides; ++i) {
      uint32_t a = j * (sides + 1) + i, b = a + 1, c = a + sides + 1, d = c + 1;
      p.indices.insert(p.indices.end(), {a, b, d, a, d, c});
    }
  return single("rock", std::move(p));
}

Mesh fallen_leaf_mesh() {
  MeshPrimitive p = primitive("fallen_leaf");
  add_quad(p, {-0.06f, 0.01f, -0.1f}, {0.06f, 0.01f, -0.1f}, {0.06f, 0.01f, 0.1f},
           {-0.06f, 0.01f, 0.1f}, {0, 1, 0}, {1, 0, 0});
  std::swap(p.indices[1], p.indices[2]);  // face +y
  std::swap(p.indices[4], p.indices[5]);
  p.double_sided = p.alpha_mask = true;
  return single("fallen_leaf", std::move(p));
}

TestModel tree_model(const std::string& name, std::vector<Mesh> lods, const std::string& species = "",
                     int variant = 0) {
  TestModel m;
  m.kind = scene::ModelKind::kTree;
  m.name = name;
  m.species = species;
  m.variant = variant;
  m.lods = std::move(lods);
  return m;
}

scene::TreeInstance tree_at(uint32_t model, uint32_t plant_id, const glm::dvec3& position, double yaw,
                            double scale, float height) {
  scene::TreeInstance t;
  t.model = model;
  t.plant_id = plant_id;
  t.position = position;
  t.rotation = glm::angleAxis(yaw, glm::dvec3(0, 1, 0));
  t.scale = scale;
  t.height = height;
  t.crown_radius = static_cast<float>(0.25 * height);
  return t;
}

}  // namespace

double forest_height(double x, double z) {
  return 1.6 * std::sin(0.061 * x + 0.3) * std::cos(0.047 * z - 0.2) +
         0.7 * std::sin(0.13 * x - 0.11 * z + 1.1) + 0.25 * std::sin(0.37 * x + 0.29 * z);
}

TestScene plane_scene(double half_size, double y) {
  TestScene s;
  s.width = 2 * half_size;
  s.depth = 0;
  s.tiles[0] = plane_mesh(half_size, y, "plain");
  return s;
}

TestScene trunk_scene() {
  TestScene s = plane_scene(2000);
  MeshPrimitive p = primitive("bark");
  add_cylinder(p, glm::mat4(1), 0.5, 0.5, 20, 96, 1);
  s.models.push_back(tree_model("trunk", {single("trunk", std::move(p))}, "trunk"));
  s.trees.push_back(tree_at(0, 42, {0, 0, 6}, 0, 1, 20));
  return s;
}

TestScene corner_scene() {
  TestScene s;
  s.width = 20;
  MeshPrimitive p = primitive("plain");
  p.double_sided = true;
  // floor 20 m square, walls 6 m long and 3 m high along +x (z = 0) and +z (x = 0)
  add_quad(p, {-10, 0, 10}, {10, 0, 10}, {10, 0, -10}, {-10, 0, -10}, {0, 1, 0}, {1, 0, 0});
  add_quad(p, {0, 0, 0}, {6, 0, 0}, {6, 3, 0}, {0, 3, 0}, {0, 0, 1}, {1, 0, 0});
  add_quad(p, {0, 0, 6}, {0, 0, 0}, {0, 3, 0}, {0, 3, 6}, {1, 0, 0}, {0, 0, -1});
  s.tiles[0] = single("corner", std::move(p));
  return s;
}

TestScene leaf_scene(bool occluder) {
  TestScene s;
  s.width = 20;
  MeshPrimitive p = primitive("leaf");
  p.double_sided = true;
  add_quad(p, {0.5f, 1.5f, 0}, {-0.5f, 1.5f, 0}, {-0.5f, 2.5f, 0}, {0.5f, 2.5f, 0}, {0, 0, -1},
           {-1, 0, 0});
  s.models.push_back(tree_model("leaf", {single("leaf", std::move(p))}));
  s.trees.push_back(tree_at(0, 7, {0, 0, 0}, 0, 1, 2.5f));
  if (occluder) {
    MeshPrimitive q = primitive("plain");
    q.double_sided = true;
    add_quad(q, {3, 1.5f, 3}, {-3, 1.5f, 3}, {-3, 5.5f, 3}, {3, 5.5f, 3}, {0, 0, -1}, {-1, 0, 0});
    s.models.push_back(tree_model("board", {single("board", std::move(q))}));
    s.trees.push_back(tree_at(1, 8, {0, 0, 0}, 0, 1, 5.5f));
  }
  return s;
}

ForestSpec small_forest() {
  ForestSpec small;
  small.width = 30, small.depth = 2, small.tile_vertices = 40, small.trees = 12;
  small.tree_variants = 3, small.grass = 4000, small.ferns = 200, small.rocks = 20;
  small.fallen_leaves = 1500;
  return small;
}

TestScene forest_scene(const ForestSpec& spec, uint64_t seed) {
  TestScene s;
  s.width = spec.width;
  s.depth = spec.depth;
  const double half = spec.width / 2;
  // terrain: a tile per node at every level, at the same vertex count (as sylva-terrain)
  for (int level = 0, node = 0; level <= spec.depth; ++level) {
    const int side = 1 << level;
    const double w = spec.width / side;
    for (int j = 0; j < side; ++j)
      for (int i = 0; i < side; ++i, ++node)
        s.tiles[node] = terrain_tile(-half + i * w, -half + j * w, w, spec.tile_vertices,
                                     "L" + std::to_string(level) + "_" + std::to_string(i) + "_" +
                                         std::to_string(j));
  }
  // trees: pooled variants × 2 LODs, instances spread with a minimum spacing
  for (int v = 0; v < spec.tree_variants; ++v)
    s.models.push_back(tree_model("synthetic/s0/v" + std::to_string(v),
                                  {tree_mesh(seed, v, true), tree_mesh(seed, v, false)}, "synthetic", v));
  RandomStream trees(seed, {hash64("render.builtin.trees")});
  std::vector<glm::dvec2> placed;
  for (int id = 0; id < spec.trees; ++id) {
    glm::dvec2 p;
    for (int attempt = 0; attempt < 100; ++attempt) {
      p = {trees.uniform(-half + 2, half - 2), trees.uniform(-half + 2, half - 2)};
      bool ok = true;
      for (const auto& q : placed) ok = ok && glm::length(p - q) > 4.0;
      if (ok) break;
    }
    placed.push_back(p);
    int v = static_cast<int>(trees.uniform_int(0, spec.tree_variants - 1));
    double scale = 0.7 + 0.5 * trees.next_double(), yaw = 2 * kPi * trees.next_double();
    double y = forest_height(p.x, p.y) - 0.1;
    s.trees.push_back(tree_at(static_cast<uint32_t>(v), static_cast<uint32_t>(id), {p.x, y, p.y}, yaw,
                              scale, static_cast<float>(12 * scale)));
  }
  // ground cover
  uint32_t cover_id = 0;
  auto scatter = [&](const char* what, const std::string& name, Mesh mesh, int count, double smin,
                     double smax) {
    TestModel m;
    m.kind = scene::ModelKind::kGroundCover;
    m.name = m.species = name;
    m.lods = {std::move(mesh)};
    s.models.push_back(std::move(m));
    const uint32_t model = static_cast<uint32_t>(s.models.size() - 1);
    RandomStream rs(seed, {hash64(what)});
    for (int i = 0; i < count; ++i) {
      double x = rs.uniform(-half, half), z = rs.uniform(-half, half);
      const glm::dquat q = glm::angleAxis(2 * kPi * rs.next_double(), glm::dvec3(0, 1, 0));
      const float scale = static_cast<float>(rs.uniform(smin, smax));
      scene::CoverInstance c;
      c.model = model;
      c.id = cover_id++;
      c.position = glm::vec3(x, forest_height(x, z), z);
      c.rotation = glm::vec4(q.x, q.y, q.z, q.w);
      c.scale = glm::vec3(scale);
      s.cover.push_back(c);
    }
  };
  scatter("render.builtin.grass", "grass", crossed_board("grass", 3, 0.7f, 0.45f), spec.grass, 0.75, 1.25);
  scatter("render.builtin.fern", "fern", crossed_board("fern", 4, 0.9f, 0.8f), spec.ferns, 0.75, 1.25);
  scatter("render.builtin.rock", "rock", rock_mesh(), spec.rocks, 0.5, 1.5);
  scatter("render.builtin.fallen", "fallen_leaf", fallen_leaf_mesh(), spec.fallen_leaves, 0.75, 1.25);
  return s;
}

TestScene named_scene(const std::string& name, uint64_t seed) {
  if (name == "plane") return plane_scene();
  if (name == "trunk") return trunk_scene();
  if (name == "corner") return corner_scene();
  if (name == "leaf") return leaf_scene(false);
  if (name == "leaf-shadowed") return leaf_scene(true);
  if (name == "forest") return forest_scene(ForestSpec{}, seed);
  if (name == "forest-small") return forest_scene(small_forest(), seed);
  throw InputError(SourceLoc{"scene"}, "unknown test scene '" + name +
                                           "' (expected plane, trunk, corner, leaf, leaf-shadowed, "
                                           "forest or forest-small)");
}

}  // namespace sylva::test
