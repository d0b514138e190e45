#include "stages/dataset/outputs.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <fcntl.h>
#include <linux/fs.h>
#include <png.h>
#include <stdio.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "pipeline/core/error.h"
#include "pipeline/dataset/layout.h"
#include "sylva/version.h"

namespace sylva::dataset_writers::detail {

namespace fs = std::filesystem;

// zlib level of every PNG: 1 (fastest) packs these flat label and depth images within a few
// per cent of level 6 at a third of the time; one fixed filter (Up) instead of libpng's
// per-row choice among five saves a tenth more and makes the files no larger (default shot:
// masks 1.22 vs 1.23 MB, depth 4.26 vs 4.34 MB; tests/bench/writers_bench.sh).
constexpr int kPngCompressionLevel = 1;

namespace {

// libpng reports errors by longjmp: the functions below keep no C++ object alive across
// their setjmp, and report through this buffer.
struct PngStatus {
  char message[256] = "";
};
void png_failed(png_structp png, png_const_charp message) {
  auto* st = static_cast<PngStatus*>(png_get_error_ptr(png));
  std::snprintf(st->message, sizeof st->message, "%s", message);
  png_longjmp(png, 1);
}
void png_warned(png_structp, png_const_charp) {}

bool encode_png(std::FILE* fp, int width, int height, int channels, int bits, png_bytep* rows,
                PngStatus* st) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, st, png_failed, png_warned);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_init_io(png, fp);
  const int type = channels == 1   ? PNG_COLOR_TYPE_GRAY
                   : channels == 3 ? PNG_COLOR_TYPE_RGB
                                   : PNG_COLOR_TYPE_RGB_ALPHA;
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), bits,
               type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, kPngCompressionLevel);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_UP);
  png_text text{};
  text.compression = PNG_TEXT_COMPRESSION_NONE;
  text.key = const_cast<char*>("Software");
  text.text = const_cast<char*>(kGenerator);
  png_set_text(png, info, &text, 1);
  png_write_info(png, info);
  if (bits == 16) png_set_swap(png);  // the rows hold native little-endian uint16
  png_write_image(png, rows);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

// Decodes an 8-bit (or 16-bit, stripped) gray/RGB/RGBA/palette PNG into RGB8 at `*out`
// (malloc'd, w·h·3), or returns false.
bool decode_png_rgb8(std::FILE* fp, int* width, int* height, unsigned char** out, PngStatus* st) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, st, png_failed, png_warned);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return false;
  }
  unsigned char* volatile pixels = nullptr;
  png_bytep* volatile rows = nullptr;
  if (setjmp(png_jmpbuf(png))) {
    std::free(pixels);
    std::free(rows);
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_init_io(png, fp);
  png_read_info(png, info);
  const png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  if (w == 0 || h == 0 || w > (1u << 17) || h > (1u << 17)) png_error(png, "bad image size");
  png_set_strip_16(png);
  png_set_palette_to_rgb(png);
  png_set_expand_gray_1_2_4_to_8(png);
  png_set_gray_to_rgb(png);
  png_set_strip_alpha(png);
  png_read_update_info(png, info);
  if (png_get_rowbytes(png, info) != size_t{w} * 3) png_error(png, "not convertible to RGB8");
  pixels = static_cast<unsigned char*>(std::malloc(size_t{w} * h * 3));
  rows = static_cast<png_bytep*>(std::malloc(sizeof(png_bytep) * h));
  if (!pixels || !rows) png_error(png, "out of memory");
  for (png_uint_32 y = 0; y < h; ++y) rows[y] = pixels + size_t{y} * w * 3;
  png_read_image(png, rows);
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  std::free(rows);
  *width = static_cast<int>(w), *height = static_cast<int>(h), *out = pixels;
  return true;
}

}  // namespace

void write_png(const fs::path& file, int width, int height, int channels, int bits,
               const void* data) {
  std::vector<png_bytep> rows(static_cast<size_t>(height));
  const size_t stride = static_cast<size_t>(width) * channels * (bits / 8);
  for (int y = 0; y < height; ++y)
    rows[y] = const_cast<png_bytep>(static_cast<const unsigned char*>(data)) + stride * y;
  std::FILE* fp = std::fopen(file.c_str(), "wb");
  if (!fp) throw IoError("cannot create " + file.string() + ": " + std::strerror(errno));
  PngStatus st;
  const bool ok = encode_png(fp, width, height, channels, bits, rows.data(), &st);
  const bool closed = std::fclose(fp) == 0;
  if (!ok || !closed)
    throw IoError("cannot write " + file.string() + ": " +
                  (st.message[0] ? st.message : std::strerror(errno)));
}

std::vector<uint8_t> read_png_rgb8(const fs::path& file, int& width, int& height) {
  std::FILE* fp = std::fopen(file.c_str(), "rb");
  if (!fp) throw IoError("cannot open " + file.string() + ": " + std::strerror(errno));
  PngStatus st;
  unsigned char* pixels = nullptr;
  const bool ok = decode_png_rgb8(fp, &width, &height, &pixels, &st);
  std::fclose(fp);
  if (!ok) throw IoError("cannot read " + file.string() + ": " + st.message);
  std::vector<uint8_t> out(pixels, pixels + static_cast<size_t>(width) * height * 3);
  std::free(pixels);
  return out;
}

void write_exr(const fs::path& file, int width, int height, const std::vector<ExrChannel>& channels,
               const std::string& description, ExrCodec codec) {
  Imf::Header header(width, height);
  header.compression() = codec == ExrCodec::kRle ? Imf::RLE_COMPRESSION : Imf::ZIP_COMPRESSION;
  // deflate level 1 (OpenEXR's default is 4): lossless all the same, and faster
  header.zipCompressionLevel() = 1;
  for (const ExrChannel& c : channels)
    header.channels().insert(c.name, Imf::Channel(c.half ? Imf::HALF : Imf::FLOAT));
  header.insert("sylva:generator", Imf::StringAttribute(kGenerator));
  header.insert("sylva:description", Imf::StringAttribute(description));
  Imf::FrameBuffer fb;
  for (const ExrChannel& c : channels) {
    const size_t bytes = c.half ? 2 : 4;
    fb.insert(c.name, Imf::Slice(c.half ? Imf::HALF : Imf::FLOAT,
                                 const_cast<char*>(static_cast<const char*>(c.data)), bytes,
                                 bytes * static_cast<size_t>(width)));
  }
  try {
    Imf::OutputFile out(file.c_str(), header);
    out.setFrameBuffer(fb);
    out.writePixels(height);
  } catch (const std::exception& e) {
    throw IoError("cannot write " + file.string() + ": " + e.what());
  }
}

StagedFolder::StagedFolder(const fs::path& parent, const std::string& name)
    : final_(parent / name) {
  static std::atomic<int> counter{0};
  temp_ = parent / dataset::writer_temp_name(name, static_cast<long>(::getpid()), counter++);
  std::error_code ec;
  fs::remove_all(temp_, ec);
  if (!fs::create_directories(temp_, ec) || ec)
    throw IoError("cannot create " + temp_.string() + ": " + (ec ? ec.message() : "exists"));
}

StagedFolder::~StagedFolder() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(temp_, ec);
}

void StagedFolder::commit() {
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(final_, ec))) {
    fs::rename(temp_, final_, ec);
    if (ec)
      throw IoError("cannot rename " + temp_.string() + " to " + final_.string() + ": " +
                    ec.message());
  } else {
    // Swap the two folders in one step, so that the old outputs stay whole until the new
    // ones are in place; then the old ones (now under the temporary name) go.
    if (::syscall(SYS_renameat2, AT_FDCWD, temp_.c_str(), AT_FDCWD, final_.c_str(),
                  RENAME_EXCHANGE) != 0) {
      const int e = errno;
      if (e != EINVAL && e != ENOSYS)
        throw IoError("cannot exchange " + temp_.string() + " and " + final_.string() + ": " +
                      std::strerror(e));
      // a file system without RENAME_EXCHANGE: move the old folder aside first
      const fs::path aside = fs::path(temp_.string() + ".old");
      fs::rename(final_, aside, ec);
      if (ec) throw IoError("cannot move " + final_.string() + " aside: " + ec.message());
      fs::rename(temp_, final_, ec);
      if (ec)
        throw IoError("cannot rename " + temp_.string() + " to " + final_.string() + ": " +
                      ec.message());
      fs::remove_all(aside, ec);
      committed_ = true;
      return;
    }
    fs::remove_all(temp_, ec);
  }
  committed_ = true;
}

}  // namespace sylva::dataset_writers::detail
