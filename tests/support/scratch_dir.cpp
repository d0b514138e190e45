#include "tests/support/scratch_dir.h"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <mutex>
#include <stdexcept>
#include <system_error>

namespace sylva::test {

namespace fs = std::filesystem;

namespace {

// Some tests take the permissions off a folder to test the error; as a user other than
// root, remove_all cannot empty such a folder. Links are not followed: a test may point
// one at a folder outside the root, which must survive.
void make_removable(const fs::path& dir) {
  std::error_code ec;
  fs::permissions(dir, fs::perms::owner_all, fs::perm_options::add, ec);
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code sec;
    if (fs::is_directory(it->symlink_status(sec))) make_removable(it->path());
  }
}

bool keep_requested() {
  const char* v = std::getenv("SYLVA_KEEP_TEST_DIRS");
  return v && *v && std::strcmp(v, "0") != 0;
}

void finish(const fs::path& root, bool passed) {
  if (!passed) {
    std::cerr << "sylva test: a test failed; its scratch files are kept in " << root.string() << "\n";
    return;
  }
  if (keep_requested()) {
    std::cerr << "sylva test: scratch files kept in " << root.string() << " (SYLVA_KEEP_TEST_DIRS)\n";
    return;
  }
  make_removable(root);
  std::error_code ec;
  fs::remove_all(root, ec);
  // A child process that outlived its test may still write there: one line rather than
  // a silent leak.
  if (ec) std::cerr << "sylva test: cannot remove " << root.string() << ": " << ec.message() << "\n";
}

// Registered on the first scratch_dir() rather than from a static initializer, which the
// linker drops from a static library when nothing references its object. OnTestProgramEnd
// sees the whole run, environment set-up and tear-down failures included.
class Cleanup : public ::testing::EmptyTestEventListener {
 public:
  explicit Cleanup(fs::path root) : root_(std::move(root)) {}
  void OnTestProgramEnd(const ::testing::UnitTest& unit) override { finish(root_, unit.Passed()); }

 private:
  fs::path root_;
};

const fs::path& root_once() {
  static std::once_flag once;
  static fs::path root;
  std::call_once(once, [] {
    const fs::path r = fs::temp_directory_path() / ("sylva_test_" + std::to_string(::getpid()));
    // The name is predictable and the temp folder shared: a folder (or link) that someone
    // else put there under it must not receive the tests' files, nor be removed for them.
    if (::mkdir(r.c_str(), 0700) != 0) {
      const int err = errno;
      struct stat st {};
      if (err != EEXIST || ::lstat(r.c_str(), &st) != 0 || !S_ISDIR(st.st_mode) ||
          st.st_uid != ::geteuid())
        throw fs::filesystem_error("cannot make the tests' scratch root", r,
                                   std::error_code(err, std::generic_category()));
    }
    root = r;
    ::testing::UnitTest::GetInstance()->listeners().Append(new Cleanup(root));
  });
  return root;
}

}  // namespace

fs::path scratch_root() { return root_once(); }

fs::path scratch_dir(const std::string& name) {
  const fs::path rel = fs::path(name).lexically_normal();
  bool climbs = false;
  for (const auto& part : rel) climbs = climbs || part == "..";
  const fs::path& root = root_once();
  const fs::path d = (root / rel).lexically_normal();
  // Wiping the root itself, or a folder outside it, is never what a test means.
  if (rel.is_absolute() || climbs || d == root.lexically_normal() ||
      d == (root / "").lexically_normal())
    throw std::invalid_argument("scratch_dir: not a folder name inside the root: '" + name + "'");
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(d, ec);
  if (fs::is_directory(st)) make_removable(d);
  if (fs::exists(st)) fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace sylva::test
