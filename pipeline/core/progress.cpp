#include "pipeline/core/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace sylva {

namespace {
std::atomic<bool> g_enabled{true};
std::atomic<int> g_force_tty{-1};

std::string format_seconds(double s) {
  char buf[32];
  if (s < 60) std::snprintf(buf, sizeof buf, "%.0fs", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%dm%02ds", int(s) / 60, int(s) % 60);
  else std::snprintf(buf, sizeof buf, "%dh%02dm", int(s) / 3600, (int(s) / 60) % 60);
  return buf;
}
}  // namespace

void Progress::set_enabled(bool enabled) { g_enabled = enabled; }
void Progress::force_tty(int tty) { g_force_tty = tty; }

Progress::Progress(std::string label, uint64_t total)
    : label_(std::move(label)), total_(total), start_(std::chrono::steady_clock::now()) {
  int f = g_force_tty;
  tty_ = f >= 0 ? f == 1 : isatty(2) == 1;
  interval_ns_ = tty_ ? 100'000'000LL : 5'000'000'000LL;
}

Progress::~Progress() { finish(); }

void Progress::set_total(uint64_t total) { total_ = total; }

void Progress::advance(uint64_t n) {
  done_.fetch_add(n, std::memory_order_relaxed);
  if (!g_enabled) return;
  int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                    std::chrono::steady_clock::now() - start_).count();
  int64_t last = last_report_ns_.load(std::memory_order_relaxed);
  if (now - last < interval_ns_) return;
  if (!last_report_ns_.compare_exchange_strong(last, now)) return;  // another thread reports
  report(false);
}

std::string Progress::line(uint64_t done, double elapsed) const {
  uint64_t total = total_;
  char buf[256];
  double frac = total ? double(done) / double(total) : 1.0;
  std::string eta;
  if (done > 0 && done < total) eta = ", ETA " + format_seconds(elapsed / frac - elapsed);
  if (tty_) {
    const int width = 30;
    int filled = static_cast<int>(std::lround(frac * width));
    std::string bar(static_cast<size_t>(filled), '#');
    bar.append(static_cast<size_t>(width - filled), '.');
    std::snprintf(buf, sizeof buf, "\r%s [%s] %llu/%llu %3.0f%%%s   ", label_.c_str(),
                  bar.c_str(), (unsigned long long)done, (unsigned long long)total, frac * 100,
                  eta.c_str());
  } else {
    std::snprintf(buf, sizeof buf, "%s: %llu/%llu (%.0f%%)%s, %s elapsed\n", label_.c_str(),
                  (unsigned long long)done, (unsigned long long)total, frac * 100, eta.c_str(),
                  format_seconds(elapsed).c_str());
  }
  return buf;
}

void Progress::report(bool final) {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::string s = line(done_.load(), elapsed);
  if (final && tty_) s += "\n";
  (void)!write(2, s.data(), s.size());
  if (final) finished_ = true;
}

void Progress::finish() {
  if (!g_enabled) return;
  // Short tasks on a log (not a terminal) stay silent: one line per stage is enough.
  double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (!tty_ && elapsed < 1.0 && last_report_ns_ == 0) {
    std::lock_guard lock(mutex_);
    finished_ = true;
    return;
  }
  report(true);
}

}  // namespace sylva
