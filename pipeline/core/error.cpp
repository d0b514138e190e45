#include "pipeline/core/error.h"

namespace sylva {

std::string SourceLoc::str() const {
  std::string s = file;
  if (line > 0) {
    // (appended piecewise: GCC 12 warns falsely on `":" + std::to_string(n)`)
    s += ':';
    s += std::to_string(line);
    if (column > 0) {
      s += ':';
      s += std::to_string(column);
    }
  }
  return s;
}

std::string Diagnostic::str() const {
  std::string where = loc.str();
  return where.empty() ? message : where + ": " + message;
}

static std::string join(const std::vector<Diagnostic>& ds) {
  std::string s;
  for (size_t i = 0; i < ds.size(); ++i) {
    if (i) s += "\n";
    s += ds[i].str();
  }
  return s;
}

InputError::InputError(std::vector<Diagnostic> diagnostics)
    : Error(ExitCode::kInvalidInput, join(diagnostics)), diagnostics_(std::move(diagnostics)) {}

InputError::InputError(SourceLoc loc, const std::string& message)
    : InputError(std::vector<Diagnostic>{Diagnostic{std::move(loc), message}}) {}

void DiagnosticSink::error(SourceLoc loc, std::string message) {
  diagnostics_.push_back({std::move(loc), std::move(message)});
}

void DiagnosticSink::throw_if_any() const {
  if (!diagnostics_.empty()) throw InputError(diagnostics_);
}

namespace detail {
void check_failed(const char* file, int line, const std::string& what) {
  throw InternalError(std::string("internal check failed at ") + file + ":" +
                      std::to_string(line) + ": " + what + " (this is a bug: please report it)");
}
}  // namespace detail

}  // namespace sylva
