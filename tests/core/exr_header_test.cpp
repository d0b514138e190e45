// check_exr_header: the structural check made before OpenEXR opens a file (OpenEXR 3.1
// allocates whatever size a corrupted header claims). The golden heightmap and the shipped
// skies pass; the soak's reproducers, and every header byte cut short, are refused.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <cstring>
#include <string>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/exr_header.h"

using namespace sylva;
namespace fs = std::filesystem;

namespace {
const fs::path kSource = SYLVA_SOURCE_DIR;

std::string problem(const fs::path& f) {
  try {
    check_exr_header(f);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(exr_header, real_files_pass) {
  for (const char* f : {"tests/data/heightmap/v1.exr", "recipes/hdri/forest.exr", "recipes/hdri/sunset.exr"})
    EXPECT_EQ(problem(kSource / f), "") << f;
}

TEST(exr_header, the_soaks_reproducers_are_refused) {
  const fs::path dir = kSource / "tests/fuzz/regressions/fuzz_heightmap_exr";
  std::string chlist = problem(dir / "opaque_attribute_after_mutated_chlist.exr");
  EXPECT_NE(chlist.find("not a readable OpenEXR file"), std::string::npos) << chlist;
  std::string huge = problem(dir / "opaque_attribute_2gib.exr");
  EXPECT_NE(huge.find("beyond the end of the file"), std::string::npos) << huge;
  for (const char* f : {"box2i_size_2320_then_opaque.exr", "compression_size_59_then_opaque.exr",
                        "compression_size_59_then_string.exr"}) {
    std::string msg = problem(dir / f);
    EXPECT_NE(msg.find("not a readable OpenEXR file"), std::string::npos) << f << ": " << msg;
  }
}

TEST(exr_header, every_prefix_of_the_header_is_refused_and_other_files_are_left_alone) {
  const std::string bytes = read_file(kSource / "tests/data/heightmap/v1.exr");
  size_t header_end = 8;  // past the attributes: the first null where a name would start
  while (header_end < bytes.size() && bytes[header_end] != '\0') {
    header_end = bytes.find('\0', header_end) + 1;  // name
    header_end = bytes.find('\0', header_end) + 1;  // type
    int32_t size = 0;
    std::memcpy(&size, bytes.data() + header_end, 4);
    header_end += 4 + static_cast<size_t>(size);
  }
  const fs::path f = fs::temp_directory_path() / ("sylva_exr_header_" + std::to_string(getpid()) + ".exr");
  for (size_t n = 8; n <= header_end; ++n) {
    write_file_atomic(f, bytes.substr(0, n));
    EXPECT_NE(problem(f), "") << "prefix of " << n << " bytes";
  }
  write_file_atomic(f, "not an exr at all");
  EXPECT_EQ(problem(f), "");  // the library reports what it is not
  fs::remove(f);
}
