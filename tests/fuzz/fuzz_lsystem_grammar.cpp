// Fuzzes the grammar file parser and, for grammars that compile, a small expansion: any
// input must end in a parsed grammar or a typed input/limit error, never a crash, a hang or
// an internal error.
//
// A piece of the input may be repeated: "\x01PIECE\x01C" stands for PIECE written 1 + C²
// times (C is one byte, so up to 65,026 times), so that short inputs reach the deep-nesting
// and long-expression limits of GRAMMAR.md §9 (e.g. an axiom "F(\x01(\x01\xff1)" with 65,026
// open parentheses, or an 80k-term sum). The expansion stops at 160 KiB: yaml-cpp reads about
// 1 MB/s under ASan, and bigger inputs would cost more runs than they find (fuzz_lsystem_rule,
// without YAML, goes past the 1 MiB text limit).
#include <cstdint>
#include <string>
#include <string_view>

#include "pipeline/core/error.h"
#include "pipeline/core/yaml.h"
#include "stages/lsystem/expand.h"
#include "stages/lsystem/grammar.h"
#include "tests/fuzz/fuzz_support.h"


extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  constexpr size_t kMaxExpanded = size_t{160} << 10;  // 160 KiB
  std::string text =
      sylva::fuzz::expand_repeats(std::string_view(reinterpret_cast<const char*>(data), size), kMaxExpanded);
  try {
    sylva::YamlFile f = sylva::parse_yaml_text(text, "fuzz.yaml");
    sylva::lsystem::Grammar g = sylva::lsystem::parse_grammar(f, sylva::lsystem::grammar_node(f));
    sylva::lsystem::ExpandOptions o;
    o.iterations = static_cast<int>(size % 5);
    o.seed = size;
    o.max_modules = 20000;
    o.grain = 7;  // many chunks: contexts across chunk boundaries
    sylva::lsystem::expand(g, o);
  } catch (const sylva::InputError&) {
  } catch (const sylva::LimitError&) {
  }
  return 0;
}
