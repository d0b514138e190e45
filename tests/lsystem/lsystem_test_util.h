#pragma once
// Helpers shared by the lsystem tests.

#include <gtest/gtest.h>

#include <string>

#include "pipeline/core/error.h"
#include "pipeline/formats/module_string.h"
#include "stages/lsystem/expand.h"
#include "stages/lsystem/grammar.h"

namespace sylva::lsystem::test {

inline Grammar grammar(const std::string& yaml) { return parse_grammar_text(yaml, "g.yaml"); }

inline std::string derive(const Grammar& g, int n, uint64_t seed = 0, size_t grain = 65536,
                          uint64_t model = 0) {
  ExpandOptions o;
  o.iterations = n;
  o.seed = seed;
  o.grain = grain;
  o.model_id = model;
  return to_text(expand(g, o));
}

inline std::string derive(const std::string& yaml, int n, uint64_t seed = 0, size_t grain = 65536) {
  return derive(grammar(yaml), n, seed, grain);
}

// The InputError a grammar raises (fails the test when it parses).
inline InputError grammar_error(const std::string& yaml) {
  try {
    parse_grammar_text(yaml, "g.yaml");
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "grammar parsed without error:\n" << yaml;
  return InputError(std::vector<Diagnostic>{});
}

inline std::string data_file(const std::string& name) {
  return std::string(SYLVA_SOURCE_DIR) + "/tests/lsystem/data/" + name;
}

}  // namespace sylva::lsystem::test
