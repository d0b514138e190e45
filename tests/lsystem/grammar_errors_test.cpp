// Bad grammars: every problem is reported with file:line:col pointing into the rule string,
// all problems of a file together.
#include <gtest/gtest.h>

#include "lsystem_test_util.h"

using namespace sylva;
using namespace sylva::lsystem;
using namespace sylva::lsystem::test;

namespace {
// The only diagnostic of a grammar whose single rule is `rule` (quoted, on line 3: the rule
// text starts at column 6).
std::string rule_error(const std::string& rule, const std::string& extra = "") {
  InputError e = grammar_error(extra + "axiom: Z\nrules:\n  - \"" + rule + "\"\n");
  if (e.diagnostics().size() != 1) {
    ADD_FAILURE() << e.what();
    return e.what();
  }
  return e.diagnostics()[0].str();
}
int lines(const std::string& extra) { return static_cast<int>(std::count(extra.begin(), extra.end(), '\n')); }
std::string at(int col, const std::string& extra = "") {
  return "g.yaml:" + std::to_string(3 + lines(extra)) + ":" + std::to_string(col) + ": ";
}
}  // namespace

TEST(lsystem, error_unbalanced_brackets) {
  EXPECT_EQ(rule_error("A -> F[+A"), at(12) + "unbalanced '[': no matching ']'");
  EXPECT_EQ(rule_error("A -> F]A"), at(12) + "unbalanced ']': no matching '['");
  InputError r = grammar_error("axiom: Z\nrules:\n  - \"A -> @repeat(i, 2) [ @end ]\"\n");
  EXPECT_EQ(r.diagnostics().at(0).str(), at(25) + "unbalanced '[': no matching ']' inside this @repeat");
  InputError e = grammar_error("axiom: \"A[\"\nrules: []\n");
  EXPECT_EQ(e.diagnostics().at(0).str(), "g.yaml:1:10: unbalanced '[': no matching ']'");
}

TEST(lsystem, error_unknown_function) {
  EXPECT_EQ(rule_error("A(x) -> A(sine(x))"),
            at(16) + "unknown function 'sine' (did you mean 'sin'?)");
  EXPECT_EQ(rule_error("A(x) -> A(atan2(x))"), at(16) + "'atan2' takes 2 arguments, found 1");
}

TEST(lsystem, error_wrong_parameter_count_in_successor) {
  std::string m = rule_error("A(x) -> F A(x, 1)");
  EXPECT_EQ(m.substr(0, at(16).size()), at(16)) << m;
  EXPECT_NE(m.find("module 'A' has 2 parameters here, but the rules for 'A' take 1"), std::string::npos) << m;
  // The axiom is checked too.
  InputError e = grammar_error("axiom: B\nrules:\n  - \"B(x) -> B(x)\"\n");
  EXPECT_NE(e.diagnostics().at(0).str().find("g.yaml:1:8: module 'B' has 0 parameters"), std::string::npos)
      << e.what();
}

TEST(lsystem, error_undefined_parameter) {
  EXPECT_EQ(rule_error("A(x) -> A(y)"), at(16) + "undefined name 'y' (did you mean 'x'?)");
  EXPECT_EQ(rule_error("A(len) -> A(lne)"), at(18) + "undefined name 'lne' (did you mean 'len'?)");
  EXPECT_EQ(rule_error("A(x) -> A(aS)", "constants:\n  aS: {range: [0, 1], per: slot}\n"),
            at(16, "constants:\n  aS: {range: [0, 1], per: slot}\n") +
                "'aS' is a per-slot constant: index it, e.g. aS[i]");
  EXPECT_EQ(rule_error("A(x) -> A(x[0])"), at(16) + "'x' is not a per-slot constant, so it cannot be indexed");
}

TEST(lsystem, error_syntax) {
  EXPECT_EQ(rule_error("A B"), at(9) +
            "expected '->' between the predecessor and the successor (rule syntax: [left <] "
            "pred [> right] [: condition] -> [(probability)] successor)");
  EXPECT_EQ(rule_error("A -> F#A"), at(12) + "'#' is not a module symbol (module symbols are "
                                             "letters and + - & ^ / \\ | ! $ % ~ [ ] ' { } .)");
  EXPECT_EQ(rule_error("A(x) -> A(x+)"), at(18) + "expected an expression, found ')'");
  EXPECT_EQ(rule_error("A(x) -> A(x"), at(17) + "expected ',' or ')' in the parameters of 'A', found the end");
  EXPECT_EQ(rule_error("A(1) -> A"), at(8) + "expected a parameter name in the predecessor "
                                             "(patterns bind names; put tests in the condition after ':')");
  EXPECT_EQ(rule_error("A B -> A"), at(8) + "the predecessor is one module; found 2 (use 'left < pred > right' for context)");
  EXPECT_EQ(rule_error("[A < B -> A"), at(6) + "brackets are not allowed in a left context (a left context skips branches by itself)");
  EXPECT_EQ(rule_error("A(x) : x > -> A"), at(17) + "expected an expression, found the end of the text");
  EXPECT_EQ(rule_error("A -> @repeat(i 3) F @end"), at(21) + "expected ',' after the loop variable of '@repeat', found '3'");
  EXPECT_EQ(rule_error("A -> @loop(i, 3) F @end"), at(12) + "unknown directive '@loop' (directives are @repeat(i, n) ... @end)");
  EXPECT_EQ(rule_error("A -> F @end"), at(13) + "'@end' without a matching '@repeat'");
  EXPECT_EQ(rule_error("A(x, x) -> B"), at(11) + "parameter 'x' is already bound in this rule");
  EXPECT_EQ(rule_error("A -> F(1/0)"), at(14) + "division by zero (1 / 0)");
}

TEST(lsystem, error_probabilities_must_sum_to_one) {
  // The reference implementation silently renormalises (forestgenerator.md §3.1); we refuse.
  InputError e = grammar_error(
      "axiom: A\nrules:\n  - \"A -> (0.4) B\"\n  - \"A -> (0.5) C\"\n  - \"B -> (1.2) C\"\n");
  ASSERT_EQ(e.diagnostics().size(), 2u) << e.what();
  EXPECT_EQ(e.diagnostics()[0].str(), "g.yaml:5:11: probability 1.2 is outside [0, 1]");
  EXPECT_EQ(e.diagnostics()[1].str(),
            "g.yaml:3:6: the probabilities of the alternatives of 'A' sum to 0.9 (0.4 + 0.5), "
            "not 1; give them probabilities that sum to 1");
  InputError mixed = grammar_error("axiom: A\nrules:\n  - \"A -> (0.5) B\"\n  - \"A -> C\"\n");
  EXPECT_NE(std::string(mixed.what()).find("g.yaml:4:6: give every alternative a probability"), std::string::npos)
      << mixed.what();
  InputError dup = grammar_error("axiom: A\nrules:\n  - \"A -> B\"\n  - \"A -> C\"\n");
  EXPECT_NE(std::string(dup.what()).find("g.yaml:4:6: this rule never applies"), std::string::npos) << dup.what();
  // Probabilities from per-model constants are checked for each model when it is drawn.
  Grammar g = grammar(
      "axiom: A\nconstants:\n  p: {range: [0.2, 0.3], per: model}\nrules:\n  - \"A -> (p) B\"\n"
      "  - \"A -> (1 - p) C\"\n  - \"B -> (p) C\"\n  - \"B -> (0.5) D\"\n");
  try {
    draw_model(g, 1, 0);
    FAIL();
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("g.yaml:7:6: the probabilities of these alternatives sum to"),
              std::string::npos) << err.what();
  }
}

TEST(lsystem, error_all_problems_of_a_file_together) {
  InputError e = grammar_error(
      "axiom: A\nrulez: []\nconstants:\n  k: [3, 1]\n  w: {range: [0, 1], per: tree}\nrules:\n"
      "  - \"A -> F(q)\"\n  - A(x) : x > 1 -> B\n  - \"B -> F[\"\n");
  ASSERT_EQ(e.diagnostics().size(), 6u) << e.what();
  EXPECT_EQ(e.diagnostics()[0].str(), "g.yaml:2:1: unknown key 'rulez' in the grammar (did you mean 'rules'?)");
  EXPECT_EQ(e.diagnostics()[1].str(), "g.yaml:4:6: 'constants.k': range [3, 1] has lo > hi");
  EXPECT_EQ(e.diagnostics()[2].str(), "g.yaml:5:27: 'constants.w.per': expected use, model or slot");
  EXPECT_EQ(e.diagnostics()[3].str(),
            "g.yaml:8:5: 'rules[1]': expected a rule string, found a mapping (quote it: an "
            "unquoted ': ' makes YAML read a mapping, e.g. \"A(x) : x > 1 -> B\")");
  EXPECT_EQ(e.diagnostics()[4].str(), "g.yaml:7:13: undefined name 'q'");
  EXPECT_EQ(e.diagnostics()[5].str(), "g.yaml:9:12: unbalanced '[': no matching ']'");
}

TEST(lsystem, error_missing_axiom_and_bad_ignore_and_functions) {
  InputError e = grammar_error("rules: []\nignore: \"+[x#\"\n");
  ASSERT_EQ(e.diagnostics().size(), 3u) << e.what();
  EXPECT_EQ(e.diagnostics()[0].str(),
            "g.yaml:2:11: brackets cannot be ignored: context matching follows the branches");
  EXPECT_EQ(e.diagnostics()[1].str(), "g.yaml:2:13: '#' is not a module symbol (module symbols are "
                                      "letters and + - & ^ / \\ | ! $ % ~ [ ] ' { } .)");
  EXPECT_EQ(e.diagnostics()[2].str(), "g.yaml:1:1: the grammar has no 'axiom'");
  InputError f = grammar_error(
      "axiom: A\nfunctions:\n  \"f(x)\": \"f(x) + 1\"\n  \"g(a)\": \"a + b\"\nrules: []\n");
  ASSERT_EQ(f.diagnostics().size(), 2u) << f.what();
  EXPECT_EQ(f.diagnostics()[0].str(), "g.yaml:3:12: function 'f' calls itself (recursion is not allowed)");
  EXPECT_EQ(f.diagnostics()[1].str(), "g.yaml:4:16: undefined name 'b' (did you mean 'a'?)");
}

TEST(lsystem, runtime_errors_name_the_rule_and_module) {
  Grammar g = grammar("axiom: \"A(2)\"\nrules:\n  - \"A(x) -> A(x - 1) F(1 / (x - 1))\"\n");
  ExpandOptions o;
  o.iterations = 1;
  EXPECT_EQ(to_text(expand(g, o)), "A(1)F(1)");
  o.iterations = 2;
  try {
    expand(g, o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "g.yaml:3:6: rule \"A(x) -> A(x - 1) F(1 / (x - 1))\": division by zero (1 / 0) "
              "while rewriting module 0 A(1) in iteration 2");
  }
  Grammar nan = grammar("axiom: \"F(0)B(3)\"\nrules:\n  - \"B(x) -> B(sqrt(2 - x))\"\n");
  try {
    expand(nan, o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "g.yaml:3:6: rule \"B(x) -> B(sqrt(2 - x))\": parameter 1 of successor module 'B' "
              "is NaN while rewriting module 1 B(3) in iteration 1");
  }
  Grammar slot = grammar(
      "axiom: \"A(-1)\"\nconstants:\n  s: {range: [0, 1], per: slot}\nrules:\n  - \"A(i) -> F(s[i])\"\n");
  o.iterations = 1;
  EXPECT_THROW(expand(slot, o), InputError);
}

TEST(lsystem, limit_names_the_iteration) {
  Grammar g = grammar("axiom: A\nrules:\n  - \"A -> AA\"\n");
  ExpandOptions o;
  o.iterations = 12;
  o.max_modules = 1000;
  o.grain = 100;
  try {
    expand(g, o);
    FAIL();
  } catch (const LimitError& e) {
    EXPECT_EQ(std::string(e.what()),
              "iteration 10 of 12 would produce more than 1000 modules, the limit; raise it with "
              "--max-modules (recipe key lsystem.max_modules) or use fewer iterations");
  }
  o.iterations = 9;
  EXPECT_EQ(expand(g, o).size(), 512u);
}

TEST(lsystem, error_non_ascii_symbols_are_named_whole) {
  // Columns count bytes from the YAML mark, as yaml-cpp's marks do (GRAMMAR.md §2).
  const std::string help =
      " is not a module symbol (module symbols are letters and + - & ^ / \\ | ! $ % ~ [ ] ' { } .)";
  EXPECT_EQ(rule_error("A -> F\xC3\xA9"), at(12) + "'\xC3\xA9' (U+00E9)" + help);
  EXPECT_EQ(rule_error("\xC3\xA9 -> A"), at(6) + "'\xC3\xA9' (U+00E9)" + help);
  EXPECT_EQ(rule_error("A -> \xF0\x9F\x8C\xB2"), at(11) + "'\xF0\x9F\x8C\xB2' (U+1F332)" + help);
  EXPECT_EQ(rule_error("A -> F(\xC3\xA9)"),
            at(13) + "expected an expression, found '\xC3\xA9' (U+00E9)");
  EXPECT_EQ(rule_error("A(x) -> A(x \xE2\x88\x92 1)"),
            at(18) + "expected ',' or ')' in the parameters of 'A', found '\xE2\x88\x92' (U+2212)");
  EXPECT_EQ(rule_error("A(x) : x \xE2\x89\xA4 1 -> A(x)"),
            at(15) + "unexpected '\xE2\x89\xA4' (U+2264) in the condition");
  // Bytes that are not UTF-8 are named as bytes.
  EXPECT_EQ(rule_error("A -> F\xC3("), at(12) + "byte 0xC3 (not valid UTF-8)" + help);
  EXPECT_EQ(rule_error("A -> F\xFF"), at(12) + "byte 0xFF (not valid UTF-8)" + help);
  // An overlong form.
  EXPECT_EQ(rule_error("A -> F\xC0\xAF"), at(12) + "byte 0xC0 (not valid UTF-8)" + help);
  // Control characters by code point.
  EXPECT_EQ(rule_error("A -> F\x01"), at(12) + "U+0001 (a control character)" + help);
  // Every character of the ignore set is reported once, at its first byte.
  InputError e = grammar_error("axiom: A\nignore: \"\xC3\xA9+\xC3\xA9\"\nrules: []\n");
  ASSERT_EQ(e.diagnostics().size(), 2u) << e.what();
  EXPECT_EQ(e.diagnostics()[0].str(), "g.yaml:2:10: '\xC3\xA9' (U+00E9)" + help);
  EXPECT_EQ(e.diagnostics()[1].str(), "g.yaml:2:13: '\xC3\xA9' (U+00E9)" + help);
  // Function heads.
  InputError f = grammar_error("axiom: A\nfunctions:\n  \"f\xC3\xA9(x)\": \"x\"\nrules: []\n");
  EXPECT_EQ(f.diagnostics().at(0).str(),
            "g.yaml:3:5: expected '(' after the function name (write name(a, b)), found "
            "'\xC3\xA9' (U+00E9)");
}

TEST(lsystem, error_indirect_recursion_is_found_without_inlining) {
  // f -> g -> h -> f: one message, at the call that closes the cycle; a rule calling f gets
  // no second message (the functions of a cycle are not inlined).
  InputError e = grammar_error(
      "axiom: \"A(1)\"\nfunctions:\n  \"f(x)\": \"g(x) + 1\"\n  \"g(x)\": \"h(x) * 2\"\n"
      "  \"h(x)\": \"x > 0 ? f(x - 1) : 0\"\nrules:\n  - \"A(x) -> A(f(x))\"\n");
  ASSERT_EQ(e.diagnostics().size(), 1u) << e.what();
  EXPECT_EQ(e.diagnostics()[0].str(),
            "g.yaml:5:20: function 'f' calls itself (f -> g -> h -> f) (recursion is not allowed)");
}
