// tests/support/scratch_dir.h, which every test's temporary files go through: fresh folders
// inside one root per process, and the root removed at exit only when every test passed.
// The exit behaviour is seen from outside: this executable runs itself again as a child
// (scratch_dir_child.body, which does nothing unless SYLVA_SCRATCH_CHILD names a mode).
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <string>

#include "tests/support/run_command.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using sylva::test::scratch_dir;
using sylva::test::scratch_root;

namespace {

bool is_empty_dir(const fs::path& d) { return fs::is_directory(d) && fs::is_empty(d); }

struct Child {
  int code = -1;
  std::string output;  // stdout + stderr
  fs::path root;       // the child's scratch root, as it printed it
};

// Runs scratch_dir_child.body in a new process with SYLVA_SCRATCH_CHILD=mode (and `env`).
Child run_child(const std::string& mode, const fs::path& outside, const std::string& env = "") {
  const fs::path self = fs::read_symlink("/proc/self/exe");
  Child c;
  c.code = sylva::test::run_command("env -u SYLVA_KEEP_TEST_DIRS " + env + " SYLVA_SCRATCH_CHILD=" + mode +
                                        " SYLVA_SCRATCH_OUTSIDE='" + outside.string() + "' '" + self.string() +
                                        "' --gtest_filter=scratch_dir_child.body 2>&1",
                                    &c.output);
  std::smatch m;
  if (std::regex_search(c.output, m, std::regex("child root: (\\S+)"))) c.root = m[1].str();
  return c;
}

}  // namespace

TEST(scratch_dir, folders_are_fresh_and_inside_one_root_per_process) {
  const fs::path root = scratch_root();
  EXPECT_EQ(root, fs::temp_directory_path() / ("sylva_test_" + std::to_string(::getpid())));
  const fs::path d = scratch_dir("a/b");
  EXPECT_EQ(d, root / "a/b");
  EXPECT_TRUE(is_empty_dir(d));
  std::ofstream(d / "f") << "x";
  fs::create_directories(d / "sub/deeper");
  EXPECT_EQ(scratch_dir("a/b"), d);
  EXPECT_TRUE(is_empty_dir(d)) << "a second call empties the folder";
  EXPECT_TRUE(is_empty_dir(scratch_dir("a")));
  struct stat st {};
  ASSERT_EQ(::lstat(root.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u) << "the root is this user's alone";
}

TEST(scratch_dir, names_that_are_not_a_folder_inside_the_root_are_refused) {
  for (const char* bad : {"", ".", "./", "a/..", "..", "../x", "a/../../x", "/tmp/x"})
    EXPECT_THROW(scratch_dir(bad), std::invalid_argument) << "'" << bad << "'";
  EXPECT_TRUE(fs::exists(scratch_root()));
}

// What the child leaves behind: the root goes after a pass, with a folder it could not
// search and a link out of the root (whose target survives); it stays after a failure and
// with SYLVA_KEEP_TEST_DIRS=1, and stderr names it.
TEST(scratch_dir, the_root_goes_after_a_pass_and_stays_after_a_failure) {
  const fs::path outside = scratch_dir("outside");
  std::ofstream(outside / "keep.txt") << "not the child's";

  const Child pass = run_child("pass", outside);
  ASSERT_EQ(pass.code, 0) << pass.output;
  ASSERT_FALSE(pass.root.empty()) << pass.output;
  EXPECT_FALSE(fs::exists(pass.root)) << pass.output;
  EXPECT_EQ(pass.output.find("kept"), std::string::npos) << pass.output;
  EXPECT_TRUE(fs::exists(outside / "keep.txt")) << "the link was followed";

  const Child fail = run_child("fail", outside);
  EXPECT_NE(fail.code, 0) << fail.output;
  ASSERT_FALSE(fail.root.empty()) << fail.output;
  EXPECT_TRUE(fs::exists(fs::path(fail.root) / "work/file.txt")) << fail.output;
  EXPECT_NE(fail.output.find("a test failed; its scratch files are kept in " + fail.root.string()),
            std::string::npos) << fail.output;

  const Child keep = run_child("pass", outside, "SYLVA_KEEP_TEST_DIRS=1");
  EXPECT_EQ(keep.code, 0) << keep.output;
  ASSERT_FALSE(keep.root.empty()) << keep.output;
  EXPECT_TRUE(fs::exists(keep.root)) << keep.output;
  EXPECT_NE(keep.output.find("scratch files kept in " + keep.root.string()), std::string::npos) << keep.output;

  // The kept roots are this test's own doing, not a failure to look at.
  for (const fs::path& r : {fail.root, keep.root}) {
    if (r.empty()) continue;
    fs::permissions(r / "work/locked", fs::perms::owner_all, fs::perm_options::add);
    std::error_code ec;
    fs::remove_all(r, ec);
    EXPECT_FALSE(ec) << r << ": " << ec.message();
  }
}

TEST(scratch_dir_child, body) {
  const char* mode = std::getenv("SYLVA_SCRATCH_CHILD");
  if (!mode) return;  // only the child that the test above starts does anything
  const fs::path d = scratch_dir("work");
  std::cout << "child root: " << scratch_root().string() << std::endl;
  std::ofstream(d / "file.txt") << "x";
  fs::create_directories(d / "locked/inner");
  std::ofstream(d / "locked/inner/f") << "x";
  fs::permissions(d / "locked", fs::perms::none);
  fs::create_directory_symlink(std::getenv("SYLVA_SCRATCH_OUTSIDE"), d / "link_out");
  if (std::string(mode) == "fail") ADD_FAILURE() << "the failure that keeps the root";
}
