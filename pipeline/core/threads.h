#pragma once
// `--threads N` for every stage: one tbb::global_control for the whole process.
// N <= 0 means "all hardware threads". Parallel algorithms take a grain size and give the
// same result for any N (see rng.h): the thread count changes speed, never output.

#include <memory>

#include <tbb/global_control.h>

namespace sylva {

class ThreadControl {
 public:
  explicit ThreadControl(int threads);
  ~ThreadControl();
  int threads() const { return threads_; }

 private:
  int threads_;
  std::unique_ptr<tbb::global_control> control_;
};

int hardware_threads();

}  // namespace sylva
