#include "pipeline/core/threads.h"

#include <tbb/global_control.h>
#include <tbb/info.h>

namespace sylva {

int hardware_threads() { return tbb::info::default_concurrency(); }

ThreadControl::ThreadControl(int threads)
    : threads_(threads > 0 ? threads : hardware_threads()),
      control_(std::make_unique<tbb::global_control>(
          tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads_))) {}

ThreadControl::~ThreadControl() = default;

}  // namespace sylva
