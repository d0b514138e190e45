// cameras.json of a shot rendered in chunks (issue 15, defect 2): whatever the chunking and
// the order in which chunks finish, even two processes at once, it lists every frame of the
// shot, byte-identical to one run over all frames; and a record always describes the EXR
// on disk. Also: frame lists and steps (defect 1) and --help (defect 16).
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <functional>
#include <vector>

#include "pipeline/recipe/render_params.h"

#include "render_helpers.h"
#include "tests/support/render_scenes.h"

using namespace render_test;
namespace fs = std::filesystem;

namespace {

const std::string& small_scene() {
  static const std::string file = [] {
    const fs::path dir = fresh_dir("cameras_scene");
    return sylva::test::write_scene_dataset(sylva::test::plane_scene(40), dir).string();
  }();
  return file;
}

std::string exe() { return (bin_dir() / "sylva-render").string(); }

// A recipe declaring the shot's frames (render.frames), as the driver's recipe.lock.yaml does.
std::string recipe(const fs::path& dir, const std::string& frames) {
  const fs::path file = dir / ("frames_" + std::to_string(std::hash<std::string>{}(frames)) + ".yaml");
  std::FILE* f = std::fopen(file.c_str(), "wb");
  std::fputs(("sylva_recipe: 1\nname: shot\nrender:\n  frames: " + frames + "\n").c_str(), f);
  std::fclose(f);
  return "--recipe " + file.string();
}

// One render of `frames` (a --frames spec, or "" for render.frames) into `shot`.
std::string command(const fs::path& shot, const std::string& frames, const std::string& extra = "") {
  return exe() + " --scene " + small_scene() +
         " --seed 3 --set render.width=32 --set render.height=18 --set render.quality=low"
         " --set render.ssao.enabled=false --set render.scattering.enabled=false"
         " --set render.camera.margin=2 --set render.camera.edge_distance=0" +
         (frames.empty() ? "" : " --frames " + frames) + " " + extra + " -q -o " + shot.string();
}

// Runs the commands at the same time (one shell, background jobs); every exit code.
std::vector<int> run_at_once(const fs::path& dir, const std::vector<std::string>& commands) {
  std::string sh;
  for (size_t i = 0; i < commands.size(); ++i)
    sh += "(" + commands[i] + " >" + (dir / ("log" + std::to_string(i))).string() + " 2>&1; echo $? >" +
          (dir / ("rc" + std::to_string(i))).string() + ") & ";
  sh += "wait";
  EXPECT_EQ(std::system(("sh -c '" + sh + "'").c_str()), 0);
  std::vector<int> rc;
  for (size_t i = 0; i < commands.size(); ++i) {
    const std::string t = read_bytes(dir / ("rc" + std::to_string(i)));
    rc.push_back(t.empty() ? -1 : std::atoi(t.c_str()));
    EXPECT_EQ(rc.back(), 0) << commands[i] << "\n" << read_bytes(dir / ("log" + std::to_string(i)));
  }
  return rc;
}

int run(const std::string& cmd) {
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::vector<int> listed_frames(const fs::path& shot) {
  std::vector<int> out;
  const nlohmann::json j = nlohmann::json::parse(read_bytes(shot / "cameras.json"));
  for (const auto& f : j["frames"]) out.push_back(f["frame"].get<int>());
  return out;
}

std::string exr_fingerprint(const fs::path& file) {
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) return "";
  return in->spec().get_string_attribute("sylva:fingerprint");
}

}  // namespace

// Every file of `shot` equals the unchunked run's in `ref` (cameras.json lists frames 1-4).
void expect_unchunked(const fs::path& shot, const fs::path& ref) {
  EXPECT_EQ(listed_frames(shot), (std::vector<int>{1, 2, 3, 4})) << shot;
  EXPECT_TRUE(read_bytes(shot / "cameras.json") == read_bytes(ref / "cameras.json"))
      << shot << ": cameras.json differs from the unchunked run";
  for (const char* f : {"frame.0001.exr", "frame.0004.exr", "classes.json"})
    EXPECT_TRUE(read_bytes(shot / f) == read_bytes(ref / f)) << shot / f;
  for (const auto& e : fs::directory_iterator(shot))  // no temporary left beside the files
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

TEST(render_cameras, chunks_finishing_in_either_order_give_the_unchunked_file) {
  const fs::path root = fresh_dir("cameras_order");
  const fs::path ref = root / "ref", a = root / "a", b = root / "b";
  ASSERT_EQ(run(command(ref, "1-4")), 0);
  ASSERT_EQ(run(command(a, "1-3")), 0);
  ASSERT_EQ(run(command(a, "4")), 0);
  ASSERT_EQ(run(command(b, "4")), 0);
  ASSERT_EQ(run(command(b, "1-3")), 0);
  expect_unchunked(a, ref);
  expect_unchunked(b, ref);
}

// Farm tasks of one shot run at the same time, each merging into the shot's cameras.json.
TEST(render_cameras, chunks_rendered_at_once_give_the_unchunked_file) {
  const fs::path root = fresh_dir("cameras_at_once");
  const fs::path ref = root / "ref", c = root / "c", d = root / "d";
  ASSERT_EQ(run(command(ref, "1-4")), 0);
  fs::create_directories(root / "logs_c");
  fs::create_directories(root / "logs_d");
  run_at_once(root / "logs_c", {command(c, "1-3"), command(c, "4")});
  run_at_once(root / "logs_d", {command(d, "1,2"), command(d, "3-4")});
  expect_unchunked(c, ref);
  expect_unchunked(d, ref);
  // as the driver runs them: the recipe declares frames 1-4, one process per chunk
  // (--frames <chunk>), the same -o
  const std::string r = recipe(root, "1-4");
  const fs::path ref_r = root / "ref_recipe", e = root / "e";
  ASSERT_EQ(run(command(ref_r, "", r)), 0);
  fs::create_directories(root / "logs_e");
  run_at_once(root / "logs_e", {command(e, "4", r), command(e, "1-3", r)});
  expect_unchunked(e, ref_r);
}

// A record always describes the EXR beside it: frames that left the shot, frames rendered
// again with other parameters, frames whose file is gone.
TEST(render_cameras, records_follow_the_frames_on_disk) {
  const fs::path root = fresh_dir("cameras_records");
  const fs::path shot = root / "shot";
  const std::string r4 = recipe(root, "1-4"), r2 = recipe(root, "1-2");
  ASSERT_EQ(run(command(shot, "", r4)), 0);
  ASSERT_EQ(listed_frames(shot), (std::vector<int>{1, 2, 3, 4}));
  // frame 2 again, with another field of view: its record is the new one
  ASSERT_EQ(run(command(shot, "2", r4 + " --set render.fov=60")), 0);
  nlohmann::json j = nlohmann::json::parse(read_bytes(shot / "cameras.json"));
  ASSERT_EQ(j["frames"].size(), 4u);
  for (const auto& f : j["frames"]) {
    const int n = f["frame"].get<int>();
    EXPECT_EQ(f["pose"]["fov"].get<double>(), n == 2 ? 60.0 : 45.0) << "frame " << n;
    EXPECT_EQ(f["fingerprint"].get<std::string>(), exr_fingerprint(shot / f["file"].get<std::string>()))
        << "frame " << n << ": the record describes another EXR than the one on disk";
  }
  // frame 3's EXR is gone: the next merge drops its record
  fs::remove(shot / "frame.0003.exr");
  ASSERT_EQ(run(command(shot, "1", r4)), 0);
  EXPECT_EQ(listed_frames(shot), (std::vector<int>{1, 2, 4}));
  // the recipe's shot shrinks to 1-2: frames 3-4 are no longer part of it
  ASSERT_EQ(run(command(shot, "", r2)), 0);
  EXPECT_EQ(listed_frames(shot), (std::vector<int>{1, 2}));
  const fs::path fresh = root / "fresh";
  ASSERT_EQ(run(command(fresh, "", r2)), 0);
  EXPECT_TRUE(read_bytes(shot / "cameras.json") == read_bytes(fresh / "cameras.json"));
  // an unreadable cameras.json is rewritten from this run's frames
  { std::FILE* f = std::fopen((shot / "cameras.json").c_str(), "wb"); std::fputs("{ broken", f); std::fclose(f); }
  ASSERT_EQ(run(command(shot, "", r2)), 0);
  EXPECT_EQ(listed_frames(shot), (std::vector<int>{1, 2}));
}

// Every form of frame spec that render.frames accepts: lists, steps, mixtures; --chunk N/M
// renders one part of them.
TEST(render_cameras, listed_and_stepped_frames_render_exactly_those_frames) {
  const fs::path root = fresh_dir("cameras_specs");
  auto exrs = [](const fs::path& shot) {
    std::vector<int> out;
    for (int f = 1; f <= 10; ++f) {
      char name[32];
      std::snprintf(name, sizeof name, "frame.%04d.exr", f);
      if (fs::exists(shot / name)) out.push_back(f);
    }
    return out;
  };
  ASSERT_EQ(run(command(root / "list", "1,3,5")), 0);
  EXPECT_EQ(exrs(root / "list"), (std::vector<int>{1, 3, 5}));
  EXPECT_EQ(listed_frames(root / "list"), (std::vector<int>{1, 3, 5}));
  ASSERT_EQ(run(command(root / "step", "1-9:2")), 0);
  EXPECT_EQ(exrs(root / "step"), (std::vector<int>{1, 3, 5, 7, 9}));
  ASSERT_EQ(run(command(root / "recipe", "", "--set render.frames=2-4:2,7")), 0);
  EXPECT_EQ(exrs(root / "recipe"), (std::vector<int>{2, 4, 7}));
  ASSERT_EQ(run(command(root / "part", "1-9:2", "--chunk 2/2")), 0);
  EXPECT_EQ(exrs(root / "part"), (std::vector<int>{5, 7, 9}));
  EXPECT_EQ(run(command(root / "bad", "1,,3")), 2);
  EXPECT_FALSE(fs::exists(root / "bad"));
}

TEST(render_cli, help_lists_every_render_parameter_with_its_default) {
  int status = -1;
  const std::string help = capture(exe() + " --help 2>&1", &status);
  ASSERT_EQ(status, 0) << help;
  // the parameter table of the other stages: key, live default, description
  for (const char* key : {"render.width", "render.height", "render.exposure", "render.frames", "render.shot",
                          "render.hdri", "render.ssao.enabled", "render.ssao.kernel_size",
                          "render.camera.mode", "render.camera.height_min", "render.terrain_apron"})
    EXPECT_NE(help.find(key), std::string::npos) << key << " missing from --help:\n" << help;
  const size_t at = help.find("render.width");
  ASSERT_NE(at, std::string::npos);
  const std::string line = help.substr(at, help.find('\n', at) - at);
  EXPECT_NE(line.find(std::to_string(sylva::RenderParams{}.width)), std::string::npos) << line;
  EXPECT_EQ(help.find("builtin:"), std::string::npos) << "no built-in scenes in the production renderer";
}
