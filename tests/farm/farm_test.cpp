// Farm submission logic against a scripted scheduler (the real-Slurm end-to-end test is
// tests/farm/slurm_e2e.sh).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/text.h"
#include "pipeline/farm/farm.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

namespace {

struct FakeSlurm {
  int next_id = 100;
  std::vector<std::vector<std::string>> calls;
  std::map<std::string, std::string> squeue;  // job id -> squeue output
  farm::CommandRunner runner() {
    return [this](const std::vector<std::string>& argv) -> std::string {
      calls.push_back(argv);
      if (argv[0] == "sbatch") return std::to_string(next_id++) + "\n";
      if (argv[0] == "squeue") {
        auto it = std::find(argv.begin(), argv.end(), "-j");
        auto q = squeue.find(*(it + 1));
        if (q == squeue.end()) throw IoError("squeue: Invalid job id specified");
        return q->second;
      }
      throw IoError("unexpected command " + argv[0]);
    };
  }
};

fs::path dataset(const std::string& name) {
  fs::path d = sylva::test::scratch_dir("farm_" + name);
  fs::create_directories(d / "bin");
  write_file_atomic(d / "recipe.lock.yaml", "sylva_recipe: 1\nname: t\n");
  write_file_atomic(d / "bin/sylva", "#!/bin/sh\n");
  write_file_atomic(d / "bin/sylva-render", "#!/bin/sh\n");
  // The generation has finished (resume regenerates a dataset without its scene).
  write_file_atomic(d / "quadtree/scene.sylvascene", "index");
  return d;
}

farm::SubmitOptions options(const fs::path& d) {
  farm::SubmitOptions o;
  o.dataset = d;
  o.bin_dir = d / "bin";
  o.recipe_name = "t";
  o.frames = parse_frames("1-5");
  o.chunk = 2;
  return o;
}

}  // namespace

TEST(farm, submit_writes_scripts_and_chains_the_array) {
  fs::path d = dataset("submit");
  FakeSlurm slurm;
  auto sub = farm::submit(options(d), slurm.runner());
  EXPECT_EQ(sub.generate_job, "100");
  EXPECT_EQ(sub.render_job, "101");
  ASSERT_EQ(sub.chunks.size(), 3u);
  EXPECT_EQ(sub.chunks[2].frames, (std::vector<int>{5}));  // last chunk clamped
  ASSERT_EQ(slurm.calls.size(), 2u);
  std::string render_cmd = join(slurm.calls[1], " ");
  EXPECT_NE(render_cmd.find("--array=0-2"), std::string::npos) << render_cmd;
  EXPECT_NE(render_cmd.find("--dependency=afterok:100"), std::string::npos) << render_cmd;
  EXPECT_EQ(read_file(d / "farm/chunks.txt"), "0 1-2\n1 3-4\n2 5\n");
  EXPECT_TRUE(fs::exists(d / "farm/bin/sylva-render"));
  // Scripts are valid bash and carry no absolute path of this machine.
  for (const char* s : {"generate.sbatch", "render.sbatch"}) {
    std::string text = read_file(d / "farm" / s);
    EXPECT_EQ(text.find(d.string()), std::string::npos) << s;
    std::string cmd = "bash -n " + (d / "farm" / s).string();
    EXPECT_EQ(std::system(cmd.c_str()), 0) << s;
  }
}

TEST(farm, dry_run_prints_commands_and_submits_nothing) {
  fs::path d = dataset("dry");
  FakeSlurm slurm;
  auto o = options(d);
  o.dry_run = true;
  auto sub = farm::submit(o, slurm.runner());
  EXPECT_TRUE(slurm.calls.empty());
  ASSERT_EQ(sub.commands.size(), 2u);
  EXPECT_NE(sub.commands[1].find("afterok:$GENERATE_JOB"), std::string::npos);
}

TEST(farm, status_and_resume_only_chunks_with_missing_frames) {
  fs::path d = dataset("resume");
  FakeSlurm slurm;
  farm::submit(options(d), slurm.runner());
  std::set<int> done = {1, 2, 5};  // chunk 1 (frames 3-4) was cancelled
  auto is_done = [&](int f) { return done.count(f) > 0; };
  auto st = farm::status(d, is_done, slurm.runner());
  EXPECT_EQ(st.done, (std::vector<int>{1, 2, 5}));
  EXPECT_EQ(st.failed, (std::vector<int>{3, 4}));
  slurm.calls.clear();
  auto sub = farm::resume(d, is_done, slurm.runner(), false);
  ASSERT_EQ(sub.chunks.size(), 1u);
  EXPECT_EQ(sub.chunks[0].index, 1);
  std::string cmd = join(slurm.calls.back(), " ");
  EXPECT_NE(cmd.find("--array=1 "), std::string::npos) << cmd;
  EXPECT_EQ(cmd.find("dependency"), std::string::npos) << cmd;  // generation has finished
  // A chunk still running is left alone.
  slurm.squeue["102"] = "102_1 RUNNING\n";
  auto again = farm::resume(d, is_done, slurm.runner(), false);
  EXPECT_TRUE(again.chunks.empty());
  auto st2 = farm::status(d, is_done, slurm.runner());
  EXPECT_EQ(st2.missing, (std::vector<int>{3, 4}));
}

// The dataset writers run once after the whole array (afterok), with the farm's chunking,
// so that the driver finds every render task's node; a resume queues them again after the
// new array.
TEST(farm, writers_job_follows_the_whole_array_and_resume) {
  fs::path d = dataset("writers");
  FakeSlurm slurm;
  auto o = options(d);
  o.writers = true;
  auto sub = farm::submit(o, slurm.runner());
  ASSERT_EQ(slurm.calls.size(), 3u);
  EXPECT_EQ(sub.writers_job, "102");
  std::string wr = join(slurm.calls[2], " ");
  EXPECT_NE(wr.find("--dependency=afterok:101"), std::string::npos) << wr;
  EXPECT_NE(wr.find("farm/dataset.sbatch"), std::string::npos) << wr;
  EXPECT_EQ(wr.find("--array"), std::string::npos) << wr;
  std::string script = read_file(d / "farm/dataset.sbatch");
  EXPECT_NE(script.find("--only dataset --render-chunk 2"), std::string::npos) << script;
  EXPECT_EQ(script.find(d.string()), std::string::npos);
  EXPECT_EQ(std::system(("bash -n " + (d / "farm/dataset.sbatch").string()).c_str()), 0);
  std::string render = read_file(d / "farm/render.sbatch");
  EXPECT_NE(render.find("--only render --render-chunk 2 --frames \"$frames\""), std::string::npos) << render;
  // Frames 3-4 missing: the chunk again, then the writers after it.
  slurm.calls.clear();
  std::set<int> done = {1, 2, 5};
  auto again = farm::resume(d, [&](int f) { return done.count(f) > 0; }, slurm.runner(), false);
  std::vector<std::string> sbatch;
  for (const auto& c : slurm.calls)
    if (c[0] == "sbatch") sbatch.push_back(join(c, " "));
  ASSERT_EQ(sbatch.size(), 2u);
  EXPECT_EQ(again.render_job, "103");
  EXPECT_EQ(again.writers_job, "104");
  EXPECT_NE(sbatch[0].find("--array=1 "), std::string::npos) << sbatch[0];
  const std::string& wr2 = sbatch[1];
  EXPECT_NE(wr2.find("--dependency=afterok:103"), std::string::npos) << wr2;
  // Without writers (no dataset.formats, or sylva-dataset not built) there is no third job.
  fs::path d2 = dataset("no_writers");
  FakeSlurm s2;
  farm::submit(options(d2), s2.runner());
  EXPECT_EQ(s2.calls.size(), 2u);
  EXPECT_FALSE(fs::exists(d2 / "farm/dataset.sbatch"));
}

TEST(farm, bad_options_are_input_errors) {
  fs::path d = dataset("bad");
  FakeSlurm slurm;
  auto o = options(d);
  o.chunk = 0;
  EXPECT_THROW(farm::submit(o, slurm.runner()), InputError);
  EXPECT_THROW(farm::status(dataset("none"), [](int) { return false; }, slurm.runner()), InputError);
}

// With parts the generation is four jobs: an array of terrain tile parts, everything else
// before the scene, an array of scene parts (several at once), the merge + export; the frames
// wait for the last.
TEST(farm, generation_parts_chain_jobs_and_resume_redoes_missing_parts) {
  fs::path d = dataset("parts");
  FakeSlurm slurm;
  auto o = options(d);
  o.scene_parts = 3;
  o.terrain_parts = 3;
  auto sub = farm::submit(o, slurm.runner());
  ASSERT_EQ(slurm.calls.size(), 5u);
  EXPECT_EQ(sub.terrain_job, "100");
  EXPECT_EQ(sub.generate_job, "101");
  EXPECT_EQ(sub.scene_job, "102");
  EXPECT_EQ(sub.assemble_job, "103");
  EXPECT_EQ(sub.render_job, "104");
  const std::string te = join(slurm.calls[0], " "), ge = join(slurm.calls[1], " "), sc = join(slurm.calls[2], " "),
                    as = join(slurm.calls[3], " "), re = join(slurm.calls[4], " ");
  EXPECT_NE(te.find("--array=0-2"), std::string::npos) << te;
  EXPECT_NE(te.find("farm/terrain.sbatch"), std::string::npos) << te;
  EXPECT_EQ(te.find("dependency"), std::string::npos) << te;
  EXPECT_NE(ge.find("--dependency=afterok:100"), std::string::npos) << ge;
  EXPECT_NE(sc.find("--array=0-2"), std::string::npos) << sc;
  EXPECT_NE(sc.find("--dependency=afterok:101"), std::string::npos) << sc;
  EXPECT_NE(sc.find("farm/scene.sbatch"), std::string::npos) << sc;
  EXPECT_NE(as.find("--dependency=afterok:102"), std::string::npos) << as;
  EXPECT_NE(as.find("farm/assemble.sbatch"), std::string::npos) << as;
  EXPECT_NE(re.find("--dependency=afterok:103"), std::string::npos) << re;
  EXPECT_NE(read_file(d / "farm/generate.sbatch").find(" --terrain-parts 3 --skip quadtree"), std::string::npos);
  EXPECT_NE(read_file(d / "farm/terrain.sbatch").find("--only terrain --terrain-parts 3 --terrain-part \"$task\""),
            std::string::npos);
  EXPECT_NE(read_file(d / "farm/scene.sbatch").find("--only quadtree --scene-parts 3 --scene-part \"$task\""),
            std::string::npos);
  EXPECT_NE(read_file(d / "farm/assemble.sbatch").find("--scene-parts 3 --skip render"), std::string::npos);
  for (const char* f : {"terrain.sbatch", "generate.sbatch", "scene.sbatch", "assemble.sbatch"}) {
    EXPECT_EQ(read_file(d / "farm" / f).find(d.string()), std::string::npos) << f;
    EXPECT_EQ(std::system(("bash -n " + (d / "farm" / f).string()).c_str()), 0) << f;
  }
  // While any generation job is queued the frames are "missing", not failed.
  slurm.squeue["102"] = "RUNNING\n";
  fs::remove(d / "quadtree/scene.sylvascene");
  auto st = farm::status(d, [](int) { return false; }, slurm.runner());
  EXPECT_EQ(st.missing.size(), 5u);
  EXPECT_TRUE(st.failed.empty());
  // Terrain part 2 and scene part 0 have no record, nothing is queued: resume runs those
  // parts only, with the rest of the chain, then every chunk after the assembly.
  slurm.squeue.clear();
  for (int k : {0, 1})
    write_file_atomic(d / ("farm/terrain-parts/part-" + std::to_string(k) + "-of-3/part.sylvatiles"), "record");
  for (int k : {1, 2})
    write_file_atomic(d / ("farm/scene-parts/part-" + std::to_string(k) + "-of-3/part.sylvapart"), "record");
  slurm.calls.clear();
  auto again = farm::resume(d, [](int) { return false; }, slurm.runner(), false);
  std::vector<std::string> sbatch;
  for (const auto& c : slurm.calls)
    if (c[0] == "sbatch") sbatch.push_back(join(c, " "));
  ASSERT_EQ(sbatch.size(), 5u);
  EXPECT_NE(sbatch[0].find("farm/terrain.sbatch"), std::string::npos) << sbatch[0];
  EXPECT_NE(sbatch[0].find("--array=2 "), std::string::npos) << sbatch[0];
  EXPECT_NE(sbatch[1].find("farm/generate.sbatch"), std::string::npos) << sbatch[1];
  EXPECT_NE(sbatch[1].find("--dependency=afterok:" + again.terrain_job), std::string::npos) << sbatch[1];
  EXPECT_NE(sbatch[2].find("--array=0 "), std::string::npos) << sbatch[2];
  EXPECT_NE(sbatch[2].find("--dependency=afterok:" + again.generate_job), std::string::npos) << sbatch[2];
  EXPECT_NE(sbatch[3].find("--dependency=afterok:" + again.scene_job), std::string::npos) << sbatch[3];
  EXPECT_NE(sbatch[4].find("--array=0-2"), std::string::npos) << sbatch[4];
  EXPECT_NE(sbatch[4].find("--dependency=afterok:" + again.assemble_job), std::string::npos) << sbatch[4];
  // Once the terrain is merged its parts are not needed again.
  write_file_atomic(d / "terrain/terrain.json", "{}");
  fs::remove_all(d / "farm/terrain-parts");
  slurm.calls.clear();
  farm::resume(d, [](int) { return false; }, slurm.runner(), false);
  for (const auto& c : slurm.calls) EXPECT_EQ(join(c, " ").find("terrain.sbatch"), std::string::npos);
  // A finished generation is left alone: only frames.
  write_file_atomic(d / "quadtree/scene.sylvascene", "index");
  slurm.calls.clear();
  farm::resume(d, [](int f) { return f != 3; }, slurm.runner(), false);
  sbatch.clear();
  for (const auto& c : slurm.calls)
    if (c[0] == "sbatch") sbatch.push_back(join(c, " "));
  ASSERT_EQ(sbatch.size(), 1u);
  EXPECT_NE(sbatch[0].find("farm/render.sbatch"), std::string::npos) << sbatch[0];
  EXPECT_EQ(sbatch[0].find("dependency"), std::string::npos) << sbatch[0];
}
