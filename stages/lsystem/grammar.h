#pragma once
// L-system grammars: parametric, stochastic, context-sensitive with an ignore set, with
// constants drawn from ranges, user functions and an indexed repetition in successors.
// The language is specified in stages/lsystem/GRAMMAR.md; the semantics follow
// Prusinkiewicz & Lindenmayer, "The Algorithmic Beauty of Plants" (1990), §1.5–1.10.
//
// A grammar is read from a YAML mapping: the top level of a standalone grammar file, or the
// `grammar:` mapping of a species file (see grammar_node()). parse_grammar() compiles every
// expression to bytecode (expression.h) and reports every problem of the file together in
// one InputError whose diagnostics point into the rule strings (file:line:col).
//
// A Grammar is immutable after parsing and may be expanded from several threads at once.

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/core/error.h"
#include "pipeline/core/params.h"
#include "pipeline/core/yaml.h"
#include "stages/lsystem/expression.h"

namespace sylva::lsystem {

// Limits on a grammar's texts (GRAMMAR.md §9; kMaxExpressionDepth and the compile limits are
// in expression.h). Beyond them a grammar is an input error at the offending character.
inline constexpr size_t kMaxTextBytes = size_t{1} << 20;  // one axiom, rule, function head or body
inline constexpr int kMaxRepeatDepth = 64;  // nested @repeat bodies (expanded recursively)

// One element of a context pattern.
struct ContextItem {
  enum class Kind : uint8_t { kModule, kPush, kPop } kind = Kind::kModule;
  char symbol = 0;
  uint8_t arity = 0;
  uint32_t first_local = 0;  // where the matched module's parameters are bound
};

// One parameter of a successor module: a literal or a program.
struct ParamValue {
  bool literal = true;
  double value = 0;
  Program prog;
};

struct SuccessorItem {
  enum class Kind : uint8_t { kModule, kRepeat, kEnd } kind = Kind::kModule;
  char symbol = 0;
  uint8_t arity = 0;
  uint32_t first_param = 0;  // kModule: Successor::params[first_param, first_param + arity)
  Program count;             // kRepeat: number of repetitions
  uint32_t var = 0;          // kRepeat: local slot of the loop variable
  uint32_t end = 0;          // kRepeat: index of the matching kEnd
  size_t offset = 0;         // position in the source text
};

struct Successor {
  std::vector<SuccessorItem> items;
  std::vector<ParamValue> params;
  size_t max_modules = 0;  // modules without repetition (a size hint)
  // A template has no repetition and only literal parameters: it is emitted by copying.
  bool is_template = false;
  std::vector<char> t_symbols;
  std::vector<uint8_t> t_arities;
  std::vector<double> t_params;
};

struct Rule {
  SourceLoc loc;       // of the rule string
  std::string text;    // the rule as written (for messages)
  char symbol = 0;     // predecessor
  uint8_t arity = 0;
  std::vector<ContextItem> left;   // left context, in string order
  std::vector<ContextItem> right;  // right context, in string order
  bool has_condition = false;
  Program condition;
  bool has_probability = false;
  Program probability;  // evaluated once per model
  Successor successor;
  uint32_t locals = 0;  // local slots: parameters, loop variables, function temporaries
  bool random = false;  // condition or successor draws random numbers
};

// Rules that share predecessor, context and condition: one deterministic rule, or
// stochastic alternatives whose probabilities sum to 1.
struct RuleGroup {
  std::vector<uint32_t> rules;
  bool stochastic = false;
  bool random = false;  // needs the module's random stream
  bool context = false;
};

struct RuleSet {
  std::vector<Rule> rules;
  std::vector<RuleGroup> groups;
  // Groups to try for a symbol, in file order: group_order[by_symbol[s].first, .second).
  std::array<std::pair<uint32_t, uint32_t>, 256> by_symbol{};
  std::vector<uint32_t> group_order;
  uint32_t max_locals = 0;
  bool empty() const { return rules.empty(); }
};

enum class ConstantKind : uint8_t { kFixed, kUse, kModel, kSlot };

struct Constant {
  std::string name;
  ConstantKind kind = ConstantKind::kFixed;
  double value = 0;  // kFixed
  DrawRange range;   // others
  uint32_t index = 0;  // into the per-kind table
  uint64_t name_hash = 0;  // stream id of per-model / per-slot draws
  SourceLoc loc;
};

struct Grammar {
  std::string file;
  // Names the random streams (expand.h): a species file's `name:`, else the file's stem,
  // as the recipe loader names species. Two species with the same rules draw differently.
  std::string species;
  Successor axiom;
  SourceLoc axiom_loc;
  uint32_t axiom_locals = 0;
  std::array<bool, 256> ignore{};
  std::vector<Constant> constants;
  std::vector<uint32_t> model_constants;  // indices into constants, by per-model index
  std::vector<uint32_t> slot_constants;   // by per-slot index
  std::vector<DrawRange> use_ranges;      // by per-use index
  std::vector<DrawRange> slot_ranges;     // by per-slot index
  std::vector<Instr> code;                // every program's instructions
  RuleSet rules;        // applied at every iteration
  RuleSet final_rules;  // applied once after the last iteration (empty: none)
};

// The mapping holding the grammar: `grammar:` when the top level has that key (a species
// file; its other keys belong to other stages), else the top level itself.
YAML::Node grammar_node(const YamlFile& file, bool* embedded = nullptr);

// Compiles the grammar held by `node` (a node of `file`). `overrides` marks values set on the
// command line so that messages name the `--set` instead of a file position.
Grammar parse_grammar(const YamlFile& file, const YAML::Node& node,
                      const params::Overrides* overrides = nullptr);

// Parses YAML text (a standalone grammar or a species file); `name` is used in messages.
Grammar parse_grammar_text(const std::string& yaml, const std::string& name);

// Reads a grammar or species file, applies `--set` overrides (keys relative to the grammar
// mapping: `constants.nB=8`, `axiom=...`) and compiles it. InputError / IoError.
Grammar load_grammar(const std::filesystem::path& path, const std::vector<std::string>& sets = {});

// Applies `--set` overrides to a grammar mapping in place. Only existing constants can be
// overridden (a misspelt name is an error with a suggestion).
void apply_grammar_overrides(YAML::Node& node, const std::vector<std::string>& sets,
                             params::Overrides& overrides, DiagnosticSink& sink);

}  // namespace sylva::lsystem
