#include "pipeline/driver/board.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace sylva::driver {

std::string human_bytes(uint64_t b) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double v = static_cast<double>(b);
  int u = 0;
  while (v >= 1024 && u < 4) v /= 1024, ++u;
  char buf[32];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", v, units[u]);
  return buf;
}

static std::string seconds_text(double s) {
  char buf[32];
  if (s < 60) std::snprintf(buf, sizeof buf, "%.1fs", s);
  else std::snprintf(buf, sizeof buf, "%dm%02ds", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  return buf;
}

Board::Board(std::FILE* stream, std::vector<std::string> stage_order, int jobs, int tty, bool quiet)
    : out_(stream), order_(std::move(stage_order)), jobs_(std::max(1, jobs)), quiet_(quiet) {
  tty_ = tty < 0 ? isatty(fileno(stream)) != 0 : tty != 0;
}

void Board::total_changed(const std::string& stage, int total) {
  if (std::find(order_.begin(), order_.end(), stage) == order_.end()) order_.push_back(stage);
  lines_[stage].total = total;
  if (tty_) redraw();
}

void Board::node_started(const std::string& stage, const std::string&) {
  Line& l = lines_[stage];
  if (!l.started) {
    l.started = true;
    l.first_start = std::chrono::steady_clock::now();
  }
  l.running++;
  if (tty_) redraw();
}

void Board::node_finished(const NodeReport& r) {
  Line& l = lines_[r.stage];
  l.done++;
  if (r.outcome == Outcome::kRan || r.outcome == Outcome::kFailed) {
    l.running = std::max(0, l.running - 1);
    l.ran++;
    l.busy_seconds += r.seconds;
  }
  if (quiet_) return;
  if (r.outcome == Outcome::kFailed) {
    if (tty_ && drawn_) {
      std::fprintf(out_, "\x1b[%dA\x1b[J", drawn_);
      drawn_ = 0;
    }
    std::fprintf(out_, "FAILED %s (%s)\n  log: %s\n", r.id.c_str(), r.reason.c_str(),
                 r.log.c_str());
  }
  if (tty_) redraw();
  else print_plain(r.stage, l.done == l.total);
}

std::string Board::text(const std::string& stage, const Line& l) const {
  std::ostringstream s;
  char head[64];
  std::snprintf(head, sizeof head, "%-10s %4d/%-4d", stage.c_str(), l.done, l.total);
  s << head;
  if (tty_) {
    int width = 24;
    int filled = l.total ? width * l.done / l.total : 0;
    s << " [" << std::string(static_cast<size_t>(filled), '#')
      << std::string(static_cast<size_t>(width - filled), '.') << "]";
  }
  if (l.done == l.total) {
    s << "  done";
  } else if (l.ran > 0) {
    // ETA: mean node time × nodes left / jobs (nodes of one stage run side by side).
    double mean = l.busy_seconds / l.ran;
    double eta = mean * (l.total - l.done) / jobs_;
    s << "  ETA " << seconds_text(eta);
  } else if (l.running > 0) {
    s << "  running";
  }
  return s.str();
}

void Board::redraw() {
  if (quiet_) return;
  std::string buf;
  if (drawn_) buf += "\x1b[" + std::to_string(drawn_) + "A";
  int n = 0;
  for (const auto& st : order_) {
    auto it = lines_.find(st);
    if (it == lines_.end() || it->second.total == 0) continue;
    buf += "\r\x1b[K" + text(st, it->second) + "\n";
    ++n;
  }
  std::fputs(buf.c_str(), out_);
  std::fflush(out_);
  drawn_ = n;
}

void Board::print_plain(const std::string& stage, bool force) {
  Line& l = lines_[stage];
  auto now = std::chrono::steady_clock::now();
  if (!force && now - l.last_print < std::chrono::seconds(2)) return;
  l.last_print = now;
  std::fprintf(out_, "%s\n", text(stage, l).c_str());
  std::fflush(out_);
}

void Board::finish() {
  if (tty_ && !quiet_) redraw();
}

std::string Board::summary_table(const RunSummary& sum, const std::vector<std::string>& order,
                                 double wall) {
  struct Row {
    int ran = 0, skipped = 0, failed = 0, other = 0;
    double seconds = 0;
    uint64_t bytes = 0;
  };
  std::map<std::string, Row> rows;
  std::vector<std::string> stages = order;
  for (const auto& n : sum.nodes) {
    if (std::find(stages.begin(), stages.end(), n.stage) == stages.end()) stages.push_back(n.stage);
    Row& r = rows[n.stage];
    switch (n.outcome) {
      case Outcome::kRan: r.ran++; break;
      case Outcome::kSkipped: r.skipped++; break;
      case Outcome::kFailed: r.failed++; break;
      default: r.other++; break;
    }
    r.seconds += n.seconds;
    r.bytes += n.output_bytes;
  }
  std::ostringstream s;
  char line[160];
  std::snprintf(line, sizeof line, "%-10s %6s %8s %7s %8s %10s %11s\n", "stage", "ran",
                "skipped", "failed", "not run", "cpu time", "output");
  s << line;
  Row total;
  for (const auto& st : stages) {
    auto it = rows.find(st);
    if (it == rows.end()) continue;
    const Row& r = it->second;
    std::snprintf(line, sizeof line, "%-10s %6d %8d %7d %8d %10s %11s\n", st.c_str(), r.ran,
                  r.skipped, r.failed, r.other, seconds_text(r.seconds).c_str(),
                  human_bytes(r.bytes).c_str());
    s << line;
    total.ran += r.ran, total.skipped += r.skipped, total.failed += r.failed,
        total.other += r.other, total.seconds += r.seconds, total.bytes += r.bytes;
  }
  std::snprintf(line, sizeof line, "%-10s %6d %8d %7d %8d %10s %11s\n", "total", total.ran,
                total.skipped, total.failed, total.other, seconds_text(total.seconds).c_str(),
                human_bytes(total.bytes).c_str());
  s << line;
  s << "wall time " << seconds_text(wall) << "\n";
  return s.str();
}

}  // namespace sylva::driver
