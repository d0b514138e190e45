#include "stages/dataset/outputs.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenImageIO/imageio.h>
#include <fcntl.h>
#include <linux/fs.h>
#include <stdio.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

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
constexpr int kPngFilterUp = 0x20;  // PNG_FILTER_UP

void write_png(const fs::path& file, int width, int height, int channels, int bits,
               const void* data) {
  auto png = OIIO::ImageOutput::create(file.string());
  if (!png) throw IoError("cannot create " + file.string() + ": " + OIIO::geterror());
  const OIIO::TypeDesc type = bits == 16 ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8;
  OIIO::ImageSpec spec(width, height, channels, type);
  spec.attribute("Software", kGenerator);
  spec.attribute("png:compressionLevel", kPngCompressionLevel);
  spec.attribute("png:filter", kPngFilterUp);
  if (!png->open(file.string(), spec) || !png->write_image(type, data) || !png->close())
    throw IoError("cannot write " + file.string() + ": " + png->geterror());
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
