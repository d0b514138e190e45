#include "stages/lsystem/grammar.h"

#include <algorithm>
#include <bitset>
#include <cmath>
#include <map>
#include <set>

#include "pipeline/core/hash.h"
#include "pipeline/core/text.h"
#include "pipeline/formats/module_string.h"

namespace sylva::lsystem {

namespace {

const char* const kGrammarKeys[] = {"axiom", "ignore", "constants", "functions", "rules",
                                    "final_rules"};
const char* const kSymbolHelp =
    "module symbols are letters and + - & ^ / \\ | ! $ % ~ [ ] ' { } .";

bool is_ident_start(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
bool is_ident_char(char c) { return is_ident_start(c) || (c >= '0' && c <= '9'); }
bool is_identifier(std::string_view s) {
  if (s.empty() || !is_ident_start(s[0])) return false;
  return std::all_of(s.begin(), s.end(), is_ident_char);
}
bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

std::string quoted(char c) { return std::string("'") + c + "'"; }

// A source string and how to turn offsets into file positions.
struct Text {
  std::string s;
  YAML::Node node;
  std::string origin;  // "--set ..." when the value came from the command line
};

struct PatternAst {
  ContextItem::Kind kind = ContextItem::Kind::kModule;
  char symbol = 0;
  size_t offset = 0;
  std::vector<std::pair<std::string, size_t>> names;
};

struct ItemAst {
  SuccessorItem::Kind kind = SuccessorItem::Kind::kModule;
  char symbol = 0;
  size_t offset = 0;
  std::vector<Expr> args;
  std::string var;
  size_t var_offset = 0;
  Expr count;
};

struct RuleAst {
  Text text;
  std::vector<PatternAst> left, right;
  PatternAst pred;
  bool has_cond = false, has_prob = false;
  Expr cond, prob;
  size_t prob_offset = 0;
  std::vector<ItemAst> succ;
  std::string key;  // predecessor + context + condition without spaces: the group key
};

// ---- character-level parsing of rule strings ---------------------------------------------

class RuleScanner {
 public:
  RuleScanner(const std::string& s) : s_(s) {}

  [[noreturn]] static void fail(size_t at, std::string m) { throw ParseFailure{at, std::move(m)}; }

  void skip(size_t& pos, size_t end) const {
    while (pos < end && is_space(s_[pos])) ++pos;
  }

  // The character at `pos` for a message: a UTF-8 character whole, with its code point.
  std::string found(size_t pos, size_t end) const {
    return describe_char(std::string_view(s_).substr(0, end), pos);
  }

  // First occurrence of `what` at parenthesis depth 0 in [begin, end), or npos.
  size_t find_top(std::string_view what, size_t begin, size_t end) const {
    int depth = 0;
    for (size_t i = begin; i < end; ++i) {
      char c = s_[i];
      if (c == '(') ++depth;
      else if (c == ')') --depth;
      else if (depth == 0 && s_.compare(i, what.size(), what) == 0 && i + what.size() <= end)
        return i;
    }
    return std::string::npos;
  }

  std::string ident(size_t& pos, size_t end, const char* what) const {
    skip(pos, end);
    size_t b = pos;
    if (pos >= end || !is_ident_start(s_[pos])) {
      fail(pos, std::string("expected ") + what +
                    (pos < end ? ", found " + found(pos, end) : ", found the end"));
    }
    while (pos < end && is_ident_char(s_[pos])) ++pos;
    return s_.substr(b, pos - b);
  }

  void expect(size_t& pos, size_t end, char c, const std::string& context) const {
    skip(pos, end);
    if (pos >= end || s_[pos] != c)
      fail(pos, "expected " + quoted(c) + " " + context +
                    (pos < end ? ", found " + found(pos, end) : ", found the end"));
    ++pos;
  }

  Expr expr(size_t& pos, size_t end) const {
    ExprParser p(std::string_view(s_).substr(0, end), pos);
    Expr e = p.parse();
    pos = p.pos();
    return e;
  }

  std::vector<PatternAst> patterns(size_t begin, size_t end, bool allow_brackets,
                                   const char* where) const {
    std::vector<PatternAst> out;
    size_t pos = begin;
    while (true) {
      skip(pos, end);
      if (pos >= end) break;
      char c = s_[pos];
      PatternAst p;
      p.offset = pos;
      if (c == '[' || c == ']') {
        if (!allow_brackets)
          fail(pos, std::string("brackets are not allowed in ") + where +
                        " (a left context skips branches by itself)");
        p.kind = c == '[' ? ContextItem::Kind::kPush : ContextItem::Kind::kPop;
        ++pos;
        out.push_back(std::move(p));
        continue;
      }
      if (!is_module_symbol(c))
        fail(pos, found(pos, end) + " is not a module symbol (" + kSymbolHelp + ")");
      p.symbol = c;
      ++pos;
      size_t save = pos;
      skip(pos, end);
      if (pos < end && s_[pos] == '(') {
        ++pos;
        skip(pos, end);
        if (pos < end && s_[pos] == ')') {
          ++pos;
        } else {
          while (true) {
            skip(pos, end);
            size_t at = pos;
            if (pos < end && !is_ident_start(s_[pos]))
              fail(pos, std::string("expected a parameter name in ") + where +
                            " (patterns bind names; put tests in the condition after ':')");
            std::string n = ident(pos, end, "a parameter name");
            p.names.emplace_back(n, at);
            skip(pos, end);
            if (pos < end && s_[pos] == ',') { ++pos; continue; }
            if (pos < end && s_[pos] == ')') { ++pos; break; }
            fail(pos, "expected ',' or ')' in the parameters of " + quoted(c));
          }
        }
      } else {
        pos = save;
      }
      if (p.names.size() > kMaxModuleParamsHere)
        fail(p.offset, "a module has at most 255 parameters");
      out.push_back(std::move(p));
    }
    return out;
  }

  std::vector<ItemAst> items(size_t pos, size_t end) const {
    std::vector<ItemAst> out;
    int repeat_depth = 0;  // @repeat bodies open here (kMaxRepeatDepth)
    while (true) {
      skip(pos, end);
      if (pos >= end) break;
      char c = s_[pos];
      ItemAst it;
      it.offset = pos;
      if (c == '@') {
        ++pos;
        size_t at = pos;
        std::string word = (pos < end && is_ident_start(s_[pos])) ? ident(pos, end, "") : "";
        if (word == "repeat") {
          if (repeat_depth >= kMaxRepeatDepth)
            fail(it.offset, "'@repeat' nested more than 64 deep (GRAMMAR.md §9)");
          static_assert(kMaxRepeatDepth == 64, "update the message");
          ++repeat_depth;
          it.kind = SuccessorItem::Kind::kRepeat;
          expect(pos, end, '(', "after '@repeat'");
          skip(pos, end);
          it.var_offset = pos;
          it.var = ident(pos, end, "a loop variable name, as in @repeat(i, n)");
          expect(pos, end, ',', "after the loop variable of '@repeat'");
          it.count = expr(pos, end);
          expect(pos, end, ')', "after the count of '@repeat'");
        } else if (word == "end") {
          if (repeat_depth > 0) --repeat_depth;  // an unmatched @end is reported later
          it.kind = SuccessorItem::Kind::kEnd;
        } else {
          std::vector<std::string> words{"repeat", "end"};
          fail(at, "unknown directive '@" + word + "'" + suggest(word, words) +
                       " (directives are @repeat(i, n) ... @end)");
        }
        out.push_back(std::move(it));
        continue;
      }
      if (!is_module_symbol(c))
        fail(pos, found(pos, end) + " is not a module symbol (" + kSymbolHelp + ")");
      it.symbol = c;
      ++pos;
      size_t save = pos;
      skip(pos, end);
      if (pos < end && s_[pos] == '(' && c != '[' && c != ']') {
        ++pos;
        skip(pos, end);
        if (pos < end && s_[pos] == ')') {
          ++pos;
        } else {
          while (true) {
            it.args.push_back(expr(pos, end));
            skip(pos, end);
            if (pos < end && s_[pos] == ',') { ++pos; continue; }
            if (pos < end && s_[pos] == ')') { ++pos; break; }
            fail(pos, "expected ',' or ')' in the parameters of " + quoted(c) +
                          (pos < end ? ", found " + found(pos, end) : ", found the end"));
          }
        }
        if (it.args.size() > kMaxModuleParamsHere)
          fail(it.offset, "a module has at most 255 parameters");
      } else {
        pos = save;
      }
      out.push_back(std::move(it));
    }
    return out;
  }

  static constexpr size_t kMaxModuleParamsHere = 255;

 private:
  const std::string& s_;
};

std::string without_spaces(std::string_view s) {
  std::string r;
  for (char c : s)
    if (!is_space(c)) r += c;
  return r;
}

// ---- the grammar compiler ----------------------------------------------------------------

class GrammarParser {
 public:
  GrammarParser(const YamlFile& file, const params::Overrides* ov) : file_(file), ov_(ov) {}

  Grammar run(const YAML::Node& node);

 private:
  SourceLoc at(const Text& t, size_t off) const {
    if (!t.origin.empty()) return SourceLoc{t.origin, 0, 0};
    return yaml_scalar_loc(file_.name, t.node, off);
  }
  SourceLoc node_loc(const std::string& path, const YAML::Node& n) const {
    if (ov_)
      if (const std::string* o = ov_->find(path)) return SourceLoc{*o, 0, 0};
    return yaml_loc(file_.name, n);
  }
  std::string origin(const std::string& path) const {
    if (ov_)
      if (const std::string* o = ov_->find(path)) return *o;
    return {};
  }
  bool text_of(const YAML::Node& n, const std::string& path, const char* what, Text& t);
  void report(const Text& t, const std::vector<CompileError>& errs) {
    for (const auto& e : errs) {
      const Text& src = e.text_id == 0 ? t : fn_texts_[e.text_id - 1];
      sink_.error(at(src, e.offset), e.message);
    }
  }

  void read_constants(const YAML::Node& n);
  void read_functions(const YAML::Node& n);
  void check_functions();
  void read_ignore(const YAML::Node& n);
  std::vector<RuleAst> read_rules(const YAML::Node& n, const std::string& key);
  bool parse_rule(RuleAst& r);
  void compile_rules(std::vector<RuleAst>& asts, RuleSet& set);
  bool compile_successor(Compiler& comp, const std::vector<ItemAst>& items, const Text& t,
                         Successor& out);
  bool check_name(const std::string& name, const Text& t, size_t off, const char* what,
                  const std::vector<std::string>& taken);

  const YamlFile& file_;
  const params::Overrides* ov_;
  DiagnosticSink sink_;
  Grammar g_;
  GlobalScope globals_;
  std::vector<Text> fn_texts_;
  CodeBudget budget_;  // shared by every Compiler of the grammar
  std::array<std::bitset<256>, 256> arities_{};  // symbol -> arities some predecessor has
  std::array<SourceLoc, 256> arity_loc_{};       // a rule that declares them
};

bool GrammarParser::text_of(const YAML::Node& n, const std::string& path, const char* what,
                            Text& t) {
  if (!n.IsScalar()) {
    std::string hint;
    if (n.IsMap())
      hint = " (quote it: an unquoted ': ' makes YAML read a mapping, e.g. \"A(x) : x > 1 -> B\")";
    sink_.error(node_loc(path, n), std::string("'") + path + "': expected " + what +
                                       ", found " + yaml_type_name(n) + hint);
    return false;
  }
  if (n.Scalar().size() > kMaxTextBytes) {
    sink_.error(node_loc(path, n), "'" + path + "' is " + std::to_string(n.Scalar().size()) +
                                       " bytes long; a grammar text (axiom, rule, function) "
                                       "may have at most " + std::to_string(kMaxTextBytes) +
                                       " (GRAMMAR.md §9)");
    return false;
  }
  t.s = n.Scalar();
  t.node = n;
  t.origin = origin(path);
  return true;
}

bool GrammarParser::check_name(const std::string& name, const Text& t, size_t off,
                               const char* what, const std::vector<std::string>& taken) {
  if (globals_.find_constant(name)) {
    sink_.error(at(t, off), std::string(what) + " '" + name + "' has the name of a constant; "
                                                    "rename one of them");
    return false;
  }
  if (std::find(taken.begin(), taken.end(), name) != taken.end()) {
    sink_.error(at(t, off), std::string(what) + " '" + name + "' is already bound in this rule");
    return false;
  }
  return true;
}

void GrammarParser::read_constants(const YAML::Node& n) {
  if (!n) return;
  if (!n.IsMap()) {
    sink_.error(node_loc("constants", n),
                std::string("'constants': expected a mapping of name: value, found ") +
                    yaml_type_name(n));
    return;
  }
  uint32_t n_use = 0, n_model = 0, n_slot = 0;
  for (auto it = n.begin(); it != n.end(); ++it) {
    std::string name = it->first.as<std::string>("");
    std::string path = "constants." + name;
    SourceLoc kloc = node_loc(path, it->first);
    SourceLoc vloc = node_loc(path, it->second);
    if (!is_identifier(name)) {
      sink_.error(kloc, "constant name '" + name + "' is not a name (letters, digits, '_')");
      continue;
    }
    if (is_builtin_function(name)) {
      sink_.error(kloc, "constant name '" + name + "' is a built-in function");
      continue;
    }
    const YAML::Node v = it->second;  // a copy: it->second is a temporary
    Constant c;
    c.name = name;
    c.loc = kloc;
    c.name_hash = hash64(name);
    auto number = [&](const YAML::Node& x, double& out) {
      if (!x.IsScalar()) return false;
      auto d = parse_double(trim(x.Scalar()));
      if (!d || !std::isfinite(*d)) return false;
      out = *d;
      return true;
    };
    auto range = [&](const YAML::Node& x, const SourceLoc& loc) {
      if (!x.IsSequence() || x.size() != 2 || !number(x[0], c.range.lo) ||
          !number(x[1], c.range.hi)) {
        sink_.error(loc, "'" + path + "': expected a range [lo, hi] of two numbers");
        return false;
      }
      if (c.range.lo > c.range.hi) {
        sink_.error(loc, "'" + path + "': range [" + format_double(c.range.lo) + ", " +
                             format_double(c.range.hi) + "] has lo > hi");
        return false;
      }
      return true;
    };
    if (v.IsScalar()) {
      if (!number(v, c.value)) {
        sink_.error(vloc, "'" + path + "': expected a number, a range [lo, hi] or "
                                       "{range: [lo, hi], integer: bool, per: use|model|slot}, "
                                       "found '" + v.Scalar() + "'");
        continue;
      }
      c.kind = ConstantKind::kFixed;
    } else if (v.IsSequence()) {
      if (!range(v, vloc)) continue;
      c.kind = ConstantKind::kUse;
    } else if (v.IsMap()) {
      static const std::vector<std::string> keys{"range", "integer", "per"};
      bool ok = true;
      for (auto kv = v.begin(); kv != v.end(); ++kv) {
        std::string k = kv->first.as<std::string>("");
        if (std::find(keys.begin(), keys.end(), k) == keys.end()) {
          sink_.error(node_loc(path + "." + k, kv->first),
                      "unknown key '" + k + "' in '" + path + "'" + suggest(k, keys));
          ok = false;
        }
      }
      if (!v["range"]) {
        sink_.error(vloc, "'" + path + "': missing 'range: [lo, hi]'");
        continue;
      }
      if (!range(v["range"], node_loc(path + ".range", v["range"]))) continue;
      bool integer = false;
      if (YAML::Node in = v["integer"]) {
        if (!params::Traits<bool>::decode(in, integer)) {
          sink_.error(node_loc(path + ".integer", in), "'" + path + ".integer': expected true or false");
          ok = false;
        }
      }
      std::string per = "use";
      if (YAML::Node p = v["per"]) {
        static const std::vector<std::string> pers{"use", "model", "slot"};
        per = p.IsScalar() ? p.Scalar() : "";
        if (std::find(pers.begin(), pers.end(), per) == pers.end()) {
          sink_.error(node_loc(path + ".per", p), "'" + path + ".per': expected use, model or slot" +
                                                      suggest(per, pers));
          ok = false;
        }
      }
      if (!ok) continue;
      c.range.integer = integer;
      if (integer) {
        if (c.range.lo != std::floor(c.range.lo) || c.range.hi != std::floor(c.range.hi) ||
            !(c.range.lo < c.range.hi)) {
          sink_.error(node_loc(path + ".range", v["range"]),
                      "'" + path + "': an integer range [lo, hi) needs integer bounds with lo < hi");
          continue;
        }
      }
      c.kind = per == "model" ? ConstantKind::kModel
             : per == "slot"  ? ConstantKind::kSlot
                              : ConstantKind::kUse;
    } else {
      sink_.error(vloc, "'" + path + "': expected a number, a range or a mapping, found " +
                            yaml_type_name(v));
      continue;
    }
    Symbol s;
    switch (c.kind) {
      case ConstantKind::kFixed: s = {Symbol::Kind::kFixed, 0, c.value}; break;
      case ConstantKind::kUse:
        c.index = n_use++;
        g_.use_ranges.push_back(c.range);
        s = {Symbol::Kind::kUse, c.index, 0};
        break;
      case ConstantKind::kModel:
        c.index = n_model++;
        g_.model_constants.push_back(static_cast<uint32_t>(g_.constants.size()));
        s = {Symbol::Kind::kModel, c.index, 0};
        break;
      case ConstantKind::kSlot:
        c.index = n_slot++;
        g_.slot_constants.push_back(static_cast<uint32_t>(g_.constants.size()));
        g_.slot_ranges.push_back(c.range);
        s = {Symbol::Kind::kSlot, c.index, 0};
        break;
    }
    globals_.add_constant(name, s);
    g_.constants.push_back(std::move(c));
  }
}

void GrammarParser::read_functions(const YAML::Node& n) {
  if (!n) return;
  if (!n.IsMap()) {
    sink_.error(node_loc("functions", n),
                std::string("'functions': expected a mapping of \"name(a, b)\": expression, found ") +
                    yaml_type_name(n));
    return;
  }
  for (auto it = n.begin(); it != n.end(); ++it) {
    Text head;
    std::string key = it->first.as<std::string>("");
    if (!text_of(it->first, "functions", "a function head \"name(a, b)\"", head)) continue;
    Text body;
    if (!text_of(it->second, "functions." + key, "an expression", body)) continue;
    UserFunction f;
    try {
      RuleScanner sc(head.s);
      size_t pos = 0, end = head.s.size();
      f.name = sc.ident(pos, end, "a function name");
      sc.expect(pos, end, '(', "after the function name (write name(a, b))");
      sc.skip(pos, end);
      if (pos < end && head.s[pos] == ')') {
        ++pos;
      } else {
        while (true) {
          size_t at_p = pos;
          std::string p = sc.ident(pos, end, "a parameter name");
          if (std::find(f.params.begin(), f.params.end(), p) != f.params.end())
            RuleScanner::fail(at_p, "parameter '" + p + "' appears twice");
          if (globals_.find_constant(p))
            RuleScanner::fail(at_p, "parameter '" + p + "' has the name of a constant");
          f.params.push_back(p);
          sc.skip(pos, end);
          if (pos < end && head.s[pos] == ',') { ++pos; continue; }
          sc.expect(pos, end, ')', "after the parameters");
          break;
        }
      }
      sc.skip(pos, end);
      if (pos < end)
        RuleScanner::fail(pos, "unexpected " + describe_char(head.s, pos) + " after ')'");
      if (is_builtin_function(f.name)) RuleScanner::fail(0, "'" + f.name + "' is a built-in function");
      if (globals_.find_constant(f.name))
        RuleScanner::fail(0, "function '" + f.name + "' has the name of a constant");
      if (globals_.find_function(f.name)) RuleScanner::fail(0, "function '" + f.name + "' is defined twice");
    } catch (const ParseFailure& e) {
      sink_.error(at(head, e.offset), e.message);
      continue;
    }
    try {
      ExprParser p(body.s);
      f.body = p.parse();
      p.skip_space();
      if (p.pos() < body.s.size())
        RuleScanner::fail(p.pos(),
                          "unexpected " + describe_char(body.s, p.pos()) + " in the expression");
    } catch (const ParseFailure& e) {
      sink_.error(at(body, e.offset), e.message);
      continue;
    }
    fn_texts_.push_back(body);
    f.text_id = fn_texts_.size();
    globals_.add_function(std::move(f));
  }
  check_functions();
}

// Checks every body once on its own, without inlining the functions it calls (each of those
// is checked on its own; call sites only repeat these messages), then finds recursion on the
// graph of calls. Linear in the size of the bodies: inlining here made every check as big as
// everything the function calls.
void GrammarParser::check_functions() {
  const size_t nf = globals_.functions.size();
  std::vector<std::vector<CallSite>> calls(nf);
  std::vector<std::vector<CompileError>> errs(nf);  // per function, in its body's text
  for (size_t fi = 0; fi < nf; ++fi) {
    const UserFunction& f = globals_.functions[fi];
    std::vector<Instr> scratch;
    Compiler c(globals_, scratch, &budget_);
    c.inline_calls = false;
    c.calls = &calls[fi];
    for (uint32_t k = 0; k < f.params.size(); ++k) c.bind(f.params[k], k);
    c.set_next_local(static_cast<uint32_t>(f.params.size()));
    Program prog;
    c.compile(f.body, prog, errs[fi]);
  }
  // Depth-first search without recursion; a call to a function on the current path closes a
  // cycle: reported at that call, and the functions of the cycle are never inlined.
  enum : uint8_t { kNew, kOnPath, kDone };
  std::vector<uint8_t> state(nf, kNew);
  struct Visit {
    uint32_t f;
    size_t next;  // next call of f to follow
  };
  std::vector<Visit> path;
  for (uint32_t root = 0; root < nf; ++root) {
    if (state[root] != kNew) continue;
    path.push_back({root, 0});
    state[root] = kOnPath;
    while (!path.empty()) {
      Visit& v = path.back();
      if (v.next == calls[v.f].size()) {
        state[v.f] = kDone;
        path.pop_back();
        continue;
      }
      const CallSite cs = calls[v.f][v.next++];
      if (state[cs.function] == kNew) {
        state[cs.function] = kOnPath;
        path.push_back({cs.function, 0});
      } else if (state[cs.function] == kOnPath) {
        std::string cycle;
        bool in = false;
        for (const Visit& p : path) {
          in = in || p.f == cs.function;
          if (!in) continue;
          globals_.functions[p.f].recursive = true;
          cycle += globals_.functions[p.f].name + " -> ";
        }
        const UserFunction& callee = globals_.functions[cs.function];
        std::string how = cs.function == v.f ? "" : " (" + cycle + callee.name + ")";
        errs[v.f].push_back({0, cs.offset, "function '" + callee.name + "' calls itself" + how +
                                               " (recursion is not allowed)"});
      }
    }
  }
  // Reported function by function, each in the order of its text.
  for (size_t fi = 0; fi < nf; ++fi) {
    auto by_offset = [](const CompileError& a, const CompileError& b) {
      return a.offset < b.offset;
    };
    std::stable_sort(errs[fi].begin(), errs[fi].end(), by_offset);
    report(fn_texts_[globals_.functions[fi].text_id - 1], errs[fi]);
  }
}

void GrammarParser::read_ignore(const YAML::Node& n) {
  if (!n) return;
  Text t;
  if (!text_of(n, "ignore", "a string of module symbols", t)) return;
  for (size_t i = 0; i < t.s.size(); i += char_bytes(t.s, i)) {
    char c = t.s[i];
    if (is_space(c)) continue;
    if (c == '[' || c == ']') {
      sink_.error(at(t, i), "brackets cannot be ignored: context matching follows the branches");
    } else if (!is_module_symbol(c)) {
      sink_.error(at(t, i),
                  describe_char(t.s, i) + " is not a module symbol (" + kSymbolHelp + ")");
    } else {
      g_.ignore[static_cast<unsigned char>(c)] = true;
    }
  }
}

bool GrammarParser::parse_rule(RuleAst& r) {
  const std::string& s = r.text.s;
  RuleScanner sc(s);
  try {
    size_t arrow = sc.find_top("->", 0, s.size());
    if (arrow == std::string::npos)
      RuleScanner::fail(s.size(), "expected '->' between the predecessor and the successor "
                                  "(rule syntax: [left <] pred [> right] [: condition] -> "
                                  "[(probability)] successor)");
    size_t colon = sc.find_top(":", 0, arrow);
    size_t pat_end = colon == std::string::npos ? arrow : colon;
    size_t lt = sc.find_top("<", 0, pat_end);
    size_t gt = sc.find_top(">", 0, pat_end);
    if (lt != std::string::npos && sc.find_top("<", lt + 1, pat_end) != std::string::npos)
      RuleScanner::fail(sc.find_top("<", lt + 1, pat_end), "a rule has at most one '<'");
    if (gt != std::string::npos && sc.find_top(">", gt + 1, pat_end) != std::string::npos)
      RuleScanner::fail(sc.find_top(">", gt + 1, pat_end), "a rule has at most one '>'");
    if (lt != std::string::npos && gt != std::string::npos && gt < lt)
      RuleScanner::fail(gt, "'>' (right context) must come after '<' (left context)");
    size_t pred_begin = lt == std::string::npos ? 0 : lt + 1;
    size_t pred_end = gt == std::string::npos ? pat_end : gt;
    if (lt != std::string::npos) r.left = sc.patterns(0, lt, false, "a left context");
    if (gt != std::string::npos) r.right = sc.patterns(gt + 1, pat_end, true, "a right context");
    auto pred = sc.patterns(pred_begin, pred_end, false, "the predecessor");
    if (pred.empty()) RuleScanner::fail(pred_begin, "expected a predecessor module");
    if (pred.size() > 1)
      RuleScanner::fail(pred[1].offset, "the predecessor is one module; found " +
                                            std::to_string(pred.size()) +
                                            " (use 'left < pred > right' for context)");
    r.pred = pred[0];
    if (colon != std::string::npos) {
      size_t pos = colon + 1;
      sc.skip(pos, arrow);
      if (pos >= arrow) RuleScanner::fail(pos, "expected a condition after ':'");
      r.cond = sc.expr(pos, arrow);
      r.has_cond = true;
      sc.skip(pos, arrow);
      if (pos < arrow)
        RuleScanner::fail(pos, "unexpected " + describe_char(s, pos) + " in the condition");
    }
    size_t pos = arrow + 2;
    sc.skip(pos, s.size());
    if (pos < s.size() && s[pos] == '(') {
      r.prob_offset = pos;
      ++pos;
      r.prob = sc.expr(pos, s.size());
      r.has_prob = true;
      sc.expect(pos, s.size(), ')', "after the probability");
    }
    r.succ = sc.items(pos, s.size());
    r.key = without_spaces(std::string_view(s).substr(0, arrow));
  } catch (const ParseFailure& e) {
    sink_.error(at(r.text, e.offset), e.message);
    return false;
  }
  return true;
}

std::vector<RuleAst> GrammarParser::read_rules(const YAML::Node& n, const std::string& key) {
  std::vector<RuleAst> out;
  if (!n) return out;
  if (!n.IsSequence()) {
    sink_.error(node_loc(key, n), "'" + key + "': expected a list of rule strings, found " +
                                      yaml_type_name(n));
    return out;
  }
  for (size_t i = 0; i < n.size(); ++i) {
    RuleAst r;
    std::string path = key + "[" + std::to_string(i) + "]";
    if (!text_of(n[i], path, "a rule string", r.text)) continue;
    if (r.text.origin.empty()) r.text.origin = origin(key);
    if (!parse_rule(r)) continue;
    auto sym = static_cast<unsigned char>(r.pred.symbol);
    arities_[sym].set(r.pred.names.size());
    if (!arity_loc_[sym].known()) arity_loc_[sym] = at(r.text, r.pred.offset);
    out.push_back(std::move(r));
  }
  return out;
}

bool GrammarParser::compile_successor(Compiler& comp, const std::vector<ItemAst>& items,
                                      const Text& t, Successor& out) {
  struct Open {
    size_t item;
    int depth;
  };
  std::vector<Open> open;
  std::vector<size_t> brackets;  // offsets of unmatched '['
  bool ok = true;
  for (const ItemAst& it : items) {
    SuccessorItem si;
    si.kind = it.kind;
    si.offset = it.offset;
    if (it.kind == SuccessorItem::Kind::kModule) {
      si.symbol = it.symbol;
      if (it.symbol == '[') brackets.push_back(it.offset);
      if (it.symbol == ']') {
        int floor_depth = open.empty() ? 0 : open.back().depth;
        if (static_cast<int>(brackets.size()) <= floor_depth) {
          sink_.error(at(t, it.offset), open.empty()
                                            ? "unbalanced ']': no matching '['"
                                            : "unbalanced ']': its '[' is outside this @repeat");
          ok = false;
        } else {
          brackets.pop_back();
        }
      }
      auto sym = static_cast<unsigned char>(it.symbol);
      if (arities_[sym].any() && !arities_[sym].test(it.args.size())) {
        std::string want;
        for (size_t k = 0; k < 256; ++k)
          if (arities_[sym].test(k)) want += (want.empty() ? "" : " or ") + std::to_string(k);
        sink_.error(at(t, it.offset),
                    "module " + quoted(it.symbol) + " has " + std::to_string(it.args.size()) +
                        " parameter" + (it.args.size() == 1 ? "" : "s") + " here, but the rules for " +
                        quoted(it.symbol) + " take " + want + " (as at " + arity_loc_[sym].str() +
                        "), so no rule could ever rewrite it");
        ok = false;
      }
      si.arity = static_cast<uint8_t>(it.args.size());
      si.first_param = static_cast<uint32_t>(out.params.size());
      for (const Expr& a : it.args) {
        ParamValue pv;
        std::vector<CompileError> errs;
        if (!comp.compile(a, pv.prog, errs)) {
          report(t, errs);
          ok = false;
        } else if (pv.prog.end - pv.prog.begin == 1 && is_pure(pv.prog)) {
          pv.literal = true;
          pv.value = g_.code[pv.prog.begin].v;
        } else {
          pv.literal = false;
        }
        out.params.push_back(pv);
      }
      ++out.max_modules;
    } else if (it.kind == SuccessorItem::Kind::kRepeat) {
      std::vector<CompileError> errs;
      if (!comp.compile(it.count, si.count, errs)) {
        report(t, errs);
        ok = false;
      }
      std::vector<std::string> names = comp.local_names();
      if (!check_name(it.var, t, it.var_offset, "loop variable", names)) ok = false;
      si.var = comp.next_local();
      comp.set_next_local(si.var + 1);
      comp.bind(it.var, si.var);
      open.push_back({out.items.size(), static_cast<int>(brackets.size())});
    } else {
      if (open.empty()) {
        sink_.error(at(t, it.offset), "'@end' without a matching '@repeat'");
        ok = false;
        continue;
      }
      if (static_cast<int>(brackets.size()) != open.back().depth) {
        sink_.error(at(t, brackets.back()), "unbalanced '[': no matching ']' inside this @repeat");
        ok = false;
        brackets.resize(static_cast<size_t>(open.back().depth));
      }
      out.items[open.back().item].end = static_cast<uint32_t>(out.items.size());
      comp.unbind(1);
      open.pop_back();
    }
    out.items.push_back(si);
  }
  for (const Open& o : open) {
    sink_.error(at(t, out.items[o.item].offset), "'@repeat' without a matching '@end'");
    ok = false;
  }
  if (open.empty() && !brackets.empty()) {
    sink_.error(at(t, brackets.back()), "unbalanced '[': no matching ']'");
    ok = false;
  }
  if (!ok) return false;
  bool tmpl = true;
  for (const auto& si : out.items)
    if (si.kind != SuccessorItem::Kind::kModule) tmpl = false;
  for (const auto& pv : out.params)
    if (!pv.literal) tmpl = false;
  out.is_template = tmpl;
  if (tmpl) {
    for (const auto& si : out.items) {
      out.t_symbols.push_back(si.symbol);
      out.t_arities.push_back(si.arity);
      for (uint32_t k = 0; k < si.arity; ++k) out.t_params.push_back(out.params[si.first_param + k].value);
    }
  }
  return true;
}

void GrammarParser::compile_rules(std::vector<RuleAst>& asts, RuleSet& set) {
  std::vector<std::string> keys;
  std::vector<const RuleAst*> sources;
  for (RuleAst& a : asts) {
    Rule r;
    r.loc = at(a.text, 0);
    r.text = a.text.s;
    r.symbol = a.pred.symbol;
    r.arity = static_cast<uint8_t>(a.pred.names.size());
    Compiler comp(globals_, g_.code, &budget_);
    std::vector<std::string> bound;
    uint32_t slot = 0;
    bool ok = true;
    auto bind_all = [&](const PatternAst& p) {
      for (const auto& [name, off] : p.names) {
        if (!check_name(name, a.text, off, "parameter", bound)) ok = false;
        bound.push_back(name);
        comp.bind(name, slot++);
      }
    };
    bind_all(a.pred);
    auto context = [&](const std::vector<PatternAst>& ps, std::vector<ContextItem>& out) {
      for (const auto& p : ps) {
        ContextItem ci;
        ci.kind = p.kind;
        ci.symbol = p.symbol;
        ci.arity = static_cast<uint8_t>(p.names.size());
        ci.first_local = slot;
        bind_all(p);
        out.push_back(ci);
      }
    };
    context(a.left, r.left);
    context(a.right, r.right);
    comp.set_next_local(slot);
    std::vector<CompileError> errs;
    if (a.has_cond) {
      r.has_condition = true;
      if (!comp.compile(a.cond, r.condition, errs)) ok = false;
      r.random |= r.condition.random;
    }
    if (a.has_prob) {
      r.has_probability = true;
      Compiler pc(globals_, g_.code, &budget_);
      pc.allow_locals = false;
      pc.allow_random = false;
      if (!pc.compile(a.prob, r.probability, errs)) {
        ok = false;
      } else if (is_pure(r.probability)) {
        double p = g_.code[r.probability.begin].v;
        if (p < 0 || p > 1) {
          sink_.error(at(a.text, a.prob_offset),
                      "probability " + format_double(p) + " is outside [0, 1]");
          ok = false;
        }
      }
    }
    report(a.text, errs);
    if (!compile_successor(comp, a.succ, a.text, r.successor)) ok = false;
    for (const auto& pv : r.successor.params) r.random |= pv.prog.random;
    for (const auto& si : r.successor.items) r.random |= si.count.random;
    r.locals = comp.locals_used();
    if (!ok) continue;
    set.max_locals = std::max(set.max_locals, r.locals);
    set.rules.push_back(std::move(r));
    keys.push_back(a.key);
    sources.push_back(&a);
  }

  // ---- group alternatives
  std::map<std::string, uint32_t> group_of;
  for (uint32_t i = 0; i < set.rules.size(); ++i) {
    auto [it, fresh] = group_of.emplace(keys[i], static_cast<uint32_t>(set.groups.size()));
    if (fresh) set.groups.emplace_back();
    set.groups[it->second].rules.push_back(i);
  }
  for (RuleGroup& g : set.groups) {
    const Rule& first = set.rules[g.rules[0]];
    size_t with_p = 0;
    for (uint32_t ri : g.rules) with_p += set.rules[ri].has_probability ? 1 : 0;
    g.context = !first.left.empty() || !first.right.empty();
    for (uint32_t ri : g.rules) g.random |= set.rules[ri].random;
    if (with_p == 0) {
      for (size_t k = 1; k < g.rules.size(); ++k)
        sink_.error(set.rules[g.rules[k]].loc,
                    "this rule never applies: the rule at " + first.loc.str() +
                        " has the same predecessor, context and condition and comes first "
                        "(give both a probability to choose between them)");
      continue;
    }
    if (with_p != g.rules.size()) {
      for (uint32_t ri : g.rules)
        if (!set.rules[ri].has_probability)
          sink_.error(set.rules[ri].loc,
                      "give every alternative a probability: rules with the same predecessor, "
                      "context and condition are chosen between by probability (see " +
                          first.loc.str() + ")");
      continue;
    }
    g.stochastic = true;
    g.random = true;
    bool literal = true;
    double sum = 0;
    for (uint32_t ri : g.rules) {
      const Program& p = set.rules[ri].probability;
      if (!is_pure(p)) literal = false;
      else sum += g_.code[p.begin].v;
    }
    if (literal && std::fabs(sum - 1.0) > 1e-9) {
      std::string list;
      for (uint32_t ri : g.rules)
        list += (list.empty() ? "" : " + ") + format_double(g_.code[set.rules[ri].probability.begin].v);
      sink_.error(first.loc, "the probabilities of the alternatives of '" + keys[g.rules[0]] +
                                 "' sum to " + format_double(sum) + " (" + list +
                                 "), not 1; give them probabilities that sum to 1");
    }
  }

  // ---- per-symbol lookup in file order
  std::array<std::vector<uint32_t>, 256> lists;
  for (uint32_t gi = 0; gi < set.groups.size(); ++gi)
    lists[static_cast<unsigned char>(set.rules[set.groups[gi].rules[0]].symbol)].push_back(gi);
  for (size_t s = 0; s < 256; ++s) {
    auto b = static_cast<uint32_t>(set.group_order.size());
    set.group_order.insert(set.group_order.end(), lists[s].begin(), lists[s].end());
    set.by_symbol[s] = {b, static_cast<uint32_t>(set.group_order.size())};
  }
}

// The species a grammar belongs to (its random streams' name): `name:` of a species file,
// else the file's stem, as pipeline/recipe/species.cpp names species.
std::string species_name(const YamlFile& f) {
  if (f.root && f.root.IsMap() && f.root["grammar"]) {
    const YAML::Node n = f.root["name"];
    if (n && n.IsScalar() && !n.Scalar().empty()) return n.Scalar();
  }
  std::string stem = std::filesystem::path(f.name).stem().string();
  return stem.empty() ? "grammar" : stem;
}

Grammar GrammarParser::run(const YAML::Node& node) {
  g_.file = file_.name;
  g_.species = species_name(file_);
  if (!node || !node.IsMap()) {
    sink_.error(yaml_loc(file_.name, node),
                std::string("a grammar is a mapping with 'axiom' and 'rules', found ") +
                    (node ? yaml_type_name(node) : "nothing"));
    sink_.throw_if_any();
  }
  std::vector<std::string> known(std::begin(kGrammarKeys), std::end(kGrammarKeys));
  for (auto it = node.begin(); it != node.end(); ++it) {
    std::string k = it->first.as<std::string>("");
    if (std::find(known.begin(), known.end(), k) == known.end())
      sink_.error(yaml_loc(file_.name, it->first),
                  "unknown key '" + k + "' in the grammar" + suggest(k, known));
  }
  read_constants(node["constants"]);
  read_functions(node["functions"]);
  read_ignore(node["ignore"]);
  std::vector<RuleAst> rules = read_rules(node["rules"], "rules");
  std::vector<RuleAst> finals = read_rules(node["final_rules"], "final_rules");
  compile_rules(rules, g_.rules);
  compile_rules(finals, g_.final_rules);

  if (YAML::Node ax = node["axiom"]) {
    Text t;
    if (text_of(ax, "axiom", "a module string", t)) {
      g_.axiom_loc = at(t, 0);
      try {
        RuleScanner sc(t.s);
        std::vector<ItemAst> items = sc.items(0, t.s.size());
        if (items.empty()) RuleScanner::fail(0, "the axiom is empty");
        Compiler comp(globals_, g_.code, &budget_);
        if (compile_successor(comp, items, t, g_.axiom)) g_.axiom_locals = comp.locals_used();
      } catch (const ParseFailure& e) {
        sink_.error(at(t, e.offset), e.message);
      }
    }
  } else {
    sink_.error(yaml_loc(file_.name, node), "the grammar has no 'axiom'");
  }

  // One message per place: a function body error would otherwise repeat per call site.
  if (!sink_.empty()) {
    DiagnosticSink unique;
    std::set<std::string> seen;
    for (const auto& d : sink_.diagnostics())
      if (seen.insert(d.str()).second) unique.error(d.loc, d.message);
    unique.throw_if_any();
  }
  return std::move(g_);
}

}  // namespace

YAML::Node grammar_node(const YamlFile& file, bool* embedded) {
  if (embedded) *embedded = false;
  if (file.root && file.root.IsMap() && file.root["grammar"]) {
    if (embedded) *embedded = true;
    return file.root["grammar"];
  }
  return file.root;
}

Grammar parse_grammar(const YamlFile& file, const YAML::Node& node,
                      const params::Overrides* overrides) {
  GrammarParser p(file, overrides);
  return p.run(node);
}

Grammar parse_grammar_text(const std::string& yaml, const std::string& name) {
  YamlFile f = parse_yaml_text(yaml, name);
  return parse_grammar(f, grammar_node(f));
}

void apply_grammar_overrides(YAML::Node& node, const std::vector<std::string>& sets,
                             params::Overrides& overrides, DiagnosticSink& sink) {
  std::vector<std::string> known(std::begin(kGrammarKeys), std::end(kGrammarKeys));
  std::vector<std::string> valid;
  for (const auto& s : sets) {
    SourceLoc loc{"--set " + s, 0, 0};
    auto eq = s.find('=');
    std::string path = trim(s.substr(0, eq == std::string::npos ? s.size() : eq));
    auto parts = split(path, '.');
    if (eq == std::string::npos || parts.empty() || parts[0].empty()) {
      valid.push_back(s);  // apply_overrides reports the malformed assignment
      continue;
    }
    if (std::find(known.begin(), known.end(), parts[0]) == known.end()) {
      sink.error(loc, "unknown grammar key '" + parts[0] + "'" + suggest(parts[0], known));
      continue;
    }
    if (parts[0] == "constants" && parts.size() >= 2) {
      std::vector<std::string> names;
      if (node["constants"] && node["constants"].IsMap())
        for (auto it = node["constants"].begin(); it != node["constants"].end(); ++it)
          names.push_back(it->first.as<std::string>(""));
      if (std::find(names.begin(), names.end(), parts[1]) == names.end()) {
        sink.error(loc, "the grammar has no constant '" + parts[1] + "'" +
                            suggest(parts[1], names));
        continue;
      }
    }
    valid.push_back(s);
  }
  node = params::apply_overrides(node, valid, overrides, sink);
}

Grammar load_grammar(const std::filesystem::path& path, const std::vector<std::string>& sets) {
  YamlFile f = load_yaml_file(path);
  YAML::Node node = grammar_node(f);
  DiagnosticSink sink;
  params::Overrides ov;
  apply_grammar_overrides(node, sets, ov, sink);
  sink.throw_if_any();
  return parse_grammar(f, node, &ov);
}

}  // namespace sylva::lsystem
