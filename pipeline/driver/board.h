#pragma once
// The driver's console output: one progress line per stage (done/total nodes and an ETA),
// redrawn in place on a terminal and printed as plain lines otherwise, then a summary
// table (nodes run/skipped/failed, time and output size per stage).

#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "pipeline/driver/engine.h"

namespace sylva::driver {

class Board : public Observer {
 public:
  // `stage_order` fixes the line order; `tty` -1 = detect from the stream.
  Board(std::FILE* stream, std::vector<std::string> stage_order, int jobs, int tty = -1,
        bool quiet = false);
  void total_changed(const std::string& stage, int total) override;
  void node_started(const std::string& stage, const std::string& id) override;
  void node_finished(const NodeReport& report) override;
  // Final redraw (terminal mode).
  void finish();

  // The summary table of a run (also used by the benchmark and tests).
  static std::string summary_table(const RunSummary& summary,
                                   const std::vector<std::string>& stage_order,
                                   double wall_seconds);

 private:
  struct Line {
    int total = 0, done = 0, ran = 0, running = 0;
    double busy_seconds = 0;  // sum of the wall times of nodes that ran
    std::chrono::steady_clock::time_point first_start{};
    bool started = false;
    std::chrono::steady_clock::time_point last_print{};
  };
  std::string text(const std::string& stage, const Line& l) const;
  void redraw();
  void print_plain(const std::string& stage, bool force);

  std::FILE* out_;
  std::vector<std::string> order_;
  std::map<std::string, Line> lines_;
  int jobs_;
  bool tty_;
  bool quiet_;
  int drawn_ = 0;
};

std::string human_bytes(uint64_t bytes);

}  // namespace sylva::driver
