#pragma once
// SIGINT/SIGTERM handling for stages and the driver.
//
// install_interrupt_handling() blocks both signals in the calling thread (so every thread
// created afterwards, TBB workers included, inherits the mask) and starts one watcher
// thread that waits for them with sigwait(). On a signal it removes every registered
// temporary file, runs registered callbacks (the driver stops its children), and exits
// with 130 (SIGINT) or 143 (SIGTERM). Call it first thing in main().

#include <filesystem>
#include <functional>

namespace sylva {

void install_interrupt_handling();

// Temporary files to delete if the process is interrupted (used by AtomicPath).
void register_temp_file(const std::filesystem::path& p);
void unregister_temp_file(const std::filesystem::path& p);

// Called from the watcher thread before exit (e.g. to forward the signal to children).
void on_interrupt(std::function<void(int signal)> callback);

}  // namespace sylva
