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
// Scanline EXR, ZIP, FLOAT channels named `names` over planar arrays (w·h floats each).
void write_float_exr(const std::filesystem::path& file, int width, int height,
                     const std::vector<std::pair<std::string, const float*>>& channels,
                     const std::string& description);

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
