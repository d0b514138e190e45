#include "stages/lsystem/stage.h"

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/progress.h"
#include "pipeline/formats/module_string.h"
#include "stages/lsystem/expand.h"
#include "stages/lsystem/grammar.h"

namespace sylva::lsystem {

namespace {
void check_format(const std::string& f, const char* flag, DiagnosticSink& sink) {
  if (!f.empty() && f != "text" && f != "binary")
    sink.error(SourceLoc{flag, 0, 0}, "expected text or binary, found '" + f + "'");
}

void write_stdout(std::string_view bytes) {
  if (std::fwrite(bytes.data(), 1, bytes.size(), stdout) != bytes.size() || std::fflush(stdout) != 0)
    throw IoError(std::string("cannot write to standard output: ") + std::strerror(errno));
}

void write_output(const ModuleString& s, const std::string& out, ModuleFormat f) {
  if (!out.empty()) {
    write_module_file(out, s, f);
    return;
  }
  if (f == ModuleFormat::kBinary) {
    write_stdout(encode_module_binary(s));
  } else {
    std::string t = to_text(s);
    t += '\n';
    write_stdout(t);
  }
}
}  // namespace

void StageOptions::validate() const {
  DiagnosticSink sink;
  if (grammar.empty()) sink.error({}, "no grammar file given (sylva-lsystem GRAMMAR.yaml -n N)");
  if (iterations < 0) sink.error(SourceLoc{"-n/--iterations", 0, 0}, "give the number of iterations (>= 0)");
  if (max_modules < 1) sink.error(SourceLoc{"--max-modules", 0, 0}, "expected a value >= 1");
  if (max_iterations < 0 || max_iterations > kMaxMaxIterations)
    sink.error(SourceLoc{"--max-iterations", 0, 0},
               "expected a value in [0, " + std::to_string(kMaxMaxIterations) + "]");
  if (grain < 1) sink.error(SourceLoc{"--grain", 0, 0}, "expected a value >= 1");
  check_format(format, "--format", sink);
  sink.throw_if_any();
}

void run(const StageOptions& o) {
  o.validate();
  // A limit, not invalid input: the same -n succeeds with a higher --max-iterations. Checked
  // before the grammar is read, so a mistyped -n fails at once.
  check_iteration_limit(o.iterations, o.max_iterations);
  Grammar g = load_grammar(o.grammar, o.sets);
  ExpandOptions eo;
  eo.iterations = o.iterations;
  eo.max_iterations = o.max_iterations;
  eo.seed = o.seed;
  eo.model_id = o.model_id;
  eo.max_modules = o.max_modules;
  eo.grain = static_cast<size_t>(o.grain);
  eo.apply_final = o.final_rules;
  Progress progress("lsystem", static_cast<uint64_t>(o.iterations) + (g.final_rules.empty() ? 0 : 1));
  eo.on_iteration = [&](int, size_t, size_t) { progress.advance(); };
  ModuleString s = expand(g, eo);
  progress.finish();
  log::info(o.grammar, ": ", o.iterations, " iteration(s), ", s.size(), " modules, ",
            s.param_count(), " parameters");
  std::string f = o.format.empty() ? (o.out.empty() ? "text" : "binary") : o.format;
  write_output(s, o.out, f == "binary" ? ModuleFormat::kBinary : ModuleFormat::kText);
}

void CatOptions::validate() const {
  DiagnosticSink sink;
  if (file.empty()) sink.error({}, "no module file given (sylva-lsystem cat FILE)");
  check_format(format, "--format", sink);
  sink.throw_if_any();
}

void run_cat(const CatOptions& o) {
  o.validate();
  ModuleString s = read_module_file(o.file);
  write_output(s, o.out, o.format == "binary" ? ModuleFormat::kBinary : ModuleFormat::kText);
}

}  // namespace sylva::lsystem
