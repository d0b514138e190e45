#include "stages/lsystem/expression.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "pipeline/core/text.h"

namespace sylva::lsystem {

// ---- parser -----------------------------------------------------------------------------

namespace {
bool is_ident_start(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
bool is_ident_char(char c) { return is_ident_start(c) || (c >= '0' && c <= '9'); }
bool is_digit(char c) { return c >= '0' && c <= '9'; }

struct BinOp {
  const char* text;
  int prec;
};
// Longest operators first so that "<=" is not read as "<".
constexpr BinOp kBinOps[] = {
    {"||", 1}, {"&&", 2}, {"==", 3}, {"!=", 3}, {"<=", 4}, {">=", 4}, {"<", 4},
    {">", 4},  {"+", 5},  {"-", 5},  {"*", 6},  {"/", 6},
};
}  // namespace

void ExprParser::fail(size_t at, std::string msg) const { throw ParseFailure{at, std::move(msg)}; }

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
  ++pos_;
  Expr a = ternary();
  skip_space();
  if (peek() != ':') fail(pos_, "expected ':' of the conditional 'c ? a : b'");
  ++pos_;
  Expr b = ternary();
  Expr t;
  t.kind = Expr::Kind::kTernary;
  t.offset = at;
  t.kids = {std::move(c), std::move(a), std::move(b)};
  return t;
}

Expr ExprParser::binary(int min_prec) {
  Expr lhs = unary();
  while (true) {
    skip_space();
    const BinOp* op = nullptr;
    for (const BinOp& b : kBinOps) {
      std::string_view t = b.text;
      if (s_.substr(pos_, t.size()) == t) { op = &b; break; }
    }
    if (!op || op->prec < min_prec) return lhs;
    size_t at = pos_;
    pos_ += std::string_view(op->text).size();
    Expr rhs = binary(op->prec + 1);
    Expr e;
    e.kind = Expr::Kind::kBinary;
    e.offset = at;
    e.name = op->text;
    e.kids = {std::move(lhs), std::move(rhs)};
    lhs = std::move(e);
  }
}

Expr ExprParser::unary() {
  skip_space();
  char c = peek();
  if (c == '-' || (c == '!' && peek(1) != '=')) {
    size_t at = pos_++;
    Expr e;
    e.kind = Expr::Kind::kUnary;
    e.offset = at;
    e.name = std::string(1, c);
    e.kids.push_back(unary());
    return e;
  }
  if (c == '+') {
    ++pos_;
    return unary();
  }
  return power();
}

Expr ExprParser::power() {
  Expr base = postfix();
  skip_space();
  if (peek() != '^') return base;
  size_t at = pos_++;
  Expr e;
  e.kind = Expr::Kind::kBinary;
  e.offset = at;
  e.name = "^";
  e.kids.push_back(std::move(base));
  e.kids.push_back(unary());  // right-associative; 2^-1 allowed
  return e;
}

Expr ExprParser::postfix() {
  Expr e = primary();
  skip_space();
  if (peek() == '[') {
    size_t at = pos_++;
    if (e.kind != Expr::Kind::kName) fail(at, "only a per-slot constant can be indexed");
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
    ++pos_;
    Expr e = ternary();
    skip_space();
    if (peek() != ')') fail(pos_, "expected ')'");
    ++pos_;
    return e;
  }
  if (at_end()) fail(at, "expected an expression, found the end of the text");
  fail(at, std::string("expected an expression, found '") + c + "'");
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

const Symbol* GlobalScope::find_constant(std::string_view name) const {
  for (const auto& [n, s] : constants)
    if (n == name) return &s;
  return nullptr;
}

const UserFunction* GlobalScope::find_function(std::string_view name) const {
  for (const auto& f : functions)
    if (f.name == name) return &f;
  return nullptr;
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

struct Compiler::Ctx {
  Program* prog;
  int depth = 0;
  int max_depth = 0;
  size_t text_id = 0;
  std::vector<CompileError>* errors;
  std::vector<std::string> calls;  // user functions being inlined (recursion check)
  void error(size_t offset, std::string m) { errors->push_back({text_id, offset, std::move(m)}); }
};

void Compiler::emit(Op op, uint32_t a, double v, int delta, Ctx& c) {
  pool_.push_back(Instr{op, a, v});
  c.depth += delta;
  c.max_depth = std::max(c.max_depth, c.depth);
}

void Compiler::emit_expr(const Expr& e, Ctx& c) {
  using K = Expr::Kind;
  switch (e.kind) {
    case K::kNumber: emit(Op::kNum, 0, e.number, 1, c); return;

    case K::kName: {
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
      std::vector<std::string> cands = local_names();
      for (const auto& [n, s] : globals_.constants) cands.push_back(n);
      std::string hint = did_you_mean(e.name, cands);
      if (find_builtin(e.name) || globals_.find_function(e.name))
        hint = " ('" + e.name + "' is a function: call it with arguments)";
      c.error(e.offset, "undefined name '" + e.name + "'" + hint);
      emit(Op::kNum, 0, 0, 1, c);
      return;
    }

    case K::kUnary:
      emit_expr(e.kids[0], c);
      emit(e.name == "-" ? Op::kNeg : Op::kNot, 0, 0, 0, c);
      return;

    case K::kBinary: {
      const std::string& o = e.name;
      if (o == "&&" || o == "||") {
        emit_expr(e.kids[0], c);
        size_t j = pool_.size();
        emit(o == "&&" ? Op::kAndJ : Op::kOrJ, 0, 0, -1, c);
        emit_expr(e.kids[1], c);
        emit(Op::kBool, 0, 0, 0, c);
        pool_[j].a = static_cast<uint32_t>(pool_.size());
        return;
      }
      emit_expr(e.kids[0], c);
      emit_expr(e.kids[1], c);
      Op op = o == "+" ? Op::kAdd : o == "-" ? Op::kSub : o == "*" ? Op::kMul
            : o == "/" ? Op::kDiv : o == "^" ? Op::kPow : o == "<" ? Op::kLt
            : o == "<=" ? Op::kLe : o == ">" ? Op::kGt : o == ">=" ? Op::kGe
            : o == "==" ? Op::kEq : Op::kNe;
      emit(op, 0, 0, -1, c);
      return;
    }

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
        std::vector<std::string> slots;
        for (const auto& [n, sym] : globals_.constants)
          if (sym.kind == Symbol::Kind::kSlot) slots.push_back(n);
        c.error(e.offset, "'" + e.name + "' is not a per-slot constant, so it cannot be indexed" +
                              did_you_mean(e.name, slots));
        emit(Op::kNum, 0, 0, 1, c);
        return;
      }
      emit_expr(e.kids[0], c);
      c.prog->uses_model = true;
      emit(Op::kSlot, s->index, 0, 0, c);
      return;
    }

    case K::kCall: {
      int n = static_cast<int>(e.kids.size());
      if (const BuiltinInfo* b = find_builtin(e.name)) {
        if (n != b->args) {
          c.error(e.offset, "'" + e.name + "' takes " + std::to_string(b->args) + " argument" +
                                (b->args == 1 ? "" : "s") + ", found " + std::to_string(n));
          emit(Op::kNum, 0, 0, 1, c);
          return;
        }
        for (const auto& k : e.kids) emit_expr(k, c);
        if (b->id == Builtin::kUniform) {
          if (!allow_random)
            c.error(e.offset, "a probability cannot draw random numbers (uniform)");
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
          c.error(e.offset, "'" + e.name + "' takes " + std::to_string(f->params.size()) +
                                " argument" + (f->params.size() == 1 ? "" : "s") + ", found " +
                                std::to_string(n));
          emit(Op::kNum, 0, 0, 1, c);
          return;
        }
        if (std::find(c.calls.begin(), c.calls.end(), f->name) != c.calls.end()) {
          c.error(e.offset, "function '" + f->name + "' calls itself (recursion is not allowed)");
          emit(Op::kNum, 0, 0, 1, c);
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
          scope.emplace_back(f->params[static_cast<size_t>(k)], slot);
        }
        std::swap(scope, locals_);
        size_t saved_text = c.text_id;
        bool saved_allow = allow_locals;
        allow_locals = true;
        c.text_id = f->text_id;
        c.calls.push_back(f->name);
        emit_expr(f->body, c);
        c.calls.pop_back();
        c.text_id = saved_text;
        allow_locals = saved_allow;
        std::swap(scope, locals_);
        return;
      }
      std::vector<std::string> names;
      for (const auto& b : kBuiltins) names.emplace_back(b.name);
      for (const auto& f : globals_.functions) names.push_back(f.name);
      c.error(e.offset, "unknown function '" + e.name + "'" + did_you_mean(e.name, names));
      emit(Op::kNum, 0, 0, 1, c);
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
  emit_expr(e, c);
  out.end = static_cast<uint32_t>(pool_.size());
  if (c.max_depth > kMaxStack) {
    c.error(e.offset, "expression too deeply nested (more than " + std::to_string(kMaxStack) +
                          " pending values)");
  }
  out.stack = static_cast<uint8_t>(std::min(c.max_depth, 255));
  if (errors.size() != errors_before) {
    pool_.resize(out.begin);
    out.end = out.begin;
    return false;
  }
  if (is_pure(out)) {
    // Fold: a literal program is a single kNum (division by zero is found here, at its place).
    Env env;
    double v = 0;
    try {
      v = evaluate(pool_.data(), out, env);
    } catch (const EvalFault& f) {
      errors.push_back({0, e.offset, f.message});
      pool_.resize(out.begin);
      out.end = out.begin;
      return false;
    }
    if (!std::isfinite(v)) {
      errors.push_back({0, e.offset, "expression evaluates to " + format_double(v)});
      pool_.resize(out.begin);
      out.end = out.begin;
      return false;
    }
    pool_.resize(out.begin);
    pool_.push_back(Instr{Op::kNum, 0, v});
    out.end = out.begin + 1;
    out.stack = 1;
  }
  return true;
}

}  // namespace sylva::lsystem
