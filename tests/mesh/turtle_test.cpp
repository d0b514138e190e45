// The turtle (stages/mesh/turtle.h, TURTLE.md): the paper's figure, rotations, tropism,
// brackets, closing, sub-models and errors, on hand-written module strings.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>

#include "mesh_test_util.h"
#include "pipeline/core/error.h"
#include "stages/mesh/tree_mesh.h"
#include "stages/mesh/turtle.h"

using namespace sylva;
using namespace sylva::mesh;

namespace {
ModuleString mods(const std::string& text) { return parse_module_text(text, "test"); }
Skeleton run(const std::string& text, uint32_t sub_models = 1) {
  TurtleOptions o;
  o.sub_model_count = sub_models;
  return interpret(mods(text), o);
}
void expect_near(const glm::dvec3& a, const glm::dvec3& b, double eps = 1e-12) {
  EXPECT_NEAR(a.x, b.x, eps);
  EXPECT_NEAR(a.y, b.y, eps);
  EXPECT_NEAR(a.z, b.z, eps);
}
}  // namespace

// The seed paper's F(1)!(0.6)F(1)F(1): four rings on the y axis, the last two of radius 0.6
// (radius convention; the initial radius is 0.5), N = 6 → 4 × 7 vertices (seam duplicated),
// 3 segments × 12 triangles.
TEST(mesh_turtle, paper_figure_rings_vertices_positions) {
  Skeleton s = run("F(1)!(0.6)F(1)F(1)");
  ASSERT_EQ(s.rings.size(), 4u);
  const double radius[] = {0.5, 0.5, 0.6, 0.6};
  for (int k = 0; k < 4; ++k) {
    expect_near(s.rings[static_cast<size_t>(k)].center, {0, k, 0});
    EXPECT_EQ(s.rings[static_cast<size_t>(k)].radius, radius[k]);
    EXPECT_EQ(s.rings[static_cast<size_t>(k)].prev, k - 1);
  }
  SpeciesGeometry g;
  MeshPrimitive bark = build_bark(s, 6, 1.0, g);
  ASSERT_EQ(bark.positions.size(), 28u);
  ASSERT_EQ(bark.indices.size(), 3u * 36);
  // Vertex j of ring k: (r sin θ_j, k, r cos θ_j), θ_j = 2πj/6 (axis_a = +z, axis_b = +x).
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j <= 6; ++j) {
      double th = 2 * std::numbers::pi * j / 6;
      glm::vec3 want(static_cast<float>(radius[k] * std::sin(th)), static_cast<float>(k),
                     static_cast<float>(radius[k] * std::cos(th)));
      glm::vec3 got = bark.positions[static_cast<size_t>(k * 7 + j)];
      EXPECT_NEAR(got.x, want.x, 1e-6) << k << "," << j;
      EXPECT_NEAR(got.y, want.y, 1e-6) << k << "," << j;
      EXPECT_NEAR(got.z, want.z, 1e-6) << k << "," << j;
    }
  // Normals point outwards (a tube, not inside-out) and are unit; the seam is continuous.
  for (size_t i = 0; i < bark.positions.size(); ++i) {
    glm::vec3 radial = bark.positions[i] - glm::vec3(0, bark.positions[i].y, 0);
    EXPECT_GT(glm::dot(bark.normals[i], radial), 0) << i;
    EXPECT_NEAR(glm::length(bark.normals[i]), 1, 1e-6);
  }
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(bark.normals[static_cast<size_t>(k * 7)], bark.normals[static_cast<size_t>(k * 7 + 6)]);
    EXPECT_EQ(bark.uvs[static_cast<size_t>(k * 7 + 6)].x, static_cast<float>(g.bark_texture_repeats));
  }
  // Bark v is the arc length in metres / bark_texture_length: no stretching per segment.
  EXPECT_FLOAT_EQ(bark.uvs[3 * 7].y, 3.0f / static_cast<float>(g.bark_texture_length));
}

TEST(mesh_turtle, rotations_follow_abop_conventions) {
  // + yaws about up (0,0,1): heading (0,1,0) -> (-sin d, cos d, 0).
  Skeleton s = run("+(90)F(1)");
  expect_near(s.rings.back().center, {-1, 0, 0});
  // & pitches towards -up: (0,1,0) -> (0, cos d, -sin d).
  s = run("&(90)F(1)");
  expect_near(s.rings.back().center, {0, 0, -1});
  // - and ^ are the inverses; | turns around.
  s = run("-(90)F(1)");
  expect_near(s.rings.back().center, {1, 0, 0});
  s = run("^(90)F(1)");
  expect_near(s.rings.back().center, {0, 0, 1});
  s = run("|F(1)");
  expect_near(s.rings.back().center, {0, -1, 0});
  // Roll changes where a later pitch goes, not the heading, and never twists the ring.
  s = run("/(90)&(90)F(1)");  // up becomes (1,0,0); pitching moves H towards -up
  expect_near(s.rings.back().center, {-1, 0, 0});
  s = run("F(1)/(90)F(1)");
  expect_near(s.rings[1].axis_a, s.rings[2].axis_a);
  // $ resets the heading to world up.
  s = run("&(70)+(20)F(1)$F(1)");
  expect_near(s.rings.back().center - s.rings[s.rings.size() - 2].center, {0, 1, 0});
}

// Tropism: after a move, H rotates towards T by α = e·|H × T| (ABOP eq. 2.4).
TEST(mesh_turtle, tropism_bends_by_the_stated_angle) {
  Skeleton s = run("T(1,0,0,0.2)F(1)F(1)");
  double a = 0.2;  // |H × T| = 1
  expect_near(s.rings[2].center - s.rings[1].center, {std::sin(a), std::cos(a), 0});
  // The joint ring is mitred: perpendicular to the bisector of both segments.
  expect_near(s.rings[1].heading, {std::sin(a / 2), std::cos(a / 2), 0});
  EXPECT_NEAR(glm::dot(s.rings[1].axis_a, s.rings[1].heading), 0, 1e-12);
  EXPECT_NEAR(glm::dot(s.rings[1].axis_b, s.rings[1].heading), 0, 1e-12);
  // At 45° between H and T: α = e·sin 45°.
  Skeleton t = run("T(0.70710678118654752,0.70710678118654752,0,0.3)F(1)F(1)");
  double a1 = 0.3 * std::sin(std::numbers::pi / 4);
  glm::dvec3 h1(std::sin(a1), std::cos(a1), 0);
  expect_near(t.rings[2].center - t.rings[1].center, h1, 1e-12);
  // The second segment bends again by e·|h1 × T|: the third segment shows it.
  double a2 = 0.3 * std::sin(std::numbers::pi / 4 - a1);
  Skeleton t3 = run("T(0.70710678118654752,0.70710678118654752,0,0.3)F(1)F(1)F(1)");
  expect_near(t3.rings[3].center - t3.rings[2].center, {std::sin(a1 + a2), std::cos(a1 + a2), 0}, 1e-12);
  // T(0) switches it off; parallel H and T never produce NaN.
  Skeleton off = run("T(1,0,0,0.2)T(0)F(1)F(1)");
  expect_near(off.rings.back().center, {0, 2, 0});
  Skeleton par = run("T(0,1,0,0.5)F(1)F(1)");
  expect_near(par.rings.back().center, {0, 2, 0});
}

TEST(mesh_turtle, brackets_restore_state_exactly) {
  std::string prefix = "F(1)+(30)&(20)/(10)!(0.3)T(0.2,-1,0,0.05)F(1)";
  std::string branch = "[+(45)&(33)/(12)!(0.1)T(0)F(2)f(1)$F(1)%!(0.7)]";
  Skeleton a = run(prefix + "F(1)");
  Skeleton b = run(prefix + branch + "F(1)");
  const CrossSection& ra = a.rings.back();
  const CrossSection& rb = b.rings.back();
  EXPECT_EQ(ra.center, rb.center);
  EXPECT_EQ(ra.heading, rb.heading);
  EXPECT_EQ(ra.axis_a, rb.axis_a);
  EXPECT_EQ(ra.axis_b, rb.axis_b);
  EXPECT_EQ(ra.radius, rb.radius);
  EXPECT_EQ(ra.length, rb.length);
  // The parent strip continues from its own last ring; the child started its own strip.
  EXPECT_EQ(b.rings[static_cast<size_t>(rb.prev)].center, a.rings[static_cast<size_t>(ra.prev)].center);
  size_t starts = 0;
  for (const auto& r : b.rings) starts += r.prev < 0;
  EXPECT_EQ(starts, 3u);  // trunk, child, child after f
}

TEST(mesh_turtle, close_makes_a_cone_tip_and_radius_never_reaches_zero) {
  Skeleton s = run("F(1)%");
  ASSERT_EQ(s.rings.size(), 3u);
  EXPECT_EQ(s.rings[2].radius, 0);
  EXPECT_EQ(s.closed_count(), 1u);
  SpeciesGeometry g;
  MeshPrimitive bark = build_bark(s, 6, 1.0, g);
  EXPECT_EQ(bark.indices.size() / 3, 12u + 6u);  // one segment + a fan of N
  EXPECT_EQ(bark.positions.size(), 7u + 7u + 6u);
  // `!` with zero, negative or tiny radii is clamped to the minimum: no zero ring, no NaN.
  TurtleOptions o;
  o.min_radius = 1e-3;
  Skeleton z = interpret(mods("F(1)!(0)F(1)!(-2)F(1)!(1e-9)F(1)"), o);
  EXPECT_EQ(z.clamped_radii, 3u);
  for (size_t i = 1; i < z.rings.size(); ++i) EXPECT_EQ(z.rings[i].radius, i == 1 ? 0.5 : 1e-3);
  MeshPrimitive zb = build_bark(z, 6, 1.0, g);
  for (size_t i = 0; i < zb.positions.size(); ++i) {
    EXPECT_TRUE(std::isfinite(zb.positions[i].x + zb.normals[i].x + zb.tangents[i].x));
    EXPECT_NEAR(glm::length(zb.normals[i]), 1, 1e-5);
  }
}

TEST(mesh_turtle, leaves_on_a_spiral_around_the_segment) {
  Skeleton s = run("!(0.1)F(2, 10, 0, 140, 40)");
  ASSERT_EQ(s.instances.size(), 10u);
  for (const auto& in : s.instances) {
    EXPECT_GT(in.position.y, 0);
    EXPECT_LT(in.position.y, 2);
    EXPECT_NEAR(std::hypot(in.position.x, in.position.z), 0.1, 1e-9);  // on the bark
    EXPECT_NEAR(glm::length(in.heading), 1, 1e-12);
    EXPECT_NEAR(glm::length(in.up), 1, 1e-12);
    EXPECT_NEAR(glm::dot(in.heading, in.up), 0, 1e-12);
    // leaning 40° away from the stem
    EXPECT_NEAR(std::acos(in.heading.y) * 180 / std::numbers::pi, 40, 1e-9);
  }
  // ~ injects at the turtle: x along the heading, y along the up vector.
  Skeleton t = run("F(1)+(90)~(0)");
  ASSERT_EQ(t.instances.size(), 1u);
  expect_near(t.instances[0].position, {0, 1, 0});
  expect_near(t.instances[0].heading, {-1, 0, 0});
  expect_near(t.instances[0].up, {0, 0, 1});
  // n_l <= 0 draws no sub-models.
  EXPECT_TRUE(run("F(1, 0, 0, 140, 40)F(1,-3,7,1,1)").instances.empty());
}

TEST(mesh_turtle, unknown_symbols_skipped_bad_arity_is_an_error) {
  Skeleton a = run("A(1,2)F(1)B X(3)[C]F(2)");
  Skeleton b = run("F(1)[]F(2)");
  ASSERT_EQ(a.rings.size(), b.rings.size());
  for (size_t i = 0; i < a.rings.size(); ++i) EXPECT_EQ(a.rings[i].center, b.rings[i].center);

  auto message = [](const std::string& text) {
    try {
      run(text);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("F(1)F(1,2)").find("module 1 'F'"), std::string::npos) << message("F(1)F(1,2)");
  EXPECT_NE(message("F(1)+").find("module 1 '+'"), std::string::npos);
  EXPECT_NE(message("!(1,2)").find("module 0 '!'"), std::string::npos);
  EXPECT_NE(message("T(1,0)").find("module 0 'T'"), std::string::npos);
  EXPECT_NE(message("T(1)").find("T(0)"), std::string::npos);
  EXPECT_NE(message("F(1)~(3)").find("sub-model"), std::string::npos);
  EXPECT_NE(message("F(1)]").find("without a matching"), std::string::npos);
  EXPECT_NE(message("F(1,4,2,1,1)").find("sub-model"), std::string::npos);
  EXPECT_NE(message("$(1)").find("module 0 '$'"), std::string::npos);
}
