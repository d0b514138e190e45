#include "pipeline/core/hash.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <memory>
#include <vector>

#define XXH_INLINE_ALL
#include <xxhash.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"

namespace sylva {

std::string Hash128::hex() const {
  char buf[33];
  std::snprintf(buf, sizeof buf, "%016llx%016llx", static_cast<unsigned long long>(hi),
                static_cast<unsigned long long>(lo));
  return buf;
}

Hash128 hash_bytes(std::span<const uint8_t> bytes) {
  XXH128_hash_t h = XXH3_128bits(bytes.data(), bytes.size());
  return {h.high64, h.low64};
}

Hash128 hash_text(std::string_view text) {
  XXH128_hash_t h = XXH3_128bits(text.data(), text.size());
  return {h.high64, h.low64};
}

uint64_t hash64(std::string_view text) { return XXH3_64bits(text.data(), text.size()); }

Hash128 hash_file(const std::filesystem::path& path) {
  require_regular_file(path);  // a FIFO would block the read forever
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read '" + path.string() + "' to hash it");
  XXH3_state_t* st = XXH3_createState();
  XXH3_128bits_reset(st);
  // Sized to the file (at most 1 MiB) and left uninitialised: the driver hashes every input
  // and output of every node, mostly small files, and zeroing a fresh 1 MiB buffer each time
  // (memset + page faults) was a large part of its per-node overhead.
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  const size_t cap = ec ? size_t{1} << 20 : static_cast<size_t>(std::clamp<uintmax_t>(size + 1, 4096, 1 << 20));
  std::unique_ptr<char[]> buf(new char[cap]);
  while (in) {
    in.read(buf.get(), static_cast<std::streamsize>(cap));
    XXH3_128bits_update(st, buf.get(), static_cast<size_t>(in.gcount()));
  }
  bool bad = in.bad();
  XXH128_hash_t h = XXH3_128bits_digest(st);
  XXH3_freeState(st);
  if (bad) throw IoError("error while reading '" + path.string() + "'");
  return {h.high64, h.low64};
}

Hasher::Hasher() : state_(XXH3_createState()) {
  XXH3_128bits_reset(static_cast<XXH3_state_t*>(state_));
}
Hasher::~Hasher() { XXH3_freeState(static_cast<XXH3_state_t*>(state_)); }

Hasher& Hasher::add(std::string_view text) {
  uint64_t n = text.size();
  XXH3_128bits_update(static_cast<XXH3_state_t*>(state_), &n, sizeof n);
  XXH3_128bits_update(static_cast<XXH3_state_t*>(state_), text.data(), text.size());
  return *this;
}

Hasher& Hasher::add(const Hash128& h) {
  uint64_t v[2] = {h.hi, h.lo};
  XXH3_128bits_update(static_cast<XXH3_state_t*>(state_), v, sizeof v);
  return *this;
}

Hash128 Hasher::finish() const {
  XXH128_hash_t h = XXH3_128bits_digest(static_cast<XXH3_state_t*>(state_));
  return {h.high64, h.low64};
}

// ---- rng key derivation lives here to keep xxhash in one TU ----

uint64_t derive_key(uint64_t parent, std::initializer_list<uint64_t> ids) {
  uint64_t buf[16];
  size_t n = 0;
  buf[n++] = parent;
  for (uint64_t id : ids) {
    if (n == 16) {  // long id lists: fold
      buf[0] = XXH3_64bits(buf, n * sizeof(uint64_t));
      n = 1;
    }
    buf[n++] = id;
  }
  return XXH3_64bits(buf, n * sizeof(uint64_t));
}

uint64_t derive_key(uint64_t parent, std::string_view name) {
  return XXH3_64bits_withSeed(name.data(), name.size(), parent);
}

__extension__ typedef unsigned __int128 u128;

int64_t RandomStream::uniform_int(int64_t lo, int64_t hi) {
  SYLVA_CHECK_LE(lo, hi);
  uint64_t range = static_cast<uint64_t>(hi) - static_cast<uint64_t>(lo) + 1;
  if (range == 0) return static_cast<int64_t>(next_u64());  // full 64-bit range
  // Lemire 2019, "Fast random integer generation in an interval".
  u128 m = static_cast<u128>(next_u64()) * range;
  uint64_t l = static_cast<uint64_t>(m);
  if (l < range) {
    uint64_t t = (0 - range) % range;
    while (l < t) {
      m = static_cast<u128>(next_u64()) * range;
      l = static_cast<uint64_t>(m);
    }
  }
  return lo + static_cast<int64_t>(m >> 64);
}

}  // namespace sylva
