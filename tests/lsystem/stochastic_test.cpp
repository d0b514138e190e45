// Stochastic choice and constant draws: frequencies by chi-square tests, stream keying.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "lsystem_test_util.h"
#include "pipeline/core/rng.h"

using namespace sylva;
using namespace sylva::lsystem;
using namespace sylva::lsystem::test;

namespace {
double chi_square(const std::vector<double>& observed, const std::vector<double>& p) {
  double n = 0, x = 0;
  for (double o : observed) n += o;
  for (size_t i = 0; i < p.size(); ++i) x += (observed[i] - n * p[i]) * (observed[i] - n * p[i]) / (n * p[i]);
  return x;
}
// Critical values of the chi-square distribution at p = 0.001.
constexpr double kChi2Df2 = 13.816, kChi2Df9 = 27.877;

const char* kThree = "rules:\n  - \"A -> (0.2) B\"\n  - \"A -> (0.3) C\"\n  - \"A -> (0.5) D\"\n";

std::vector<double> counts(const std::string& s, const std::string& symbols) {
  std::vector<double> c(symbols.size(), 0);
  for (char ch : s) {
    auto k = symbols.find(ch);
    if (k != std::string::npos) ++c[k];
  }
  return c;
}
}  // namespace

TEST(lsystem, stochastic_choice_frequencies_over_seeds) {
  Grammar g = grammar(std::string("axiom: A\n") + kThree);
  std::string all;
  for (uint64_t seed = 0; seed < 3000; ++seed) all += derive(g, 1, seed);
  EXPECT_LT(chi_square(counts(all, "BCD"), {0.2, 0.3, 0.5}), kChi2Df2);
}

TEST(lsystem, stochastic_choice_frequencies_along_a_string) {
  Grammar g = grammar(std::string("axiom: \"@repeat(i, 6000) A @end\"\n") + kThree);
  std::string s = derive(g, 1, 7, 1000);
  EXPECT_EQ(s.size(), 6000u);
  EXPECT_LT(chi_square(counts(s, "BCD"), {0.2, 0.3, 0.5}), kChi2Df2);
}

TEST(lsystem, stochastic_choice_uses_the_documented_stream) {
  // Module i of iteration k of model m draws from RandomStream(seed, {m, k, i}).
  Grammar g = grammar("axiom: \"@repeat(i, 64) A @end\"\nrules:\n  - \"A -> (0.5) B\"\n  - \"A -> (0.5) C\"\n");
  ExpandOptions o;
  o.iterations = 1;
  o.seed = 99;
  o.model_id = 5;
  std::string s = to_text(expand(g, o));
  for (uint64_t i = 0; i < 64; ++i) {
    RandomStream r(99, {5, 1, i});
    EXPECT_EQ(s[i], r.next_double() < 0.5 ? 'B' : 'C') << i;
  }
}

TEST(lsystem, stochastic_alternatives_under_conditions) {
  // Pine-style (forestgenerator.md §3.7): deterministic for long and short branches,
  // a 0.6/0.4 choice in between.
  Grammar g = grammar(R"Y(
axiom: "@repeat(i, 4000) B(0.7)B(0.4)B(0.1) @end"
rules:
  - "B(l) : l >= 0.6 -> X"
  - "B(l) : l >= 0.3 && l < 0.6 -> (0.6) Y"
  - "B(l) : l >= 0.3 && l < 0.6 -> (0.4) Z"
  - "B(l) : l < 0.3 -> W"
)Y");
  std::string s = derive(g, 1, 3);
  ASSERT_EQ(s.size(), 12000u);
  std::vector<double> yz{0, 0};
  for (size_t i = 0; i < s.size(); i += 3) {
    EXPECT_EQ(s[i], 'X');
    ASSERT_TRUE(s[i + 1] == 'Y' || s[i + 1] == 'Z');
    ++yz[s[i + 1] == 'Y' ? 0 : 1];
    EXPECT_EQ(s[i + 2], 'W');
  }
  // chi-square with 1 degree of freedom, p = 0.001.
  EXPECT_LT(chi_square(yz, {0.6, 0.4}), 10.828);
}

TEST(lsystem, per_use_constants_are_uniform_and_fresh) {
  Grammar g = grammar(R"Y(
axiom: "@repeat(i, 20000) A @end"
constants:
  a0: [15, 30]
  k: {range: [1, 4], integer: true}
rules:
  - "A -> F(a0, a0, k)"
)Y");
  ExpandOptions o;
  o.iterations = 1;
  o.seed = 11;
  ModuleString s = expand(g, o);
  std::vector<double> bins(10, 0), ks(3, 0);
  size_t same = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    double a = s.params()[3 * i], b = s.params()[3 * i + 1], k = s.params()[3 * i + 2];
    ASSERT_GE(a, 15);
    ASSERT_LT(a, 30);
    ++bins[static_cast<size_t>((a - 15) / 1.5)];
    same += a == b;
    ASSERT_TRUE(k == 1 || k == 2 || k == 3) << k;
    ++ks[static_cast<size_t>(k - 1)];
  }
  EXPECT_EQ(same, 0u) << "each occurrence is its own draw";
  EXPECT_LT(chi_square(bins, std::vector<double>(10, 0.1)), kChi2Df9);
  EXPECT_LT(chi_square(ks, {1.0 / 3, 1.0 / 3, 1.0 / 3}), kChi2Df2);
  // uniform(a, b) in expressions.
  Grammar u = grammar("axiom: \"@repeat(i, 1000) A @end\"\nrules:\n  - \"A -> F(uniform(-2, 3))\"\n");
  ModuleString su = expand(u, o);
  for (double v : su.params()) {
    EXPECT_GE(v, -2);
    EXPECT_LT(v, 3);
  }
}

TEST(lsystem, per_model_constants_are_fixed_within_a_model) {
  Grammar g = grammar(R"Y(
axiom: "@repeat(i, 50) A @end"
constants:
  nB: {range: [7, 9], integer: true, per: model}
  s: {range: [0, 1], per: model}
rules:
  - "A -> F(nB, s)A"
)Y");
  std::map<double, int> nbs;
  std::set<double> ss;
  for (uint64_t model = 0; model < 200; ++model) {
    ExpandOptions o;
    o.iterations = 3;
    o.seed = 1;
    o.model_id = model;
    ModuleString s = expand(g, o);
    auto p = s.params();
    ASSERT_EQ(p.size(), 300u);
    for (size_t i = 0; i < p.size(); i += 2) {
      EXPECT_EQ(p[i], p[0]);
      EXPECT_EQ(p[i + 1], p[1]);
    }
    ++nbs[p[0]];
    ss.insert(p[1]);
  }
  ASSERT_EQ(nbs.size(), 2u);
  EXPECT_EQ(nbs.begin()->first, 7);
  EXPECT_NEAR(nbs[7], 100, 30);  // binomial(200, 0.5), 4 sd
  EXPECT_EQ(ss.size(), 200u);
}

TEST(lsystem, per_slot_constants_are_fixed_per_model_and_slot) {
  Grammar g = grammar(R"Y(
axiom: "@repeat(i, 6) A(i) @end"
constants:
  aS: {range: [0, 360], per: slot}
rules:
  - "A(i) -> F(aS[i])A(i)"
)Y");
  ExpandOptions o;
  o.iterations = 4;
  o.seed = 2;
  ModuleString s = expand(g, o);
  ModelValues mv = draw_model(g, 2, 0);
  std::set<double> distinct;
  auto off = s.offsets();
  for (size_t m = 0; m < s.size(); ++m) {
    if (s.symbols()[m] != 'F') continue;
    // Find this F's slot: the A that follows it in its run.
    size_t a = m;
    while (s.symbols()[a] != 'A') ++a;
    auto slot = static_cast<uint64_t>(s.params()[off[a]]);
    EXPECT_EQ(s.params()[off[m]], slot_constant(g, mv, "aS", slot));
    distinct.insert(s.params()[off[m]]);
  }
  EXPECT_EQ(distinct.size(), 6u);
  o.model_id = 1;
  EXPECT_NE(to_text(expand(g, o)), to_text(s));
}
