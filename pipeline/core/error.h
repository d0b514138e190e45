#pragma once
// Typed errors and internal checks shared by every stage.
//
// Library code throws; only a stage's main() maps an Error to a process exit code
// (DESIGN.md "Errors and exit codes"). User-facing problems carry a SourceLoc so that a
// message reads `recipes/oak.yaml:42:7: unknown key 'denisty' (did you mean 'density'?)`.
// Several problems of one file travel together in one InputError.

#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace sylva {

// Process exit codes (DESIGN.md). Stable: scripts and the farm rely on them.
enum class ExitCode : int {
  kOk = 0,
  kInternal = 1,      // a bug: report it
  kInvalidInput = 2,  // recipe, grammar or file content is wrong
  kIo = 3,            // input or output I/O failure
  kLimit = 4,         // an explicit resource limit was hit
  kInterrupted = 130, // SIGINT (SIGTERM gives 143)
};

// Where a token came from. line/column are 1-based; 0 means unknown.
struct SourceLoc {
  std::string file;
  int line = 0;
  int column = 0;

  bool known() const { return line > 0; }
  // "file:line:col", "file:line", or "file"; empty when nothing is known.
  std::string str() const;
};

// One problem found in user input.
struct Diagnostic {
  SourceLoc loc;
  std::string message;  // what is wrong and, where possible, how to fix it
  std::string str() const;
};

class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ExitCode code() const { return code_; }

 private:
  ExitCode code_;
};

// Invalid user input. Holds every problem found in one pass so that all of them are
// reported together.
class InputError : public Error {
 public:
  explicit InputError(std::vector<Diagnostic> diagnostics);
  InputError(SourceLoc loc, const std::string& message);
  const std::vector<Diagnostic>& diagnostics() const { return diagnostics_; }

 private:
  std::vector<Diagnostic> diagnostics_;
};

class IoError : public Error {
 public:
  explicit IoError(const std::string& message) : Error(ExitCode::kIo, message) {}
};

// An input path that names something other than a regular file: a directory, a FIFO, a
// device or a socket. Refused before anything is read from it, so that a FIFO nobody
// writes to never blocks a run (read_file, load_yaml_file). Callers that know what the
// file was meant to be (a species file, an included recipe) turn a directory into an
// InputError at the recipe's location.
class NotRegularFileError : public IoError {
 public:
  NotRegularFileError(const std::string& message, std::string kind, bool directory)
      : IoError(message), kind_(std::move(kind)), directory_(directory) {}
  const std::string& kind() const { return kind_; }  // "a directory", "a FIFO (named pipe)", ...
  bool directory() const { return directory_; }

 private:
  std::string kind_;
  bool directory_;
};

// A configurable limit was reached; the message names the limit and how to raise it.
class LimitError : public Error {
 public:
  explicit LimitError(const std::string& message) : Error(ExitCode::kLimit, message) {}
};

class InternalError : public Error {
 public:
  explicit InternalError(const std::string& message) : Error(ExitCode::kInternal, message) {}
};

// Collects diagnostics while a file is checked, then throws them all at once.
class DiagnosticSink {
 public:
  void error(SourceLoc loc, std::string message);
  bool empty() const { return diagnostics_.empty(); }
  size_t size() const { return diagnostics_.size(); }
  const std::vector<Diagnostic>& diagnostics() const { return diagnostics_; }
  // Throws InputError with everything collected, if anything was.
  void throw_if_any() const;

 private:
  std::vector<Diagnostic> diagnostics_;
};

namespace detail {
[[noreturn]] void check_failed(const char* file, int line, const std::string& what);
template <class A, class B>
[[noreturn]] void check_op_failed(const char* file, int line, const char* expr, const A& a,
                                  const B& b) {
  std::ostringstream s;
  s << expr << " (" << a << " vs " << b << ")";
  check_failed(file, line, s.str());
}
}  // namespace detail

}  // namespace sylva

// Internal invariants: a failure is a bug, reported with file:line and exit code 1.
#define SYLVA_CHECK(cond) \
  do { if (!(cond)) ::sylva::detail::check_failed(__FILE__, __LINE__, #cond); } while (0)
#define SYLVA_CHECK_OP(a, op, b)                                                      \
  do {                                                                                \
    const auto& sylva_a_ = (a);                                                       \
    const auto& sylva_b_ = (b);                                                       \
    if (!(sylva_a_ op sylva_b_))                                                      \
      ::sylva::detail::check_op_failed(__FILE__, __LINE__, #a " " #op " " #b, sylva_a_, sylva_b_); \
  } while (0)
#define SYLVA_CHECK_EQ(a, b) SYLVA_CHECK_OP(a, ==, b)
#define SYLVA_CHECK_NE(a, b) SYLVA_CHECK_OP(a, !=, b)
#define SYLVA_CHECK_LT(a, b) SYLVA_CHECK_OP(a, <, b)
#define SYLVA_CHECK_LE(a, b) SYLVA_CHECK_OP(a, <=, b)
#define SYLVA_CHECK_GE(a, b) SYLVA_CHECK_OP(a, >=, b)
