// Fuzzes the grammar file parser and, for grammars that compile, a small expansion: any
// input must end in a parsed grammar or a typed input/limit error, never a crash, a hang or
// an internal error.
#include <cstdint>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/core/yaml.h"
#include "stages/lsystem/expand.h"
#include "stages/lsystem/grammar.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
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
