#pragma once
// Content hashing (XXH3-128) for fingerprints, manifests and provenance.

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

namespace sylva {

struct Hash128 {
  uint64_t hi = 0, lo = 0;
  bool operator==(const Hash128&) const = default;
  std::string hex() const;  // 32 lowercase hex digits
};

Hash128 hash_bytes(std::span<const uint8_t> bytes);
Hash128 hash_text(std::string_view text);
// Streams the file; throws IoError if it cannot be read.
Hash128 hash_file(const std::filesystem::path& path);
uint64_t hash64(std::string_view text);

// Incremental hashing of several pieces (a fingerprint of parameters + input hashes).
class Hasher {
 public:
  Hasher();
  ~Hasher();
  Hasher(const Hasher&) = delete;
  Hasher& operator=(const Hasher&) = delete;
  Hasher& add(std::string_view text);  // length-prefixed, so ("ab","c") != ("a","bc")
  Hasher& add(const Hash128& h);
  Hash128 finish() const;

 private:
  void* state_;
};

}  // namespace sylva
