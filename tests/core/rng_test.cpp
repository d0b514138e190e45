#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "pipeline/core/rng.h"

using sylva::RandomStream;

TEST(rng, same_key_same_numbers_anywhere) {
  RandomStream a(42, {1, 2, 3});
  RandomStream b(42, {1, 2, 3});
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.next_u64(), b.next_u64());
  RandomStream c(42, {1, 2, 3});
  EXPECT_EQ(c.at(57), RandomStream(42, {1, 2, 3}).at(57));  // random access = sequential
}

TEST(rng, different_ids_give_different_streams) {
  std::set<uint64_t> firsts;
  for (uint64_t id = 0; id < 1000; ++id) firsts.insert(RandomStream(7, {id}).next_u64());
  EXPECT_EQ(firsts.size(), 1000u);
  EXPECT_NE(RandomStream(7, {1, 2}).next_u64(), RandomStream(7, {2, 1}).next_u64());
}

TEST(rng, uniform_double_moments) {
  RandomStream r(1, {9});
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    double x = r.next_double();
    ASSERT_GE(x, 0.0);
    ASSERT_LT(x, 1.0);
    sum += x;
    sum2 += x * x;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.005);
  EXPECT_NEAR(sum2 / n - (sum / n) * (sum / n), 1.0 / 12, 0.002);
}

TEST(rng, uniform_int_is_unbiased_chi_square) {
  RandomStream r(3, {4});
  const int k = 7, n = 70000;
  std::vector<int> counts(k);
  for (int i = 0; i < n; ++i) {
    int64_t v = r.uniform_int(-3, 3);
    ASSERT_GE(v, -3);
    ASSERT_LE(v, 3);
    counts[static_cast<size_t>(v + 3)]++;
  }
  double chi2 = 0, e = double(n) / k;
  for (int c : counts) chi2 += (c - e) * (c - e) / e;
  EXPECT_LT(chi2, 22.46);  // p = 0.001 critical value for 6 degrees of freedom
}
