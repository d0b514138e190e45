#include <gtest/gtest.h>

#include "stages/render/render.h"

using namespace sylva::render;

TEST(render_stdin_commands, seed_characters_move_and_look) {
  CameraPose p;
  p.position = {0, 3.3, 0};
  StdinStep s = apply_stdin_line("WW", p, 0.5, 1);
  EXPECT_TRUE(s.render);
  EXPECT_NEAR(p.position.z, 1.0, 1e-12);  // yaw 0 looks along +z
  apply_stdin_line("d", p, 0.5, 1);      // right of +z is -x
  EXPECT_NEAR(p.position.x, -0.5, 1e-12);
  apply_stdin_line(" ", p, 0.5, 1);
  EXPECT_NEAR(p.position.y, 3.8, 1e-12);
  apply_stdin_line("-", p, 0.5, 1);
  EXPECT_NEAR(p.position.y, 3.3, 1e-12);
  apply_stdin_line("iiJ", p, 0.5, 1);
  EXPECT_NEAR(p.pitch, 2, 1e-12);
  EXPECT_NEAR(p.yaw, 1, 1e-12);
  for (int i = 0; i < 100; ++i) apply_stdin_line("k", p, 0.5, 1);
  EXPECT_NEAR(p.pitch, -89, 1e-12);
  EXPECT_TRUE(apply_stdin_line("c", p, 0.5, 1).checkpoint);
  EXPECT_FALSE(apply_stdin_line("wX", p, 0.5, 1).render);
  EXPECT_TRUE(apply_stdin_line("", p, 0.5, 1).render);  // empty line: same pose again
}

TEST(render_stdin_commands, explicit_commands) {
  CameraPose p;
  EXPECT_TRUE(apply_stdin_line("pose 1 2 3 45 -10 5", p, 0.5, 1).error.empty());
  EXPECT_EQ(p.position, glm::dvec3(1, 2, 3));
  EXPECT_EQ(p.yaw, 45);
  EXPECT_EQ(p.pitch, -10);
  EXPECT_EQ(p.roll, 5);
  EXPECT_TRUE(apply_stdin_line("fov 60", p, 0.5, 1).error.empty());
  EXPECT_EQ(p.fov, 60);
  EXPECT_FALSE(apply_stdin_line("pose 1 2", p, 0.5, 1).error.empty());
  EXPECT_FALSE(apply_stdin_line("fov 0", p, 0.5, 1).error.empty());
  EXPECT_EQ(p.fov, 60);
  EXPECT_TRUE(apply_stdin_line("render", p, 0.5, 1).render);
  EXPECT_FALSE(apply_stdin_line("quit", p, 0.5, 1).render);
}
