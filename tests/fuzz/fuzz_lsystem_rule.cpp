// Fuzzes the rule and expression parsers directly (no YAML syntax in the way): the input is
// one rule string, tried against a fixed axiom with contexts, parameters and brackets.
#include <cstdint>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/core/yaml.h"
#include "stages/lsystem/expand.h"
#include "stages/lsystem/grammar.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string rule(reinterpret_cast<const char*>(data), size);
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
