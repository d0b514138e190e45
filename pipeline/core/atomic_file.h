#pragma once
// Atomic outputs: write `<name>.tmp-<pid>-<n>`, check every write and the close, then
// rename over the target. A killed process never leaves a file that looks complete; an
// uncommitted temporary is removed by the destructor, and by the interrupt handler
// (signals.h) on SIGINT/SIGTERM.

#include <cstdint>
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

// ---- inputs ---------------------------------------------------------------------------
// Every input is a regular file. A directory, FIFO, device or socket is refused with
// NotRegularFileError (an IoError, exit code 3) naming the path and what it is, before any
// byte is read: the path is stat()ed, then opened with O_NONBLOCK and fstat()ed again, so a
// FIFO that nobody writes to (or a /dev/stdin that is a pipe) never blocks.

// Reads a whole regular file; throws IoError.
std::string read_file(const std::filesystem::path& path);
// The same, refusing a file larger than `max_bytes` without reading it: InputError at the
// file with `too_large` as the message (which names the limit).
std::string read_file(const std::filesystem::path& path, uint64_t max_bytes,
                      const std::string& too_large);
// Throws NotRegularFileError when `path` exists and is not a regular file (after following
// symbolic links); nothing when it is one or does not exist (the reader reports that). For
// inputs read by libraries that open files themselves (OpenImageIO, OpenEXR, Assimp).
void require_regular_file(const std::filesystem::path& path);

}  // namespace sylva
