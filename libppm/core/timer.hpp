// Wall-time accounting for the run log and the benchmarks (never for decisions: timings
// are not deterministic).
#pragma once

#include <chrono>

namespace ppm {

/// Adds the wall time since construction (std::chrono::steady_clock, seconds) to
/// `accumulator` on destruction, so a throwing phase is still counted.
class ScopedTimer {
 public:
  explicit ScopedTimer(double& accumulator)
      : accumulator_(accumulator), start_(std::chrono::steady_clock::now()) {}
  ~ScopedTimer() {
    accumulator_ +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  double& accumulator_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace ppm
