// stdin mode driven by a program: one line per frame, one JSON line back per frame.
#include <gtest/gtest.h>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include "render_helpers.h"

extern char** environ;

using namespace render_test;
namespace fs = std::filesystem;

namespace {

struct Child {
  pid_t pid = -1;
  FILE* to = nullptr;    // its stdin
  FILE* from = nullptr;  // its stdout

  void start(const std::vector<std::string>& args) {
    int in_pipe[2], out_pipe[2];
    ASSERT_EQ(::pipe(in_pipe), 0);
    ASSERT_EQ(::pipe(out_pipe), 0);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, in_pipe[0], 0);
    posix_spawn_file_actions_adddup2(&fa, out_pipe[1], 1);
    posix_spawn_file_actions_addclose(&fa, in_pipe[1]);
    posix_spawn_file_actions_addclose(&fa, out_pipe[0]);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ASSERT_EQ(posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&fa);
    ::close(in_pipe[0]);
    ::close(out_pipe[1]);
    to = ::fdopen(in_pipe[1], "w");
    from = ::fdopen(out_pipe[0], "r");
  }
  nlohmann::json read_line() {
    char buf[8192];
    if (!std::fgets(buf, sizeof buf, from)) return nullptr;
    return nlohmann::json::parse(buf);
  }
  nlohmann::json send(const std::string& line) {
    std::fputs((line + "\n").c_str(), to);
    std::fflush(to);
    return read_line();
  }
  int finish() {
    if (to) std::fclose(to), to = nullptr;
    int status = 0;
    ::waitpid(pid, &status, 0);
    if (from) std::fclose(from), from = nullptr;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
};

glm::dvec3 position(const nlohmann::json& j) {
  return {j["pose"]["position"][0].get<double>(), j["pose"]["position"][1].get<double>(),
          j["pose"]["position"][2].get<double>()};
}

}  // namespace

TEST(render_stdin_mode, poses_move_as_commanded_and_eof_exits_0) {
  fs::path dir = fresh_dir("stdin");
  Child c;
  c.start({(bin_dir() / "sylva-render").string(), "--stdin", "--scene", scene_file("forest-small"),
           "--set", "render.width=96", "--set", "render.height=54", "--set", "render.quality=low",
           "--set", "render.camera.move_step=0.5", "-q", "--log-level", "error", "-o", dir.string()});
  nlohmann::json first = c.read_line();  // frame 1 at the start pose, before any input
  ASSERT_FALSE(first.is_null());
  EXPECT_EQ(first["frame"], 1);
  EXPECT_EQ(position(first), glm::dvec3(0, 3.3, 0));

  nlohmann::json j = c.send("ww");
  EXPECT_EQ(j["frame"], 2);
  EXPECT_NEAR(position(j).z, 1.0, 1e-12);
  j = c.send("JJJ");
  EXPECT_NEAR(j["pose"]["yaw"].get<double>(), 3, 1e-12);
  j = c.send("pose 2 4 -3 90 -15 0");
  EXPECT_EQ(position(j), glm::dvec3(2, 4, -3));
  EXPECT_EQ(j["pose"]["pitch"], -15);
  j = c.send("w");  // yaw 90: forward is +x
  EXPECT_NEAR(position(j).x, 2.5, 1e-12);
  EXPECT_NEAR(position(j).z, -3, 1e-12);
  j = c.send("fov 60");
  EXPECT_EQ(j["pose"]["fov"], 60);
  j = c.send("pose 1 2");  // malformed: an error line, no frame
  EXPECT_TRUE(j.contains("error"));
  j = c.send("c");
  EXPECT_EQ(j["frame"], 7);
  ASSERT_TRUE(j.contains("checkpoint"));
  EXPECT_TRUE(fs::exists(dir / j["checkpoint"].get<std::string>()));
  EXPECT_EQ(c.finish(), 0);  // EOF ends cleanly
  for (int f = 1; f <= 7; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "frame.%04d.exr", f);
    EXPECT_TRUE(fs::exists(dir / name)) << name;
  }
  nlohmann::json cams = nlohmann::json::parse(read_bytes(dir / "cameras.json"));
  EXPECT_EQ(cams["frames"].size(), 7u);
}

TEST(render_stdin_mode, x_exits_without_a_frame) {
  fs::path dir = fresh_dir("stdin_x");
  Child c;
  c.start({(bin_dir() / "sylva-render").string(), "--stdin", "--scene", scene_file("plane"),
           "--set", "render.width=32", "--set", "render.height=18", "-q", "--log-level", "error",
           "-o", dir.string()});
  ASSERT_FALSE(c.read_line().is_null());
  std::fputs("x\n", c.to);
  std::fflush(c.to);
  EXPECT_TRUE(c.read_line().is_null());  // no second frame: stdout closed
  EXPECT_EQ(c.finish(), 0);
  EXPECT_FALSE(fs::exists(dir / "frame.0002.exr"));
}
