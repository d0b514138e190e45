#include "pipeline/driver/engine.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <ctime>
#include <deque>
#include <mutex>

#include <tbb/global_control.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/driver/process.h"

namespace sylva::driver {

namespace {
std::atomic<bool> g_stop{false};
std::mutex g_inflight_mutex;
std::map<std::string, std::pair<fs::path, std::vector<std::string>>> g_inflight;
void remove_output(const fs::path& dataset, const std::string& rel);
void remove_temporaries(const fs::path& dataset, const std::string& rel);

struct FileStat {
  uint64_t size = 0;
  int64_t mtime_ns = 0;
  bool ok = false;
};

FileStat stat_file(const fs::path& p) {
  struct stat st{};
  FileStat s;
  if (::stat(p.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return s;
  s.size = static_cast<uint64_t>(st.st_size);
  s.mtime_ns = static_cast<int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec;
  s.ok = true;
  return s;
}

std::string utc_now() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Regular files of a dataset-relative output (a file, or every file below a directory),
// sorted, as dataset-relative generic paths.
std::vector<std::string> files_of(const fs::path& dataset, const std::string& rel) {
  std::vector<std::string> out;
  fs::path p = dataset / rel;
  std::error_code ec;
  if (fs::is_directory(p, ec)) {
    for (auto it = fs::recursive_directory_iterator(p, ec); !ec && it != fs::end(it);
         it.increment(ec)) {
      if (!it->is_regular_file(ec) || is_bookkeeping_file(it->path().filename())) continue;
      out.push_back(fs::relative(it->path(), dataset, ec).generic_string());
    }
    std::sort(out.begin(), out.end());
  } else if (fs::is_regular_file(p, ec)) {
    out.push_back(fs::path(rel).generic_string());
  }
  return out;
}

// Temporaries of a killed writer beside a file output: "<stem>.tmp-<pid>-<n><ext>".
void remove_temporaries(const fs::path& dataset, const std::string& rel) {
  fs::path p = dataset / rel;
  std::error_code ec;
  if (p.has_parent_path() && fs::is_directory(p.parent_path(), ec)) {
    std::string prefix = p.stem().string() + ".tmp-";
    std::vector<fs::path> doomed;
    for (auto& e : fs::directory_iterator(p.parent_path(), ec))
      if (e.path().filename().string().rfind(prefix, 0) == 0) doomed.push_back(e.path());
    for (const auto& d : doomed) fs::remove(d, ec);
  }
}

void remove_output(const fs::path& dataset, const std::string& rel) {
  fs::path p = dataset / rel;
  std::error_code ec;
  remove_temporaries(dataset, rel);
  if (fs::is_directory(p, ec)) {
    // Keep the stage manifest when the output is the stage directory itself.
    for (auto& e : fs::directory_iterator(p, ec)) {
      if (e.path().filename() == dataset::kManifestName || e.path().filename() == dataset::kManifestLockName) continue;
      fs::remove_all(e.path(), ec);
    }
  } else {
    fs::remove(p, ec);
  }
}
}  // namespace

const char* outcome_name(Outcome o) {
  switch (o) {
    case Outcome::kPending: return "pending";
    case Outcome::kRan: return "ran";
    case Outcome::kSkipped: return "up to date";
    case Outcome::kFailed: return "failed";
    case Outcome::kBlocked: return "blocked";
    case Outcome::kNotRun: return "not run";
  }
  return "?";
}

int RunSummary::count(Outcome o) const {
  return static_cast<int>(std::count_if(nodes.begin(), nodes.end(),
                                        [o](const NodeReport& r) { return r.outcome == o; }));
}
int RunSummary::failed() const { return count(Outcome::kFailed); }

bool is_bookkeeping_file(const fs::path& name) {
  std::string n = name.filename().string();
  return n == dataset::kManifestName || n == dataset::kManifestLockName || n.find(".tmp-") != std::string::npos;
}

Hash128 hash_path(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    Hasher h;
    std::vector<std::string> files = files_of(path, ".");
    for (const auto& f : files) {
      h.add(fs::path(f).lexically_normal().generic_string());
      h.add(hash_file(path / f));
    }
    return h.finish();
  }
  return hash_file(path);
}

nlohmann::json read_manifest(const fs::path& dataset, const std::string& stage) {
  fs::path p = dataset / dataset::manifest_path(stage);
  std::error_code ec;
  if (!fs::exists(p, ec)) return nlohmann::json::object();
  try {
    auto j = nlohmann::json::parse(read_file(p));
    if (j.is_object() && j.value("format", 0) == kManifestVersion && j.contains("nodes") &&
        j["nodes"].is_object())
      return j;
  } catch (const std::exception&) {
  }
  return nlohmann::json::object();
}

// ---------------------------------------------------------------------------------------

struct Engine::Impl {
  struct State {
    Node node;
    std::vector<size_t> dependents;
    int remaining = 0;        // deps not yet up to date
    bool blocked = false;     // an upstream node failed or was not built
    bool forced = false;      // --from
    bool stale_upstream = false;  // dry run: an upstream node would run
    bool done = false;        // finished (its dependents have been released)
    std::string block_reason;
    NodeReport report;
  };

  EngineOptions opt;
  std::deque<State> states;
  std::vector<Node> node_list;
  std::map<std::string, size_t> index;
  std::map<std::string, nlohmann::json> manifests;  // stage -> manifest
  std::mutex mutex;        // graph state, manifests
  std::mutex observer_mutex;
  std::mutex cache_mutex;
  std::map<std::string, std::pair<FileStat, Hash128>> hash_cache;  // rel path -> stat, hash
  tbb::task_group* group = nullptr;

  nlohmann::json& manifest(const std::string& stage) {
    auto it = manifests.find(stage);
    if (it != manifests.end()) return it->second;
    nlohmann::json m = read_manifest(opt.dataset, stage);
    if (m.empty()) m = {{"format", kManifestVersion}, {"stage", stage},
                        {"nodes", nlohmann::json::object()}};
    // Recorded output hashes seed the cache, so a no-op rerun hashes nothing.
    for (auto& [id, rec] : m["nodes"].items()) {
      if (!rec.contains("outputs") || !rec["outputs"].is_object()) continue;
      for (auto& [path, o] : rec["outputs"].items()) {
        FileStat s;
        s.size = o.value("size", uint64_t{0});
        s.mtime_ns = o.value("mtime_ns", int64_t{0});
        s.ok = true;
        Hash128 h;
        std::string hex = o.value("hash", std::string());
        if (hex.size() != 32) continue;
        h.hi = std::stoull(hex.substr(0, 16), nullptr, 16);
        h.lo = std::stoull(hex.substr(16), nullptr, 16);
        std::lock_guard lock(cache_mutex);
        hash_cache[path] = {s, h};
      }
    }
    return manifests.emplace(stage, std::move(m)).first->second;
  }

  // Sets (rec non-null) or erases the record of node `id` in memory and on disk, merging
  // with the manifest on disk under an flock (other drivers may write it concurrently).
  void update_record(const std::string& stage, const std::string& id, nlohmann::json rec) {
    // Caller holds `mutex`.
    auto& mem = manifest(stage)["nodes"];
    auto apply = [&] {
      if (rec.is_null()) mem.erase(id);
      else mem[id] = rec;
    };
    if (opt.dry_run) return apply();
    std::error_code ec;
    fs::create_directories((opt.dataset / dataset::manifest_lock_path(stage)).parent_path(), ec);
    int fd = ::open((opt.dataset / dataset::manifest_lock_path(stage)).c_str(),
                    O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd >= 0) ::flock(fd, LOCK_EX);
    // The disk holds every record this driver wrote (each write is immediate) and the
    // other drivers' latest ones: start from it, then apply this node's change.
    nlohmann::json disk = read_manifest(opt.dataset, stage);
    if (!disk.empty()) mem = disk["nodes"];
    apply();
    try {
      write_manifest(stage);
    } catch (...) {
      if (fd >= 0) ::close(fd);
      throw;
    }
    if (fd >= 0) ::close(fd);
  }

  void write_manifest(const std::string& stage) {
    // Caller holds `mutex`. Atomic (temporary + rename) but without fsync: a killed driver
    // can never leave a torn manifest, and after a power loss a lost or unreadable manifest
    // only means its nodes rerun. fsync here cost ~10 ms per node on the CI VM.
    if (opt.dry_run) return;
    fs::path target = opt.dataset / dataset::manifest_path(stage);
    fs::path temp = target;
    temp += ".tmp-" + std::to_string(::getpid());
    std::error_code ec;
    fs::create_directories(target.parent_path(), ec);
    std::string text = manifests[stage].dump(1) + "\n";
    std::FILE* f = std::fopen(temp.c_str(), "wb");
    bool ok = f && std::fwrite(text.data(), 1, text.size(), f) == text.size();
    if (f && std::fclose(f) != 0) ok = false;
    if (ok) {
      fs::rename(temp, target, ec);
      ok = !ec;
    }
    if (!ok) {
      fs::remove(temp, ec);
      throw IoError("cannot write the manifest '" + target.string() + "'");
    }
  }

  // Hash of one dataset-relative regular file, from the cache when its stat matches.
  Hash128 file_hash(const std::string& rel, FileStat* stat_out = nullptr) {
    FileStat s = stat_file(opt.dataset / rel);
    if (!s.ok) throw IoError("missing file '" + rel + "'");
    if (stat_out) *stat_out = s;
    {
      std::lock_guard lock(cache_mutex);
      auto it = hash_cache.find(rel);
      if (it != hash_cache.end() && it->second.first.size == s.size &&
          it->second.first.mtime_ns == s.mtime_ns)
        return it->second.second;
    }
    Hash128 h = hash_file(opt.dataset / rel);
    std::lock_guard lock(cache_mutex);
    hash_cache[rel] = {s, h};
    return h;
  }

  // Hash of an input (file or directory, like hash_path but cached per file).
  Hash128 input_hash(const std::string& rel) {
    std::error_code ec;
    fs::path p = opt.dataset / rel;
    if (fs::is_directory(p, ec)) {
      Hasher h;
      std::string base = fs::path(rel).generic_string();
      for (const auto& f : files_of(opt.dataset, rel)) {
        h.add(fs::path(f).lexically_relative(base).generic_string());
        h.add(file_hash(f));
      }
      return h.finish();
    }
    return file_hash(fs::path(rel).generic_string());
  }

  std::vector<std::string> command_of(const Node& n) const {
    std::vector<std::string> argv = n.argv;
    if (n.threaded) {
      argv.push_back("--threads");
      argv.push_back(std::to_string(opt.child_threads));
    }
    return argv;
  }

  std::string command_text(const Node& n) const {
    std::string s;
    for (size_t i = 1; i < n.argv.size(); ++i) s += n.argv[i] + '\0';
    return fs::path(n.argv.empty() ? "" : n.argv[0]).filename().string() + '\0' + s;
  }

  // --------------------------------------------------------------------------------------
  struct Decision {
    bool run = false;
    std::string reason;
    std::map<std::string, std::string> inputs;  // path -> hash hex
    Hash128 fingerprint;
    std::string params_hash;
  };

  Decision decide(State& st) {
    const Node& n = st.node;
    Decision d;
    d.params_hash = hash_text(n.params).hex();
    Hasher fp;
    fp.add(n.tool).add(n.params).add(command_text(n));
    std::vector<std::string> inputs = n.inputs;
    std::sort(inputs.begin(), inputs.end());
    inputs.erase(std::unique(inputs.begin(), inputs.end()), inputs.end());
    std::string missing;
    for (const auto& in : inputs) {
      try {
        Hash128 h = input_hash(in);
        d.inputs[in] = h.hex();
        fp.add(in).add(h);
      } catch (const IoError&) {
        if (missing.empty()) missing = in;
      }
    }
    std::vector<ExternalInput> external = n.external_inputs;
    std::sort(external.begin(), external.end(),
              [](const ExternalInput& x, const ExternalInput& y) { return x.key < y.key; });
    for (const auto& in : external) {
      try {
        SYLVA_CHECK(in.file.is_absolute() || in.file.empty());
        Hash128 h = file_hash(in.file.string());
        d.inputs[in.key] = h.hex();
        fp.add(in.key).add(h);
      } catch (const IoError&) {
        if (missing.empty()) missing = in.key + " (" + in.file.filename().string() + ")";
      }
    }
    d.fingerprint = fp.finish();
    nlohmann::json rec;
    {
      std::lock_guard lock(mutex);
      auto& nodes = manifest(n.stage)["nodes"];
      if (nodes.contains(n.id)) rec = nodes[n.id];
    }
    auto stale = [&](std::string why) {
      d.run = true;
      d.reason = std::move(why);
      return d;
    };
    if (st.forced) return stale("forced by --from " + opt.from);
    if (!missing.empty()) return stale("input '" + missing + "' is missing");
    if (rec.is_null()) return stale("never built (or its last run did not finish)");
    if (rec.value("fingerprint", "") == d.fingerprint.hex()) {
      // Outputs still there and unchanged?
      for (auto& [path, o] : rec["outputs"].items()) {
        try {
          Hash128 h = file_hash(path);
          if (h.hex() != o.value("hash", "")) return stale("output '" + path + "' was modified");
        } catch (const IoError&) {
          return stale("output '" + path + "' is missing");
        }
      }
      d.run = false;
      d.reason = "up to date";
      return d;
    }
    if (rec.value("tool", "") != n.tool)
      return stale("tool version changed (" + rec.value("tool", "?") + " -> " + n.tool + ")");
    if (rec.value("params_hash", "") != d.params_hash) return stale("parameters changed");
    if (rec.value("command", "") != hash_text(command_text(n)).hex())
      return stale("command line changed");
    auto old_inputs = rec.value("inputs", nlohmann::json::object());
    for (const auto& [path, hex] : d.inputs) {
      if (!old_inputs.contains(path)) return stale("new input '" + path + "'");
      if (old_inputs[path] != hex) return stale("input '" + path + "' changed");
    }
    return stale("inputs changed");
  }

  // --------------------------------------------------------------------------------------
  void notify_total(const std::string& stage) {
    if (!opt.observer) return;
    int total = 0;
    {
      std::lock_guard lock(mutex);
      for (auto& s : states) total += s.node.stage == stage;
    }
    std::lock_guard lock(observer_mutex);
    opt.observer->total_changed(stage, total);
  }

  void finished(State& st) {
    if (opt.observer) {
      std::lock_guard lock(observer_mutex);
      opt.observer->node_finished(st.report);
    }
  }

  static std::string log_name(const std::string& id) { return dataset::log_path(id); }

  void process_node(size_t i) {
    State& st = states[i];
    NodeReport& rep = st.report;
    rep.id = st.node.id;
    rep.stage = st.node.stage;
    rep.command = shell_command(command_of(st.node), opt.dataset);
    rep.log = log_name(st.node.id);
    bool up_to_date = false;
    if (st.blocked) {
      rep.outcome = Outcome::kBlocked;
      rep.reason = st.block_reason;
    } else if (g_stop.load()) {
      rep.outcome = Outcome::kNotRun;
      rep.reason = "interrupted";
    } else if (!opt.only.empty() && !opt.only.count(st.node.stage)) {
      // Held by --only: usable only if it is up to date.
      Decision d = decide(st);
      if (d.run || st.stale_upstream) {
        rep.outcome = Outcome::kNotRun;
        rep.reason = "excluded by --only (stale: " + (st.stale_upstream ? std::string("upstream") : d.reason) + ")";
      } else {
        rep.outcome = Outcome::kSkipped;
        rep.reason = "up to date";
        up_to_date = true;
      }
    } else if (opt.dry_run && st.stale_upstream) {
      rep.outcome = Outcome::kNotRun;
      rep.reason = "stale: an upstream node will rerun";
    } else {
      Decision d = decide(st);
      if (!d.run) {
        rep.outcome = Outcome::kSkipped;
        rep.reason = d.reason;
        up_to_date = true;
      } else if (opt.dry_run) {
        rep.outcome = Outcome::kNotRun;
        rep.reason = "stale: " + d.reason;
      } else {
        rep.reason = d.reason;
        up_to_date = execute(st, d);
      }
    }
    std::vector<Node> more;
    if (up_to_date) {
      {
        std::lock_guard lock(mutex);
        auto& nodes = manifest(st.node.stage)["nodes"];
        if (nodes.contains(st.node.id))
          for (auto& [p, o] : nodes[st.node.id]["outputs"].items())
            rep.output_bytes += o.value("size", uint64_t{0});
      }
      if (st.node.expand) {
        try {
          more = st.node.expand(opt.dataset);
        } catch (const std::exception& e) {
          rep.outcome = Outcome::kFailed;
          rep.reason = std::string("cannot extend the graph from its outputs: ") + e.what();
          up_to_date = false;
        }
      }
    }
    finished(st);
    complete(i, std::move(more));
  }

  void process(size_t i) {
    try {
      process_node(i);
    } catch (const std::exception& e) {
      State& st = states[i];
      st.report.outcome = Outcome::kFailed;
      st.report.reason = std::string("driver error: ") + e.what();
      finished(st);
      complete(i, {});
    }
  }

  bool execute(State& st, const Decision& d) {
    NodeReport& rep = st.report;
    const Node& n = st.node;
    // Forget the old record first: if we are killed mid-way, the node is rerun.
    {
      std::lock_guard lock(mutex);
      auto& nodes = manifest(n.stage)["nodes"];
      if (nodes.contains(n.id)) update_record(n.stage, n.id, nullptr);
      if (g_stop.load()) {
        rep.outcome = Outcome::kNotRun;
        rep.reason = "interrupted";
        return false;
      }
    }
    if (!n.incremental) {
      std::lock_guard lock(g_inflight_mutex);
      g_inflight[n.id] = {opt.dataset, n.outputs};
    }
    struct InflightGuard {
      std::string id;
      ~InflightGuard() {
        std::lock_guard lock(g_inflight_mutex);
        g_inflight.erase(id);
      }
    } inflight_guard{n.id};
    // An incremental node keeps its finished outputs; only a killed writer's temporaries go
    // (no other driver writes this node's outputs at the same time).
    for (const auto& o : n.outputs)
      if (n.incremental) remove_temporaries(opt.dataset, o);
      else remove_output(opt.dataset, o);
    std::error_code ec;
    fs::remove(opt.dataset / rep.log, ec);
    if (opt.observer) {
      std::lock_guard lock(observer_mutex);
      opt.observer->node_started(n.stage, n.id);
    }
    ProcessResult pr;
    try {
      std::vector<std::string> env = n.env;
      // llvmpipe (the renderer's OSMesa backend) sizes its thread pool from LP_NUM_THREADS.
      if (n.threaded) env.push_back("LP_NUM_THREADS=" + std::to_string(opt.child_threads));
      pr = run_process(command_of(n), opt.dataset, opt.dataset / rep.log, env);
    } catch (const Error& e) {
      pr.exit_code = 127;
      rep.reason = e.what();
    }
    rep.seconds = pr.seconds;
    rep.exit_code = pr.exit_code;
    if (g_stop.load()) {
      if (!n.incremental)
        for (const auto& o : n.outputs) remove_output(opt.dataset, o);
      rep.outcome = Outcome::kNotRun;
      rep.reason = "interrupted";
      return false;
    }
    if (pr.exit_code != 0) {
      rep.outcome = Outcome::kFailed;
      rep.reason = (pr.signalled ? "killed by signal " + std::to_string(pr.exit_code - 128)
                                 : "exit code " + std::to_string(pr.exit_code));
      return false;
    }
    // Record the outputs.
    nlohmann::json outputs = nlohmann::json::object();
    for (const auto& o : n.outputs) {
      std::vector<std::string> files = files_of(opt.dataset, o);
      if (files.empty()) {
        rep.outcome = Outcome::kFailed;
        rep.reason = "succeeded but did not write '" + o + "'";
        return false;
      }
      for (const auto& f : files) {
        FileStat s;
        Hash128 h = file_hash(f, &s);
        outputs[f] = {{"size", s.size}, {"mtime_ns", s.mtime_ns}, {"hash", h.hex()}};
      }
    }
    nlohmann::json rec = {
        {"fingerprint", d.fingerprint.hex()},
        {"tool", n.tool},
        {"params_hash", d.params_hash},
        {"command", hash_text(command_text(n)).hex()},
        {"inputs", d.inputs},
        {"outputs", outputs},
        {"seconds", pr.seconds},
        {"run", opt.run_id},
        {"finished", utc_now()},
    };
    {
      std::lock_guard lock(mutex);
      if (g_stop.load()) {
        rep.outcome = Outcome::kNotRun;
        rep.reason = "interrupted";
        return false;
      }
      update_record(n.stage, n.id, std::move(rec));
    }
    rep.outcome = Outcome::kRan;
    return true;
  }

  void block_below(size_t i, const std::string& why) {
    // Caller holds `mutex`.
    std::vector<size_t> stack = states[i].dependents;
    while (!stack.empty()) {
      size_t k = stack.back();
      stack.pop_back();
      if (states[k].blocked) continue;
      states[k].blocked = true;
      states[k].block_reason = why;
      for (size_t c : states[k].dependents) stack.push_back(c);
    }
  }

  void complete(size_t i, std::vector<Node> more) {
    std::vector<size_t> ready;
    std::vector<std::string> totals;
    if (!more.empty()) {
      std::lock_guard lock(mutex);
      for (auto& n : more) {
        std::vector<std::string> feeds = n.feeds;
        size_t k = add_locked(std::move(n));
        totals.push_back(states[k].node.stage);
        for (const auto& f : feeds) {
          auto it = index.find(f);
          if (it == index.end()) throw InternalError("expanded node feeds unknown node " + f);
          State& target = states[it->second];
          target.node.deps.push_back(states[k].node.id);
          for (const auto& o : states[k].node.outputs) target.node.inputs.push_back(o);
          states[k].dependents.push_back(it->second);
          target.remaining++;
          if (states[k].forced) target.forced = true;
        }
        if (states[k].remaining == 0) ready.push_back(k);
      }
    }
    for (const auto& s : totals) notify_total(s);
    {
      std::lock_guard lock(mutex);
      State& st = states[i];
      bool failed = st.report.outcome == Outcome::kFailed;
      bool not_built = st.report.outcome == Outcome::kNotRun ||
                       st.report.outcome == Outcome::kBlocked;
      if (failed) block_below(i, "upstream node '" + st.node.id + "' failed");
      else if (not_built && !opt.dry_run)
        block_below(i, "upstream node '" + st.node.id + "' was not built");
      bool stale = opt.dry_run && st.report.outcome == Outcome::kNotRun;
      st.done = true;
      for (size_t c : st.dependents) {
        if (stale || st.stale_upstream) states[c].stale_upstream = true;
        if (--states[c].remaining == 0) ready.push_back(c);
      }
    }
    for (size_t k : ready) group->run([this, k] { process(k); });
  }

  size_t add_locked(Node n) {
    if (index.count(n.id)) throw InternalError("duplicate graph node " + n.id);
    size_t k = states.size();
    states.emplace_back();
    State& st = states.back();
    for (const auto& dep : n.deps) {
      auto it = index.find(dep);
      if (it == index.end()) throw InternalError("node " + n.id + " depends on unknown " + dep);
      State& d = states[it->second];
      if (d.done) {
        // An expansion may depend on a node that already finished.
        Outcome o = d.report.outcome;
        if (o != Outcome::kRan && o != Outcome::kSkipped) {
          st.blocked = true;
          st.block_reason = "upstream node '" + d.node.id + "' was not built";
        }
        if (o == Outcome::kNotRun && opt.dry_run) st.stale_upstream = true;
        if (d.forced) st.forced = true;
        continue;
      }
      d.dependents.push_back(k);
      st.remaining++;
      if (states[it->second].forced) st.forced = true;
      if (states[it->second].blocked) { st.blocked = true; st.block_reason = states[it->second].block_reason; }
    }
    if (!opt.from.empty() && n.stage == opt.from) st.forced = true;
    st.report.id = n.id;
    st.report.stage = n.stage;
    index[n.id] = k;
    st.node = std::move(n);
    return k;
  }
};

Engine::Engine(EngineOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->opt = std::move(options);
  if (impl_->opt.jobs < 1) impl_->opt.jobs = 1;
  if (impl_->opt.child_threads < 1) impl_->opt.child_threads = 1;
}
Engine::~Engine() = default;

void Engine::add(Node node) {
  std::lock_guard lock(impl_->mutex);
  impl_->node_list.push_back(node);
  impl_->add_locked(std::move(node));
}

const std::vector<Node>& Engine::nodes() const { return impl_->node_list; }

void Engine::request_stop() { g_stop.store(true); }
void Engine::remove_inflight_outputs() {
  std::lock_guard lock(g_inflight_mutex);
  for (const auto& [id, what] : g_inflight)
    for (const auto& o : what.second) remove_output(what.first, o);
}
bool Engine::stop_requested() { return g_stop.load(); }

RunSummary Engine::run() {
  Impl& m = *impl_;
  std::set<std::string> stages;
  for (auto& s : m.states) stages.insert(s.node.stage);
  for (const auto& s : stages) m.notify_total(s);
  // Room for `jobs` blocking tasks even when jobs exceeds the hardware threads.
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism,
                         static_cast<size_t>(m.opt.jobs) + 1);
  tbb::task_arena arena(m.opt.jobs);
  tbb::task_group group;
  m.group = &group;
  arena.execute([&] {
    std::vector<size_t> roots;
    for (size_t i = 0; i < m.states.size(); ++i)
      if (m.states[i].remaining == 0) roots.push_back(i);
    for (size_t i : roots) group.run([&m, i] { m.process(i); });
    group.wait();
  });
  m.group = nullptr;
  RunSummary sum;
  for (auto& s : m.states) {
    if (s.report.outcome == Outcome::kPending) {
      s.report.outcome = Outcome::kNotRun;
      s.report.reason = "not reached";
    }
    sum.nodes.push_back(s.report);
  }
  sum.interrupted = g_stop.load();
  return sum;
}

}  // namespace sylva::driver
