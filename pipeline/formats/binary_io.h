#pragma once
// Building blocks of Sylva's binary formats (FORMATS.md): little-endian primitives, the
// common header (8 magic bytes, a format version with a named constant per change, the
// producer's version string) and a trailing XXH3-64 checksum, so that a truncated or
// corrupted file is rejected with a clear message instead of being half-read.

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "pipeline/core/error.h"

namespace sylva::bin {

static_assert(std::endian::native == std::endian::little,
              "Sylva's binary formats are little-endian; add byte swapping for this target");

class Writer {
 public:
  void u8(uint8_t v) { buf_.push_back(static_cast<char>(v)); }
  void u16(uint16_t v) { raw(&v, sizeof v); }
  void u32(uint32_t v) { raw(&v, sizeof v); }
  void u64(uint64_t v) { raw(&v, sizeof v); }
  void f32(float v) { raw(&v, sizeof v); }
  void f64(double v) { raw(&v, sizeof v); }
  void str(std::string_view s) { u32(static_cast<uint32_t>(s.size())); raw(s.data(), s.size()); }
  void raw(const void* p, size_t n) { buf_.append(static_cast<const char*>(p), n); }
  void reserve(size_t n) { buf_.reserve(n); }
  const std::string& data() const { return buf_; }
  std::string take() { return std::move(buf_); }

 private:
  std::string buf_;
};

class Reader {
 public:
  Reader(std::string_view data, std::string name) : data_(data), name_(std::move(name)) {}
  uint8_t u8() { uint8_t v; raw(&v, 1); return v; }
  uint16_t u16() { uint16_t v; raw(&v, sizeof v); return v; }
  uint32_t u32() { uint32_t v; raw(&v, sizeof v); return v; }
  uint64_t u64() { uint64_t v; raw(&v, sizeof v); return v; }
  float f32() { float v; raw(&v, sizeof v); return v; }
  double f64() { double v; raw(&v, sizeof v); return v; }
  std::string str(size_t max_len = 1 << 20);
  void raw(void* p, size_t n) {
    need(n);
    if (n) std::memcpy(p, data_.data() + pos_, n);  // p may be null when n == 0 (empty vector)
    pos_ += n;
  }
  // A view of the next n bytes (advances).
  std::string_view bytes(size_t n) {
    need(n);
    std::string_view v = data_.substr(pos_, n);
    pos_ += n;
    return v;
  }
  void need(size_t n) const;
  size_t pos() const { return pos_; }
  size_t remaining() const { return data_.size() - pos_; }
  const std::string& name() const { return name_; }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  std::string_view data_;
  std::string name_;
  size_t pos_ = 0;
};

struct Header {
  uint32_t version = 0;
  std::string producer;  // e.g. "sylva 0.1.0"
};

// Writes magic (exactly 8 bytes), version and this build's generator string.
void write_header(Writer& w, std::string_view magic, uint32_t version);
// Checks magic and version ∈ [1, newest]; rejects others naming both numbers.
Header read_header(Reader& r, std::string_view magic, std::string_view what, uint32_t newest);
// True when `data` starts with `magic`.
bool has_magic(std::string_view data, std::string_view magic);

// Appends XXH3-64 of everything written so far.
void append_checksum(Writer& w);
// Verifies the trailing checksum and returns the payload without it.
std::string_view verify_checksum(std::string_view data, const std::string& name);

}  // namespace sylva::bin
