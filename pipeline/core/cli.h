#pragma once
// The common command line of every stage executable. Include only from a main.cpp: CLI11
// is slow to compile, so each executable has exactly one translation unit that sees it.
//
//   int main(int argc, char** argv) {
//     sylva::cli::Common common;
//     CLI::App app{"Expands an L-system", "sylva-lsystem"};
//     sylva::cli::add_common(app, common, {.seed = true});
//     app.add_option(...);
//     return sylva::cli::run(app, argc, argv, common, [&] { ...; });
//   }
//
// run() parses, installs interrupt handling and one tbb::global_control, runs the body and
// maps errors to exit codes (DESIGN.md): InputError → 2, IoError → 3, LimitError → 4,
// anything else → 1. A command-line mistake is invalid input (2), not CLI11's 105/106.

#include <CLI/CLI.hpp>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <new>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/progress.h"
#include "pipeline/core/signals.h"
#include "pipeline/core/threads.h"
#include "sylva/version.h"

namespace sylva::cli {

struct Common {
  int threads = 0;             // 0 = all hardware threads
  uint64_t seed = 0;           // only when a stage is stochastic
  bool seed_given = false;
  std::string out;             // -o/--out
  std::vector<std::string> sets;  // --set key=value
  std::string log_level = "info";
  bool quiet = false;
};

struct CommonFlags {
  bool seed = false;  // the stage is stochastic
  bool out = true;
  bool sets = true;
};

inline void add_common(CLI::App& app, Common& c, CommonFlags flags = {}) {
  app.add_option("--threads,-j", c.threads, "worker threads (0 = all cores)")
      ->envname("SYLVA_THREADS")
      ->check(CLI::Range(0, 4096));
  if (flags.seed)
    app.add_option_function<uint64_t>(
        "--seed", [&c](const uint64_t& s) { c.seed = s, c.seed_given = true; },
        "random seed (overrides the file's seed)");
  if (flags.out) app.add_option("-o,--out", c.out, "output path");
  if (flags.sets)
    app.add_option("--set", c.sets, "override a parameter: --set key.path=value (repeatable)")
        ->take_all();
  app.add_option("--log-level", c.log_level, "error|warn|info|debug")
      ->check(CLI::IsMember({"error", "warn", "info", "debug"}));
  app.add_flag("-q,--quiet", c.quiet, "no progress output");
  app.set_version_flag("--version", std::string(kGenerator));
}

inline int run_body(CLI::App& app, int argc, char** argv, Common& common,
                    const std::function<void()>& body) {
  install_interrupt_handling();
  log::set_program(app.get_name());
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    log::error(e.what(), "\n  run '", app.get_name(), " --help' for the options");
    return static_cast<int>(ExitCode::kInvalidInput);
  }
  log::Level lvl;
  if (log::parse_level(common.log_level, lvl)) log::set_level(lvl);
  if (common.quiet) Progress::set_enabled(false);
  try {
    ThreadControl threads(common.threads);
    body();
    return 0;
  } catch (const InputError& e) {
    log::error(e.diagnostics().size() == 1 ? "" : "invalid input:\n", e.what());
    return static_cast<int>(ExitCode::kInvalidInput);
  } catch (const Error& e) {
    log::error(e.what());
    return static_cast<int>(e.code());
  } catch (const std::filesystem::filesystem_error& e) {
    log::error(e.what());  // an unwrapped file system call: an I/O failure with its path
    return static_cast<int>(ExitCode::kIo);
  } catch (const std::bad_alloc&) {
    log::error("out of memory; lower the input size or raise the limits (see --help)");
    return static_cast<int>(ExitCode::kLimit);
  } catch (const std::exception& e) {
    log::error("internal error: ", e.what(), " (this is a bug: please report it)");
    return static_cast<int>(ExitCode::kInternal);
  }
}

// Farm parts of a stage's output (sylva-terrain, sylva-quadtree): `--part K/N` writes part
// K of N into `--parts-dir`; `--merge N`, or the environment variable `env_name` = "DIR:N"
// (which the driver sets so that the merging node's command line stays the one-process
// one), builds the output from the N parts. InputError naming the option when malformed.
struct Parts {
  int part = -1, parts = 0;
  bool merge = false;
  std::filesystem::path dir;
};
inline void add_parts(CLI::App& app, std::string& part, int& merge, std::string& dir) {
  app.add_option("--part", part, "write only part K/N into --parts-dir (a farm task)");
  app.add_option("--merge", merge, "build the output from the N parts in --parts-dir");
  app.add_option("--parts-dir", dir, "folder of the parts (part-K-of-N/)");
}
inline Parts parse_parts(const std::string& part, int merge, const std::string& dir, const char* env_name) {
  Parts p;
  p.dir = dir;
  auto number = [](const std::string& s) -> std::optional<long long> {
    if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos || s.size() > 6) return std::nullopt;
    return std::stoll(s);
  };
  if (!part.empty()) {
    const auto slash = part.find('/');
    const auto k = slash == std::string::npos ? std::nullopt : number(part.substr(0, slash));
    const auto n = slash == std::string::npos ? std::nullopt : number(part.substr(slash + 1));
    if (!k || !n) throw InputError(SourceLoc{"--part " + part}, "expected K/N, e.g. --part 0/4");
    p.part = static_cast<int>(*k), p.parts = static_cast<int>(*n);
  } else if (merge > 0) {
    p.merge = true, p.parts = merge;
  } else if (const char* env = std::getenv(env_name); env && *env) {
    const std::string v = env;
    const auto colon = v.rfind(':');
    const auto n = colon == std::string::npos ? std::nullopt : number(v.substr(colon + 1));
    if (!n) throw InputError(SourceLoc{std::string(env_name) + "=" + v}, "expected DIR:N");
    p.merge = true, p.dir = v.substr(0, colon), p.parts = static_cast<int>(*n);
  }
  return p;
}

// Ends the process through exit_process(): an interrupt being handled wins over the code.
[[noreturn]] inline int run(CLI::App& app, int argc, char** argv, Common& common,
                            const std::function<void()>& body) {
  exit_process(run_body(app, argc, argv, common, body));
}

}  // namespace sylva::cli
