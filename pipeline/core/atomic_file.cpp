#include "pipeline/core/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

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
  std::string name = stem + ".tmp-" + std::to_string(getpid()) + "-" +
                     std::to_string(g_counter.fetch_add(1)) + ext;
  temp_ = target_.parent_path() / name;
  register_temp_file(temp_);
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

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read '" + path.string() + "': " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw IoError("error while reading '" + path.string() + "'");
  return ss.str();
}

}  // namespace sylva
