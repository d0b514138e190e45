#pragma once
// SIGINT/SIGTERM handling for stages and the driver.
//
// install_interrupt_handling() blocks both signals in the calling thread (so every thread
// created afterwards, TBB workers included, inherits the mask) and starts one watcher
// thread that waits for them with sigwait(). On a signal it marks the process interrupted,
// runs the registered callbacks (the driver stops its children and removes their partial
// outputs), removes every registered temporary file and exits with 130 (SIGINT) or 143
// (SIGTERM). Call it first thing in main().
//
// Why the rest of the process cooperates: the other threads keep running while the
// watcher cleans up. A thread that would create a temporary after the signal blocks
// instead (create_temp_file), so no temporary appears after the final sweep; and a
// process ends through exit_process(), which, once a signal is being handled, waits for
// the watcher's exit code instead of returning a success that did not happen.

#include <filesystem>
#include <functional>

namespace sylva {

void install_interrupt_handling();

// Creates the empty file `p` (O_EXCL) and registers it for removal on interrupt, both under
// the lock the watcher takes, so a temporary either exists and is registered or was never
// made. Once an interrupt is being handled it never returns (the watcher exits the
// process). Returns false with errno set when the file cannot be created.
bool create_temp_file(const std::filesystem::path& p);
// Temporary files to delete if the process is interrupted (create_temp_file registers).
void register_temp_file(const std::filesystem::path& p);
void unregister_temp_file(const std::filesystem::path& p);

// Called from the watcher thread before exit (e.g. to forward the signal to children).
void on_interrupt(std::function<void(int signal)> callback);

// The signal being handled (SIGINT or SIGTERM), or 0.
int interrupt_signal();

// Ends the process with `code` (after flushing stdio), or, when a signal is being handled,
// waits for the watcher to end it with 128 + signal. Skips static destructors, which
// would race the watcher thread.
[[noreturn]] void exit_process(int code);

}  // namespace sylva
