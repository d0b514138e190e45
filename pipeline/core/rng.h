#pragma once
// Counter-based random streams keyed by (seed, stable item id).
//
// Results must never depend on scheduling (DESIGN.md "Determinism"), so there is no shared
// generator: every item (a species' model, a tile, a plant, a frame) derives its own key
// from the recipe seed and its identity, and draws value k of its stream as a pure
// function mix(key, k). Two streams with different ids are independent; a stream can be
// re-created anywhere (another thread, another process, another farm node) and yields the
// same numbers.
//
// The mixer is SplitMix64's finaliser over key + k·γ (Steele, Lea & Flood 2014, "Fast
// splittable pseudorandom number generators"), which is itself a counter-based generator;
// keys are derived with XXH3 so that structured ids (seed, 0, 1, 2 …) do not collide.

#include <cstdint>
#include <initializer_list>
#include <string_view>

namespace sylva {

inline constexpr uint64_t splitmix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Derives a stream key from a parent key and a list of integer ids / a name.
uint64_t derive_key(uint64_t parent, std::initializer_list<uint64_t> ids);
uint64_t derive_key(uint64_t parent, std::string_view name);

class RandomStream {
 public:
  explicit RandomStream(uint64_t key, uint64_t counter = 0) : key_(key), counter_(counter) {}
  RandomStream(uint64_t seed, std::initializer_list<uint64_t> ids)
      : key_(derive_key(seed, ids)), counter_(0) {}

  // The k-th value of this stream, without advancing.
  uint64_t at(uint64_t k) const { return splitmix64(key_ + (k + 1) * 0x9e3779b97f4a7c15ULL); }
  uint64_t next_u64() { return at(counter_++); }
  // Uniform in [0, 1) with 53 random bits.
  double next_double() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * next_double(); }
  // Uniform integer in [lo, hi] (inclusive), unbiased (Lemire's method with rejection).
  int64_t uniform_int(int64_t lo, int64_t hi);
  // A child stream for a sub-item, independent of this one's draws.
  RandomStream child(uint64_t id) const { return RandomStream(derive_key(key_, {id})); }

  uint64_t key() const { return key_; }
  uint64_t counter() const { return counter_; }

 private:
  uint64_t key_;
  uint64_t counter_;
};

}  // namespace sylva
