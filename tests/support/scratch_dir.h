#pragma once
// Scratch folders for the tests. Every test process gets one root, $TMPDIR/sylva_test_<pid>/,
// and each scratch_dir() is a folder inside it. The root goes away when the process ends
// with every test passed, so a full ctest run leaves nothing behind in /tmp; when a test
// failed it stays, and one line on stderr says where, so the failure can be looked at.
// SYLVA_KEEP_TEST_DIRS=1 keeps it after a passing run too.

#include <filesystem>
#include <string>

namespace sylva::test {

// A fresh, empty folder `name` under the process's root (emptied if an earlier call in the
// same process made it). `name` is relative and may have several parts ("render/scene_a");
// one that is empty, absolute or climbs out with ".." throws std::invalid_argument.
std::filesystem::path scratch_dir(const std::string& name);

// The process's root itself (made on the first call), for tests that check that no
// absolute scratch path leaks into what they write.
std::filesystem::path scratch_root();

}  // namespace sylva::test
