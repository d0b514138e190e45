#include "pipeline/farm/farm.h"

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/text.h"
#include "pipeline/dataset/layout.h"

namespace sylva::farm {

namespace fs = std::filesystem;

namespace {

// Single-quotes a word for bash.
std::string sh_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'') q += "'\\''";
    else q += c;
  }
  return q + "'";
}

std::string command_line(const std::vector<std::string>& argv) {
  std::vector<std::string> q;
  for (const auto& a : argv) {
    bool plain = !a.empty() && a.find_first_not_of(
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_./=:,@%+") == std::string::npos;
    q.push_back(plain ? a : sh_quote(a));
  }
  return join(q, " ");
}

std::string header(const SubmitOptions& o, const std::string& job, const std::string& log) {
  std::string s = "#!/usr/bin/env bash\n";
  s += "#SBATCH --job-name=" + job + "\n";
  s += "#SBATCH --cpus-per-task=" + std::to_string(o.cpus_per_task) + "\n";
  if (!o.partition.empty()) s += "#SBATCH --partition=" + o.partition + "\n";
  if (!o.time_limit.empty()) s += "#SBATCH --time=" + o.time_limit + "\n";
  s += "#SBATCH --output=" + log + "\n";
  return s;
}

// Everything below runs in the dataset folder: sbatch is called with --chdir=<dataset>, so
// a job starts there (SLURM_SUBMIT_DIR is where sbatch ran, not --chdir); run by hand, a
// script falls back to its own location. No submitting-machine path is needed.
std::string prologue() {
  return std::string("set -euo pipefail\n") + "[ -f " + dataset::kLockFile +
         " ] || cd \"$(dirname \"$0\")/..\"\n"
         "threads=${SLURM_CPUS_PER_TASK:-1}\n"
         "export LP_NUM_THREADS=$threads   # llvmpipe rasteriser threads\n";
}

// "exec farm/bin/sylva run recipe.lock.yaml -o . --threads "$threads"": every task's
// driver, from the copied executables, on the pinned recipe of the dataset.
std::string driver_line() {
  return "exec " + dataset::farm_bin_dir() + "/sylva run " + dataset::kLockFile +
         " -o . --threads \"$threads\"";
}

std::string job_id(const std::string& parsable) {
  std::string id = trim(parsable);
  auto semi = id.find(';');  // "123;cluster"
  if (semi != std::string::npos) id = id.substr(0, semi);
  if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
    throw IoError("sbatch did not print a job id (got '" + trim(parsable) + "')");
  return id;
}

void copy_executables(const fs::path& bin_dir, const fs::path& dest) {
  std::error_code ec;
  fs::create_directories(dest, ec);
  if (ec) throw IoError("cannot create '" + dest.string() + "': " + ec.message());
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(bin_dir)) {
    std::string name = e.path().filename().string();
    if (!e.is_regular_file() || !(name == "sylva" || name.starts_with("sylva-"))) continue;
    if (name.find(".tmp-") != std::string::npos) continue;
    AtomicPath tmp(dest / name);
    fs::copy_file(e.path(), tmp.temp(), fs::copy_options::overwrite_existing, ec);
    if (ec) throw IoError("cannot copy '" + e.path().string() + "': " + ec.message());
    fs::permissions(tmp.temp(), fs::perms::owner_all | fs::perms::group_read |
                                    fs::perms::group_exec | fs::perms::others_read |
                                    fs::perms::others_exec, ec);
    tmp.commit();
    ++n;
  }
  if (n == 0 || !fs::exists(dest / "sylva"))
    throw IoError("no 'sylva' executable in '" + bin_dir.string() + "' to copy for the farm");
}

std::string array_spec(const std::vector<FrameChunk>& chunks) {
  std::vector<int> idx;
  for (const auto& c : chunks) idx.push_back(c.index);
  return format_frames(idx);  // "0-4" or "1,3": the same compact list syntax
}

nlohmann::json read_jobs(const fs::path& dataset) {
  fs::path p = dataset / dataset::farm_jobs_path();
  if (!fs::exists(p))
    throw InputError(SourceLoc{p.string(), 0, 0},
                     "no farm submission in this dataset; run 'sylva farm submit' first");
  try {
    return nlohmann::json::parse(read_file(p));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(SourceLoc{p.string(), 0, 0}, std::string("unreadable: ") + e.what());
  }
}

std::vector<FrameChunk> read_chunks(const nlohmann::json& jobs) {
  std::vector<FrameChunk> chunks;
  for (const auto& c : jobs.at("chunks")) {
    FrameChunk fc;
    fc.index = c.at("index").get<int>();
    fc.frames = parse_frames(c.at("frames").get<std::string>(), dataset::farm_jobs_path());
    chunks.push_back(std::move(fc));
  }
  return chunks;
}

// Array task ids (e.g. "123_4", "123_[5-7]") still queued or running.
std::set<int> active_tasks(const nlohmann::json& jobs, const CommandRunner& run) {
  std::set<int> active;
  for (const auto& sub : jobs.at("render_jobs")) {
    std::string id = sub.at("job").get<std::string>();
    std::string out;
    try {
      out = run({"squeue", "-h", "-r", "-j", id, "-o", "%i %T"});
    } catch (const IoError&) {
      continue;  // an ended job is unknown to squeue (accounting is often off)
    }
    for (const auto& line : split(out, '\n')) {
      auto t = trim(line);
      auto us = t.find('_');
      auto sp = t.find(' ');
      if (us == std::string::npos || sp == std::string::npos || sp < us) continue;
      if (auto v = parse_int(t.substr(us + 1, sp - us - 1))) active.insert(static_cast<int>(*v));
    }
  }
  return active;
}

// True while any of the recorded generation jobs is queued or running.
bool generation_active(const nlohmann::json& jobs, const CommandRunner& run) {
  std::vector<std::string> ids;
  if (!jobs.value("generate_job", "").empty()) ids.push_back(jobs["generate_job"].get<std::string>());
  for (const char* list : {"terrain_jobs", "scene_jobs"})
    if (jobs.contains(list))
      for (const auto& j : jobs[list]) ids.push_back(j.get<std::string>());
  if (!jobs.value("assemble_job", "").empty()) ids.push_back(jobs["assemble_job"].get<std::string>());
  for (const auto& id : ids) {
    try {
      if (!trim(run({"squeue", "-h", "-j", id, "-o", "%T"})).empty()) return true;
    } catch (const IoError&) {
    }
  }
  return false;
}

}  // namespace

// The generation jobs (generate; with scene parts also the parts' array for `parts` and the
// assembly), each after the one before (afterok). Returns the id the frames wait for
// ("$GENERATE_JOB" / "$ASSEMBLE_JOB" on a dry run).
std::string submit_generation(const SubmitOptions& o, const CommandRunner& run, const std::vector<int>& terrain,
                              const std::vector<int>& parts, Submission& sub) {
  const std::string chdir = "--chdir=" + o.dataset.string();
  std::vector<std::string> gen = {"sbatch", "--parsable", chdir};
  if (o.scene_parts > 1 && !terrain.empty()) {
    std::vector<std::string> te = {"sbatch", "--parsable", chdir, "--array=" + format_frames(terrain),
                                   dataset::farm_terrain_script()};
    sub.commands.push_back(command_line(te));
    if (!o.dry_run) sub.terrain_job = job_id(run(te));
    gen.insert(gen.end(), {"--kill-on-invalid-dep=yes",
                           "--dependency=afterok:" + (o.dry_run ? std::string("$TERRAIN_JOB") : sub.terrain_job)});
  }
  gen.push_back(dataset::farm_generate_script());
  sub.commands.push_back(command_line(gen));
  if (!o.dry_run) sub.generate_job = job_id(run(gen));
  if (o.scene_parts <= 1) return o.dry_run ? std::string("$GENERATE_JOB") : sub.generate_job;
  std::string after = o.dry_run ? std::string("$GENERATE_JOB") : sub.generate_job;
  if (!parts.empty()) {
    std::vector<std::string> sc = {"sbatch", "--parsable", chdir, "--array=" + format_frames(parts),
                                   "--kill-on-invalid-dep=yes", "--dependency=afterok:" + after,
                                   dataset::farm_scene_script()};
    sub.commands.push_back(command_line(sc));
    if (!o.dry_run) sub.scene_job = job_id(run(sc));
    after = o.dry_run ? std::string("$SCENE_JOB") : sub.scene_job;
  }
  std::vector<std::string> as = {"sbatch", "--parsable", chdir, "--kill-on-invalid-dep=yes",
                                 "--dependency=afterok:" + after, dataset::farm_assemble_script()};
  sub.commands.push_back(command_line(as));
  if (!o.dry_run) sub.assemble_job = job_id(run(as));
  return o.dry_run ? std::string("$ASSEMBLE_JOB") : sub.assemble_job;
}

CommandRunner system_runner() {
  return [](const std::vector<std::string>& argv) {
    std::string cmd = command_line(argv) + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) throw IoError("cannot run '" + argv.at(0) + "'");
    std::string out;
    std::array<char, 4096> buf;
    size_t n;
    while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
    int rc = pclose(p);
    if (rc != 0)
      throw IoError("'" + command_line(argv) + "' failed (exit " +
                    std::to_string(WIFEXITED(rc) ? WEXITSTATUS(rc) : rc) + "): " + trim(out));
    return out;
  };
}

std::string generate_script(const SubmitOptions& o) {
  std::string s = header(o, "sylva-" + o.recipe_name + "-gen", dataset::farm_logs_dir() + "/generate-%j.log");
  if (o.scene_parts > 1) {
    s += "# Generated by 'sylva farm submit': every stage before the scene (" + dataset::farm_scene_script() +
         " and " + dataset::farm_assemble_script() + " follow).\n";
    s += prologue();
    s += driver_line();
    if (o.terrain_parts > 1) s += " --terrain-parts " + std::to_string(o.terrain_parts);
    for (const char* a : kGeneratePartsArgs) s += std::string(" ") + a;
  } else {
    s += "# Generated by 'sylva farm submit': every stage of the dataset except rendering.\n";
    s += prologue();
    s += driver_line();
    for (const char* a : kGenerateArgs) s += std::string(" ") + a;
  }
  s += "\n";
  return s;
}

namespace {
// An array script whose task K runs part K of N of one stage (`--only STAGE --FLAG-parts N
// --FLAG-part K`).
std::string part_array_script(const SubmitOptions& o, int parts, const std::string& what, const std::string& job,
                              const std::string& stage, const std::string& flag, const std::string& dir) {
  const std::string n = std::to_string(parts);
  std::string s = header(o, "sylva-" + o.recipe_name + "-" + job, dataset::farm_logs_dir() + "/" + job + "-%A_%a.log");
  s += "# Generated by 'sylva farm submit': array task K writes " + what + " of part K of " + n + " into " + dir + "/.\n";
  s += prologue();
  s += "task=${SLURM_ARRAY_TASK_ID:?this script runs as a Slurm array task}\n";
  s += driver_line() + " --only " + stage + " --" + flag + "-parts " + n + " --" + flag + "-part \"$task\"\n";
  return s;
}
}  // namespace

std::string scene_script(const SubmitOptions& o) {
  return part_array_script(o, o.scene_parts, "the scene's pages (its page rows)", "scene", "quadtree", "scene",
                           dataset::farm_scene_parts_dir());
}

std::string terrain_script(const SubmitOptions& o) {
  return part_array_script(o, o.terrain_parts, "the terrain's tiles", "terrain", "terrain", "terrain",
                           dataset::farm_terrain_parts_dir());
}

std::string assemble_script(const SubmitOptions& o) {
  std::string s = header(o, "sylva-" + o.recipe_name + "-assemble", dataset::farm_logs_dir() + "/assemble-%j.log");
  s += "# Generated by 'sylva farm submit': the scene merged from its parts, and the export.\n";
  s += prologue();
  s += driver_line() + " --scene-parts " + std::to_string(o.scene_parts);
  for (const char* a : kAssembleArgs) s += std::string(" ") + a;
  s += "\n";
  return s;
}

std::string render_script(const SubmitOptions& o) {
  const std::string chunks = dataset::farm_chunks_path();
  std::string s = header(o, "sylva-" + o.recipe_name + "-render", dataset::farm_logs_dir() + "/render-%A_%a.log");
  s += "# Generated by 'sylva farm submit': array task i renders chunk i of " + chunks + ".\n";
  s += prologue();
  s += "task=${SLURM_ARRAY_TASK_ID:?this script runs as a Slurm array task}\n";
  s += "frames=$(awk -v i=\"$task\" '$1 == i { print $2 }' " + chunks + ")\n";
  s += "[ -n \"$frames\" ] || { echo \"no chunk $task in " + chunks + "\" >&2; exit 2; }\n";
  s += driver_line();
  for (const char* a : kRenderArgs) s += std::string(" ") + a;
  // One render node per task (--render-chunk = the task's chunk): the writers' job, which
  // chunks the whole shot the same way, then finds every node's record.
  s += " --render-chunk " + std::to_string(o.chunk) + " --frames \"$frames\"\n";
  return s;
}

std::string writers_script(const SubmitOptions& o) {
  std::string s = header(o, "sylva-" + o.recipe_name + "-dataset", dataset::farm_logs_dir() + "/dataset-%j.log");
  s += "# Generated by 'sylva farm submit': the dataset writers of the shot, after every frame.\n";
  s += prologue();
  s += driver_line();
  for (const char* a : kWritersArgs) s += std::string(" ") + a;
  s += " --render-chunk " + std::to_string(o.chunk) + "\n";
  return s;
}

Submission submit(const SubmitOptions& o, const CommandRunner& run) {
  if (o.chunk < 1) throw InputError(SourceLoc{"--chunk", 0, 0}, "expected at least 1 frame per chunk");
  if (o.cpus_per_task < 1)
    throw InputError(SourceLoc{"--cpus-per-task", 0, 0}, "expected at least 1 CPU per task");
  if (o.frames.empty()) throw InputError(SourceLoc{"--frames", 0, 0}, "the shot has no frames");
  if (!fs::exists(o.dataset / dataset::kLockFile))
    throw IoError("'" + (o.dataset / dataset::kLockFile).string() + "' does not exist");
  Submission sub;
  sub.chunks = chunk_frames(o.frames, o.chunk);
  std::error_code ec;
  fs::create_directories(o.dataset / dataset::farm_logs_dir(), ec);
  copy_executables(o.bin_dir, o.dataset / dataset::farm_bin_dir());

  std::string table;
  for (const auto& c : sub.chunks) table += std::to_string(c.index) + " " + format_frames(c.frames) + "\n";
  write_file_atomic(o.dataset / dataset::farm_chunks_path(), table);
  write_file_atomic(o.dataset / dataset::farm_generate_script(), generate_script(o));
  write_file_atomic(o.dataset / dataset::farm_render_script(), render_script(o));
  if (o.writers) write_file_atomic(o.dataset / dataset::farm_writers_script(), writers_script(o));
  if (o.scene_parts > 1) {
    write_file_atomic(o.dataset / dataset::farm_scene_script(), scene_script(o));
    write_file_atomic(o.dataset / dataset::farm_assemble_script(), assemble_script(o));
  }
  if (o.scene_parts > 1 && o.terrain_parts > 1)
    write_file_atomic(o.dataset / dataset::farm_terrain_script(), terrain_script(o));

  std::string chdir = "--chdir=" + o.dataset.string();
  std::vector<std::string> ren = {"sbatch", "--parsable", chdir, "--array=" + array_spec(sub.chunks),
                                  "--kill-on-invalid-dep=yes"};
  if (o.generate) {
    std::vector<int> scene, terrain;
    for (int k = 0; k < o.scene_parts; ++k) scene.push_back(k);
    for (int k = 0; k < o.terrain_parts && o.scene_parts > 1; ++k) terrain.push_back(k);
    const std::string last = submit_generation(o, run, terrain, scene, sub);
    ren.push_back("--dependency=afterok:" + last);
  }
  ren.push_back(dataset::farm_render_script());
  sub.commands.push_back(command_line(ren));
  if (!o.dry_run) sub.render_job = job_id(run(ren));
  if (o.writers) {
    std::vector<std::string> wr = {"sbatch", "--parsable", chdir, "--kill-on-invalid-dep=yes",
                                   "--dependency=afterok:" + (o.dry_run ? std::string("$RENDER_JOB") : sub.render_job),
                                   dataset::farm_writers_script()};
    sub.commands.push_back(command_line(wr));
    if (!o.dry_run) sub.writers_job = job_id(run(wr));
  }

  nlohmann::json jobs;
  jobs["shot"] = o.shot;
  jobs["frames"] = format_frames(o.frames);
  jobs["chunk"] = o.chunk;
  jobs["generate_job"] = sub.generate_job;
  jobs["scene_parts"] = o.scene_parts;
  jobs["terrain_parts"] = o.scene_parts > 1 ? o.terrain_parts : 1;
  jobs["terrain_jobs"] = nlohmann::json::array();
  if (!sub.terrain_job.empty()) jobs["terrain_jobs"].push_back(sub.terrain_job);
  jobs["scene_jobs"] = nlohmann::json::array();
  if (!sub.scene_job.empty()) jobs["scene_jobs"].push_back(sub.scene_job);
  jobs["assemble_job"] = sub.assemble_job;
  jobs["cpus_per_task"] = o.cpus_per_task;
  jobs["writers"] = o.writers;
  jobs["writers_jobs"] = nlohmann::json::array();
  if (!o.dry_run && o.writers) jobs["writers_jobs"].push_back(sub.writers_job);
  jobs["chunks"] = nlohmann::json::array();
  for (const auto& c : sub.chunks)
    jobs["chunks"].push_back({{"index", c.index}, {"frames", format_frames(c.frames)}});
  jobs["render_jobs"] = nlohmann::json::array();
  if (!o.dry_run)
    jobs["render_jobs"].push_back({{"job", sub.render_job}, {"array", array_spec(sub.chunks)}});
  write_file_atomic(o.dataset / dataset::farm_jobs_path(), jobs.dump(2) + "\n");
  return sub;
}

FrameStatus status(const fs::path& dataset, const std::function<bool(int)>& is_done,
                   const CommandRunner& run) {
  nlohmann::json jobs = read_jobs(dataset);
  std::vector<FrameChunk> chunks = read_chunks(jobs);
  std::set<int> active = active_tasks(jobs, run);
  const bool generating = generation_active(jobs, run);
  FrameStatus st;
  for (const auto& c : chunks) {
    bool task_active = generating || active.count(c.index);
    for (int f : c.frames) {
      if (is_done(f)) st.done.push_back(f);
      else if (task_active || jobs["render_jobs"].empty()) st.missing.push_back(f);
      else st.failed.push_back(f);  // its task ended without writing the frame
    }
  }
  return st;
}

Submission resume(const fs::path& dataset, const std::function<bool(int)>& is_done,
                  const CommandRunner& run, bool dry_run) {
  nlohmann::json jobs = read_jobs(dataset);
  std::vector<FrameChunk> chunks = read_chunks(jobs);
  std::set<int> active = active_tasks(jobs, run);
  Submission sub;
  for (const auto& c : chunks) {
    if (active.count(c.index)) continue;  // still queued or running: leave it alone
    for (int f : c.frames)
      if (!is_done(f)) {
        sub.chunks.push_back(c);
        break;
      }
  }
  if (sub.chunks.empty()) return sub;
  std::vector<std::string> ren = {"sbatch", "--parsable", "--chdir=" + dataset.string(),
                                  "--array=" + array_spec(sub.chunks), "--kill-on-invalid-dep=yes"};
  const bool generating = generation_active(jobs, run);
  std::error_code ec;
  const bool generated = fs::is_regular_file(dataset / dataset::scene_path(), ec);
  const std::string gen = jobs.value("generate_job", "");
  if (generating) {
    // Wait for the last generation job recorded (the frames need its outputs).
    std::string last = jobs.value("assemble_job", "");
    if (last.empty()) last = gen;
    if (!last.empty()) ren.push_back("--dependency=afterok:" + last);
  } else if (!generated && !gen.empty()) {
    // A generation job failed or was cancelled: generate again (the driver skips every node
    // that finished), with scene parts only those without a record, then the frames.
    SubmitOptions o;
    o.dataset = dataset;
    o.dry_run = dry_run;
    o.scene_parts = jobs.value("scene_parts", 1);
    o.terrain_parts = jobs.value("terrain_parts", 1);
    // Parts without a record (the driver checks the ones with a record, and builds any part
    // still stale itself).
    auto missing = [&](const std::string& dir, int n, const char* record) {
      std::vector<int> out;
      for (int k = 0; k < n && n > 1 && o.scene_parts > 1; ++k)
        if (!fs::is_regular_file(dataset / dir / ("part-" + std::to_string(k) + "-of-" + std::to_string(n)) / record, ec))
          out.push_back(k);
      return out;
    };
    const std::vector<int> terrain = fs::is_regular_file(dataset / dataset::kTerrainDir / dataset::kTerrainInfoName, ec)
                                         ? std::vector<int>{}
                                         : missing(dataset::farm_terrain_parts_dir(), o.terrain_parts, "part.sylvatiles");
    const std::vector<int> parts = missing(dataset::farm_scene_parts_dir(), o.scene_parts, "part.sylvapart");
    Submission g;
    const std::string last = submit_generation(o, run, terrain, parts, g);
    sub.commands = g.commands;
    sub.terrain_job = g.terrain_job;
    sub.generate_job = g.generate_job, sub.scene_job = g.scene_job, sub.assemble_job = g.assemble_job;
    ren.push_back("--dependency=afterok:" + last);
    if (!dry_run) {
      jobs["generate_job"] = g.generate_job;
      if (!g.terrain_job.empty()) jobs["terrain_jobs"].push_back(g.terrain_job);
      if (!g.scene_job.empty()) jobs["scene_jobs"].push_back(g.scene_job);
      jobs["assemble_job"] = g.assemble_job;
    }
  }
  ren.push_back(dataset::farm_render_script());
  sub.commands.push_back(command_line(ren));
  if (!dry_run) sub.render_job = job_id(run(ren));
  // The writers ran (or were cancelled by the failed array) without these frames: again
  // after the new array.
  const bool writers = jobs.value("writers", false);
  std::vector<std::string> wr;
  if (writers) {
    wr = {"sbatch", "--parsable", "--chdir=" + dataset.string(), "--kill-on-invalid-dep=yes",
          "--dependency=afterok:" + (dry_run ? std::string("$RENDER_JOB") : sub.render_job),
          dataset::farm_writers_script()};
    sub.commands.push_back(command_line(wr));
  }
  if (!dry_run) {
    jobs["render_jobs"].push_back({{"job", sub.render_job}, {"array", array_spec(sub.chunks)}});
    if (writers) {
      sub.writers_job = job_id(run(wr));
      jobs["writers_jobs"].push_back(sub.writers_job);
    }
    write_file_atomic(dataset / dataset::farm_jobs_path(), jobs.dump(2) + "\n");
  }
  return sub;
}

}  // namespace sylva::farm
