#pragma once
// Internal: the file writers shared by the stage's translation units (PNG, EXR, folders).
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace sylva::dataset_writers::detail {

// PNG, 8 or 16 bits per channel (`bits`), rows from the top; `data` holds w·h·channels
// values of that width. The file is written to `file` directly (callers write into a
// temporary folder) with a fixed zlib level, so the bytes depend on the pixels only.
void write_png(const std::filesystem::path& file, int width, int height, int channels, int bits,
               const void* data);
// One channel of write_exr: planar w·h values, 32-bit float, or 16-bit half (its bits).
struct ExrChannel {
  std::string name;
  const void* data = nullptr;
  bool half = false;
};
// Lossless EXR codecs: ZIP (deflate level 1), or RLE where deflate buys little for its time
// (flow: 15.1 vs 16.2 MB on the default shot for 110 ms more per frame).
enum class ExrCodec { kZip, kRle };
// An 8-bit RGB copy of a PNG (the previews): gray, palette and alpha converted. IoError.
std::vector<uint8_t> read_png_rgb8(const std::filesystem::path& file, int& width, int& height);

// Scanline EXR, the channels in the given order.
void write_exr(const std::filesystem::path& file, int width, int height,
               const std::vector<ExrChannel>& channels, const std::string& description,
               ExrCodec codec = ExrCodec::kZip);

// A folder filled under a temporary name beside its final place ("<name>.tmp-<pid>-<n>")
// and swapped in by commit(); removed by the destructor when not committed.
class StagedFolder {
 public:
  StagedFolder(const std::filesystem::path& parent, const std::string& name);
  ~StagedFolder();
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;
  const std::filesystem::path& path() const { return temp_; }
  // Replaces the final folder by the temporary one (the old one, if any, is removed after
  // the exchange). IoError on failure.
  void commit();

 private:
  std::filesystem::path final_, temp_;
  bool committed_ = false;
};

}  // namespace sylva::dataset_writers::detail
