// `sylva view` and `sylva farm submit|status|resume` (pipeline/farm does the work).
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/frames.h"
#include "pipeline/core/log.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/dataset/validate.h"
#include "pipeline/driver/pipeline.h"
#include "pipeline/farm/farm.h"
#include "pipeline/recipe/estimates.h"
#include "pipeline/scene/paged.h"

namespace sylva::driver {

int cmd_view(const fs::path& bin_dir, const fs::path& dataset, int port) {
  fs::path exe = bin_dir / "sylva-export";
  if (::access(exe.c_str(), X_OK) != 0)
    throw IoError("'" + exe.string() + "' is not built: 'sylva view' runs 'sylva-export view'");
  std::vector<std::string> args = {exe.string(), "view", dataset.string()};
  if (port > 0) args.insert(args.end(), {"--port", std::to_string(port)});
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::fflush(nullptr);
  execv(argv[0], argv.data());
  throw IoError("cannot execute '" + exe.string() + "': " + std::strerror(errno));
}

namespace {

struct FarmDataset {
  LoadedRecipe recipe;
  fs::path dataset;
  fs::path shot_dir;
  std::vector<int> frames;
};

// Loads the recipe; with `write`, creates the dataset and writes recipe.lock.yaml (as
// `sylva run` does).
FarmDataset open_dataset(const DriverOptions& o, bool write) {
  FarmDataset d{load_recipe(o.recipe, o.sets), {}, {}, {}};
  d.dataset = dataset_dir(d.recipe, o.out);
  d.frames = parse_frames(d.recipe.recipe.render.frames, "render.frames");
  d.shot_dir = d.dataset / dataset::shot_dir(d.recipe.recipe.render.shot);
  if (write) {
    // A submission runs every stage: everything checkable is checked before a job is queued.
    dataset::validate_recipe(d.recipe);
    fs::create_directories(d.dataset);
    write_dataset_inputs(d.recipe, d.dataset);
  }
  return d;
}

// A frame is done when its EXR exists: the renderer writes it atomically (temporary +
// rename), so existence means complete.
std::function<bool(int)> done_in(const fs::path& shot_dir) {
  return [shot_dir](int f) {
    std::error_code ec;
    return fs::is_regular_file(shot_dir / dataset::frame_exr_name(f), ec);
  };
}

// Exit code 3 when the scheduler's tools fail or are missing.
template <class F> int with_scheduler(F&& f) {
  try {
    return f();
  } catch (const IoError& e) {
    std::string what = e.what();
    if (what.find("sbatch") != std::string::npos || what.find("squeue") != std::string::npos ||
        what.find("sacct") != std::string::npos) {
      log::error(what);
      return 3;
    }
    throw;
  }
}

void print_commands(const farm::Submission& s) {
  for (const auto& c : s.commands) std::printf("  %s\n", c.c_str());
}

}  // namespace

namespace {

// Generation parts (the terrain's tiles and the scene's page rows) for a submission: as
// asked, or one per 25 M ground-cover instances (at most 64 and the scene's page rows) when
// the cover is regenerated on demand, which scene parts need.
constexpr double kCoverPerScenePart = 25e6;
int scene_parts_for(const Recipe& r, int asked, bool twigs) {
  const int rows = 1 << scene::page_level_for(r.terrain.width, r.terrain.depth, r.quadtree.page_width);
  const bool on_demand = !r.terrain.ground_cover.store_instances;
  if (asked == 1) return 1;
  if (asked > 1) {
    if (!on_demand)
      throw InputError(SourceLoc{"--parts " + std::to_string(asked)},
                       "scene parts need the ground cover regenerated on demand: set "
                       "terrain.ground_cover.store_instances: false (or --parts 1)");
    if (asked > rows)
      throw InputError(SourceLoc{"--parts " + std::to_string(asked)},
                       "the scene has " + std::to_string(rows) + " page rows (quadtree.page_width " +
                           format_double(r.quadtree.page_width) + " m): at most that many parts");
    return asked;
  }
  if (!on_demand) return 1;
  const double cover = static_cast<double>(total_instances(estimate_ground_cover(r.terrain, twigs)));
  return std::clamp(static_cast<int>(std::ceil(cover / kCoverPerScenePart)), 1, std::min(rows, 64));
}

}  // namespace

int cmd_farm_submit(const DriverOptions& o, const FarmOptions& f) {
  if (f.scheduler != "slurm")
    throw InputError(SourceLoc{"--scheduler " + f.scheduler}, "unknown scheduler (supported: slurm)");
  FarmDataset d = open_dataset(o, true);
  farm::SubmitOptions so;
  so.dataset = d.dataset;
  so.bin_dir = o.bin_dir;
  so.recipe_name = d.recipe.recipe.name;
  so.shot = d.recipe.recipe.render.shot;
  so.frames = d.frames;
  so.chunk = f.chunk;
  so.partition = f.partition;
  so.time_limit = f.time;
  so.cpus_per_task = f.cpus_per_task;
  so.dry_run = f.dry_run;
  so.scene_parts = scene_parts_for(d.recipe.recipe, f.scene_parts, !d.recipe.recipe.twig_species.empty());
  so.terrain_parts = so.scene_parts;  // the tiles in as many parts (there are more tiles than page rows)
  so.writers = !d.recipe.recipe.dataset.formats.empty() &&
               std::find(o.skip.begin(), o.skip.end(), "dataset") == o.skip.end() &&
               ::access((o.bin_dir / "sylva-dataset").c_str(), X_OK) == 0;
  return with_scheduler([&] {
    farm::Submission s = farm::submit(so, farm::system_runner());
    std::printf("dataset %s: shot '%s', %zu frames in %zu chunks of up to %d\n", d.dataset.c_str(),
                so.shot.c_str(), so.frames.size(), s.chunks.size(), so.chunk);
    if (f.dry_run) {
      std::printf("dry run: would submit\n");
      print_commands(s);
    } else {
      if (!s.terrain_job.empty())
        std::printf("terrain parts array job %s (%d parts)\n", s.terrain_job.c_str(), so.terrain_parts);
      std::printf("generate job %s\n", s.generate_job.c_str());
      if (!s.scene_job.empty())
        std::printf("scene parts array job %s (%d parts)\nassemble job %s\n", s.scene_job.c_str(),
                    so.scene_parts, s.assemble_job.c_str());
      std::printf("render array job %s\n", s.render_job.c_str());
      if (!s.writers_job.empty()) std::printf("dataset writers job %s\n", s.writers_job.c_str());
    }
    return 0;
  });
}

int cmd_farm_status(const DriverOptions& o) {
  FarmDataset d = open_dataset(o, false);
  return with_scheduler([&] {
    farm::FrameStatus st = farm::status(d.dataset, done_in(d.shot_dir), farm::system_runner());
    std::printf("dataset %s, shot '%s'\n", d.dataset.c_str(), d.recipe.recipe.render.shot.c_str());
    auto line = [](const char* what, const std::vector<int>& v) {
      std::printf("  %-8s %4zu  %s\n", what, v.size(), v.empty() ? "" : format_frames(v).c_str());
    };
    line("done", st.done);
    line("missing", st.missing);
    line("failed", st.failed);
    if (!st.failed.empty()) std::printf("run 'sylva farm resume' to render the failed frames again\n");
    return 0;
  });
}

int cmd_farm_resume(const DriverOptions& o, bool dry_run) {
  FarmDataset d = open_dataset(o, false);
  return with_scheduler([&] {
    farm::Submission s = farm::resume(d.dataset, done_in(d.shot_dir), farm::system_runner(), dry_run);
    if (s.chunks.empty()) {
      std::printf("nothing to resume: every frame is done or still queued\n");
      return 0;
    }
    std::vector<int> frames;
    for (const auto& c : s.chunks) frames.insert(frames.end(), c.frames.begin(), c.frames.end());
    std::printf("%zu chunk(s) with missing frames (%s)\n", s.chunks.size(), format_frames(frames).c_str());
    if (dry_run) {
      std::printf("dry run: would submit\n");
      print_commands(s);
    } else {
      if (!s.terrain_job.empty()) std::printf("terrain parts array job %s\n", s.terrain_job.c_str());
      if (!s.generate_job.empty()) std::printf("generation again: generate job %s\n", s.generate_job.c_str());
      if (!s.scene_job.empty()) std::printf("scene parts array job %s\n", s.scene_job.c_str());
      if (!s.assemble_job.empty()) std::printf("assemble job %s\n", s.assemble_job.c_str());
      std::printf("render array job %s\n", s.render_job.c_str());
      if (!s.writers_job.empty()) std::printf("dataset writers job %s\n", s.writers_job.c_str());
    }
    return 0;
  });
}

}  // namespace sylva::driver
