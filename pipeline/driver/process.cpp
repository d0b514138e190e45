#include "pipeline/driver/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <mutex>
#include <set>

#include "pipeline/core/error.h"

namespace sylva::driver {

namespace fs = std::filesystem;

namespace {
std::mutex g_mutex;
std::set<pid_t>& children() {
  static std::set<pid_t> s;
  return s;
}
}  // namespace

ProcessResult run_process(const std::vector<std::string>& argv, const fs::path& cwd,
                          const fs::path& log_file, const std::vector<std::string>& env) {
  if (argv.empty()) throw InternalError("run_process: empty command");
  std::error_code ec;
  fs::create_directories(log_file.parent_path(), ec);
  int log_fd = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0)
    throw IoError("cannot open log file '" + log_file.string() + "': " + std::strerror(errno));
  int null_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  // Everything the child touches is prepared before fork(): after it only
  // async-signal-safe calls are allowed (the driver is multithreaded).
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  // The child's environment: ours, with the `env` entries replacing same-named ones.
  std::vector<std::string> env_text;
  for (char** e = environ; e && *e; ++e) {
    std::string entry(*e);
    std::string name = entry.substr(0, entry.find('='));
    bool replaced = false;
    for (const auto& x : env) replaced = replaced || x.substr(0, x.find('=')) == name;
    if (!replaced) env_text.push_back(std::move(entry));
  }
  for (const auto& x : env) env_text.push_back(x);
  std::vector<char*> envp;
  for (auto& e : env_text) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::string dir = cwd.string();
  pid_t parent = getpid();
  auto start = std::chrono::steady_clock::now();
  pid_t pid;
  {
    // Registering under the lock means signal_children() never misses a child that has
    // been forked but not yet recorded.
    std::lock_guard lock(g_mutex);
    pid = fork();
    if (pid == 0) {
      setpgid(0, 0);
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(137);  // the driver died before prctl took effect
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      signal(SIGINT, SIG_DFL);
      signal(SIGTERM, SIG_DFL);
      signal(SIGPIPE, SIG_DFL);
      if (null_fd >= 0) dup2(null_fd, 0);
      dup2(log_fd, 1);
      dup2(log_fd, 2);
      if (chdir(dir.c_str()) != 0) {
        static const char msg[] = "sylva: cannot enter the dataset directory\n";
        (void)!write(2, msg, sizeof msg - 1);
        _exit(127);
      }
      execve(args[0], args.data(), envp.data());
      static const char msg[] = "sylva: cannot execute the stage program\n";
      (void)!write(2, msg, sizeof msg - 1);
      _exit(127);
    }
    if (pid > 0) {
      setpgid(pid, pid);  // also from the parent: no window in which the group is missing
      children().insert(pid);
    }
  }
  int fork_errno = errno;
  ::close(log_fd);
  if (null_fd >= 0) ::close(null_fd);
  if (pid < 0) throw IoError(std::string("cannot start a process: ") + std::strerror(fork_errno));

  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  {
    std::lock_guard lock(g_mutex);
    children().erase(pid);
  }
  ProcessResult r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (WIFEXITED(status)) {
    r.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    r.signalled = true;
    r.exit_code = 128 + WTERMSIG(status);
  } else {
    r.exit_code = 1;
  }
  return r;
}

void signal_children(int sig) {
  std::lock_guard lock(g_mutex);
  for (pid_t p : children()) kill(-p, sig);
}

int running_children() {
  std::lock_guard lock(g_mutex);
  return static_cast<int>(children().size());
}

std::string shell_quote(const std::string& w) {
  if (!w.empty() && w.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                        "0123456789-_./=:,+@%") == std::string::npos)
    return w;
  std::string q = "'";
  for (char c : w) {
    if (c == '\'') q += "'\\''";
    else q += c;
  }
  return q + "'";
}

std::string shell_command(const std::vector<std::string>& argv, const fs::path& cwd) {
  std::string s = "(cd " + shell_quote(cwd.string()) + " &&";
  for (const auto& a : argv) s += " " + shell_quote(a);
  return s + ")";
}

std::string tail_of_file(const fs::path& file, int max_lines) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return "";
  in.seekg(0, std::ios::end);
  std::streamoff size = in.tellg();
  std::streamoff from = size > 65536 ? size - 65536 : 0;
  in.seekg(from);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!text.empty() && text.back() == '\n') text.pop_back();
  size_t pos = text.size();
  int lines = 0;
  while (pos > 0) {
    size_t nl = text.rfind('\n', pos - 1);
    if (nl == std::string::npos) { pos = 0; break; }
    if (++lines == max_lines) { pos = nl + 1; break; }
    pos = nl;
  }
  return text.substr(pos);
}

}  // namespace sylva::driver
