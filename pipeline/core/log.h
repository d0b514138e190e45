#pragma once
// Logging to stderr. stdout is reserved for a stage's data (text module strings, the
// stdin-mode JSON lines), so nothing here ever writes to it. Thread-safe: each message
// is written with one write().

#include <sstream>
#include <string>
#include <string_view>

namespace sylva::log {

enum class Level { kError = 0, kWarn = 1, kInfo = 2, kDebug = 3 };

void set_level(Level level);
Level level();
// "error", "warn", "info", "debug"; returns false for anything else.
bool parse_level(std::string_view name, Level& out);
// Program name printed before every line ("sylva-lsystem: ...").
void set_program(std::string name);

void write(Level level, std::string_view message);

template <class... Args> std::string concat(const Args&... args) {
  std::ostringstream s;
  (s << ... << args);
  return s.str();
}

template <class... Args> void error(const Args&... a) { write(Level::kError, concat(a...)); }
template <class... Args> void warn(const Args&... a) {
  if (level() >= Level::kWarn) write(Level::kWarn, concat(a...));
}
template <class... Args> void info(const Args&... a) {
  if (level() >= Level::kInfo) write(Level::kInfo, concat(a...));
}
template <class... Args> void debug(const Args&... a) {
  if (level() >= Level::kDebug) write(Level::kDebug, concat(a...));
}

}  // namespace sylva::log
