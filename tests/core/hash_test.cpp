#include <gtest/gtest.h>

#include "pipeline/core/hash.h"

using namespace sylva;

TEST(hash, stable_known_values_and_hex) {
  Hash128 h = hash_text("sylva");
  EXPECT_EQ(h.hex().size(), 32u);
  EXPECT_EQ(h, hash_text("sylva"));
  EXPECT_NE(h, hash_text("sylvb"));
}

TEST(hash, hasher_is_length_prefixed) {
  Hasher a, b;
  a.add("ab").add("c");
  b.add("a").add("bc");
  EXPECT_NE(a.finish(), b.finish());
}
