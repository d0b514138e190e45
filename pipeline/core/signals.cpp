#include "pipeline/core/signals.h"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <mutex>
#include <set>
#include <thread>
#include <vector>

namespace sylva {

namespace {
std::mutex g_mutex;
std::set<std::filesystem::path>& temps() {
  static std::set<std::filesystem::path> s;
  return s;
}
std::vector<std::function<void(int)>>& callbacks() {
  static std::vector<std::function<void(int)>> v;
  return v;
}
}  // namespace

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
        for (const auto& p : temps()) {
          std::error_code ec;
          std::filesystem::remove(p, ec);
        }
        temps().clear();
        cbs = callbacks();
      }
      for (auto& cb : cbs) cb(sig);
      static const char msg[] = "interrupted: partial outputs removed\n";
      (void)!write(2, msg, sizeof msg - 1);
      _exit(128 + sig);
    }).detach();
  });
}

}  // namespace sylva
