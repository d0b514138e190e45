#include "pipeline/core/log.h"

#include <unistd.h>

#include <atomic>
#include <mutex>

namespace sylva::log {

namespace {
std::atomic<Level> g_level{Level::kInfo};
std::mutex g_program_mutex;
std::string g_program = "sylva";
}  // namespace

void set_level(Level l) { g_level = l; }
Level level() { return g_level; }

bool parse_level(std::string_view name, Level& out) {
  if (name == "error") return out = Level::kError, true;
  if (name == "warn") return out = Level::kWarn, true;
  if (name == "info") return out = Level::kInfo, true;
  if (name == "debug") return out = Level::kDebug, true;
  return false;
}

void set_program(std::string name) {
  std::lock_guard lock(g_program_mutex);
  g_program = std::move(name);
}

void write(Level l, std::string_view message) {
  std::string line;
  {
    std::lock_guard lock(g_program_mutex);
    line = g_program;
  }
  switch (l) {
    case Level::kError: line += ": error: "; break;
    case Level::kWarn: line += ": warning: "; break;
    case Level::kInfo: line += ": "; break;
    case Level::kDebug: line += ": debug: "; break;
  }
  line += message;
  if (line.empty() || line.back() != '\n') line += '\n';
  size_t off = 0;
  while (off < line.size()) {
    ssize_t n = ::write(2, line.data() + off, line.size() - off);
    if (n <= 0) break;
    off += static_cast<size_t>(n);
  }
}

}  // namespace sylva::log
