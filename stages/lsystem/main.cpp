// sylva-lsystem: expands an L-system grammar into a module string (see GRAMMAR.md).
#include <string>

#include "pipeline/core/cli.h"
#include "stages/lsystem/stage.h"

int main(int argc, char** argv) {
  sylva::cli::Common common;
  sylva::lsystem::StageOptions opt;
  sylva::lsystem::CatOptions cat;
  CLI::App app{"Expands an L-system grammar (a grammar file, or a species file's 'grammar:' "
               "block) for N iterations and writes the module string.\n"
               "Without -o the text form goes to standard output.",
               "sylva-lsystem"};
  app.fallthrough();
  sylva::cli::add_common(app, common, {.seed = true});
  app.add_option("grammar", opt.grammar, "grammar or species file (YAML)");
  app.add_option("-n,--iterations", opt.iterations, "derivation steps (required)");
  app.add_option("--format", opt.format,
                 "text|binary (default: binary with -o, text on standard output)")
      ->check(CLI::IsMember({"text", "binary"}));
  app.add_option("--max-modules", opt.max_modules,
                 "stop with exit code 4 when a string would exceed this many modules")
      ->capture_default_str();
  app.add_option("--max-iterations", opt.max_iterations,
                 "stop with exit code 4 when -n asks for more iterations than this")
      ->capture_default_str();
  app.add_option("--model", opt.model_id,
                 "model (variant) id: per-model and per-slot constants are drawn for it")
      ->capture_default_str();
  app.add_option("--grain", opt.grain, "modules per parallel chunk (speed only)")
      ->capture_default_str();
  app.add_flag("!--no-final", opt.final_rules, "do not apply the grammar's final_rules");

  CLI::App* cat_cmd = app.add_subcommand(
      "cat", "print a module file (binary or text) in the text form (or --format binary)");
  cat_cmd->add_option("file", cat.file, "module file")->required();
  cat_cmd->add_option("--format", cat.format, "text|binary")
      ->check(CLI::IsMember({"text", "binary"}))
      ->capture_default_str();

  return sylva::cli::run(app, argc, argv, common, [&] {
    if (*cat_cmd) {
      cat.out = common.out;
      sylva::lsystem::run_cat(cat);
      return;
    }
    opt.out = common.out;
    opt.sets = common.sets;
    opt.seed = common.seed;
    sylva::lsystem::run(opt);
  });
}
