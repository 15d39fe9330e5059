// Internal to libppm/linalg: factories of the two solver families behind
// make_linear_solver, and the timing helper they share. Not part of the public seam.
#pragma once

#include <chrono>
#include <memory>

#include "linalg/linear_solver.hpp"

namespace ppm::linalg::detail {

/// CHOLMOD or UMFPACK (linear_solver_suitesparse.cpp, the only SuiteSparse includer).
std::unique_ptr<LinearSolver> make_direct_solver(const LinearSolverOptions& options);
/// Eigen CG or GMRES (linear_solver_iterative.cpp).
std::unique_ptr<LinearSolver> make_iterative_solver(const LinearSolverOptions& options);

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

}  // namespace ppm::linalg::detail
