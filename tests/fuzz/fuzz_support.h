#pragma once
// Helpers shared by the fuzz targets: for readers that take a file rather than bytes, a
// private scratch folder for the process (removed at exit) and a plain file write; for the
// text parsers, the repeat notation that lets short inputs reach the length and depth limits.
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

// "\x01PIECE\x01C" stands for PIECE written 1 + C² times (C one byte: up to 65,026 times),
// so that short inputs reach deep nesting and long expressions; the result stops growing at
// `max_bytes`.
inline std::string expand_repeats(std::string_view in, size_t max_bytes) {
  std::string out;
  size_t i = 0;
  while (i < in.size()) {
    const size_t a = in.find('\x01', i);
    const size_t b = a == std::string_view::npos ? a : in.find('\x01', a + 1);
    if (b == std::string_view::npos || b + 1 >= in.size()) {
      out.append(in.substr(i));
      break;
    }
    out.append(in.substr(i, a - i));
    const std::string_view piece = in.substr(a + 1, b - a - 1);
    const auto c = static_cast<size_t>(static_cast<unsigned char>(in[b + 1]));
    for (size_t k = 0; k < 1 + c * c && out.size() < max_bytes; ++k) out.append(piece);
    i = b + 2;
  }
  return out;
}

}  // namespace sylva::fuzz
