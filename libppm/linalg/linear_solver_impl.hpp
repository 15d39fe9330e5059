// Internal to libppm/linalg: factories of the two solver families behind
// make_linear_solver, and the timing helper they share. Not part of the public seam.
#pragma once

#include <memory>

#include "core/timer.hpp"
#include "linalg/linear_solver.hpp"

namespace ppm::linalg::detail {

/// CHOLMOD or UMFPACK (linear_solver_suitesparse.cpp, the only SuiteSparse includer).
std::unique_ptr<LinearSolver> make_direct_solver(const LinearSolverOptions& options);
/// Eigen CG or GMRES (linear_solver_iterative.cpp).
std::unique_ptr<LinearSolver> make_iterative_solver(const LinearSolverOptions& options);

/// The timer the solvers account with (core/timer.hpp).
using ppm::ScopedTimer;

}  // namespace ppm::linalg::detail
