#include <gtest/gtest.h>

#include <filesystem>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

static fs::path scratch(const std::string& name) {
  return sylva::test::scratch_dir("atomic_" + name);
}

static size_t count_files(const fs::path& d) {
  size_t n = 0;
  for ([[maybe_unused]] auto& e : fs::directory_iterator(d)) ++n;
  return n;
}

TEST(atomic_file, commit_replaces_target) {
  fs::path d = scratch("commit");
  write_file_atomic(d / "a.txt", "old");
  write_file_atomic(d / "a.txt", "new contents");
  EXPECT_EQ(read_file(d / "a.txt"), "new contents");
  EXPECT_EQ(count_files(d), 1u);
}

TEST(atomic_file, abandoned_write_leaves_nothing_and_keeps_old) {
  fs::path d = scratch("abandon");
  write_file_atomic(d / "a.txt", "old");
  {
    AtomicFile f(d / "a.txt");
    f.write("half of a new fi");
    // no commit: e.g. an exception unwound past the writer
  }
  EXPECT_EQ(read_file(d / "a.txt"), "old");
  EXPECT_EQ(count_files(d), 1u);
}

TEST(atomic_file, temp_path_keeps_extension) {
  fs::path d = scratch("ext");
  AtomicPath p(d / "frame.0001.exr");
  EXPECT_EQ(p.temp().extension(), ".exr");
  EXPECT_NE(p.temp().filename().string().find(".tmp-"), std::string::npos);
}

TEST(atomic_file, unwritable_target_is_io_error) {
  EXPECT_THROW(write_file_atomic("/proc/sylva-cannot-write/x", "a"), IoError);
  EXPECT_THROW(read_file("/nonexistent/sylva"), IoError);
}
