// Byte-identical frames for any llvmpipe thread count and any chunking; finished frames
// are skipped by fingerprint.
#include <gtest/gtest.h>

#include "render_helpers.h"

using namespace render_test;
namespace fs = std::filesystem;

namespace {
std::string args() {
  return "--scene " + scene_file("forest-small", 11) +
         " --seed 11 --set render.width=160 --set render.height=90 --set render.quality=low --frames 1-4 ";
}

void expect_same_files(const fs::path& a, const fs::path& b) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(a)) {
    std::string name = e.path().filename().string();
    if (name == "log.txt") continue;
    ASSERT_TRUE(fs::exists(b / name)) << name;
    EXPECT_TRUE(read_bytes(e.path()) == read_bytes(b / name)) << name << " differs";
    ++n;
  }
  EXPECT_EQ(n, 4 * 2 + 3);  // EXR + PNG per frame, cameras.json, classes.json, the cameras lock
}
}  // namespace

TEST(render_determinism, threads_and_chunks_give_identical_bytes) {
  const std::string kArgs = args();
  fs::path single = fresh_dir("det_single"), chunked = fresh_dir("det_chunked");
  ASSERT_EQ(run_render(kArgs + "-o " + single.string(), "LP_NUM_THREADS=2"), 0);
  // one thread: the frames are also written in turn, not beside the next render
  ASSERT_EQ(run_render(kArgs + "--threads 1 --chunk 1/2 -o " + chunked.string(), "LP_NUM_THREADS=1"), 0);
  ASSERT_EQ(run_render(kArgs + "--threads 1 --chunk 2/2 -o " + chunked.string(), "LP_NUM_THREADS=1"), 0);
  expect_same_files(single, chunked);
}

TEST(render_determinism, same_frame_twice_and_current_frames_are_skipped) {
  const std::string kArgs = args();
  fs::path a = fresh_dir("det_a"), b = fresh_dir("det_b");
  ASSERT_EQ(run_render(kArgs + "-o " + a.string()), 0);
  ASSERT_EQ(run_render(kArgs + "-o " + b.string()), 0);
  expect_same_files(a, b);
  // second run in the same folder: all four frames skipped, files untouched
  auto before = fs::last_write_time(a / "frame.0002.exr");
  ASSERT_EQ(run_render(kArgs + "-o " + a.string(), "", a / "log.txt"), 0);
  std::string log = read_bytes(a / "log.txt");
  size_t skipped = 0;
  for (size_t p = log.find("skipped"); p != std::string::npos; p = log.find("skipped", p + 1)) ++skipped;
  EXPECT_EQ(skipped, 4u) << log;
  EXPECT_EQ(fs::last_write_time(a / "frame.0002.exr"), before);
  // a changed parameter re-renders (the fingerprint covers it)
  ASSERT_EQ(run_render(kArgs + "--set render.exposure=0.9 -o " + a.string(), "", a / "log.txt"), 0);
  EXPECT_EQ(read_bytes(a / "log.txt").find("skipped"), std::string::npos);
  EXPECT_TRUE(read_bytes(a / "frame.0002.png") != read_bytes(b / "frame.0002.png"));
  // another build of the renderer (here: the same program with a byte appended, which
  // changes its hash and nothing else) does not trust this build's frames
  fs::path other = a / "sylva-render-other-build";
  fs::copy_file(bin_dir() / "sylva-render", other);
  { std::FILE* f = std::fopen(other.c_str(), "ab"); std::fputc(0, f); std::fclose(f); }
  fs::permissions(other, fs::perms::owner_exec, fs::perm_options::add);
  std::string cmd = other.string() + " " + kArgs + "--set render.exposure=0.9 -o " + a.string() + " >" +
                    (a / "log.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_bytes(a / "log.txt");
  EXPECT_EQ(read_bytes(a / "log.txt").find("skipped"), std::string::npos) << read_bytes(a / "log.txt");
  // a truncated frame is not "complete": it is rendered again
  std::string full = read_bytes(b / "frame.0003.exr");
  {
    std::FILE* f = std::fopen((b / "frame.0003.exr").c_str(), "wb");
    std::fwrite(full.data(), 1, full.size() / 2, f);
    std::fclose(f);
  }
  ASSERT_EQ(run_render(kArgs + "-o " + b.string()), 0);
  EXPECT_TRUE(read_bytes(b / "frame.0003.exr") == full);
}
