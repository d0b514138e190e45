// Stochastic choice and constant draws: frequencies by chi-square tests, stream keying.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "lsystem_test_util.h"
#include "pipeline/core/rng.h"
#include "pipeline/core/threads.h"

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
  // Module i of iteration k of model m of species sp draws from
  // RandomStream(derive_key(derive_key(seed, "lsystem"), sp), {m, k, i}); a standalone
  // grammar file's species is its file stem ("g" for g.yaml).
  Grammar g = grammar("axiom: \"@repeat(i, 64) A @end\"\nrules:\n  - \"A -> (0.5) B\"\n  - \"A -> (0.5) C\"\n");
  EXPECT_EQ(g.species, "g");
  ExpandOptions o;
  o.iterations = 1;
  o.seed = 99;
  o.model_id = 5;
  std::string s = to_text(expand(g, o));
  const uint64_t root = derive_key(derive_key(99, "lsystem"), "g");
  EXPECT_EQ(stream_root(99, "g"), root);
  for (uint64_t i = 0; i < 64; ++i) {
    RandomStream r(root, {5, 1, i});
    EXPECT_EQ(s[i], r.next_double() < 0.5 ? 'B' : 'C') << i;
  }
}

namespace {
// A species file whose grammar draws at every step: stochastic choice, per-use, per-model
// and per-slot constants.
std::string species_file(const std::string& name) {
  return (name.empty() ? std::string() : "name: " + name + "\n") +
         "ecology: {density: 0.5}\ngrammar:\n  axiom: \"@repeat(i, 40) A(i) @end\"\n"
         "  constants:\n    a: [0, 1]\n    m: {range: [0, 1], per: model}\n"
         "    s: {range: [0, 1], per: slot}\n"
         "  rules:\n    - \"A(i) -> (0.5) F(a, m, s[i])A(i)\"\n    - \"A(i) -> (0.5) A(i)\"\n";
}
}  // namespace

TEST(lsystem, species_draw_from_their_own_streams) {
  // Two species with the same grammar (shape and all) but different names derive different
  // strings for the same seed and variant: every stream is keyed by the species name.
  Grammar oak = parse_grammar_text(species_file("oak"), "recipes/species/oak.yaml");
  Grammar pine = parse_grammar_text(species_file("pine"), "recipes/species/pine.yaml");
  EXPECT_EQ(oak.species, "oak");
  EXPECT_EQ(pine.species, "pine");
  for (uint64_t variant : {0, 1, 7}) {
    std::string a = derive(oak, 4, 3, 65536, variant), b = derive(pine, 4, 3, 65536, variant);
    EXPECT_NE(a, b) << "variant " << variant;
    // The per-model constant differs too (it is the same in every module of one model).
    ModelValues mo = draw_model(oak, 3, variant), mp = draw_model(pine, 3, variant);
    EXPECT_NE(model_constant(oak, mo, "m"), model_constant(pine, mp, "m"));
    EXPECT_NE(slot_constant(oak, mo, "s", 0), slot_constant(pine, mp, "s", 0));
  }
  // The name, not the file, is the key: the driver's copy lsystem/oak/species.yaml (which
  // has `name: oak`) derives what recipes/species/oak.yaml does.
  Grammar copy = parse_grammar_text(species_file("oak"), "out/lsystem/oak/species.yaml");
  EXPECT_EQ(derive(copy, 4, 3), derive(oak, 4, 3));
  // Without `name:` the file stem names the species, as the recipe loader does.
  Grammar unnamed = parse_grammar_text(species_file(""), "x/pine.yaml");
  EXPECT_EQ(unnamed.species, "pine");
  EXPECT_EQ(derive(unnamed, 4, 3), derive(pine, 4, 3));
}

TEST(lsystem, species_streams_are_deterministic_for_any_thread_count_and_grain) {
  Grammar oak = parse_grammar_text(species_file("oak"), "oak.yaml");
  std::string ref;
  {
    ThreadControl one(1);
    ref = derive(oak, 6, 11, 65536, 2);
  }
  for (int threads : {1, 2, 4}) {
    ThreadControl tc(threads);
    for (size_t grain : {1, 7, 65536})
      EXPECT_EQ(derive(oak, 6, 11, grain, 2), ref) << threads << " threads, grain " << grain;
  }
  EXPECT_NE(derive(oak, 6, 12, 65536, 2), ref) << "another seed";
  EXPECT_NE(derive(oak, 6, 11, 65536, 3), ref) << "another variant";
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
