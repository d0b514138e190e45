#pragma once
// Progress reporting on stderr: a redrawn bar on a terminal, a plain line every few
// seconds otherwise (logs, CI, farm tasks). Thread-safe: advance() is a relaxed atomic add
// plus, at most every 100 ms, a redraw by whichever thread gets there.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace sylva {

class Progress {
 public:
  Progress(std::string label, uint64_t total);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void advance(uint64_t n = 1);
  void set_total(uint64_t total);
  // Prints the final state (once).
  void finish();

  // Global switch (--quiet, tests).
  static void set_enabled(bool enabled);
  // Overrides terminal detection (tests).
  static void force_tty(int tty);  // -1 auto, 0 no, 1 yes

 private:
  void report(bool final);
  std::string line(uint64_t done, double elapsed) const;

  std::string label_;
  std::atomic<uint64_t> total_, done_{0};
  std::chrono::steady_clock::time_point start_;
  std::atomic<int64_t> last_report_ns_{0};
  std::mutex mutex_;
  bool tty_;
  bool finished_ = false;
  int64_t interval_ns_;
};

}  // namespace sylva
