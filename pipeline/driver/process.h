#pragma once
// Child processes of the driver: one stage invocation per graph node.
//
// A child runs in its own process group (so a terminal's Ctrl-C reaches only the driver,
// which then stops every child in order), with SIGINT/SIGTERM unblocked, stdin from
// /dev/null and stdout + stderr appended to a log file. On Linux it also gets
// PR_SET_PDEATHSIG = SIGKILL, so a driver killed with SIGKILL takes its children with it
// and a rerun never races with orphans still writing.
//
// Thread-safety: spawn()/wait() may be called from any thread; the registry of running
// children is shared and guarded.

#include <filesystem>
#include <string>
#include <vector>

namespace sylva::driver {

struct ProcessResult {
  int exit_code = 0;   // the child's exit status, or 128 + signal when it was killed
  bool signalled = false;
  double seconds = 0;  // wall time
};

// Runs `argv` (argv[0] = executable path) in `cwd`, appending its output to `log_file`
// (created with parent directories), and waits for it. Throws IoError when the process
// cannot be started.
// `env` entries ("NAME=value") are set in the child on top of the driver's environment.
ProcessResult run_process(const std::vector<std::string>& argv, const std::filesystem::path& cwd,
                          const std::filesystem::path& log_file,
                          const std::vector<std::string>& env = {});

// Sends `sig` to every running child's process group (the driver's interrupt handler).
void signal_children(int sig);
// Number of children currently running.
int running_children();

// Quotes one word for a POSIX shell when needed ("a b" → 'a b').
std::string shell_quote(const std::string& word);
// The command line a user can paste to rerun a node by hand.
std::string shell_command(const std::vector<std::string>& argv, const std::filesystem::path& cwd);

// The last `max_lines` lines of a file (at most 64 KiB read), "" when unreadable.
std::string tail_of_file(const std::filesystem::path& file, int max_lines);

}  // namespace sylva::driver
