#pragma once
// Arithmetic expressions of parametric L-systems (Prusinkiewicz & Lindenmayer 1990, §1.10),
// compiled to a flat postfix program evaluated over a small fixed stack.
//
// Parsing produces an `Expr` tree (kept only while a grammar is compiled); `Compiler`
// resolves names against a scope, inlines user functions and emits `Instr`s into a shared
// code pool; `evaluate()` runs a program. Angles are in degrees: sin/cos/tan take degrees,
// asin/acos/atan/atan2 return degrees. Comparisons and logic yield 1 or 0; `&&`, `||` and
// `?:` short-circuit (so `x != 0 && 1/x > 2` is safe and random draws on the branch not
// taken are not consumed).
//
// Thread-safety: compiled programs are immutable; evaluate() only touches its Env.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/core/rng.h"

namespace sylva::lsystem {

// ---- syntax tree ------------------------------------------------------------------------

struct Expr {
  enum class Kind : uint8_t { kNumber, kName, kUnary, kBinary, kTernary, kCall, kIndex };
  Kind kind = Kind::kNumber;
  size_t offset = 0;      // position in the source text (for messages)
  double number = 0;      // kNumber
  std::string name;       // kName, kCall, kIndex; operator text for kUnary/kBinary
  std::vector<Expr> kids; // operands / arguments / index
};

// Recursive-descent expression parser over one source string. Errors throw ParseFailure
// with the offset of the offending character.
struct ParseFailure {
  size_t offset;
  std::string message;
};

class ExprParser {
 public:
  explicit ExprParser(std::string_view text, size_t pos = 0) : s_(text), pos_(pos) {}
  // Parses one expression starting at pos(); stops at the first character that cannot
  // continue it (',', ')', ']', end ...).
  Expr parse();
  size_t pos() const { return pos_; }
  void skip_space();

 private:
  Expr ternary();
  Expr binary(int min_prec);
  Expr unary();
  Expr power();
  Expr postfix();
  Expr primary();
  [[noreturn]] void fail(size_t at, std::string msg) const;
  bool at_end() const { return pos_ >= s_.size(); }
  char peek(size_t k = 0) const { return pos_ + k < s_.size() ? s_[pos_ + k] : '\0'; }

  std::string_view s_;
  size_t pos_;
};

// ---- programs ---------------------------------------------------------------------------

enum class Op : uint8_t {
  kNum,      // push v
  kLocal,    // push locals[a]
  kModel,    // push model[a] (constant drawn once per model)
  kUse,      // push a fresh draw of per-use constant a
  kSlot,     // pop index, push slot constant a at that index
  kUniform,  // pop hi, lo; push a draw in [lo, hi)
  kStore,    // pop into locals[a]
  kNeg, kNot, kAdd, kSub, kMul, kDiv, kPow,
  kLt, kLe, kGt, kGe, kEq, kNe,
  kJz,       // pop; jump to a when zero
  kJmp,      // jump to a
  kAndJ,     // top zero: leave 0, jump to a; else pop
  kOrJ,      // top non-zero: replace by 1, jump to a; else pop
  kBool,     // top = top != 0
  kFn1, kFn2, kFn3,  // builtin function a over 1/2/3 popped arguments
};

struct Instr {
  Op op;
  uint32_t a = 0;
  double v = 0;
};

enum class Builtin : uint32_t {
  kSin, kCos, kTan, kAsin, kAcos, kAtan, kSqrt, kAbs, kExp, kLog, kFloor, kCeil,  // 1 arg
  kAtan2, kPow, kMin, kMax,                                                        // 2 args
  kClamp,                                                                          // 3 args
  kUniform,  // compiled to Op::kUniform
};

// A draw range of a constant.
struct DrawRange {
  double lo = 0, hi = 0;
  bool integer = false;
  double draw(uint64_t bits) const;  // maps 64 random bits into [lo, hi) (floored if integer)
};

// A program is a slice [begin, end) of the code pool.
struct Program {
  uint32_t begin = 0, end = 0;
  uint8_t stack = 0;        // maximum stack depth
  bool random = false;      // draws random numbers (needs Env::stream)
  bool uses_model = false;  // reads per-model or per-slot constants
  bool uses_locals = false;
};

inline constexpr int kMaxStack = 64;

// Everything a running program may read.
struct Env {
  double* locals = nullptr;
  const double* model = nullptr;         // per-model constant values
  const uint64_t* slot_keys = nullptr;   // per-model stream keys of per-slot constants
  const DrawRange* use_ranges = nullptr; // per-use constants
  const DrawRange* slot_ranges = nullptr;
  RandomStream* stream = nullptr;        // the module's stream (Program::random)
};

// A run-time failure inside an expression; the caller adds the rule and module.
struct EvalFault {
  std::string message;
};

double evaluate(const Instr* code, const Program& p, Env& env);  // throws EvalFault

// ---- names and compilation --------------------------------------------------------------

// What a name resolves to.
struct Symbol {
  enum class Kind : uint8_t { kLocal, kFixed, kModel, kUse, kSlot } kind;
  uint32_t index = 0;  // slot / table index
  double value = 0;    // kFixed
};

struct UserFunction {
  std::string name;
  std::vector<std::string> params;
  Expr body;
  size_t text_id = 0;  // which source string the body offsets refer to
};

// Name lookup shared by all expressions of a grammar.
struct GlobalScope {
  std::vector<std::pair<std::string, Symbol>> constants;
  std::vector<UserFunction> functions;
  const Symbol* find_constant(std::string_view name) const;
  const UserFunction* find_function(std::string_view name) const;
};

// A compile error at `offset` of the source string `text_id` (0 = the expression's own
// text; user function bodies have their own ids).
struct CompileError {
  size_t text_id;
  size_t offset;
  std::string message;
};

class Compiler {
 public:
  Compiler(const GlobalScope& globals, std::vector<Instr>& pool)
      : globals_(globals), pool_(pool) {}

  // Locals visible by name (rule parameters, loop variables). Slots are allocated by the
  // caller; temporaries for inlined functions are allocated above next_local().
  void bind(const std::string& name, uint32_t slot) { locals_.emplace_back(name, slot); }
  void unbind(size_t count) { locals_.resize(locals_.size() - count); }
  void set_next_local(uint32_t n) {
    next_local_ = n;
    if (n > max_local_) max_local_ = n;
  }
  uint32_t next_local() const { return next_local_; }
  uint32_t locals_used() const { return max_local_; }
  std::vector<std::string> local_names() const;

  bool allow_locals = true;  // false for probabilities
  bool allow_random = true;  // false for probabilities

  // Compiles `e`; on success returns true and sets `out` (a literal when the program is
  // pure, see folded()). Errors are appended to `errors`.
  bool compile(const Expr& e, Program& out, std::vector<CompileError>& errors);

 private:
  struct Ctx;
  void emit_expr(const Expr& e, Ctx& c);
  void emit(Op op, uint32_t a, double v, int stack_delta, Ctx& c);

  const GlobalScope& globals_;
  std::vector<Instr>& pool_;
  std::vector<std::pair<std::string, uint32_t>> locals_;
  uint32_t next_local_ = 0;
  uint32_t max_local_ = 0;
};

bool is_builtin_function(std::string_view name);

// True when `p` reads nothing but literals (it can be evaluated once at compile time).
bool is_pure(const Program& p);

}  // namespace sylva::lsystem
