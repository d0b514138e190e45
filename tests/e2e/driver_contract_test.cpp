// The dataset contract through the driver (issue "One dataset contract"): frame lists of
// every form with any chunking, cameras.json of chunked shots, SIGTERM/SIGINT exit codes
// with nothing temporary left, --only without its inputs, unwritable outputs, and bytes
// that do not depend on where the dataset is.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/hash.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/driver/pipeline.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

namespace {

fs::path bin_dir() {
  const char* b = std::getenv("SYLVA_BIN_DIR");
  return b ? fs::path(b) : fs::path(SYLVA_BINARY_DIR "/bin");
}

const fs::path kCi = fs::path(SYLVA_SOURCE_DIR) / "recipes/ci.yaml";

#define REQUIRE_STAGES()                                                                     \
  do {                                                                                       \
    for (const auto& s : driver::stage_table())                                              \
      if (!driver::stage_available(bin_dir(), s))                                            \
        GTEST_SKIP() << s.program << " is not built in " << bin_dir();                       \
  } while (0)

fs::path root() {
  static const fs::path r = sylva::test::scratch_dir("contract");
  return r;
}

// Starts `sylva ARGS` in a process group of its own (as a shell's job control does), with
// stdout and stderr into `log`.
pid_t spawn(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<std::string> argv = {(bin_dir() / "sylva").string()};
  argv.insert(argv.end(), args.begin(), args.end());
  pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    FILE* f = std::fopen(log.c_str(), "w");
    if (f) dup2(fileno(f), 1), dup2(fileno(f), 2);
    std::vector<char*> a;
    for (auto& s : argv) a.push_back(s.data());
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  setpgid(pid, pid);
  return pid;
}

int wait_for(pid_t pid) {
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

struct Result {
  int code;
  std::string output;
};

Result run_sylva(const std::vector<std::string>& args) {
  static int n = 0;
  fs::path log = root() / ("log_" + std::to_string(n++) + ".txt");
  int rc = wait_for(spawn(args, log));
  return {rc, read_file(log)};
}

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& more) {
  a.insert(a.end(), more.begin(), more.end());
  return a;
}

// Every file of a dataset → content hash, except logs/ and reports/ (timings), the lock
// file (its paths are relative to where the recipe is) and manifests (compared apart).
std::map<std::string, std::string> contents(const fs::path& ds) {
  std::map<std::string, std::string> out;
  for (auto& e : fs::recursive_directory_iterator(ds)) {
    if (!e.is_regular_file()) continue;
    std::string rel = fs::relative(e.path(), ds).generic_string();
    if (rel.rfind("logs/", 0) == 0 || rel.rfind("reports/", 0) == 0 || rel == "recipe.lock.yaml" ||
        e.path().filename() == dataset::kManifestName || e.path().filename() == dataset::kManifestLockName ||
        e.path().filename() == dataset::kWritersManifestName ||
        e.path().filename() == dataset::kWritersManifestLockName)
      continue;
    out[rel] = hash_file(e.path()).hex();
  }
  return out;
}

// Files whose names say they are temporaries ("<name>.tmp-<pid>-<n>").
std::vector<std::string> temporaries(const fs::path& ds) {
  std::vector<std::string> out;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(ds, ec); !ec && it != fs::end(it); it.increment(ec))
    if (it->path().filename().string().find(".tmp-") != std::string::npos)
      out.push_back(fs::relative(it->path(), ds).generic_string());
  return out;
}

std::vector<int> frames_on_disk(const fs::path& shot) {
  std::vector<int> out;
  for (int f = 1; f <= 20; ++f)
    if (fs::exists(shot / ("frame." + std::string(f < 10 ? "000" : "00") + std::to_string(f) + ".exr")))
      out.push_back(f);
  return out;
}

std::vector<int> camera_frames(const fs::path& shot) {
  auto j = nlohmann::json::parse(read_file(shot / "cameras.json"));
  std::vector<int> out;
  for (const auto& f : j["frames"]) out.push_back(f["frame"].get<int>());
  return out;
}

// A dataset built up to the scene once; tests copy it and render into the copy.
const fs::path& scene_only() {
  static fs::path ds = [] {
    fs::path d = root() / "scene";
    Result r = run_sylva({"run", kCi.string(), "-o", d.string(), "--skip", "render", "-q"});
    EXPECT_EQ(r.code, 0) << r.output;
    return d;
  }();
  return ds;
}

fs::path copy_of_scene(const std::string& name) {
  fs::path d = root() / name;
  fs::remove_all(d);
  fs::copy(scene_only(), d, fs::copy_options::recursive);
  return d;
}

}  // namespace

TEST(e2e_contract, every_frame_list_form_renders_its_frames_with_any_chunking) {
  REQUIRE_STAGES();
  struct Case {
    std::string frames;
    std::string chunk;
    std::vector<int> expect;
  };
  for (const Case& c : {Case{"1-9:2", "2", {1, 3, 5, 7, 9}}, Case{"1-4:2", "1", {1, 3}},
                        Case{"1,3,5", "10", {1, 3, 5}}, Case{"2-3,6", "2", {2, 3, 6}}}) {
    fs::path ds = copy_of_scene("frames_" + std::to_string(c.expect.size()) + "_" + c.chunk);
    Result r = run_sylva({"run", kCi.string(), "-o", ds.string(), "-q", "--set", "render.frames=" + c.frames,
                      "--render-chunk", c.chunk});
    ASSERT_EQ(r.code, 0) << c.frames << "\n" << r.output;
    EXPECT_EQ(frames_on_disk(ds / "render/ci"), c.expect) << c.frames;
    EXPECT_EQ(camera_frames(ds / "render/ci"), c.expect) << c.frames;
  }
}

TEST(e2e_contract, chunked_cameras_json_lists_every_frame_and_matches_an_unchunked_run) {
  REQUIRE_STAGES();
  fs::path whole = copy_of_scene("cams_whole");
  Result r = run_sylva({"run", kCi.string(), "-o", whole.string(), "-q", "--render-chunk", "10"});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(camera_frames(whole / "render/ci"), (std::vector<int>{1, 2, 3, 4}));
  for (const char* chunk : {"3", "1"}) {
    fs::path ds = copy_of_scene(std::string("cams_chunk") + chunk);
    r = run_sylva({"run", kCi.string(), "-o", ds.string(), "-q", "--render-chunk", chunk});
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_EQ(read_file(ds / "render/ci/cameras.json"), read_file(whole / "render/ci/cameras.json"))
        << "--render-chunk " << chunk;
  }
  // Farm-style: each chunk its own driver (render-only runs share the dataset), the later
  // chunk first.
  fs::path farm = copy_of_scene("cams_farm");
  fs::path lock = farm / "recipe.lock.yaml";
  pid_t a = spawn({"run", lock.string(), "-o", farm.string(), "--only", "render", "--frames", "4", "-q"},
                  root() / "farm_a.log");
  pid_t b = spawn({"run", lock.string(), "-o", farm.string(), "--only", "render", "--frames", "1-3", "-q"},
                  root() / "farm_b.log");
  EXPECT_EQ(wait_for(a), 0) << read_file(root() / "farm_a.log");
  EXPECT_EQ(wait_for(b), 0) << read_file(root() / "farm_b.log");
  EXPECT_EQ(read_file(farm / "render/ci/cameras.json"), read_file(whole / "render/ci/cameras.json"));
}

TEST(e2e_contract, sigterm_and_sigint_exit_143_and_130_and_leave_no_temporaries) {
  REQUIRE_STAGES();
  // The repro: the whole process group signalled while the graph runs, at several
  // points of a cold run.
  int trial = 0;
  for (int sig : {SIGTERM, SIGINT})
    for (double at : {0.15, 0.4, 0.8, 1.6}) {
      fs::path ds = root() / ("signal_" + std::to_string(trial++));
      pid_t pid = spawn({"run", kCi.string(), "-o", ds.string(), "-q"}, root() / "signal.log");
      std::this_thread::sleep_for(std::chrono::duration<double>(at));
      ::kill(-pid, sig);
      int rc = wait_for(pid);
      std::string log = read_file(root() / "signal.log");
      if (rc == 0) continue;  // finished before the signal: nothing to check
      EXPECT_EQ(rc, 128 + sig) << "signal " << sig << " at " << at << " s\n" << log;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      EXPECT_EQ(temporaries(ds), std::vector<std::string>{}) << "signal " << sig << " at " << at << " s";
    }
}

TEST(e2e_contract, only_a_stage_without_its_inputs_is_an_error_naming_them) {
  REQUIRE_STAGES();
  fs::path ds = root() / "only_render";
  Result r = run_sylva({"run", kCi.string(), "-o", ds.string(), "--only", "render"});
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--only render: nothing could run: the outputs it reads are not up to date"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("terrain: excluded by --only (stale: never built"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("make them with: sylva run " + kCi.string() + " -o " + ds.string()),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(ds / "render"));
  // With the inputs up to date it runs, and exits 0.
  fs::path ok = copy_of_scene("only_render_ok");
  r = run_sylva({"run", kCi.string(), "-o", ok.string(), "--only", "render", "-q"});
  EXPECT_EQ(r.code, 0) << r.output;
}

TEST(e2e_contract, unwritable_outputs_are_io_errors_that_say_what_and_where) {
  REQUIRE_STAGES();
  write_file_atomic(root() / "a_file", "x");
  Result r = run_sylva({"run", kCi.string(), "-o", (root() / "a_file").string(), "-q"});
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("exists and is not a folder"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("this is a bug"), std::string::npos) << r.output;
  r = run_sylva({"run", kCi.string(), "-o", (root() / "a_file/sub").string(), "-q"});
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("a_file' exists and is not a folder"), std::string::npos) << r.output;
  // A read-only file system: a fresh dataset, and a complete one remounted read-only.
  fs::path ro = root() / "ro";
  fs::create_directories(ro);
  fs::copy(scene_only(), ro / "done", fs::copy_options::recursive);
  std::string probe = "unshare -m sh -c 'mount --bind " + ro.string() + " " + ro.string() +
                      " && mount -o remount,bind,ro " + ro.string() + "' 2>/dev/null";
  if (std::system(probe.c_str()) != 0) GTEST_SKIP() << "no mount namespace (unshare -m) here";
  auto in_ro = [&](const std::string& args) {
    fs::path log = root() / "ro.log";
    std::string cmd = "unshare -m sh -c 'mount --bind " + ro.string() + " " + ro.string() +
                      " && mount -o remount,bind,ro " + ro.string() + " && " +
                      (bin_dir() / "sylva").string() + " " + args + "' > " + log.string() + " 2>&1";
    int st = std::system(cmd.c_str());
    return Result{WIFEXITED(st) ? WEXITSTATUS(st) : -1, read_file(log)};
  };
  r = in_ro("run " + kCi.string() + " -o " + (ro / "fresh").string() + " -q");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("Read-only file system"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("this is a bug"), std::string::npos) << r.output;
  r = in_ro("run " + kCi.string() + " -o " + (ro / "done").string() + " --skip render -q");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("Read-only file system"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("is held"), std::string::npos) << r.output;
}

TEST(e2e_contract, bytes_do_not_depend_on_where_the_dataset_is) {
  REQUIRE_STAGES();
  fs::path a = root() / "loc/ref", b = root() / "loc/b/c/deeper/X";
  Result r = run_sylva({"run", kCi.string(), "-o", a.string(), "-q"});
  ASSERT_EQ(r.code, 0) << r.output;
  r = run_sylva({"run", kCi.string(), "-o", b.string(), "-q"});
  ASSERT_EQ(r.code, 0) << r.output;
  auto ca = contents(a), cb = contents(b);
  EXPECT_EQ(ca, cb);
  EXPECT_TRUE(ca.count("export/forest.glb"));
  EXPECT_TRUE(ca.count("render/ci/frame.0001.exr"));
  // Manifests: the same records but for when and by which run they were made.
  for (const auto& st : driver::stage_table()) {
    auto ma = driver::read_manifest(a, st.name), mb = driver::read_manifest(b, st.name);
    ASSERT_EQ(ma.contains("nodes"), mb.contains("nodes")) << st.name;
    if (!ma.contains("nodes")) continue;
    for (auto* m : {&ma, &mb})
      for (auto& [id, rec] : (*m)["nodes"].items()) {
        for (const char* k : {"run", "started", "finished", "seconds", "cpu_seconds", "max_rss_kib"})
          rec.erase(k);
        for (auto& [p, o] : rec["outputs"].items()) o.erase("mtime_ns");
      }
    EXPECT_EQ(ma.dump(1), mb.dump(1)) << st.name;
  }
  // No absolute path of this machine in any file of the dataset: not the dataset's, the
  // source tree's, the build tree's or the temporary folder's.
  for (const fs::path& ds : {a, b}) {
    for (auto& e : fs::recursive_directory_iterator(ds)) {
      if (!e.is_regular_file()) continue;
      std::string rel = fs::relative(e.path(), ds).generic_string();
      if (rel.rfind("logs/", 0) == 0 || rel.rfind("farm/bin/", 0) == 0) continue;  // stderr, executables
      std::string bytes = read_file(e.path());
      if (rel == "recipe.lock.yaml") {
        // Its paths lead to the recipe's files from the dataset: relative, never absolute.
        for (const char* key : {"use: \"", "hdri: \"", "path: \"", "file: \""})
          for (size_t at = bytes.find(key); at != std::string::npos; at = bytes.find(key, at + 1))
            EXPECT_NE(bytes[at + std::strlen(key)], '/') << bytes.substr(at, 80);
        continue;
      }
      for (const std::string& dir : {ds.string(), std::string(SYLVA_SOURCE_DIR), std::string(SYLVA_BINARY_DIR),
                                     fs::temp_directory_path().string() + "/sylva"})
        EXPECT_EQ(bytes.find(dir), std::string::npos) << rel << " contains " << dir;
    }
  }
}

TEST(e2e_contract, frames_that_leave_the_shot_leave_the_shot_folder) {
  REQUIRE_STAGES();
  fs::path ds = copy_of_scene("shrink");
  Result r = run_sylva({"run", kCi.string(), "-o", ds.string(), "-q"});
  ASSERT_EQ(r.code, 0) << r.output;
  ASSERT_EQ(frames_on_disk(ds / "render/ci"), (std::vector<int>{1, 2, 3, 4}));
  r = run_sylva({"run", kCi.string(), "-o", ds.string(), "-q", "--set", "render.frames=2-3"});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(frames_on_disk(ds / "render/ci"), (std::vector<int>{2, 3}));
  EXPECT_FALSE(fs::exists(ds / "render/ci/frame.0001.png"));
  EXPECT_FALSE(fs::exists(ds / "render/ci/frame.0004.png"));
  EXPECT_EQ(camera_frames(ds / "render/ci"), (std::vector<int>{2, 3}));
}

// The seed paper's default scene shows every species: so does the shipped default recipe
// (the population of each at the end of the simulation, from stats.json).
TEST(e2e_contract, the_default_recipe_keeps_all_five_species_alive) {
  REQUIRE_STAGES();
  const fs::path recipe = fs::path(SYLVA_SOURCE_DIR) / "recipes/default.yaml";
  fs::path ds = root() / "default_species";
  // Up to the ecosystem only: the L-system skeleton and sizes tables, the terrain, then the
  // simulation (whose placed meshes are left out by --only).
  Result r = run_sylva({"run", recipe.string(), "-o", ds.string(), "-q", "--only", "lsystem", "--only",
                        "mesh", "--only", "terrain"});
  ASSERT_EQ(r.code, 0) << r.output;
  r = run_sylva({"run", recipe.string(), "-o", ds.string(), "-q", "--only", "ecosystem"});
  ASSERT_EQ(r.code, 0) << r.output;
  auto stats = nlohmann::json::parse(read_file(ds / "ecosystem/stats.json"));
  std::set<std::string> alive;
  for (const auto& s : stats["species"]) {
    EXPECT_GT(s["final"].get<int64_t>(), 0) << s.dump();
    if (s["final"].get<int64_t>() > 0) alive.insert(s["name"].get<std::string>());
  }
  EXPECT_EQ(alive, (std::set<std::string>{"aspen", "branching", "oak", "pine", "poplar"}));
}
