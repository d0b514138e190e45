#pragma once
// The driver's engine: a graph of stage invocations (nodes), their fingerprints and
// manifests, and a TBB scheduler that runs them as child processes.
//
// Fingerprint of a node (DESIGN.md "Incremental reruns"): its tool version, the hash of
// exactly the parameters it reads (canonical text), its command line (without --threads)
// and the hashes of its input files. A node is skipped only when the record in its stage's
// manifest (<dataset>/<stage>/_stage.json) matches all of them and its recorded outputs are
// still on disk unchanged. Several drivers may share a manifest (farm render tasks run in
// parallel on one dataset): each record write locks <stage>/.manifest.lock and merges
// into the manifest on disk, so no driver loses another's records. A record is removed before its node reruns and written
// (atomically) only after the node succeeded, so a killed run leaves stale-but-consistent
// state and the next run redoes exactly the unfinished nodes.
//
// Thread-safety: an Engine is used from one thread; it runs nodes on a task arena of
// `jobs` threads internally.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pipeline/core/hash.h"

namespace sylva::driver {

namespace fs = std::filesystem;

// Version of the _stage.json layout. 1: first release.
inline constexpr int kManifestVersion1 = 1;
inline constexpr int kManifestVersion = kManifestVersion1;

struct Node;

// A file outside the dataset that a node reads (a sky map, a user texture), named in the
// manifest by `key` (where the recipe names it, e.g. "recipe:render.hdri") and its content
// hash, so that no path of the machine is written into the dataset.
struct ExternalInput {
  std::string key;
  fs::path file;
};

// Called once a node is up to date (ran or skipped); returns nodes to add to the graph.
using Expander = std::function<std::vector<Node>(const fs::path& dataset)>;

struct Node {
  std::string id;                    // unique, e.g. "lsystem/oak/s2/v1"
  std::string stage;                 // stage name; its manifest is <dataset>/<stage>/_stage.json
  std::vector<std::string> argv;     // argv[0] = absolute path of the stage executable
  bool threaded = true;              // append "--threads N"
  std::string tool;                  // tool version text
  std::string params;                // canonical text of every parameter the node reads
  std::vector<std::string> inputs;   // dataset-relative files or directories it reads
  std::vector<ExternalInput> external_inputs;  // files outside the dataset it reads
  std::vector<std::string> outputs;  // dataset-relative files or directories it writes
  std::vector<std::string> deps;     // ids of nodes that must be up to date first
  std::vector<std::string> feeds;    // (expanded nodes only) existing nodes that wait for this one
  Expander expand;                   // optional
  std::vector<std::string> env;      // extra child environment, "NAME=value"
  // The stage skips its own up-to-date outputs and writes each one atomically (the
  // renderer's frames): its outputs are not removed before it reruns or when it is
  // interrupted, so a killed run keeps every finished output.
  bool incremental = false;
};

enum class Outcome { kPending, kRan, kSkipped, kFailed, kBlocked, kNotRun };
const char* outcome_name(Outcome o);

struct NodeReport {
  std::string id, stage;
  Outcome outcome = Outcome::kPending;
  std::string reason;      // why it ran / was stale / failed / was blocked
  double seconds = 0;
  int exit_code = 0;
  std::string log;         // dataset-relative log file
  std::string command;     // to rerun by hand
  uint64_t output_bytes = 0;
};

// Receives progress events (the console board, tests). Called from worker threads, one
// call at a time (the engine serialises them).
class Observer {
 public:
  virtual ~Observer() = default;
  virtual void total_changed(const std::string& stage, int total) = 0;
  virtual void node_started(const std::string& stage, const std::string& id) = 0;
  virtual void node_finished(const NodeReport& report) = 0;
};

struct EngineOptions {
  fs::path dataset;                   // absolute dataset directory (the children's cwd)
  int jobs = 1;                       // processes at once
  int child_threads = 1;              // --threads given to each child
  std::set<std::string> only;         // --only: run nodes of these stages only
  std::string from;                   // --from: force this stage and everything downstream
  bool dry_run = false;               // status: decide, never run
  std::string run_id;                 // recorded in every record written
  Observer* observer = nullptr;
};

struct RunSummary {
  std::vector<NodeReport> nodes;      // in graph order (expanded nodes at the end)
  bool interrupted = false;
  int failed() const;
  int count(Outcome o) const;
};

class Engine {
 public:
  explicit Engine(EngineOptions options);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  // Adds a node; its deps must have been added before. Throws InternalError on duplicates
  // or unknown deps.
  void add(Node node);
  const std::vector<Node>& nodes() const;

  // Runs (or, with dry_run, only evaluates) the whole graph.
  RunSummary run();

  // Set by the interrupt handler: no further node starts.
  static void request_stop();
  static bool stop_requested();
  // Removes the outputs of every node that was running (after its process was stopped),
  // so an interrupted run leaves no partial outputs. Called by the interrupt handler.
  static void remove_inflight_outputs();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Hash of a dataset-relative file or directory (a directory: every regular file below it
// in name order, except manifests and temporaries). Throws IoError when unreadable.
Hash128 hash_path(const fs::path& path);

// The manifest of one stage, as stored ({} when absent or unreadable).
nlohmann::json read_manifest(const fs::path& dataset, const std::string& stage);

// True for names the driver never treats as outputs: _stage.json, .manifest.lock and
// "*.tmp-*" files.
bool is_bookkeeping_file(const fs::path& name);

}  // namespace sylva::driver
