#include "stages/lsystem/expression.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "pipeline/core/text.h"

namespace sylva::lsystem {

// ---- source characters ------------------------------------------------------------------

namespace {
// Length of the well-formed UTF-8 sequence at `pos` (RFC 3629: no overlong forms, no
// surrogates, at most U+10FFFF), 0 when there is none; its code point in `cp`.
size_t utf8_sequence(std::string_view s, size_t pos, uint32_t& cp) {
  auto byte = [&](size_t k) { return static_cast<unsigned char>(s[pos + k]); };
  const unsigned char b0 = byte(0);
  size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // range of the second byte
  if (b0 < 0x80) {
    cp = b0;
    return 1;
  } else if (b0 >= 0xC2 && b0 <= 0xDF) {
    n = 2;
    cp = b0 & 0x1Fu;
  } else if (b0 >= 0xE0 && b0 <= 0xEF) {
    n = 3;
    cp = b0 & 0x0Fu;
    if (b0 == 0xE0) lo = 0xA0;
    if (b0 == 0xED) hi = 0x9F;
  } else if (b0 >= 0xF0 && b0 <= 0xF4) {
    n = 4;
    cp = b0 & 0x07u;
    if (b0 == 0xF0) lo = 0x90;
    if (b0 == 0xF4) hi = 0x8F;
  } else {
    return 0;
  }
  if (pos + n > s.size()) return 0;
  for (size_t k = 1; k < n; ++k) {
    const unsigned char b = byte(k);
    if (b < (k == 1 ? lo : 0x80) || b > (k == 1 ? hi : 0xBF)) return 0;
    cp = (cp << 6) | (b & 0x3Fu);
  }
  return n;
}

std::string code_point(uint32_t cp) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "U+%04X", static_cast<unsigned>(cp));
  return buf;
}
}  // namespace

size_t char_bytes(std::string_view text, size_t pos) {
  if (pos >= text.size()) return 0;
  uint32_t cp = 0;
  size_t n = utf8_sequence(text, pos, cp);
  return n ? n : 1;
}

std::string describe_char(std::string_view text, size_t pos) {
  if (pos >= text.size()) return "the end";
  uint32_t cp = 0;
  const size_t n = utf8_sequence(text, pos, cp);
  if (n == 0) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "byte 0x%02X (not valid UTF-8)",
                  static_cast<unsigned>(static_cast<unsigned char>(text[pos])));
    return buf;
  }
  if (cp < 0x20 || (cp >= 0x7F && cp < 0xA0)) return code_point(cp) + " (a control character)";
  if (n == 1) return std::string("'") + text[pos] + "'";
  return "'" + std::string(text.substr(pos, n)) + "' (" + code_point(cp) + ")";
}

std::string suggest(std::string_view word, std::span<const std::string> candidates) {
  constexpr size_t kMaxSuggestedLength = 64;
  return word.size() > kMaxSuggestedLength ? std::string() : did_you_mean(word, candidates);
}

// ---- parser -----------------------------------------------------------------------------

namespace {
bool is_ident_start(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
bool is_ident_char(char c) { return is_ident_start(c) || (c >= '0' && c <= '9'); }
bool is_digit(char c) { return c >= '0' && c <= '9'; }

struct BinOp {
  std::string_view text;
  int prec;
  Op op;
};
// Longest operators first so that "<=" is not read as "<".
constexpr BinOp kBinOps[] = {
    {"||", 1, Op::kOrJ}, {"&&", 2, Op::kAndJ}, {"==", 3, Op::kEq}, {"!=", 3, Op::kNe},
    {"<=", 4, Op::kLe},  {">=", 4, Op::kGe},   {"<", 4, Op::kLt},  {">", 4, Op::kGt},
    {"+", 5, Op::kAdd},  {"-", 5, Op::kSub},   {"*", 6, Op::kMul}, {"/", 6, Op::kDiv},
};
constexpr int kPowPrec = 9;  // above every chain operator: never merged into a chain

int precedence(Op op) {
  if (op == Op::kPow) return kPowPrec;
  for (const BinOp& b : kBinOps)
    if (b.op == op) return b.prec;
  return 0;
}

const char* const kTooDeep =
    "expression nested too deeply: more than 256 levels (each parenthesis, call, index, unary "
    "operator, '^' and '?:' opens one; GRAMMAR.md §9)";
static_assert(kMaxExpressionDepth == 256, "update the message");
}  // namespace

void ExprParser::fail(size_t at, std::string msg) const { throw ParseFailure{at, std::move(msg)}; }

ExprParser::Level::Level(ExprParser& p, size_t at) : p_(p) {
  if (p_.depth_ >= kMaxExpressionDepth) p_.fail(at, kTooDeep);
  ++p_.depth_;
}

void ExprParser::skip_space() {
  while (!at_end() && (s_[pos_] == ' ' || s_[pos_] == '\t')) ++pos_;
}

Expr ExprParser::parse() { return ternary(); }

Expr ExprParser::ternary() {
  skip_space();
  size_t at = pos_;
  Expr c = binary(1);
  skip_space();
  if (peek() != '?') return c;
  Level level(*this, pos_);
  ++pos_;
  Expr a = ternary();
  skip_space();
  if (peek() != ':') fail(pos_, "expected ':' of the conditional 'c ? a : b'");
  ++pos_;
  Expr b = ternary();
  Expr t;
  t.kind = Expr::Kind::kTernary;
  t.offset = at;
  t.kids.reserve(3);
  t.kids.push_back(std::move(c));
  t.kids.push_back(std::move(a));
  t.kids.push_back(std::move(b));
  return t;
}

// Precedence climbing; operators of one level accumulate in one chain node. (Building
// `{lhs, rhs}` pairs instead made a tree as deep as the sum was long — a stack overflow in
// its destructor — and copying lhs through an initializer_list made parsing quadratic.)
Expr ExprParser::binary(int min_prec) {
  Expr lhs = unary();
  while (true) {
    skip_space();
    const BinOp* op = nullptr;
    for (const BinOp& b : kBinOps) {
      if (s_.substr(pos_, b.text.size()) == b.text) { op = &b; break; }
    }
    if (!op || op->prec < min_prec) return lhs;
    size_t at = pos_;
    pos_ += op->text.size();
    Expr rhs = binary(op->prec + 1);
    if (lhs.kind != Expr::Kind::kBinary || precedence(lhs.ops[0].op) != op->prec) {
      Expr e;
      e.kind = Expr::Kind::kBinary;
      e.offset = at;
      e.kids.push_back(std::move(lhs));
      lhs = std::move(e);
    }
    lhs.kids.push_back(std::move(rhs));
    lhs.ops.push_back({op->op, at});
  }
}

Expr ExprParser::unary() {
  skip_space();
  char c = peek();
  if (c == '-' || (c == '!' && peek(1) != '=') || c == '+') {
    size_t at = pos_++;
    Level level(*this, at);
    if (c == '+') return unary();
    Expr e;
    e.kind = Expr::Kind::kUnary;
    e.offset = at;
    e.name = std::string(1, c);
    e.kids.push_back(unary());
    return e;
  }
  return power();
}

Expr ExprParser::power() {
  Expr base = postfix();
  skip_space();
  if (peek() != '^') return base;
  size_t at = pos_++;
  Level level(*this, at);
  Expr e;
  e.kind = Expr::Kind::kBinary;
  e.offset = at;
  e.kids.reserve(2);
  e.kids.push_back(std::move(base));
  e.kids.push_back(unary());  // right-associative; 2^-1 allowed
  e.ops.push_back({Op::kPow, at});
  return e;
}

Expr ExprParser::postfix() {
  Expr e = primary();
  skip_space();
  if (peek() == '[') {
    size_t at = pos_++;
    if (e.kind != Expr::Kind::kName) fail(at, "only a per-slot constant can be indexed");
    Level level(*this, at);
    Expr idx = ternary();
    skip_space();
    if (peek() != ']') fail(pos_, "expected ']' after the slot index");
    ++pos_;
    e.kind = Expr::Kind::kIndex;
    e.kids.push_back(std::move(idx));
  }
  return e;
}

Expr ExprParser::primary() {
  skip_space();
  size_t at = pos_;
  char c = peek();
  if (is_digit(c) || (c == '.' && is_digit(peek(1)))) {
    size_t end = pos_;
    while (end < s_.size() && (is_digit(s_[end]) || s_[end] == '.')) ++end;
    if (end < s_.size() && (s_[end] == 'e' || s_[end] == 'E')) {
      size_t e = end + 1;
      if (e < s_.size() && (s_[e] == '+' || s_[e] == '-')) ++e;
      if (e < s_.size() && is_digit(s_[e])) {
        end = e;
        while (end < s_.size() && is_digit(s_[end])) ++end;
      }
    }
    auto v = parse_double(s_.substr(pos_, end - pos_));
    if (!v) fail(at, "malformed number '" + std::string(s_.substr(pos_, end - pos_)) + "'");
    pos_ = end;
    Expr e;
    e.kind = Expr::Kind::kNumber;
    e.offset = at;
    e.number = *v;
    return e;
  }
  if (is_ident_start(c)) {
    size_t end = pos_;
    while (end < s_.size() && is_ident_char(s_[end])) ++end;
    Expr e;
    e.kind = Expr::Kind::kName;
    e.offset = at;
    e.name = std::string(s_.substr(pos_, end - pos_));
    pos_ = end;
    skip_space();
    if (peek() == '(') {
      Level level(*this, pos_);
      ++pos_;
      e.kind = Expr::Kind::kCall;
      skip_space();
      if (peek() == ')') {
        ++pos_;
        return e;
      }
      while (true) {
        e.kids.push_back(ternary());
        skip_space();
        if (peek() == ',') { ++pos_; continue; }
        if (peek() == ')') { ++pos_; break; }
        fail(pos_, "expected ',' or ')' in the arguments of '" + e.name + "'");
      }
    }
    return e;
  }
  if (c == '(') {
    Level level(*this, pos_);
    ++pos_;
    Expr e = ternary();
    skip_space();
    if (peek() != ')') fail(pos_, "expected ')'");
    ++pos_;
    return e;
  }
  if (at_end()) fail(at, "expected an expression, found the end of the text");
  fail(at, "expected an expression, found " + describe_char(s_, at));
}

// ---- evaluation -------------------------------------------------------------------------

double DrawRange::draw(uint64_t bits) const {
  double u = static_cast<double>(bits >> 11) * 0x1.0p-53;
  double v = lo + (hi - lo) * u;
  if (integer) {
    v = std::floor(v);
    if (v >= hi && hi > lo) v = hi - 1;
  } else if (v >= hi && hi > lo) {
    v = std::nextafter(hi, lo);
  }
  return v;
}

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

std::string num(double v) { return format_double(v); }

double call1(Builtin f, double x) {
  switch (f) {
    case Builtin::kSin: return std::sin(x * kDeg);
    case Builtin::kCos: return std::cos(x * kDeg);
    case Builtin::kTan: return std::tan(x * kDeg);
    case Builtin::kAsin: return std::asin(x) / kDeg;
    case Builtin::kAcos: return std::acos(x) / kDeg;
    case Builtin::kAtan: return std::atan(x) / kDeg;
    case Builtin::kSqrt: return std::sqrt(x);
    case Builtin::kAbs: return std::fabs(x);
    case Builtin::kExp: return std::exp(x);
    case Builtin::kLog: return std::log(x);
    case Builtin::kFloor: return std::floor(x);
    case Builtin::kCeil: return std::ceil(x);
    default: return std::nan("");
  }
}
double call2(Builtin f, double a, double b) {
  switch (f) {
    case Builtin::kAtan2: return std::atan2(a, b) / kDeg;
    case Builtin::kPow: return std::pow(a, b);
    case Builtin::kMin: return std::min(a, b);
    case Builtin::kMax: return std::max(a, b);
    default: return std::nan("");
  }
}

[[noreturn]] void fault(std::string m) { throw EvalFault{std::move(m)}; }

inline void no_nan(double a, double b, const char* op) {
  if (std::isnan(a) || std::isnan(b)) fault(std::string("comparison '") + op + "' with NaN");
}
}  // namespace

double evaluate(const Instr* code, const Program& p, Env& env) {
  double st[kMaxStack];
  int sp = -1;
  uint32_t pc = p.begin;
  while (pc < p.end) {
    const Instr& in = code[pc++];
    switch (in.op) {
      case Op::kNum: st[++sp] = in.v; break;
      case Op::kLocal: st[++sp] = env.locals[in.a]; break;
      case Op::kModel: st[++sp] = env.model[in.a]; break;
      case Op::kUse: st[++sp] = env.use_ranges[in.a].draw(env.stream->next_u64()); break;
      case Op::kSlot: {
        double x = st[sp];
        if (!(x >= 0) || x != std::floor(x) || x > 0x1.0p53)
          fault("slot index " + num(x) + " is not a non-negative integer");
        st[sp] = env.slot_ranges[in.a].draw(
            RandomStream(env.slot_keys[in.a]).at(static_cast<uint64_t>(x)));
        break;
      }
      case Op::kUniform: {
        double hi = st[sp--], lo = st[sp];
        st[sp] = lo + (hi - lo) * env.stream->next_double();
        break;
      }
      case Op::kStore: env.locals[in.a] = st[sp--]; break;
      case Op::kNeg: st[sp] = -st[sp]; break;
      case Op::kNot: st[sp] = st[sp] == 0 ? 1.0 : 0.0; break;
      case Op::kAdd: --sp; st[sp] = st[sp] + st[sp + 1]; break;
      case Op::kSub: --sp; st[sp] = st[sp] - st[sp + 1]; break;
      case Op::kMul: --sp; st[sp] = st[sp] * st[sp + 1]; break;
      case Op::kDiv:
        --sp;
        if (st[sp + 1] == 0) fault("division by zero (" + num(st[sp]) + " / 0)");
        st[sp] = st[sp] / st[sp + 1];
        break;
      case Op::kPow: --sp; st[sp] = std::pow(st[sp], st[sp + 1]); break;
      case Op::kLt: --sp; no_nan(st[sp], st[sp + 1], "<"); st[sp] = st[sp] < st[sp + 1]; break;
      case Op::kLe: --sp; no_nan(st[sp], st[sp + 1], "<="); st[sp] = st[sp] <= st[sp + 1]; break;
      case Op::kGt: --sp; no_nan(st[sp], st[sp + 1], ">"); st[sp] = st[sp] > st[sp + 1]; break;
      case Op::kGe: --sp; no_nan(st[sp], st[sp + 1], ">="); st[sp] = st[sp] >= st[sp + 1]; break;
      case Op::kEq: --sp; no_nan(st[sp], st[sp + 1], "=="); st[sp] = st[sp] == st[sp + 1]; break;
      case Op::kNe: --sp; no_nan(st[sp], st[sp + 1], "!="); st[sp] = st[sp] != st[sp + 1]; break;
      case Op::kJz: {
        double c = st[sp--];
        if (std::isnan(c)) fault("condition of '?:' is NaN");
        if (c == 0) pc = in.a;
        break;
      }
      case Op::kJmp: pc = in.a; break;
      case Op::kAndJ:
        if (std::isnan(st[sp])) fault("operand of '&&' is NaN");
        if (st[sp] == 0) { st[sp] = 0; pc = in.a; } else --sp;
        break;
      case Op::kOrJ:
        if (std::isnan(st[sp])) fault("operand of '||' is NaN");
        if (st[sp] != 0) { st[sp] = 1; pc = in.a; } else --sp;
        break;
      case Op::kBool:
        if (std::isnan(st[sp])) fault("logical operand is NaN");
        st[sp] = st[sp] != 0 ? 1.0 : 0.0;
        break;
      case Op::kFn1: st[sp] = call1(static_cast<Builtin>(in.a), st[sp]); break;
      case Op::kFn2: --sp; st[sp] = call2(static_cast<Builtin>(in.a), st[sp], st[sp + 1]); break;
      case Op::kFn3: {
        sp -= 2;  // clamp(x, lo, hi)
        double x = st[sp], lo = st[sp + 1], hi = st[sp + 2];
        if (lo > hi) fault("clamp(" + num(x) + ", " + num(lo) + ", " + num(hi) + "): lo > hi");
        st[sp] = std::min(std::max(x, lo), hi);
        break;
      }
    }
  }
  return st[0];
}

// ---- compilation ------------------------------------------------------------------------

// The indices key string_views into the names they index: a vector may move its elements
// on growth, and a short std::string keeps its characters inside itself, so the views are
// rebuilt whenever the vector reallocates.
void GlobalScope::add_constant(std::string name, Symbol s) {
  const bool moves = constants.size() == constants.capacity();
  constants.emplace_back(std::move(name), s);
  if (moves) {
    constant_index_.clear();
    for (size_t i = 0; i < constants.size(); ++i) constant_index_.emplace(constants[i].first, i);
  } else {
    constant_index_.emplace(constants.back().first, constants.size() - 1);
  }
}

void GlobalScope::add_function(UserFunction f) {
  const bool moves = functions.size() == functions.capacity();
  functions.push_back(std::move(f));
  if (moves) {
    function_index_.clear();
    for (size_t i = 0; i < functions.size(); ++i) function_index_.emplace(functions[i].name, i);
  } else {
    function_index_.emplace(functions.back().name, functions.size() - 1);
  }
}

const Symbol* GlobalScope::find_constant(std::string_view name) const {
  auto it = constant_index_.find(name);
  return it == constant_index_.end() ? nullptr : &constants[it->second].second;
}

const UserFunction* GlobalScope::find_function(std::string_view name) const {
  auto it = function_index_.find(name);
  return it == function_index_.end() ? nullptr : &functions[it->second];
}

namespace {
struct BuiltinInfo {
  const char* name;
  Builtin id;
  int args;
};
constexpr BuiltinInfo kBuiltins[] = {
    {"sin", Builtin::kSin, 1},     {"cos", Builtin::kCos, 1},     {"tan", Builtin::kTan, 1},
    {"asin", Builtin::kAsin, 1},   {"acos", Builtin::kAcos, 1},   {"atan", Builtin::kAtan, 1},
    {"sqrt", Builtin::kSqrt, 1},   {"abs", Builtin::kAbs, 1},     {"exp", Builtin::kExp, 1},
    {"log", Builtin::kLog, 1},     {"floor", Builtin::kFloor, 1}, {"ceil", Builtin::kCeil, 1},
    {"atan2", Builtin::kAtan2, 2}, {"pow", Builtin::kPow, 2},     {"min", Builtin::kMin, 2},
    {"max", Builtin::kMax, 2},     {"clamp", Builtin::kClamp, 3}, {"uniform", Builtin::kUniform, 2},
};
const BuiltinInfo* find_builtin(std::string_view name) {
  for (const auto& b : kBuiltins)
    if (name == b.name) return &b;
  return nullptr;
}
}  // namespace

bool is_builtin_function(std::string_view name) { return find_builtin(name) != nullptr; }

std::vector<std::string> Compiler::local_names() const {
  std::vector<std::string> v;
  for (const auto& [n, s] : locals_) v.push_back(n);
  return v;
}

namespace {
// Thrown out of emit_expr() when a limit is hit; compile() turns it into one error.
struct TooDeep {};
struct OverBudget {};
}  // namespace

struct Compiler::Ctx {
  Program* prog;
  int depth = 0;      // stack depth at this point of the program
  int max_depth = 0;
  int nesting = 0;    // emit_expr() frames (kMaxCompileDepth)
  size_t text_id = 0;
  std::vector<CompileError>* errors;
  // The outermost user function call being inlined, in the expression's own text: where
  // limits hit inside inlined bodies are reported.
  bool in_call = false;
  size_t call_offset = 0;
  void error(size_t offset, std::string m) { errors->push_back({text_id, offset, std::move(m)}); }
};

void Compiler::emit(Op op, uint32_t a, double v, int delta, Ctx& c) {
  if (budget_ && ++budget_->emitted > kMaxGrammarInstructions) throw OverBudget{};
  pool_.push_back(Instr{op, a, v});
  c.depth += delta;
  c.max_depth = std::max(c.max_depth, c.depth);
}

void Compiler::emit_name(const Expr& e, Ctx& c) {
  for (auto it = locals_.rbegin(); it != locals_.rend(); ++it) {
    if (it->first != e.name) continue;
    if (!allow_locals)
      c.error(e.offset, "'" + e.name + "' is a parameter; a probability may use only "
                                         "numbers and fixed or per-model constants");
    c.prog->uses_locals = true;
    emit(Op::kLocal, it->second, 0, 1, c);
    return;
  }
  if (const Symbol* s = globals_.find_constant(e.name)) {
    switch (s->kind) {
      case Symbol::Kind::kFixed: emit(Op::kNum, 0, s->value, 1, c); return;
      case Symbol::Kind::kModel:
        c.prog->uses_model = true;
        emit(Op::kModel, s->index, 0, 1, c);
        return;
      case Symbol::Kind::kUse:
        if (!allow_random)
          c.error(e.offset, "'" + e.name + "' is drawn at every use; a probability may use "
                                           "only numbers and fixed or per-model constants");
        c.prog->random = true;
        emit(Op::kUse, s->index, 0, 1, c);
        return;
      case Symbol::Kind::kSlot:
        c.error(e.offset, "'" + e.name + "' is a per-slot constant: index it, e.g. " +
                              e.name + "[i]");
        emit(Op::kNum, 0, 0, 1, c);
        return;
      case Symbol::Kind::kLocal: break;
    }
  }
  std::string hint;
  if (may_suggest()) {
    std::vector<std::string> cands = local_names();
    for (const auto& [n, s] : globals_.constants) cands.push_back(n);
    hint = suggest(e.name, cands);
  }
  if (find_builtin(e.name) || globals_.find_function(e.name))
    hint = " ('" + e.name + "' is a function: call it with arguments)";
  c.error(e.offset, "undefined name '" + e.name + "'" + hint);
  emit(Op::kNum, 0, 0, 1, c);
}

void Compiler::emit_user_call(const Expr& e, const UserFunction& f, Ctx& c) {
  const int n = static_cast<int>(e.kids.size());
  if (!inline_calls || f.recursive) {
    // Checked, not inlined: the arguments, then a stand-in for the result. (A recursive
    // function was reported where it is defined.)
    if (calls && !inline_calls)
      calls->push_back({static_cast<uint32_t>(&f - globals_.functions.data()), e.offset});
    for (const auto& k : e.kids) emit_expr(k, c);
    c.prog->uses_locals = true;  // never folded
    emit(Op::kNum, 0, 0, 1 - n, c);
    return;
  }
  // Arguments are evaluated once, in order, into fresh locals; the body sees only its
  // own parameters and the grammar's constants and functions.
  std::vector<std::pair<std::string, uint32_t>> scope;
  for (int k = 0; k < n; ++k) {
    emit_expr(e.kids[static_cast<size_t>(k)], c);
    uint32_t slot = next_local_++;
    max_local_ = std::max(max_local_, next_local_);
    c.prog->uses_locals = true;
    emit(Op::kStore, slot, 0, -1, c);
    scope.emplace_back(f.params[static_cast<size_t>(k)], slot);
  }
  std::swap(scope, locals_);
  const size_t saved_text = c.text_id;
  const bool saved_allow = allow_locals, saved_in_call = c.in_call;
  if (!c.in_call && c.text_id == 0) {
    c.in_call = true;
    c.call_offset = e.offset;
  }
  allow_locals = true;
  c.text_id = f.text_id;
  emit_expr(f.body, c);
  c.text_id = saved_text;
  c.in_call = saved_in_call;
  allow_locals = saved_allow;
  std::swap(scope, locals_);
}

// Error paths live out of line: emit_expr(), emit_call() and emit_user_call() recurse, and
// the strings of their messages would otherwise take room in every frame.
void Compiler::emit_bad_call(const Expr& e, int expected, Ctx& c) {
  const int n = static_cast<int>(e.kids.size());
  if (expected >= 0) {
    c.error(e.offset, "'" + e.name + "' takes " + std::to_string(expected) + " argument" +
                          (expected == 1 ? "" : "s") + ", found " + std::to_string(n));
  } else {
    std::string hint;
    if (may_suggest()) {
      std::vector<std::string> names;
      for (const auto& b : kBuiltins) names.emplace_back(b.name);
      for (const auto& f : globals_.functions) names.push_back(f.name);
      hint = suggest(e.name, names);
    }
    c.error(e.offset, "unknown function '" + e.name + "'" + hint);
  }
  emit(Op::kNum, 0, 0, 1, c);
}

void Compiler::emit_bad_index(const Expr& e, Ctx& c) {
  std::string hint;
  if (may_suggest()) {
    std::vector<std::string> slots;
    for (const auto& [n, sym] : globals_.constants)
      if (sym.kind == Symbol::Kind::kSlot) slots.push_back(n);
    hint = suggest(e.name, slots);
  }
  c.error(e.offset, "'" + e.name + "' is not a per-slot constant, so it cannot be indexed" + hint);
  emit(Op::kNum, 0, 0, 1, c);
}

bool Compiler::may_suggest() {
  if (!budget_) return true;
  if (budget_->suggestions_left <= 0) return false;
  --budget_->suggestions_left;
  return true;
}

void Compiler::emit_call(const Expr& e, Ctx& c) {
  int n = static_cast<int>(e.kids.size());
  if (const BuiltinInfo* b = find_builtin(e.name)) {
    if (n != b->args) {
      emit_bad_call(e, b->args, c);
      return;
    }
    for (const auto& k : e.kids) emit_expr(k, c);
    if (b->id == Builtin::kUniform) {
      if (!allow_random) c.error(e.offset, "a probability cannot draw random numbers (uniform)");
      c.prog->random = true;
      emit(Op::kUniform, 0, 0, -1, c);
    } else {
      Op op = n == 1 ? Op::kFn1 : n == 2 ? Op::kFn2 : Op::kFn3;
      emit(op, static_cast<uint32_t>(b->id), 0, 1 - n, c);
    }
    return;
  }
  if (const UserFunction* f = globals_.find_function(e.name)) {
    if (n != static_cast<int>(f->params.size())) {
      emit_bad_call(e, static_cast<int>(f->params.size()), c);
      return;
    }
    emit_user_call(e, *f, c);
    return;
  }
  emit_bad_call(e, -1, c);
}

void Compiler::emit_expr(const Expr& e, Ctx& c) {
  // Frames of this recursion are bounded by the tree's depth, which parsing bounds for one
  // text; inlining adds the depth of every function body on the way down.
  struct Frame {
    Ctx& c;
    explicit Frame(Ctx& ctx) : c(ctx) {
      if (c.nesting >= kMaxCompileDepth) throw TooDeep{};
      ++c.nesting;
    }
    ~Frame() { --c.nesting; }
  } frame(c);

  using K = Expr::Kind;
  switch (e.kind) {
    case K::kNumber: emit(Op::kNum, 0, e.number, 1, c); return;
    case K::kName: emit_name(e, c); return;
    case K::kCall: emit_call(e, c); return;

    case K::kUnary:
      emit_expr(e.kids[0], c);
      emit(e.name == "-" ? Op::kNeg : Op::kNot, 0, 0, 0, c);
      return;

    case K::kBinary:
      // A chain: kids[0], then each operator with its right operand, left to right.
      emit_expr(e.kids[0], c);
      for (size_t k = 1; k < e.kids.size(); ++k) {
        const Op op = e.ops[k - 1].op;
        if (op == Op::kAndJ || op == Op::kOrJ) {
          size_t j = pool_.size();
          emit(op, 0, 0, -1, c);
          emit_expr(e.kids[k], c);
          emit(Op::kBool, 0, 0, 0, c);
          pool_[j].a = static_cast<uint32_t>(pool_.size());
        } else {
          emit_expr(e.kids[k], c);
          emit(op, 0, 0, -1, c);
        }
      }
      return;

    case K::kTernary: {
      emit_expr(e.kids[0], c);
      size_t jz = pool_.size();
      emit(Op::kJz, 0, 0, -1, c);
      int d = c.depth;
      emit_expr(e.kids[1], c);
      size_t jmp = pool_.size();
      emit(Op::kJmp, 0, 0, 0, c);
      pool_[jz].a = static_cast<uint32_t>(pool_.size());
      c.depth = d;
      emit_expr(e.kids[2], c);
      pool_[jmp].a = static_cast<uint32_t>(pool_.size());
      return;
    }

    case K::kIndex: {
      const Symbol* s = globals_.find_constant(e.name);
      if (!s || s->kind != Symbol::Kind::kSlot) {
        emit_bad_index(e, c);
        return;
      }
      emit_expr(e.kids[0], c);
      c.prog->uses_model = true;
      emit(Op::kSlot, s->index, 0, 0, c);
      return;
    }
  }
}

bool is_pure(const Program& p) { return !p.random && !p.uses_model && !p.uses_locals; }

bool Compiler::compile(const Expr& e, Program& out, std::vector<CompileError>& errors) {
  size_t errors_before = errors.size();
  out = Program{};
  out.begin = static_cast<uint32_t>(pool_.size());
  Ctx c;
  c.prog = &out;
  c.errors = &errors;
  max_local_ = std::max(max_local_, next_local_);
  auto fail = [&] {
    pool_.resize(out.begin);
    out.end = out.begin;
    return false;
  };
  // Where a limit hit inside an inlined function is reported: at the outermost call.
  auto limit_at = [&] { return c.in_call ? c.call_offset : e.offset; };
  const std::vector<std::pair<std::string, uint32_t>> saved_locals = locals_;
  const uint32_t saved_next = next_local_;
  const bool saved_allow = allow_locals;
  try {
    if (budget_ && budget_->exhausted) throw OverBudget{};
    emit_expr(e, c);
  } catch (const TooDeep&) {
    errors.push_back({0, limit_at(),
                      c.in_call ? "expression nested too deeply after inlining the functions it "
                                  "calls: more than 2048 levels (GRAMMAR.md §9)"
                                : "expression nested too deeply: more than 2048 levels "
                                  "(GRAMMAR.md §9)"});
    static_assert(kMaxCompileDepth == 2048, "update the message");
  } catch (const OverBudget&) {
    if (!budget_->exhausted) {
      budget_->exhausted = true;
      errors.push_back({0, limit_at(),
                        "the grammar compiles to more than 4194304 instructions (with every "
                        "function call inlined; GRAMMAR.md §9)"});
      static_assert(kMaxGrammarInstructions == 4194304, "update the message");
    }
    // Every later compilation fails at once; the grammar is invalid already.
  }
  // An exception leaves the scopes of the calls it unwound: restore them.
  locals_ = saved_locals;
  next_local_ = saved_next;
  allow_locals = saved_allow;
  if (budget_ && budget_->exhausted) return fail();
  out.end = static_cast<uint32_t>(pool_.size());
  if (c.max_depth > kMaxStack) {
    c.error(e.offset, "expression too deeply nested (more than " + std::to_string(kMaxStack) +
                          " pending values)");
  }
  out.stack = static_cast<uint8_t>(std::min(c.max_depth, 255));
  if (errors.size() != errors_before) return fail();
  if (is_pure(out)) {
    // Fold: a literal program is a single kNum (division by zero is found here, at its place).
    Env env;
    double v = 0;
    try {
      v = evaluate(pool_.data(), out, env);
    } catch (const EvalFault& f) {
      errors.push_back({0, e.offset, f.message});
      return fail();
    }
    if (!std::isfinite(v)) {
      errors.push_back({0, e.offset, "expression evaluates to " + format_double(v)});
      return fail();
    }
    pool_.resize(out.begin);
    pool_.push_back(Instr{Op::kNum, 0, v});
    out.end = out.begin + 1;
    out.stack = 1;
  }
  return true;
}

}  // namespace sylva::lsystem
