#pragma once
// Atomic outputs: write `<name>.tmp-<pid>-<n>`, check every write and the close, then
// rename over the target. A killed process never leaves a file that looks complete; an
// uncommitted temporary is removed by the destructor, and by the interrupt handler
// (signals.h) on SIGINT/SIGTERM.

#include <cstdio>
#include <filesystem>
#include <string_view>

namespace sylva {

// A temporary path beside `target` that keeps its extension (some libraries choose the
// format from it): "frame.0001.exr" → "frame.0001.tmp-4242-0.exr". Registered for
// removal on interrupt until commit().
class AtomicPath {
 public:
  explicit AtomicPath(std::filesystem::path target);
  ~AtomicPath();
  AtomicPath(const AtomicPath&) = delete;
  AtomicPath& operator=(const AtomicPath&) = delete;

  const std::filesystem::path& temp() const { return temp_; }
  const std::filesystem::path& target() const { return target_; }
  // Renames the finished temporary over the target. Throws IoError.
  void commit();

 private:
  std::filesystem::path target_, temp_;
  bool committed_ = false;
};

// A file written through stdio into an AtomicPath.
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(const void* data, size_t size);
  void write(std::string_view s) { write(s.data(), s.size()); }
  // Flushes, closes (checking both) and renames. Throws IoError.
  void commit();

 private:
  AtomicPath path_;
  std::FILE* file_ = nullptr;
};

// Whole-file convenience.
void write_file_atomic(const std::filesystem::path& target, std::string_view bytes);
// Reads a whole file; throws IoError.
std::string read_file(const std::filesystem::path& path);

}  // namespace sylva
