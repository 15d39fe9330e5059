// The one seam between libppm and sparse linear algebra: analyze / factorize / solve.
// Only linear_solver_suitesparse.cpp includes SuiteSparse.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>

#include "linalg/csr_matrix.hpp"

namespace ppm::linalg {

enum class LinearSolverKind {
  cholmod,  ///< sparse Cholesky (SPD); supernodal, OpenBLAS
  umfpack,  ///< sparse LU (general)
  cg,       ///< preconditioned conjugate gradients (SPD), Eigen
  gmres,    ///< preconditioned GMRES (general), Eigen
  /// CG preconditioned by a caller-supplied SPD matrix factorized once by CHOLMOD (the
  /// bond-based delta-stencil stiffness for 3D correspondence tangents, issue 8);
  /// linalg/preconditioned_cg.hpp. Needs set_preconditioner_matrix() before factorize().
  pcg_bond,
  /// CHOLMOD on the symmetric part (A + A^T) / 2 of a structurally symmetric, nearly
  /// symmetric A (the undrained coupled mechanical tangent): a preconditioner, not A's
  /// inverse (factors_exactly() false), for GMRES on A. CHOLMOD's supernodal solve is
  /// ~4x faster than UMFPACK's on the same 2D tangent. Falls back to UMFPACK on A (then
  /// exact) when the symmetric part is not positive definite, or A's pattern is not
  /// symmetric.
  cholmod_symmetric,
};

enum class Preconditioner { jacobi, ilu };

/// y = A x for a matrix given only by its product (both of length n).
using LinearOperator = std::function<void(std::span<const double> x, std::span<double> y)>;

struct LinearSolverOptions {
  LinearSolverKind kind = LinearSolverKind::cholmod;
  Preconditioner preconditioner = Preconditioner::ilu;
  double rtol = 1e-10;  ///< iterative solvers: relative residual
  int max_iterations = 2000;
  int threads = 1;  ///< OpenBLAS threads, set process-wide by the direct solvers; < 1: untouched
  /// CHOLMOD: apply_inverse() (the preconditioner application of GMRES and of the bond
  /// preconditioner's CG) sweeps a single-precision copy of the supernodal factor on up to
  /// two threads (threads >= 2); false: CHOLMOD's double solve, as solve() always is.
  bool single_precision_preconditioner = true;
};

struct LinearSolveStats {
  int iterations = 0;       ///< iterative solvers; 0 for direct
  double residual = 0.0;    ///< final relative residual (iterative) or 0
  long analyses = 0;        ///< symbolic analyses so far
  long factorizations = 0;  ///< numeric factorizations so far
  double analyze_seconds = 0, factorize_seconds = 0, solve_seconds = 0;
  /// Direct solvers: flops of the current factorization and of one solve with it (2 per
  /// stored factor entry per triangular sweep); deterministic, unlike the timings.
  double factorization_flops = 0, solve_flops = 0;
};

/// A linear solver for a fixed sparsity pattern. analyze() once per pattern,
/// factorize() whenever the values change, solve() any number of times. A singular
/// or indefinite matrix (for cholmod) throws ppm::NumericalError naming the solver.
class LinearSolver {
 public:
  virtual ~LinearSolver() = default;
  virtual void analyze(const CsrMatrix& a) = 0;
  virtual void factorize(const CsrMatrix& a) = 0;
  virtual void solve(std::span<const double> b, std::span<double> x) = 0;
  virtual const LinearSolveStats& stats() const = 0;
  virtual std::string name() const = 0;
  /// True for the direct factorizations (CHOLMOD, UMFPACK): solve() applies the exact
  /// inverse of the factorized matrix, so it can precondition Krylov on a nearby matrix
  /// (linalg/krylov.hpp; Newton's factorization reuse).
  virtual bool is_direct() const { return false; }
  /// False when the factorized matrix is only near the one given (cholmod_symmetric):
  /// solve() then applies a preconditioner, and Newton solves every system by GMRES on
  /// the given matrix (solver/newton.hpp). True for every other solver.
  virtual bool factors_exactly() const { return true; }
  /// x = M^-1 b with the factorization as it is, without iterative refinement: the
  /// preconditioner application of linalg/krylov.hpp (the Krylov method corrects).
  virtual void apply_inverse(std::span<const double> b, std::span<double> x) { solve(b, x); }
  /// True for the solvers that can solve with a matrix given only by its product
  /// (pcg_bond: CG needs A x, the preconditioner is its own matrix): solve_operator().
  virtual bool solves_operators() const { return false; }
  /// Solves A x = b with A given by `apply`, to ||b - A x|| <= rtol ||b||. The rows
  /// flagged in `eliminated` are Dirichlet rows as linalg::apply_dirichlet leaves them
  /// (A's row and column zero but the diagonal `diag`); apply must honour that. Analyze
  /// and factorize are not needed. ppm::NumericalError when it does not converge, or for
  /// a solver without solves_operators().
  virtual void solve_operator(const LinearOperator& apply, std::span<const std::uint8_t> eliminated,
                              double diag, std::span<const double> b, std::span<double> x,
                              double rtol);
};

std::unique_ptr<LinearSolver> make_linear_solver(const LinearSolverOptions& options);

}  // namespace ppm::linalg
