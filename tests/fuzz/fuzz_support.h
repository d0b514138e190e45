#pragma once
// Helpers shared by the fuzz targets whose readers take a file rather than bytes: a private
// scratch folder for the process (removed at exit) and a plain file write.
//
// Every target follows one rule: an input ends in a value or in a typed user-facing error
// (InputError, IoError, LimitError). Anything else is a finding and crashes the target so
// that libFuzzer keeps the input: a signal, a sanitizer report, a hang (-timeout), an
// exception of another type, and also sylva::InternalError, which means "a bug" (exit 1).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include <unistd.h>

namespace sylva::fuzz {

// A folder of this process's own (under /dev/shm when it exists: no disk traffic).
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    std::string base = std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp";
    std::string tmpl = base + "/sylva-fuzz-XXXXXX";
    if (!mkdtemp(tmpl.data())) std::abort();
    std::filesystem::path p = tmpl;
    static const std::filesystem::path removed_at_exit = p;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(removed_at_exit, ec);
    });
    return p;
  }();
  return dir;
}

inline void write_bytes(const std::filesystem::path& p, std::string_view bytes) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) std::abort();  // the scratch folder itself failed: not a finding of the reader
}

// Crashes with a message (libFuzzer keeps the input).
[[noreturn]] inline void finding(const char* what) {
  std::fprintf(stderr, "FUZZ FINDING: %s\n", what);
  std::abort();
}

}  // namespace sylva::fuzz
