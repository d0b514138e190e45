#pragma once
// Render farm submission (`sylva farm submit|status|resume`), Slurm first.
//
// The dataset folder is the only coordination between the submitting machine and the
// tasks: `submit` copies the stage executables into `<dataset>/farm/bin/`, writes the job
// scripts and the chunk table into `<dataset>/farm/`, submits one generation job (every
// stage but rendering) and then the frames as a job array that depends on it
// (`--dependency=afterok`). Each array task renders one chunk of frames through the driver
// (`sylva run recipe.lock.yaml --only render --frames A-B`), so finished frames are skipped
// by their fingerprints and a half-written frame never exists: a failed or pre-empted task
// costs only its own unfinished frames, and `resume` resubmits only chunks with missing
// frames. Job scripts use paths relative to the dataset folder only.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "pipeline/core/frames.h"

namespace sylva::farm {

struct SubmitOptions {
  std::filesystem::path dataset;   // the dataset folder (holds recipe.lock.yaml)
  std::filesystem::path bin_dir;   // where sylva and the stage executables are
  std::string recipe_name;         // job names: sylva-<name>-gen / -render
  std::string shot = "main";       // render/<shot>/
  std::vector<int> frames;         // all frames of the shot
  int chunk = 10;                  // frames per array task
  std::string partition;           // empty = the cluster default
  std::string time_limit;          // e.g. "01:00:00"; empty = partition default
  int cpus_per_task = 2;
  bool dry_run = false;
  bool generate = true;            // submit the generation job (false: frames only)
  // Submit the dataset writers' job (`sylva run --only dataset`) after the whole array:
  // the recipe asks for dataset.formats and sylva-dataset is built.
  bool writers = false;
  // > 1: the generation in parts (farm/generate.sbatch builds everything before the scene,
  // the array farm/scene.sbatch writes scene part K in task K, farm/assemble.sbatch merges
  // them and runs the export), so several nodes generate at once.
  int scene_parts = 1;
  // > 1 (with scene_parts): the terrain's tiles first, as the array farm/terrain.sbatch.
  int terrain_parts = 1;
};

struct Submission {
  std::string generate_job;            // job id ("" when not submitted)
  std::string terrain_job;             // terrain parts' array job id (terrain_parts > 1)
  std::string scene_job;               // scene parts' array job id (scene_parts > 1)
  std::string assemble_job;            // the merge + export job (scene_parts > 1)
  std::string render_job;              // array job id
  std::string writers_job;             // dataset writers' job id ("" when not submitted)
  std::vector<std::string> commands;   // the sbatch command lines (printed by --dry-run)
  std::vector<FrameChunk> chunks;
};

// Runs a command line and returns its stdout; throws IoError when it exits non-zero.
using CommandRunner = std::function<std::string(const std::vector<std::string>& argv)>;
CommandRunner system_runner();

// Writes farm/bin/, farm/chunks.txt, farm/generate.sbatch, farm/render.sbatch,
// farm/dataset.sbatch (with `writers`) and farm/jobs.json, then (unless dry_run) submits.
// The writers' job depends on the whole array (afterok), so the COLMAP model, COCO file
// and transforms list every frame of the shot however it was chunked. Throws
// InputError/IoError.
Submission submit(const SubmitOptions& options, const CommandRunner& run);

struct FrameStatus {
  std::vector<int> done, missing, failed;  // failed ⊆ frames of chunks whose task ended badly
};

// Scans render/<shot>/ for finished frames (a frame is done when its file exists and its
// fingerprint sidecar matches, as decided by `is_done`), and asks the scheduler which
// tasks of the recorded array ended without finishing their frames.
FrameStatus status(const std::filesystem::path& dataset,
                   const std::function<bool(int frame)>& is_done, const CommandRunner& run);

// Resubmits, as one new array, only the chunks that have missing frames, and the writers'
// job after it when the submission had one. When the generation ended without the scene
// (a generation task failed or was cancelled: no quadtree/scene.sylvascene and no
// generation job queued), the generation is submitted again first — with scene parts, only
// the parts whose record is missing — and the frames wait for it. Returns the submission
// (render_job empty when nothing was missing).
Submission resume(const std::filesystem::path& dataset,
                  const std::function<bool(int frame)>& is_done, const CommandRunner& run,
                  bool dry_run);

// Submits the generation jobs (see SubmitOptions::scene_parts), with array tasks for the
// listed terrain and scene parts only; returns the job the frames wait for. Used by submit
// and resume.
std::string submit_generation(const SubmitOptions& o, const CommandRunner& run, const std::vector<int>& terrain_parts,
                              const std::vector<int>& scene_parts, Submission& sub);

// The job scripts (exposed for tests: `bash -n` must accept them). The render array's task
// list is given on the sbatch command line (`--array=0-4` on submit, `--array=1,3` on
// resume), so one script serves both.
std::string generate_script(const SubmitOptions& o);
std::string render_script(const SubmitOptions& o);
std::string writers_script(const SubmitOptions& o);
std::string scene_script(const SubmitOptions& o);
std::string terrain_script(const SubmitOptions& o);
std::string assemble_script(const SubmitOptions& o);

// The driver arguments a generation job and a render task run (after `sylva run
// recipe.lock.yaml -o .`).
inline const char* const kGenerateArgs[] = {"--skip", "render"};
// With scene parts: everything before the scene; then the scene and the export.
inline const char* const kGeneratePartsArgs[] = {"--skip", "quadtree"};  // + --terrain-parts N
inline const char* const kAssembleArgs[] = {"--skip", "render"};
inline const char* const kRenderArgs[] = {"--only", "render"};
inline const char* const kWritersArgs[] = {"--only", "dataset"};

}  // namespace sylva::farm
