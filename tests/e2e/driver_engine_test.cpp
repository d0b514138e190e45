// The driver's engine on synthetic nodes (small shell commands): fingerprints, skipping,
// exact reruns, failure isolation, graph expansion. The real stages are exercised by
// driver_pipeline_test.cpp.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "pipeline/core/atomic_file.h"
#include "pipeline/driver/board.h"
#include "pipeline/driver/engine.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;
using namespace sylva::driver;

namespace {

fs::path fresh_dir(const std::string& name) {
  return sylva::test::scratch_dir("engine_" + name);
}

// A node running `sh -c script` in the dataset folder.
Node sh(const std::string& id, const std::string& stage, const std::string& script,
        std::vector<std::string> outputs, std::vector<std::string> inputs = {},
        std::vector<std::string> deps = {}, const std::string& params = "") {
  Node n;
  n.id = id;
  n.stage = stage;
  n.argv = {"/bin/sh", "-c", script};
  n.threaded = false;
  n.tool = "test-tool 1";
  n.params = params;
  n.outputs = std::move(outputs);
  n.inputs = std::move(inputs);
  n.deps = std::move(deps);
  return n;
}

// a → c, b → c; d independent.
std::vector<Node> diamond(const std::string& pa = "a=1") {
  // `a` writes its parameter, so a parameter change changes its output.
  return {sh("a", "one", "mkdir -p one && echo A " + pa + " > one/a.txt", {"one/a.txt"}, {}, {}, pa),
          sh("b", "one", "mkdir -p one && echo B > one/b.txt", {"one/b.txt"}),
          sh("c", "two", "mkdir -p two && cat one/a.txt one/b.txt > two/c.txt", {"two/c.txt"},
             {"one/a.txt", "one/b.txt"}, {"a", "b"}),
          sh("d", "two", "mkdir -p two && echo D > two/d.txt", {"two/d.txt"})};
}

RunSummary run(const fs::path& d, std::vector<Node> nodes, int jobs = 2, const std::string& run_id = "r") {
  EngineOptions o;
  o.dataset = d;
  o.jobs = jobs;
  o.run_id = run_id;
  Engine e(o);
  for (auto& n : nodes) e.add(std::move(n));
  return e.run();
}

Outcome outcome(const RunSummary& s, const std::string& id) {
  for (const auto& n : s.nodes)
    if (n.id == id) return n.outcome;
  return Outcome::kPending;
}

std::set<std::string> ran_in(const fs::path& d, const std::vector<std::string>& stages, const std::string& run_id) {
  std::set<std::string> out;
  for (const auto& st : stages) {
    auto m = read_manifest(d, st);
    if (!m.contains("nodes")) continue;
    for (auto& [id, rec] : m["nodes"].items())
      if (rec.value("run", "") == run_id) out.insert(id);
  }
  return out;
}

}  // namespace

TEST(e2e_engine, runs_everything_then_skips_everything) {
  fs::path d = fresh_dir("skip");
  RunSummary s1 = run(d, diamond(), 2, "r1");
  EXPECT_EQ(s1.count(Outcome::kRan), 4);
  EXPECT_EQ(read_file(d / "two/c.txt"), "A a=1\nB\n");
  RunSummary s2 = run(d, diamond(), 2, "r2");
  EXPECT_EQ(s2.count(Outcome::kSkipped), 4);
  EXPECT_TRUE(ran_in(d, {"one", "two"}, "r2").empty());
  // Manifests record the fingerprint pieces.
  auto m = read_manifest(d, "two");
  ASSERT_TRUE(m["nodes"].contains("c"));
  EXPECT_EQ(m["nodes"]["c"]["inputs"].size(), 2u);
  EXPECT_EQ(m["nodes"]["c"]["outputs"]["two/c.txt"]["size"], 8);
}

TEST(e2e_engine, a_parameter_change_reruns_its_node_and_dependents_only) {
  fs::path d = fresh_dir("params");
  run(d, diamond(), 2, "r1");
  RunSummary s = run(d, diamond("a=2"), 2, "r2");
  EXPECT_EQ(ran_in(d, {"one", "two"}, "r2"), (std::set<std::string>{"a", "c"}));
  for (const auto& n : s.nodes)
    if (n.id == "a") { EXPECT_EQ(n.reason, "parameters changed"); }
}

TEST(e2e_engine, unchanged_output_content_stops_propagation) {
  fs::path d = fresh_dir("cutoff");
  run(d, diamond(), 1, "r1");
  // `b` reruns (new command) but writes the same bytes: `c` stays up to date.
  auto nodes = diamond();
  nodes[1].argv[2] = "mkdir -p one && printf 'B\\n' > one/b.txt";
  run(d, nodes, 1, "r2");
  EXPECT_EQ(ran_in(d, {"one", "two"}, "r2"), (std::set<std::string>{"b"}));
}

TEST(e2e_engine, missing_or_modified_outputs_are_rebuilt) {
  fs::path d = fresh_dir("tamper");
  run(d, diamond(), 2, "r1");
  fs::remove(d / "one/b.txt");
  write_file_atomic(d / "two/d.txt", "tampered\n");
  RunSummary s = run(d, diamond(), 2, "r2");
  EXPECT_EQ(ran_in(d, {"one", "two"}, "r2"), (std::set<std::string>{"b", "d"}));
  EXPECT_EQ(read_file(d / "two/d.txt"), "D\n");
}

TEST(e2e_engine, a_failure_blocks_its_dependents_and_lets_other_branches_finish) {
  fs::path d = fresh_dir("fail");
  auto nodes = diamond();
  nodes[1].argv[2] = "echo 'bad grammar at line 3' >&2; exit 2";
  RunSummary s = run(d, nodes, 2, "r1");
  EXPECT_EQ(outcome(s, "b"), Outcome::kFailed);
  EXPECT_EQ(outcome(s, "c"), Outcome::kBlocked);
  EXPECT_EQ(outcome(s, "a"), Outcome::kRan);
  EXPECT_EQ(outcome(s, "d"), Outcome::kRan);
  for (const auto& n : s.nodes)
    if (n.id == "b") {
      EXPECT_EQ(n.exit_code, 2);
      EXPECT_NE(read_file(d / n.log).find("bad grammar at line 3"), std::string::npos);
      EXPECT_NE(n.command.find("/bin/sh -c"), std::string::npos) << n.command;
    }
  EXPECT_FALSE(read_manifest(d, "one")["nodes"].contains("b"));
  // Fixed: the next run does exactly the unfinished work.
  RunSummary s2 = run(d, diamond(), 2, "r2");
  EXPECT_EQ(ran_in(d, {"one", "two"}, "r2"), (std::set<std::string>{"b", "c"}));
}

TEST(e2e_engine, a_node_that_does_not_write_its_output_fails) {
  fs::path d = fresh_dir("noout");
  RunSummary s = run(d, {sh("x", "one", "true", {"one/x.txt"})});
  EXPECT_EQ(outcome(s, "x"), Outcome::kFailed);
  EXPECT_NE(s.nodes[0].reason.find("did not write 'one/x.txt'"), std::string::npos);
}

TEST(e2e_engine, expansion_adds_nodes_that_feed_a_waiting_node) {
  fs::path d = fresh_dir("expand");
  auto make = [] {
    std::vector<Node> nodes;
    Node list = sh("list", "one", "mkdir -p one && printf 'p\\nq\\n' > one/list.txt", {"one/list.txt"});
    list.expand = [](const fs::path& ds) {
      std::vector<Node> more;
      std::ifstream in(ds / "one/list.txt");
      std::string w;
      while (in >> w) {
        Node n = sh("item/" + w, "items", "mkdir -p items && echo " + w + " > items/" + w + ".txt",
                    {"items/" + w + ".txt"});
        n.feeds = {"join"};
        more.push_back(n);
      }
      return more;
    };
    nodes.push_back(list);
    nodes.push_back(sh("join", "two", "mkdir -p two && cat items/*.txt > two/all.txt", {"two/all.txt"},
                       {"one/list.txt"}, {"list"}));
    return nodes;
  };
  RunSummary s = run(d, make(), 2, "r1");
  EXPECT_EQ(s.count(Outcome::kRan), 4) << Board::summary_table(s, {}, 0);
  EXPECT_EQ(read_file(d / "two/all.txt"), "p\nq\n");
  // The join's inputs now include the expanded outputs.
  auto rec = read_manifest(d, "two")["nodes"]["join"];
  EXPECT_TRUE(rec["inputs"].contains("items/p.txt"));
  RunSummary s2 = run(d, make(), 2, "r2");
  EXPECT_EQ(s2.count(Outcome::kSkipped), 4);
}

TEST(e2e_engine, dry_run_reports_stale_nodes_without_running) {
  fs::path d = fresh_dir("dry");
  run(d, diamond(), 2, "r1");
  EngineOptions o;
  o.dataset = d;
  o.dry_run = true;
  Engine e(o);
  for (auto& n : diamond("a=3")) e.add(std::move(n));
  RunSummary s = e.run();
  EXPECT_EQ(outcome(s, "a"), Outcome::kNotRun);
  EXPECT_EQ(outcome(s, "c"), Outcome::kNotRun);
  EXPECT_EQ(outcome(s, "b"), Outcome::kSkipped);
  EXPECT_EQ(outcome(s, "d"), Outcome::kSkipped);
  EXPECT_TRUE(ran_in(d, {"one", "two"}, "r1").count("a"));  // the record is untouched
}

TEST(e2e_engine, jobs_run_side_by_side) {
  fs::path d = fresh_dir("jobs");
  // Each node waits until the other has started: finishes only when both run at once.
  auto nodes = std::vector<Node>{
      sh("p", "one", "mkdir -p one && touch one/p.started && for i in $(seq 200); do [ -e one/q.started ] && break; sleep 0.01; done; [ -e one/q.started ] && echo ok > one/p.txt", {"one/p.txt"}),
      sh("q", "one", "mkdir -p one && touch one/q.started && for i in $(seq 200); do [ -e one/p.started ] && break; sleep 0.01; done; [ -e one/p.started ] && echo ok > one/q.txt", {"one/q.txt"})};
  RunSummary s = run(d, nodes, 2, "r1");
  EXPECT_EQ(s.count(Outcome::kRan), 2) << Board::summary_table(s, {}, 0);
}
