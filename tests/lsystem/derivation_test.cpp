// Exact derivations from "The Algorithmic Beauty of Plants" (Prusinkiewicz & Lindenmayer
// 1990) and string lengths of classic systems.
#include <gtest/gtest.h>

#include <map>
#include <numbers>
#include <utility>
#include <vector>
#include <tbb/global_control.h>

#include "lsystem_test_util.h"
#include "pipeline/core/text.h"
#include "tests/support/scratch_dir.h"

using namespace sylva;
using namespace sylva::lsystem;
using namespace sylva::lsystem::test;

namespace {
// Independent oracle for context-free, non-parametric, deterministic systems.
std::string naive(std::string s, const std::map<char, std::string>& rules, int n) {
  for (int k = 0; k < n; ++k) {
    std::string t;
    for (char c : s) {
      auto it = rules.find(c);
      t += it == rules.end() ? std::string(1, c) : it->second;
    }
    s = t;
  }
  return s;
}
}  // namespace

TEST(lsystem, bracketed_deterministic_abop_fig_1_24) {
  // ABOP Fig. 1.24(d): X -> F[+X]F[-X]+X, F -> FF.
  const std::string yaml = "axiom: X\nrules:\n  - \"X -> F[+X]F[-X]+X\"\n  - \"F -> FF\"\n";
  EXPECT_EQ(derive(yaml, 0), "X");
  EXPECT_EQ(derive(yaml, 1), "F[+X]F[-X]+X");
  EXPECT_EQ(derive(yaml, 2), "FF[+F[+X]F[-X]+X]FF[-F[+X]F[-X]+X]+F[+X]F[-X]+X");
  for (int n = 0; n <= 7; ++n)
    EXPECT_EQ(derive(yaml, n, 0, 5), naive("X", {{'X', "F[+X]F[-X]+X"}, {'F', "FF"}}, n)) << n;
}

TEST(lsystem, parametric_abop_section_1_10) {
  // ABOP §1.10, Fig. 1.32 (p. 43).
  const std::string yaml = R"Y(
axiom: "B(2)A(4,4)"
rules:
  - "A(x,y) : y <= 3 -> A(x*2, x+y)"
  - "A(x,y) : y > 3 -> B(x)A(x/y, 0)"
  - "B(x) : x < 1 -> C"
  - "B(x) : x >= 1 -> B(x-1)"
)Y";
  Grammar g = grammar(yaml);
  EXPECT_EQ(derive(g, 0), "B(2)A(4,4)");
  EXPECT_EQ(derive(g, 1), "B(1)B(4)A(1,0)");
  EXPECT_EQ(derive(g, 2), "B(0)B(3)A(2,1)");
  EXPECT_EQ(derive(g, 3), "CB(2)A(4,3)");
  EXPECT_EQ(derive(g, 4), "CB(1)A(8,7)");
  EXPECT_EQ(derive(g, 5), "CB(0)B(8)A(" + format_double(8.0 / 7.0) + ",0)");
}

TEST(lsystem, signal_propagation_abop_section_1_8) {
  // ABOP §1.8: ω = baaaaaaaa, b < a -> b, b -> a: the signal moves one step per iteration.
  const std::string yaml = "axiom: baaaaaaaa\nrules:\n  - \"b < a -> b\"\n  - \"b -> a\"\n";
  Grammar g = grammar(yaml);
  for (int n = 0; n <= 8; ++n) {
    std::string want(9, 'a');
    want[static_cast<size_t>(n)] = 'b';
    EXPECT_EQ(derive(g, n), want) << n;
    EXPECT_EQ(derive(g, n, 0, 1), want) << "grain 1 (context across every chunk boundary)";
  }
  EXPECT_EQ(derive(g, 9), "aaaaaaaaa");
}

TEST(lsystem, parametric_context_binds_neighbour_parameters) {
  // Acropetal signal with values: each module takes its left neighbour's value plus one.
  const std::string yaml = "axiom: \"A(0)A(5)A(5)A(5)\"\nrules:\n  - \"A(l) < A(x) -> A(l+1)\"\n";
  EXPECT_EQ(derive(yaml, 1), "A(0)A(1)A(6)A(6)");
  EXPECT_EQ(derive(yaml, 3), "A(0)A(1)A(2)A(3)");
}

TEST(lsystem, bracketed_context_abop_page_32) {
  // ABOP p. 32: BC < S > G[H]M applies to S in ABC[DE][SG[HI[JK]L]MNO]: the left context
  // skips the branch [DE] and steps out of [SG...] to its parent; the right context skips
  // the rest of the branch [HI[JK]L].
  const std::string axiom = "ABC[DE][SG[HI[JK]L]MNO]";
  std::string yaml = "axiom: \"" + axiom + "\"\nrules:\n  - \"B C < S > G [ H ] M -> X\"\n";
  EXPECT_EQ(derive(yaml, 1), "ABC[DE][XG[HI[JK]L]MNO]");
  // Each part of the context is required.
  for (const char* rule : {"B D < S -> X", "A C < S -> X", "S > G [ H ] N -> X",
                           "S > G [ I ] M -> X", "E < S -> X"}) {
    std::string y = "axiom: \"" + axiom + "\"\nrules:\n  - \"" + rule + "\"\n";
    EXPECT_EQ(derive(y, 1), axiom) << rule;
  }
  // A right context skips whole branches: G's next module on its own axis is M.
  EXPECT_EQ(derive("axiom: \"" + axiom + "\"\nrules:\n  - \"G > M -> Y\"\n", 1),
            "ABC[DE][SY[HI[JK]L]MNO]");
  // A left context does not see into a branch it is not on: H's left context is G.
  EXPECT_EQ(derive("axiom: \"" + axiom + "\"\nrules:\n  - \"G < H -> Z\"\n  - \"L < M -> Z\"\n", 1),
            "ABC[DE][SG[ZI[JK]L]MNO]");
  // M's left neighbour on its axis is G (the branch [HI[JK]L] is skipped).
  EXPECT_EQ(derive("axiom: \"" + axiom + "\"\nrules:\n  - \"G < M -> Z\"\n", 1),
            "ABC[DE][SG[HI[JK]L]ZNO]");
}

TEST(lsystem, ignore_set_is_skipped_in_context) {
  const std::string yaml =
      "axiom: \"a+-/b\"\nignore: \"+-/\"\nrules:\n  - \"a < b -> c\"\n  - \"a > b -> d\"\n";
  EXPECT_EQ(derive(yaml, 1), "d+-/c");
  // Without the ignore set the contexts do not match.
  EXPECT_EQ(derive("axiom: \"a+-/b\"\nrules:\n  - \"a < b -> c\"\n  - \"a > b -> d\"\n", 1),
            "a+-/b");
  // Ignored symbols inside a skipped branch and around brackets.
  EXPECT_EQ(derive("axiom: \"a+[-x]+b\"\nignore: \"+-\"\nrules:\n  - \"a < b -> c\"\n", 1),
            "a+[-x]+c");
}

TEST(lsystem, string_lengths_fibonacci_and_koch) {
  // Anabaena (ABOP §1.2): a -> ab, b -> a; |w_n| is Fibonacci.
  Grammar algae = grammar("axiom: a\nrules:\n  - \"a -> ab\"\n  - \"b -> a\"\n");
  uint64_t f0 = 1, f1 = 2;  // |w0| = 1, |w1| = 2
  for (int n = 0; n <= 30; ++n) {
    ExpandOptions o;
    o.iterations = n;
    o.grain = 1000;
    EXPECT_EQ(expand(algae, o).size(), f0) << n;
    uint64_t f2 = f0 + f1;
    f0 = f1;
    f1 = f2;
  }
  // Quadratic Koch island edge (ABOP Fig. 1.7b): F -> F+F-F-F+F gives 5^n F and 5^n - 1 turns.
  Grammar koch = grammar("axiom: F\nrules:\n  - \"F -> F+F-F-F+F\"\n");
  uint64_t p = 1;
  for (int n = 0; n <= 8; ++n, p *= 5) {
    ExpandOptions o;
    o.iterations = n;
    o.grain = 777;
    ModuleString s = expand(koch, o);
    EXPECT_EQ(s.size(), 2 * p - 1) << n;
    EXPECT_EQ(std::count(s.symbols().begin(), s.symbols().end(), 'F'), static_cast<ptrdiff_t>(p));
  }
}

TEST(lsystem, identical_for_any_grain_and_thread_count) {
  // Parametric + stochastic + context-sensitive + repetition: every feature that could leak
  // the chunk partition or the schedule into the output.
  const std::string yaml = R"Y(
axiom: "A(1,0)"
ignore: "+-/"
constants:
  a0: [15, 30]
  nB: {range: [2, 5], integer: true, per: model}
  aS: {range: [0, 360], per: slot}
rules:
  - "A(x,d) -> (0.5) F(x)[+(a0)A(x*0.9, d+1)]/(aS[d])A(x*0.8, d+1)"
  - "A(x,d) -> (0.5) F(x) @repeat(i, nB) [-(i*a0)B(i)] @end A(x*0.7, d+1)"
  - "F(l) < B(i) -> B(i+l)"
  - "F(l) : l > 0.5 -> F(l*uniform(0.9, 1.1))"
)Y";
  Grammar g = grammar(yaml);
  ExpandOptions o;
  o.iterations = 14;
  o.seed = 42;
  o.grain = 65536;
  std::string ref;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    ref = to_text(expand(g, o));
  }
  ASSERT_GT(ref.size(), 10000u);
  for (size_t grain : {1, 3, 64, 1000}) {
    for (int threads : {1, 2, 4}) {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
      o.grain = grain;
      EXPECT_EQ(to_text(expand(g, o)), ref) << "grain " << grain << ", threads " << threads;
    }
  }
  o.seed = 43;
  EXPECT_NE(to_text(expand(g, o)), ref);
}

TEST(lsystem, buffers_outgrow_the_previous_steps_expansion) {
  // Chunk buffers are sized from the previous step's output per input module; here that
  // ratio alternates 1, 8, 1, ..., so every third step each buffer outgrows its estimate
  // several times (with parameters too), and the later strings (2 M modules, 16 MB of
  // parameters) span several arena blocks, which are recycled every other step.
  Grammar g = grammar(R"Y(
axiom: "A(1)"
rules:
  - "A(x) -> B(x)"
  - "B(x) -> C(x)C(x+1)C(x+2)C(x+3)C(x+4)C(x+5)C(x+6)C(x+7)"
  - "C(x) -> A(x+x)"
)Y");
  // Oracle: the same rewriting on a plain vector.
  std::vector<std::pair<char, double>> s{{'A', 1}};
  for (int n = 0; n <= 20; ++n) {
    if (n > 0) {
      std::vector<std::pair<char, double>> t;
      for (auto [c, x] : s) {
        if (c == 'A') t.push_back({'B', x});
        if (c == 'B')
          for (int i = 0; i < 8; ++i) t.push_back({'C', x + i});
        if (c == 'C') t.push_back({'A', x + x});
      }
      s = std::move(t);
    }
    if (n % 4 != 1 && n != 20) continue;  // a sample of steps, and the largest
    ModuleString want;
    for (auto [c, x] : s) want.push(c, {x});
    for (size_t grain : {size_t{100}, size_t{4096}, size_t{65536}}) {
      for (int threads : {1, 2}) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism,
                              static_cast<size_t>(threads));
        ExpandOptions o;
        o.iterations = n;
        o.grain = grain;
        ModuleString got = expand(g, o);
        ASSERT_EQ(got.size(), want.size()) << "n " << n << ", grain " << grain;
        ASSERT_TRUE(got == want) << "n " << n << ", grain " << grain << ", threads " << threads;
      }
    }
  }
  EXPECT_EQ(s.size(), size_t{1} << 21);  // 8^7 modules C after step 20
}

TEST(lsystem, a_string_that_explodes_from_one_module_is_not_over_reserved) {
  // Step 1 writes 300 000 modules per input module; step 2 must not size each of its chunk
  // buffers by that ratio (65 536 x 300 000 modules) but still derive the exact string.
  Grammar g = grammar("axiom: A\nrules:\n  - \"A -> @repeat(i, 300000) B(i) @end\"\n"
                      "  - \"B(x) -> B(x)C\"\n");
  ExpandOptions o;
  o.iterations = 2;
  ModuleString s = expand(g, o);
  ASSERT_EQ(s.size(), 600000u);
  ASSERT_EQ(s.param_count(), 300000u);
  for (size_t i = 0; i < s.size(); i += 2) {
    ASSERT_EQ(s.symbols()[i], 'B') << i;
    ASSERT_EQ(s.symbols()[i + 1], 'C') << i;
    ASSERT_EQ(s.params()[i / 2], static_cast<double>(i / 2)) << i;
  }
}

TEST(lsystem, expressions_functions_and_degrees) {
  const std::string yaml = R"Y(
axiom: "A(3)"
constants:
  r: 0.5
functions:
  half(x): "x * r"
  tri(a, b): "sqrt(a^2 + b^2)"
rules:
  - "A(x) -> F(half(x), tri(3, 4), -2^2, sin(30), cos(60) + acos(0), atan2(1, 1), x > 2 ? 1 : 0, x < 2 || x > 2, !(x == 3), min(x, 2), max(x, 5), clamp(x, 0, 1), floor(2.7), ceil(2.2), abs(-x), pow(2, 10), exp(0), log(1), 7 - 2 - 1, 2^3^2)"
)Y";
  EXPECT_EQ(derive(yaml, 1),
            "F(1.5,5,-4," + format_double(std::sin(30 * std::numbers::pi / 180)) + "," +
                format_double(std::cos(60 * std::numbers::pi / 180) + 90) + "," +
                format_double(std::atan2(1.0, 1.0) * 180 / std::numbers::pi) +
                ",1,1,0,2,5,1,2,3,3,1024,1,0,4,512)");
}

TEST(lsystem, repeat_with_loop_variable_and_nesting) {
  const std::string yaml = R"Y(
axiom: "A(3)"
rules:
  - "A(n) -> @repeat(i, n) [ @repeat(j, i) F(i, j) @end ] @end X(n)"
)Y";
  EXPECT_EQ(derive(yaml, 1), "[][F(1,0)][F(2,0)F(2,1)]X(3)");
  EXPECT_EQ(derive("axiom: \"@repeat(k, 3) B(k*2) @end\"\nrules: []\n", 0), "B(0)B(2)B(4)");
}

TEST(lsystem, final_rules_apply_once_after_the_last_iteration) {
  const std::string yaml = "axiom: A\nrules:\n  - \"A -> F[+A]A\"\nfinal_rules:\n  - \"A -> ~(0)\"\n";
  EXPECT_EQ(derive(yaml, 0), "~(0)");
  EXPECT_EQ(derive(yaml, 1), "F[+~(0)]~(0)");
  Grammar g = grammar(yaml);
  ExpandOptions o;
  o.iterations = 1;
  o.apply_final = false;
  EXPECT_EQ(to_text(expand(g, o)), "F[+A]A");
}

TEST(lsystem, unmatched_modules_are_copied_and_arity_must_match) {
  // A rule for A(x) does not touch a parameterless A from another symbol's successor;
  // modules without rules (any arity) pass through unchanged.
  const std::string yaml = "axiom: \"F(1,2,3)A(1)+(90)\"\nrules:\n  - \"A(x) -> A(x+1)\"\n";
  EXPECT_EQ(derive(yaml, 2), "F(1,2,3)A(3)+(90)");
}

TEST(lsystem, first_matching_rule_in_file_order_wins) {
  const std::string yaml =
      "axiom: \"A(5)\"\nrules:\n  - \"A(x) : x > 3 -> B\"\n  - \"A(x) : x > 1 -> C\"\n  - \"A(x) -> D\"\n";
  EXPECT_EQ(derive(yaml, 1), "B");
  EXPECT_EQ(derive("axiom: \"A(2)A(0)\"\nrules:\n  - \"A(x) : x > 3 -> B\"\n  - \"A(x) : x > 1 -> C\"\n  - \"A(x) -> D\"\n", 1), "CD");
}

TEST(lsystem, overrides_replace_constants) {
  std::string path = (sylva::test::scratch_dir("lsystem_override") / "override.yaml").string();
  {
    FILE* f = std::fopen(path.c_str(), "w");
    std::fputs("axiom: A\nconstants:\n  n: 2\nrules:\n  - \"A -> @repeat(i, n) F @end\"\n", f);
    std::fclose(f);
  }
  ExpandOptions o;
  o.iterations = 1;
  EXPECT_EQ(to_text(expand(load_grammar(path), o)), "FF");
  EXPECT_EQ(to_text(expand(load_grammar(path, {"constants.n=4"}), o)), "FFFF");
  try {
    load_grammar(path, {"constants.m=4"});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no constant 'm'"), std::string::npos) << e.what();
  }
  try {
    load_grammar(path, {"constant.n=4"});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'constants'"), std::string::npos) << e.what();
  }
}

TEST(lsystem, species_file_embeds_the_grammar) {
  // Other top-level keys belong to other stages and are ignored; the grammar block itself
  // is checked strictly.
  const std::string yaml = R"Y(
name: test_tree
ecology: {density: 0.5}
growth: {min_iterations: 3}
grammar:
  axiom: A
  rules:
    - "A -> FA"
)Y";
  EXPECT_EQ(derive(yaml, 3), "FFFA");
  InputError e = grammar_error("name: t\ngrammar:\n  axiom: A\n  rulse: []\n");
  ASSERT_EQ(e.diagnostics().size(), 1u);
  EXPECT_EQ(e.diagnostics()[0].str(),
            "g.yaml:4:3: unknown key 'rulse' in the grammar (did you mean 'rules'?)");
}

// An empty successor erases the module (found by fuzz_lsystem_rule: "A(X,y) : y <= 0 ->"
// copied from a null pointer); an empty result string stays empty.
TEST(lsystem, empty_successor_erases_the_module) {
  const std::string yaml = R"Y(
axiom: "A(1,1)B A(2,0)B"
rules:
  - "A(x,y) : y <= 0 ->"
  - "A(x,y) : y > 0 -> A(x,y-1)"
  - "B ->"
)Y";
  Grammar g = grammar(yaml);
  EXPECT_EQ(derive(g, 1), "A(1,0)");
  EXPECT_EQ(derive(g, 2), "");
  EXPECT_EQ(derive(g, 3), "");
}
