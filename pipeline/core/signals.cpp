#include "pipeline/core/signals.h"

#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

namespace sylva {

namespace {
// Guards the temporaries, the callbacks and the two flags below. Never destroyed (the
// watcher may use it while the main thread is exiting).
std::mutex& g_mutex = *new std::mutex;
std::atomic<int> g_signal{0};  // set once, by the watcher, under g_mutex
bool g_exiting = false;        // exit_process() has decided the exit code
std::set<std::filesystem::path>& temps() {
  static auto* s = new std::set<std::filesystem::path>;
  return *s;
}
std::vector<std::function<void(int)>>& callbacks() {
  static auto* v = new std::vector<std::function<void(int)>>;
  return *v;
}

[[noreturn]] void wait_for_watcher() {
  for (;;) ::pause();  // the watcher calls _exit
}
}  // namespace

bool create_temp_file(const std::filesystem::path& p) {
  std::unique_lock lock(g_mutex);
  if (g_signal.load() != 0) {
    lock.unlock();
    wait_for_watcher();
  }
  int fd = ::open(p.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return false;
  ::close(fd);
  temps().insert(p);
  return true;
}

void register_temp_file(const std::filesystem::path& p) {
  std::lock_guard lock(g_mutex);
  temps().insert(p);
}

void unregister_temp_file(const std::filesystem::path& p) {
  std::lock_guard lock(g_mutex);
  temps().erase(p);
}

void on_interrupt(std::function<void(int)> callback) {
  std::lock_guard lock(g_mutex);
  callbacks().push_back(std::move(callback));
}

int interrupt_signal() { return g_signal.load(); }

void exit_process(int code) {
  std::cout.flush();
  std::cerr.flush();
  std::fflush(nullptr);
  std::unique_lock lock(g_mutex);
  if (g_signal.load() != 0) {
    lock.unlock();
    wait_for_watcher();
  }
  g_exiting = true;  // a signal from now on finds the work done and is ignored
  ::_exit(code);
}

void install_interrupt_handling() {
  static std::once_flag once;
  std::call_once(once, [] {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    std::thread([set] {
      int sig = 0;
      while (sigwait(&set, &sig) != 0) {
      }
      std::vector<std::function<void(int)>> cbs;
      {
        std::lock_guard lock(g_mutex);
        if (g_exiting) return;  // the process is ending with its own, complete result
        g_signal.store(sig);
        cbs = callbacks();
      }
      for (auto& cb : cbs) cb(sig);
      // The final sweep holds the lock until _exit: no temporary can be created after it.
      g_mutex.lock();
      for (const auto& p : temps()) {
        std::error_code ec;
        std::filesystem::remove(p, ec);
      }
      static const char msg[] = "interrupted: partial outputs removed\n";
      (void)!write(2, msg, sizeof msg - 1);
      ::_exit(128 + sig);
    }).detach();
  });
}

}  // namespace sylva
