#pragma once
// Arithmetic expressions of parametric L-systems (Prusinkiewicz & Lindenmayer 1990, §1.10),
// compiled to a flat postfix program evaluated over a small fixed stack.
//
// Parsing produces an `Expr` tree (kept only while a grammar is compiled); `Compiler`
// resolves names against a scope, inlines user functions and emits `Instr`s into a shared
// code pool; `evaluate()` runs a program.
//
// Hostile input cannot exhaust the stack or the time (GRAMMAR.md §9): the parser nests at
// most kMaxExpressionDepth levels, and a run of operators of one precedence (`1+1+...+1`)
// is one flat node, so a tree is never much deeper than its nesting and parsing is linear;
// compilation nests at most kMaxCompileDepth levels (deeper only through inlined functions)
// and emits at most kMaxGrammarInstructions instructions per grammar.
//
// Angles are in degrees: sin/cos/tan take degrees, asin/acos/atan/atan2 return degrees.
// Comparisons and logic yield 1 or 0; `&&`, `||` and `?:` short-circuit (so
// `x != 0 && 1/x > 2` is safe and random draws on the branch not taken are not consumed).
//
// Thread-safety: compiled programs are immutable; evaluate() only touches its Env.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "pipeline/core/rng.h"

namespace sylva::lsystem {

// ---- limits (GRAMMAR.md §9) -------------------------------------------------------------

// Nesting levels of one expression text: every parenthesis, call or index bracket, unary
// operator, '^' operand and '?:' opens one. Deeper is an input error at the character that
// opens level kMaxExpressionDepth + 1. (Real grammars nest a handful of levels; the stack
// limit kMaxStack below already refuses most expressions nested more than 64 deep.)
inline constexpr int kMaxExpressionDepth = 256;
// Levels of the syntax tree being compiled, the bodies of inlined functions included. A
// single text stays below it (one level of nesting makes at most 7 tree levels: a call or
// index and six chains of operators of falling precedence), so it limits chains of
// functions calling functions. It bounds the compiler's recursion: at most ~0.5 MiB of
// stack in release builds, ~2 MiB under ASan (the parser at kMaxExpressionDepth: ~0.7 MiB),
// far inside a main thread's 8 MiB.
inline constexpr int kMaxCompileDepth = 2048;
// Instructions emitted for a whole grammar, every inlined function body counted (64 MiB of
// code): stops functions whose inlining doubles at every level.
inline constexpr size_t kMaxGrammarInstructions = size_t{1} << 22;

// ---- source characters ------------------------------------------------------------------

// How a message names the character at byte `pos` of `text`: 'c' for printable ASCII,
// 'é' (U+00E9) for a UTF-8 sequence, U+0001 (a control character), byte 0xC3 (not valid
// UTF-8) for a byte that does not start a well-formed sequence.
std::string describe_char(std::string_view text, size_t pos);
// Bytes of the character at `pos`: its UTF-8 sequence length, 1 for ASCII or a bad byte.
size_t char_bytes(std::string_view text, size_t pos);

// did_you_mean(), skipped for words longer than any plausible misspelling: its edit distance
// costs length × candidate length, and hostile input has names of a megabyte.
std::string suggest(std::string_view word, std::span<const std::string> candidates);

// ---- syntax tree ------------------------------------------------------------------------

enum class Op : uint8_t;

// One operator of a chain (Expr::Kind::kBinary).
struct ChainOp {
  Op op;          // kAdd ... kNe, kPow; kAndJ for '&&', kOrJ for '||'
  size_t offset;  // where the operator is
};

struct Expr {
  enum class Kind : uint8_t { kNumber, kName, kUnary, kBinary, kTernary, kCall, kIndex };
  Kind kind = Kind::kNumber;
  size_t offset = 0;      // position in the source text (for messages)
  double number = 0;      // kNumber
  std::string name;       // kName, kCall, kIndex; operator text for kUnary
  std::vector<Expr> kids; // operands / arguments / index
  // kBinary: kids[0] ops[0] kids[1] ops[1] ... kids[n], applied left to right: a run of
  // left-associative operators of one precedence is one node (flat, not n deep). A '^'
  // has one operator; its right-associative chains nest.
  std::vector<ChainOp> ops;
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

  // Opens one nesting level at `at` for its lifetime (kMaxExpressionDepth).
  class Level {
   public:
    Level(ExprParser& p, size_t at);
    ~Level() { --p_.depth_; }
    Level(const Level&) = delete;
    Level& operator=(const Level&) = delete;

   private:
    ExprParser& p_;
  };

  std::string_view s_;
  size_t pos_;
  int depth_ = 0;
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
  size_t text_id = 0;      // which source string the body offsets refer to
  bool recursive = false;  // on a cycle of calls (an error reported at its definition):
                           // call sites do not inline it
};

// Name lookup shared by all expressions of a grammar (hashed: a grammar may define many).
struct GlobalScope {
  GlobalScope() = default;
  GlobalScope(const GlobalScope&) = delete;  // the indices point into the names
  GlobalScope& operator=(const GlobalScope&) = delete;

  std::vector<std::pair<std::string, Symbol>> constants;  // in definition order
  std::vector<UserFunction> functions;
  void add_constant(std::string name, Symbol s);
  void add_function(UserFunction f);
  const Symbol* find_constant(std::string_view name) const;
  const UserFunction* find_function(std::string_view name) const;

 private:
  std::unordered_map<std::string_view, size_t> constant_index_, function_index_;
};

// A compile error at `offset` of the source string `text_id` (0 = the expression's own
// text; user function bodies have their own ids).
struct CompileError {
  size_t text_id;
  size_t offset;
  std::string message;
};

// Work done so far by all the Compilers of one grammar.
struct CodeBudget {
  size_t emitted = 0;      // instructions (kMaxGrammarInstructions)
  bool exhausted = false;  // reported once; later compilations fail without a message
  // "did you mean" suggestions still to make: each compares a name with every constant or
  // function, so unbounded they cost (undefined names) × (definitions).
  int suggestions_left = 100;
};

// A call of a user function found while compiling without inlining (see inline_calls).
struct CallSite {
  uint32_t function;  // index into GlobalScope::functions
  size_t offset;
};

class Compiler {
 public:
  Compiler(const GlobalScope& globals, std::vector<Instr>& pool, CodeBudget* budget = nullptr)
      : globals_(globals), pool_(pool), budget_(budget) {}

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
  // false: a user function call is checked (name, argument count, its arguments) and
  // recorded in `calls` but its body is not inlined; the code is only good for checking
  // (used to check each function body once, on its own).
  bool inline_calls = true;
  std::vector<CallSite>* calls = nullptr;

  // Compiles `e`; on success returns true and sets `out` (a literal when the program is
  // pure, see folded()). Errors are appended to `errors`.
  bool compile(const Expr& e, Program& out, std::vector<CompileError>& errors);

 private:
  struct Ctx;
  void emit_expr(const Expr& e, Ctx& c);
  void emit_name(const Expr& e, Ctx& c);
  void emit_call(const Expr& e, Ctx& c);
  void emit_user_call(const Expr& e, const UserFunction& f, Ctx& c);
  [[gnu::noinline]] void emit_bad_call(const Expr& e, int expected_args, Ctx& c);
  [[gnu::noinline]] void emit_bad_index(const Expr& e, Ctx& c);
  bool may_suggest();  // counts down CodeBudget::suggestions_left
  void emit(Op op, uint32_t a, double v, int stack_delta, Ctx& c);

  const GlobalScope& globals_;
  std::vector<Instr>& pool_;
  CodeBudget* budget_;
  std::vector<std::pair<std::string, uint32_t>> locals_;
  uint32_t next_local_ = 0;
  uint32_t max_local_ = 0;
};

bool is_builtin_function(std::string_view name);

// True when `p` reads nothing but literals (it can be evaluated once at compile time).
bool is_pure(const Program& p);

}  // namespace sylva::lsystem
