#include "pipeline/core/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>

#include "pipeline/core/error.h"
#include "pipeline/core/signals.h"

namespace sylva {

namespace fs = std::filesystem;

static std::atomic<uint64_t> g_counter{0};

AtomicPath::AtomicPath(fs::path target) : target_(std::move(target)) {
  std::error_code ec;
  if (target_.has_parent_path()) {
    fs::create_directories(target_.parent_path(), ec);
    if (ec)
      throw IoError("cannot create directory '" + target_.parent_path().string() +
                    "': " + ec.message());
  }
  std::string stem = target_.stem().string(), ext = target_.extension().string();
  // Created empty here (and registered in the same step) so that an interrupt removes it
  // whichever library later writes it. A name left by a killed process of the same pid is
  // skipped.
  for (int attempt = 0;; ++attempt) {
    std::string name = stem + ".tmp-" + std::to_string(getpid()) + "-" +
                       std::to_string(g_counter.fetch_add(1)) + ext;
    temp_ = target_.parent_path() / name;
    if (create_temp_file(temp_)) break;
    if (errno != EEXIST || attempt == 100)
      throw IoError("cannot create '" + temp_.string() + "': " + std::strerror(errno));
  }
}

AtomicPath::~AtomicPath() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(temp_, ec);
  }
  unregister_temp_file(temp_);
}

void AtomicPath::commit() {
  SYLVA_CHECK(!committed_);
  std::error_code ec;
  fs::rename(temp_, target_, ec);
  if (ec) throw IoError("cannot rename '" + temp_.string() + "' to '" + target_.string() +
                        "': " + ec.message());
  committed_ = true;
}

AtomicFile::AtomicFile(fs::path target) : path_(std::move(target)) {
  file_ = std::fopen(path_.temp().c_str(), "wb");
  if (!file_)
    throw IoError("cannot create '" + path_.temp().string() + "': " + std::strerror(errno));
}

AtomicFile::~AtomicFile() {
  if (file_) std::fclose(file_);
}

void AtomicFile::write(const void* data, size_t size) {
  SYLVA_CHECK(file_ != nullptr);
  if (size && std::fwrite(data, 1, size, file_) != size)
    throw IoError("cannot write '" + path_.target().string() + "': " + std::strerror(errno));
}

void AtomicFile::commit() {
  SYLVA_CHECK(file_ != nullptr);
  bool ok = std::fflush(file_) == 0;
  int err = errno;
  if (ok && fsync(fileno(file_)) != 0 && errno != EINVAL) ok = false, err = errno;
  if (std::fclose(file_) != 0 && ok) ok = false, err = errno;
  file_ = nullptr;
  if (!ok) throw IoError("cannot write '" + path_.target().string() + "': " + std::strerror(err));
  path_.commit();
}

void write_file_atomic(const fs::path& target, std::string_view bytes) {
  AtomicFile f(target);
  f.write(bytes);
  f.commit();
}

namespace {

// "a directory", "a FIFO (named pipe)", ... for a stat mode that is not a regular file.
std::string file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

[[noreturn]] void not_regular(const fs::path& path, mode_t mode) {
  const std::string kind = file_kind(mode);
  throw NotRegularFileError("cannot read '" + path.string() + "': it is " + kind +
                                ", not a regular file (inputs are read from regular files only)",
                            kind, S_ISDIR(mode));
}

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

std::string read_regular(const fs::path& path, uint64_t max_bytes, const std::string* too_large) {
  // stat() first: a FIFO or device is never opened at all ...
  struct stat st;
  if (::stat(path.c_str(), &st) != 0)
    throw IoError("cannot read '" + path.string() + "': " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) not_regular(path, st.st_mode);
  // ... and what was opened is checked again (it may have been replaced in between);
  // O_NONBLOCK keeps open() itself from waiting for a FIFO's writer.
  Fd f;
  f.fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (f.fd < 0) throw IoError("cannot read '" + path.string() + "': " + std::strerror(errno));
  if (::fstat(f.fd, &st) != 0)
    throw IoError("cannot read '" + path.string() + "': " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) not_regular(path, st.st_mode);
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  if (too_large && size > max_bytes) throw InputError(SourceLoc{path.string()}, *too_large);
  const int flags = ::fcntl(f.fd, F_GETFL);
  if (flags >= 0) ::fcntl(f.fd, F_SETFL, flags & ~O_NONBLOCK);
  std::string out;
  out.reserve(static_cast<size_t>(std::min<uint64_t>(size, max_bytes)) + 1);
  char buf[1 << 16];
  while (true) {
    const ssize_t n = ::read(f.fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw IoError("error while reading '" + path.string() + "': " + std::strerror(errno));
    if (n == 0) break;
    out.append(buf, static_cast<size_t>(n));
    if (too_large && out.size() > max_bytes)  // it grew while being read
      throw InputError(SourceLoc{path.string()}, *too_large);
  }
  return out;
}

}  // namespace

std::string read_file(const fs::path& path) {
  return read_regular(path, UINT64_MAX, nullptr);
}

std::string read_file(const fs::path& path, uint64_t max_bytes, const std::string& too_large) {
  return read_regular(path, max_bytes, &too_large);
}

void require_regular_file(const fs::path& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) not_regular(path, st.st_mode);
}

}  // namespace sylva
