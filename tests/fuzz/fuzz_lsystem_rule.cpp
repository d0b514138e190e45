// Fuzzes the rule and expression parsers directly (no YAML syntax in the way): the input is
// one rule string, tried against a fixed axiom with contexts, parameters and brackets.
//
// A piece of the input may be repeated: "\x01PIECE\x01C" stands for PIECE written 1 + C²
// times (C is one byte, so up to 65,026 times), so that short inputs reach the deep-nesting
// and long-expression limits of GRAMMAR.md §9: "A(x,y) -> F(\x01(\x01\xffx)" nests 65,026
// parentheses, "A(x,y) -> F(x\x01+x\x01\xff)" is a 65k-term sum. The functions chain (h
// calls g calls f) so that inlining is exercised too. The expansion stops at 1.25 MiB, past
// the 1 MiB text limit.
#include <cstdint>
#include <string>
#include <string_view>

#include "pipeline/core/error.h"
#include "pipeline/core/yaml.h"
#include "stages/lsystem/expand.h"
#include "stages/lsystem/grammar.h"
#include "tests/fuzz/fuzz_support.h"


extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  constexpr size_t kMaxExpanded = (size_t{5} << 20) / 4;  // 1.25 MiB, past the 1 MiB text limit
  std::string rule =
      sylva::fuzz::expand_repeats(std::string_view(reinterpret_cast<const char*>(data), size), kMaxExpanded);
  if (rule.find('\0') != std::string::npos) return 0;
  sylva::YamlFile f;
  f.name = "fuzz.yaml";
  YAML::Node root;
  root["axiom"] = "A(1,2)B(3)[+C(0.5)A(2,-1)]D(4)[-B(0)]A(0,0)";
  root["ignore"] = "+-";
  root["constants"]["r"] = 0.5;
  root["constants"]["u"].push_back(1);
  root["constants"]["u"].push_back(2);
  root["constants"]["s"]["range"].push_back(0);
  root["constants"]["s"]["range"].push_back(10);
  root["constants"]["s"]["per"] = "slot";
  root["functions"]["f(x)"] = "x * r + 1";
  root["functions"]["g(x, y)"] = "f(x) + f(y) * u";
  root["functions"]["h(x)"] = "g(f(x), x) > 2 ? g(x, 1) : -x";
  root["rules"].push_back(rule);
  f.root = root;
  try {
    sylva::lsystem::Grammar g = sylva::lsystem::parse_grammar(f, f.root);
    sylva::lsystem::ExpandOptions o;
    o.iterations = 3;
    o.max_modules = 20000;
    o.grain = 3;
    sylva::lsystem::expand(g, o);
  } catch (const sylva::InputError&) {
  } catch (const sylva::LimitError&) {
  }
  return 0;
}
