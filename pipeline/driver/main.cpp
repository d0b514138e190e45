// sylva: the pipeline driver. Thin main over pipeline/driver/pipeline.h.
#include <unistd.h>

#include <climits>
#include <iostream>

#include <CLI/CLI.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/signals.h"
#include "pipeline/driver/pipeline.h"
#include "sylva/version.h"

namespace fs = std::filesystem;
using namespace sylva;

static fs::path executable_dir(const char* argv0) {
  char buf[PATH_MAX];
  ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n > 0) {
    buf[n] = '\0';
    return fs::path(buf).parent_path();
  }
  return fs::absolute(argv0).parent_path();
}

namespace {

int main_body(int argc, char** argv) {
  log::set_program("sylva");
  driver::DriverOptions o;
  o.bin_dir = executable_dir(argv[0]);
  if (const char* b = std::getenv("SYLVA_BIN_DIR")) o.bin_dir = b;

  CLI::App app{"Sylva: runs a recipe's stages as a graph and reruns only what is stale", "sylva"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(kGenerator));
  std::string progress = "auto";
  auto add_recipe = [&](CLI::App* c, bool required) {
    auto* opt = c->add_option("recipe", o.recipe, "recipe YAML file");
    if (required) opt->required();
    c->add_option("-o,--out", o.out, "dataset folder (default: out/<recipe name>)");
    c->add_option("--set", o.sets, "override a parameter: --set key.path=value (repeatable)")
        ->take_all();
  };
  CLI::App* run = app.add_subcommand("run", "build the dataset (only what is stale)");
  add_recipe(run, true);
  run->add_option("--threads", o.threads, "cores to use in total (default: all)")
      ->check(CLI::Range(0, 4096));
  run->add_option("--jobs", o.jobs, "stage processes at once (default: --threads); each gets "
                                    "max(1, threads/jobs) threads")
      ->check(CLI::Range(0, 4096));
  run->add_option("--only", o.only, "run only the nodes of this stage (repeatable)");
  run->add_option("--from", o.from, "rerun this stage and everything downstream");
  run->add_option("--skip", o.skip, "leave out this stage and what depends on it (repeatable)");
  run->add_option("--frames", o.frames, "render only these frames of the shot: A-B[:STEP][,..]");
  run->add_option("--render-chunk", o.render_chunk, "frames per render node (default 10)")
      ->check(CLI::Range(1, 1000000));
  run->add_option("--scene-parts", o.scene_parts,
                  "build the scene in N page-row parts, then merge them (farm generation; the "
                  "files are those of one process)")
      ->check(CLI::Range(0, 4096));
  run->add_option("--scene-part", o.scene_part, "with --scene-parts: run only part K's node (a farm task)")
      ->check(CLI::Range(0, 4095));
  run->add_option("--terrain-parts", o.terrain_parts,
                  "build the terrain's tiles in N parts, then take them from there (farm generation)")
      ->check(CLI::Range(0, 4096));
  run->add_option("--terrain-part", o.terrain_part, "with --terrain-parts: run only part K's node (a farm task)")
      ->check(CLI::Range(0, 4095));
  run->add_option("--progress", progress, "auto|bar|plain")->check(CLI::IsMember({"auto", "bar", "plain"}));
  run->add_flag("-q,--quiet", o.quiet, "no progress or summary (failures are still shown)");
  CLI::App* status = app.add_subcommand("status", "list the stale nodes and why");
  add_recipe(status, true);
  status->add_option("--from", o.from, "as 'run --from': treat this stage as stale");
  status->add_option("--skip", o.skip, "as 'run --skip'");
  status->add_option("--frames", o.frames, "as 'run --frames'");
  status->add_option("--render-chunk", o.render_chunk, "as 'run --render-chunk'")
      ->check(CLI::Range(1, 1000000));
  status->add_option("--scene-parts", o.scene_parts, "as 'run --scene-parts'")->check(CLI::Range(0, 4096));
  fs::path view_dataset;
  int view_port = 0;
  CLI::App* view = app.add_subcommand("view", "serve DATASET/export/forest.glb (sylva-export view)");
  view->add_option("DATASET", view_dataset, "dataset folder")->required();
  view->add_option("--port", view_port, "HTTP port")->check(CLI::Range(1, 65535));
  driver::FarmOptions fo;
  CLI::App* farm = app.add_subcommand("farm", "render on a cluster (Slurm job arrays)");
  farm->require_subcommand(1);
  CLI::App* fsubmit = farm->add_subcommand("submit", "generate the dataset and render its shot as jobs");
  add_recipe(fsubmit, true);
  fsubmit->add_option("--scheduler", fo.scheduler, "scheduler (slurm)")->required();
  fsubmit->add_option("--chunk", fo.chunk, "frames per array task (default 10)")
      ->check(CLI::Range(1, 1000000));
  fsubmit->add_option("--partition", fo.partition, "Slurm partition");
  fsubmit->add_option("--time", fo.time, "time limit per job, e.g. 01:00:00");
  fsubmit->add_option("--cpus-per-task", fo.cpus_per_task, "CPUs per job (default 2)")
      ->check(CLI::Range(1, 4096));
  fsubmit->add_flag("--dry-run", fo.dry_run, "write the job scripts, print the sbatch commands");
  fsubmit->add_option("--parts", fo.scene_parts,
                      "generation in N parts: array tasks that build the terrain's tiles and then the "
                      "scene's pages at once (0 = one per 25 M ground-cover instances, at most 64; "
                      "1 = the whole generation in one job)")
      ->check(CLI::Range(0, 4096));
  CLI::App* fstatus = farm->add_subcommand("status", "frames done / missing / failed");
  add_recipe(fstatus, true);
  CLI::App* fresume = farm->add_subcommand("resume", "resubmit the chunks with missing frames");
  add_recipe(fresume, true);
  bool resume_dry = false;
  fresume->add_flag("--dry-run", resume_dry, "print the sbatch command only");
  CLI::App* clean = app.add_subcommand("clean", "remove the recipe's dataset folder");
  add_recipe(clean, true);
  CLI::App* validate = app.add_subcommand("validate", "check the recipe; write nothing");
  add_recipe(validate, true);
  CLI::App* stages = app.add_subcommand("stages", "list the stages (and a recipe's graph)");
  add_recipe(stages, false);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    log::error(e.what(), "\n  run 'sylva --help' for the commands");
    return static_cast<int>(ExitCode::kInvalidInput);
  }
  o.tty = progress == "bar" ? 1 : progress == "plain" ? 0 : -1;
  try {
    if (*run) return driver::cmd_run(o);
    if (*status) return driver::cmd_status(o);
    if (*clean) return driver::cmd_clean(o);
    if (*validate) return driver::cmd_validate(o);
    if (*stages) return driver::cmd_stages(o);
    if (*view) return driver::cmd_view(o.bin_dir, view_dataset, view_port);
    if (*fsubmit) return driver::cmd_farm_submit(o, fo);
    if (*fstatus) return driver::cmd_farm_status(o);
    if (*fresume) return driver::cmd_farm_resume(o, resume_dry);
    return 1;
  } catch (const InputError& e) {
    log::error(e.diagnostics().size() == 1 ? "" : "invalid input:\n", e.what());
    return static_cast<int>(ExitCode::kInvalidInput);
  } catch (const Error& e) {
    log::error(e.what());
    return static_cast<int>(e.code());
  } catch (const std::filesystem::filesystem_error& e) {
    // A file or folder the library did not wrap: still an I/O failure, with its path.
    log::error(e.what());
    return static_cast<int>(ExitCode::kIo);
  } catch (const std::bad_alloc&) {
    log::error("out of memory; lower the input size or raise the limits (see --help)");
    return static_cast<int>(ExitCode::kLimit);
  } catch (const std::exception& e) {
    log::error("internal error: ", e.what(), " (this is a bug: please report it)");
    return static_cast<int>(ExitCode::kInternal);
  }
}

}  // namespace

int main(int argc, char** argv) {
  install_interrupt_handling();
  driver::install_driver_interrupt_handler();
  // exit_process: an interrupt being handled decides the exit code (130/143), never a
  // summary the main thread reached while the children were being stopped.
  exit_process(main_body(argc, argv));
}
