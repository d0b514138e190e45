#pragma once
// Runs a shell command for the tests that drive the stage executables: its stdout (append
// " 2>&1" to the command for stderr too) and its exit status.

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace sylva::test {

// Returns the exit code (128 + signal when killed, -1 when the shell could not start);
// the command's stdout goes to `out` when given.
inline int run_command(const std::string& command, std::string* out = nullptr) {
  FILE* p = ::popen(command.c_str(), "r");
  if (!p) return -1;
  std::array<char, 4096> buf;
  std::string text;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) text.append(buf.data(), n);
  const int st = ::pclose(p);
  if (out) *out = std::move(text);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

}  // namespace sylva::test
