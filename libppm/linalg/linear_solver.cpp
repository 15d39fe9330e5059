// make_linear_solver: validates the options and picks the solver family.
#include <string>

#include "core/error.hpp"
#include "linalg/linear_solver_impl.hpp"
#include "linalg/preconditioned_cg.hpp"

namespace ppm::linalg {

void LinearSolver::solve_operator(const LinearOperator&, std::span<const std::uint8_t>, double,
                                  std::span<const double>, std::span<double>, double) {
  throw NumericalError(name() + ": needs the assembled matrix (no matrix-free solve)");
}

std::unique_ptr<LinearSolver> make_linear_solver(const LinearSolverOptions& options) {
  if (!(options.rtol > 0.0 && options.rtol < 1.0))
    throw InputError("",
                     "linear solver: rtol must lie in (0, 1), got " + std::to_string(options.rtol));
  if (options.max_iterations < 1)
    throw InputError("", "linear solver: max_iterations must be >= 1, got " +
                             std::to_string(options.max_iterations));
  switch (options.kind) {
    case LinearSolverKind::cholmod:
    case LinearSolverKind::umfpack:
    case LinearSolverKind::cholmod_symmetric:
      return detail::make_direct_solver(options);
    case LinearSolverKind::cg:
    case LinearSolverKind::gmres:
      return detail::make_iterative_solver(options);
    case LinearSolverKind::pcg_bond:
      return std::make_unique<BondPreconditionedCg>(options);
  }
  throw InputError("",
                   "linear solver: unknown kind (valid: cholmod, umfpack, cg, gmres, pcg_bond, "
                   "cholmod_symmetric)");
}

}  // namespace ppm::linalg
