// check_exr_header: the structural check made before OpenEXR opens a file (OpenEXR 3.1
// allocates whatever size a corrupted header claims). The golden heightmap and the shipped
// skies pass; the soak's reproducers, and every header byte cut short, are refused.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/exr_header.h"
#include "tests/support/scratch_dir.h"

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
  // data windows the file cannot hold: OpenEXR allocated 1.6 GB (20001²) and 1 GiB of line
  // buffers (16777216 × 1) on opening them
  for (const char* f : {"data_window_20001.exr", "data_window_16777216x1.exr", "data_window_20001_oom2.exr"}) {
    std::string msg = problem(dir / f);
    EXPECT_TRUE(msg.find("holds even compressed") != std::string::npos ||
                msg.find("larger than") != std::string::npos)
        << f << ": " << msg;
  }
}

// The image-size bound is sound for what real files do: a constant image, which ZIP
// compresses the most, passes; the same header on a file cut to its header does not.
TEST(exr_header, a_constant_zip_image_passes_and_its_header_alone_does_not) {
  const fs::path dir = sylva::test::scratch_dir("exr_const");
  const int w = 2048, h = 1024;
  {
    std::vector<float> zeros(size_t(w) * h * 4, 0.f);
    Imf::Header header(w, h);
    header.compression() = Imf::ZIP_COMPRESSION;
    for (const char* c : {"R", "G", "B", "A"}) header.channels().insert(c, Imf::Channel(Imf::FLOAT));
    Imf::OutputFile out((dir / "zero.exr").c_str(), header, 1);
    Imf::FrameBuffer fb;
    const char* names[] = {"R", "G", "B", "A"};
    for (int c = 0; c < 4; ++c)
      fb.insert(names[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(zeros.data() + c), 16, 16 * size_t(w)));
    out.setFrameBuffer(fb);
    out.writePixels(h);
  }
  EXPECT_EQ(problem(dir / "zero.exr"), "") << fs::file_size(dir / "zero.exr") << " bytes";
  const std::string bytes = read_file(dir / "zero.exr");
  write_file_atomic(dir / "cut.exr", bytes.substr(0, 400));
  EXPECT_NE(problem(dir / "cut.exr"), "");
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
  const fs::path f = sylva::test::scratch_dir("exr_header") / "prefix.exr";
  for (size_t n = 8; n <= header_end; ++n) {
    write_file_atomic(f, bytes.substr(0, n));
    EXPECT_NE(problem(f), "") << "prefix of " << n << " bytes";
  }
  write_file_atomic(f, "not an exr at all");
  EXPECT_EQ(problem(f), "");  // the library reports what it is not
}
