// Hostile grammars: nesting, length and iteration counts beyond the named limits of
// GRAMMAR.md §9 are input errors (or limit errors) at the offending character, never a stack
// overflow, and long but flat expressions parse in linear time.
#include <gtest/gtest.h>

#include <string>

#include "lsystem_test_util.h"
#include "pipeline/core/text.h"

using namespace sylva;
using namespace sylva::lsystem;
using namespace sylva::lsystem::test;

namespace {
std::string repeat(const std::string& s, size_t n) {
  std::string r;
  r.reserve(s.size() * n);
  for (size_t i = 0; i < n; ++i) r += s;
  return r;
}

// `axiom: "F(<e>)"`: the expression starts at column 11 of line 1.
std::string axiom_with(const std::string& e) { return "axiom: \"F(" + e + ")\"\nrules: []\n"; }

// The first diagnostic of a grammar.
std::string first_error(const std::string& yaml) {
  InputError e = grammar_error(yaml);
  if (e.diagnostics().empty()) return "(no diagnostics)";
  return e.diagnostics()[0].str();
}

const std::string kTooDeep =
    "expression nested too deeply: more than 256 levels (each parenthesis, call, index, unary "
    "operator, '^' and '?:' opens one; GRAMMAR.md §9)";

// Column of character `offset` of the expression in axiom_with().
std::string col(size_t offset) { return "g.yaml:1:" + std::to_string(11 + offset) + ": "; }
}  // namespace

TEST(lsystem, limit_constants_are_the_documented_values) {
  EXPECT_EQ(kMaxExpressionDepth, 256);
  EXPECT_EQ(kMaxTextBytes, size_t{1} << 20);
  EXPECT_EQ(kMaxRepeatDepth, 64);
  EXPECT_EQ(kMaxCompileDepth, 2048);
  EXPECT_EQ(kMaxGrammarInstructions, size_t{1} << 22);
  EXPECT_EQ(kDefaultMaxIterations, 1000);
}

TEST(lsystem, deep_parentheses_are_an_error_at_the_offending_parenthesis) {
  for (size_t n : {257, 5000, 100000}) {
    // The parenthesis that opens level 257 is character 256 of the expression.
    EXPECT_EQ(first_error(axiom_with(repeat("(", n) + "1" + repeat(")", n))), col(256) + kTooDeep)
        << n;
  }
  // 256 levels are allowed.
  Grammar g = grammar(axiom_with(repeat("(", 256) + "7" + repeat(")", 256)));
  EXPECT_EQ(derive(g, 0), "F(7)");
}

TEST(lsystem, deep_unary_operators_are_an_error) {
  for (size_t n : {257, 5000, 100000})
    EXPECT_EQ(first_error(axiom_with(repeat("-", n) + "1")), col(256) + kTooDeep) << n;
  EXPECT_EQ(first_error(axiom_with(repeat("!", 100000) + "1")), col(256) + kTooDeep);
  EXPECT_EQ(derive(grammar(axiom_with(repeat("-", 256) + "3")), 0), "F(3)");
  EXPECT_EQ(derive(grammar(axiom_with(repeat("-", 255) + "3")), 0), "F(-3)");
  // A unary plus is no node but still a level of recursion.
  EXPECT_EQ(first_error(axiom_with(repeat("+", 100000) + "1")), col(256) + kTooDeep);
}

TEST(lsystem, long_power_chains_are_an_error_at_the_operator) {
  // 1^1^1^... is right-associative: the 257th '^' (character 2·257 − 1) opens level 257.
  for (size_t n : {257, 5000, 100000})
    EXPECT_EQ(first_error(axiom_with("1" + repeat("^1", n))), col(2 * 257 - 1) + kTooDeep) << n;
}

TEST(lsystem, deep_conditionals_calls_and_indices_are_errors) {
  const size_t n = 100000;
  // 1?1?1?...1:1:1 nests in the middle branch; the 257th '?' opens level 257.
  EXPECT_EQ(first_error(axiom_with(repeat("1?", n) + "1" + repeat(":1", n))),
            col(2 * 257 - 1) + kTooDeep);
  // 1?1:1?1:... nests in the last branch.
  EXPECT_EQ(first_error(axiom_with(repeat("1?1:", n) + "1")), col(4 * 256 + 1) + kTooDeep);
  // sin(sin(...)): the '(' of the 257th call.
  EXPECT_EQ(first_error(axiom_with(repeat("sin(", n) + "1" + repeat(")", n))),
            col(4 * 257 - 1) + kTooDeep);
  EXPECT_EQ(first_error(axiom_with(repeat("max(1,", n) + "1" + repeat(")", n))),
            col(6 * 257 - 3) + kTooDeep);
  // s[s[...]]: the '[' of the 257th index.
  EXPECT_EQ(first_error("constants:\n  s: {range: [0, 1], per: slot}\n" +
                        axiom_with(repeat("s[", n) + "0" + repeat("]", n))),
            "g.yaml:3:" + std::to_string(11 + 2 * 257 - 1) + ": " + kTooDeep);
}

TEST(lsystem, deep_nesting_in_rules_functions_and_repeat_counts) {
  const std::string deep = repeat("(", 5000) + "x" + repeat(")", 5000);
  // In a rule's successor, condition and probability (the rule text starts at column 6).
  EXPECT_EQ(first_error("axiom: \"A(1)\"\nrules:\n  - \"A(x) -> A(" + deep + ")\"\n"),
            "g.yaml:3:" + std::to_string(6 + 10 + 256) + ": " + kTooDeep);
  EXPECT_EQ(first_error("axiom: \"A(1)\"\nrules:\n  - \"A(x) : " + deep + " -> A(x)\"\n"),
            "g.yaml:3:" + std::to_string(6 + 7 + 256) + ": " + kTooDeep);
  EXPECT_EQ(first_error("axiom: \"A(1)\"\nrules:\n  - \"A(x) -> @repeat(i, " + deep +
                        ") F @end A(x)\"\n"),
            "g.yaml:3:" + std::to_string(6 + 19 + 256) + ": " + kTooDeep);
  // In a function body (the body text starts at column 12).
  EXPECT_EQ(first_error("axiom: \"A(1)\"\nfunctions:\n  \"f(x)\": \"" + deep + "\"\nrules: []\n"),
            "g.yaml:3:" + std::to_string(12 + 256) + ": " + kTooDeep);
}

TEST(lsystem, deep_repeat_nesting_is_an_error) {
  // Nested @repeat bodies are expanded recursively: at most kMaxRepeatDepth deep.
  for (size_t n : {65, 5000, 50000}) {
    std::string ax = repeat("@repeat(i, 1) ", n) + "F" + repeat(" @end", n);
    // The 65th @repeat starts at character 14·64 of the axiom (column 9).
    EXPECT_EQ(first_error("axiom: \"" + ax + "\"\nrules: []\n"),
              "g.yaml:1:" + std::to_string(9 + 14 * 64) +
                  ": '@repeat' nested more than 64 deep (GRAMMAR.md §9)")
        << n;
  }
  // 64 nested loops, with distinct variables, are fine.
  std::string ax;
  for (int k = 0; k < 64; ++k) ax += "@repeat(i" + std::to_string(k) + ", 1) ";
  ax += "F" + repeat(" @end", 64);
  EXPECT_EQ(derive("axiom: \"" + ax + "\"\nrules: []\n", 0), "F");
}

TEST(lsystem, deep_brackets_are_fine) {
  // Branch nesting is handled without recursion (parser, balance check, context matching).
  const size_t n = 100000;
  Grammar g = grammar("axiom: \"" + repeat("[A", n) + repeat("]", n) + "\"\nrules:\n"
                      "  - \"A < A -> B\"\n  - \"A > [ -> C\"\n");
  std::string s = derive(g, 1);
  ASSERT_EQ(s.size(), 3 * n);
  EXPECT_EQ(s.substr(0, 4), "[C[B");  // the first A has no left context
  EXPECT_EQ(s.substr(2 * n - 2, 4), "[B]]");
}

TEST(lsystem, function_inlining_depth_is_limited) {
  // f0 calls f1 calls ... f4999: inlined, the tree would be 10,000 levels deep.
  std::string fs;
  const int n = 5000;
  for (int k = 0; k < n; ++k)
    fs += "  \"f" + std::to_string(k) + "(x)\": \"" +
          (k + 1 < n ? "f" + std::to_string(k + 1) + "(x) + 1" : std::string("x")) + "\"\n";
  InputError e = grammar_error("axiom: \"F(f0(1))\"\nfunctions:\n" + fs + "rules: []\n");
  std::string all = e.what();
  EXPECT_NE(all.find("g.yaml:1:11: expression nested too deeply after inlining the functions it "
                     "calls: more than 2048 levels (GRAMMAR.md §9)"),
            std::string::npos)
      << all.substr(0, 2000);
  // A short chain is fine.
  Grammar g = grammar("axiom: \"F(f0(1))\"\nfunctions:\n  \"f0(x)\": \"f1(x) + 1\"\n"
                      "  \"f1(x)\": \"x * 2\"\nrules: []\n");
  EXPECT_EQ(derive(g, 0), "F(3)");
}

TEST(lsystem, the_deepest_single_text_stays_within_the_compile_depth) {
  // 255 levels of parentheses, each holding six chains of falling precedence around the
  // next level: a tree 6·255 + 1 levels deep, within kMaxCompileDepth.
  std::string e = "1";
  for (int k = 0; k < 255; ++k) e = "(" + e + "*1+0<2==1&&1||0)";
  EXPECT_EQ(derive(grammar(axiom_with(e)), 0), "F(1)");
}

TEST(lsystem, exponential_inlining_hits_the_code_limit) {
  // f_k(x) = f_{k+1}(x) + f_{k+1}(x): 2^40 calls once inlined.
  std::string fs;
  const int n = 40;
  for (int k = 0; k < n; ++k)
    fs += "  \"f" + std::to_string(k) + "(x)\": \"" +
          (k + 1 < n ? "f" + std::to_string(k + 1) + "(x) + f" + std::to_string(k + 1) + "(x)"
                     : std::string("x")) +
          "\"\n";
  InputError e = grammar_error("axiom: \"A(1)\"\nfunctions:\n" + fs +
                               "rules:\n  - \"A(x) -> A(f0(x))\"\n");
  EXPECT_NE(std::string(e.what()).find(
                "the grammar compiles to more than 4194304 instructions (with every function "
                "call inlined; GRAMMAR.md §9)"),
            std::string::npos)
      << std::string(e.what()).substr(0, 2000);
}

TEST(lsystem, a_sum_of_200000_terms_parses) {
  // Flat chains of one precedence level are kept flat: no deep tree, linear time.
  const size_t n = 200000;
  Grammar g = grammar(axiom_with("1" + repeat("+1", n - 1)));
  EXPECT_EQ(derive(g, 0), "F(" + format_double(200000) + ")");
  // Not folded: evaluated for every module rewritten.
  const size_t m = 50000;
  Grammar mixed = grammar("axiom: \"A(2)\"\nrules:\n  - \"A(x) -> A(x" + repeat(" + x*2 - 1", m) +
                          ")\"\n");
  EXPECT_EQ(derive(mixed, 1), "A(" + format_double(2 + 3 * m) + ")");
  Grammar logic = grammar(axiom_with("1" + repeat(" && 1", m) + repeat(" || 0", m)));
  EXPECT_EQ(derive(logic, 0), "F(1)");
}

TEST(lsystem, texts_longer_than_the_limit_are_an_error) {
  std::string e = "1" + repeat("+1", kMaxTextBytes / 2);
  std::string ax = "F(" + e + ")";
  EXPECT_EQ(first_error("axiom: \"" + ax + "\"\nrules: []\n"),
            "g.yaml:1:8: 'axiom' is " + std::to_string(ax.size()) +
                " bytes long; a grammar text (axiom, rule, function) may have at most 1048576 "
                "(GRAMMAR.md §9)");
  EXPECT_EQ(first_error("axiom: A\nrules:\n  - \"A -> " + ax + "\"\n"),
            "g.yaml:3:5: 'rules[0]' is " + std::to_string(ax.size() + 5) +
                " bytes long; a grammar text (axiom, rule, function) may have at most 1048576 "
                "(GRAMMAR.md §9)");
}

TEST(lsystem, iterations_beyond_the_limit_are_a_limit_error) {
  Grammar g = grammar("axiom: A\nrules:\n  - \"A -> A\"\n");
  ExpandOptions o;
  o.iterations = 2000000000;
  try {
    expand(g, o);
    FAIL();
  } catch (const LimitError& e) {
    EXPECT_EQ(std::string(e.what()),
              "2000000000 iterations is more than the limit of 1000; raise it with "
              "--max-iterations (or use fewer iterations)");
  }
  o.iterations = 11;
  o.max_iterations = 10;
  EXPECT_THROW(expand(g, o), LimitError);
  o.max_iterations = 11;
  EXPECT_EQ(to_text(expand(g, o)), "A");
}

TEST(lsystem, repeat_passes_that_emit_nothing_count_toward_the_module_limit) {
  // Nested loops with empty bodies produce no module, so the module limit alone never
  // stopped them: 10^18 passes, a hang. Each empty pass now counts as a module.
  Grammar g = grammar(
      "axiom: \"@repeat(i, 1000000000) @repeat(j, 1000000000) @end @end F\"\nrules: []\n");
  ExpandOptions o;
  o.max_modules = 100000;
  try {
    expand(g, o);
    FAIL();
  } catch (const LimitError& e) {
    EXPECT_EQ(std::string(e.what()),
              "the axiom would run @repeat bodies that emit no module more than 100000 times "
              "(each such pass counts as a module toward the limit); lower the @repeat counts, "
              "or raise the limit with --max-modules (recipe key lsystem.max_modules)");
  }
  // Over all the modules of a step, whatever the chunks.
  Grammar r = grammar("axiom: \"AAA\"\nrules:\n  - \"A -> @repeat(i, 1000) @end A\"\n");
  o.iterations = 1;
  o.grain = 1;
  o.max_modules = 2999;
  EXPECT_THROW(expand(r, o), LimitError);
  o.max_modules = 3001;
  EXPECT_EQ(to_text(expand(r, o)), "AAA");
  // Passes that emit modules count once, as those modules.
  Grammar full = grammar("axiom: \"@repeat(i, 1000) F @end\"\nrules: []\n");
  o.max_modules = 1000;
  EXPECT_EQ(expand(full, o).size(), 1000u);
}

TEST(lsystem, suggestions_are_made_for_the_first_100_unknown_names) {
  // Each suggestion compares the name with every constant: unbounded, a grammar with many
  // constants and many undefined names took (names) × (constants) time.
  std::string consts = "constants:\n";
  for (int k = 0; k < 10; ++k) consts += "  c" + std::to_string(k) + ": 1\n";
  std::string args = "cx";
  for (int k = 1; k < 150; ++k) args += " + cx";
  InputError e = grammar_error(consts + axiom_with(args));
  ASSERT_EQ(e.diagnostics().size(), 150u);
  size_t with_hint = 0;
  for (const auto& d : e.diagnostics())
    with_hint += d.message.find("did you mean") != std::string::npos;
  EXPECT_EQ(with_hint, 100u);
  EXPECT_EQ(e.diagnostics()[0].message, "undefined name 'cx' (did you mean 'c0'?)");
}
