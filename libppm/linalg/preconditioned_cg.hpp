// Conjugate gradients preconditioned by the direct factorization of an auxiliary SPD
// matrix (issue 8): for the 3D correspondence tangent A (2 delta stencil, ~2 700 entries
// per row at m = 3, too dense to factor), the preconditioner is the bond-based
// delta-stencil stiffness P (physics/bond_stiffness.hpp), factorized once by CHOLMOD
// through the LinearSolver seam and reused for every Newton iteration and time step
// until the caller hands in a new P (bonds broke) or the Dirichlet set changes.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "linalg/csr_matrix.hpp"
#include "linalg/linear_solver.hpp"

namespace ppm::linalg {

struct PcgResult {
  int iterations = 0;
  double residual = 0.0;  ///< final ||b - A x|| / ||b|| (recursive residual)
  bool converged = false;
};

/// Preconditioned CG from x = 0 on an SPD operator: stops when ||r|| <= rtol ||b|| or
/// after max_iterations. `precondition` applies M^-1 (SPD); an empty one is plain CG.
/// Dot products are summed in fixed blocks in index order, so the result does not
/// depend on the thread count. b = 0 gives x = 0, 0 iterations. Scratch vectors are
/// allocated per call (4 n doubles).
PcgResult preconditioned_cg(const LinearOperator& apply_a, const LinearOperator& precondition,
                            std::span<const double> b, std::span<double> x, double rtol,
                            int max_iterations, int threads = 1);

/// y = A x with OpenMP over rows (`threads` < 1: 1); each row summed in CSR order.
void multiply_threaded(const CsrMatrix& a, std::span<const double> x, std::span<double> y,
                       int threads);

/// LinearSolver "pcg_bond": CG on A preconditioned by CHOLMOD's factor of P.
///  * set_preconditioner_matrix(P): P is SPD (up to the Dirichlet rows), on any pattern
///    that holds every diagonal entry; it is copied, and factorized at the next factorize().
///  * analyze(A) / factorize(A): A's pattern and values are copied (CG only needs A x).
///    Rows of A whose off-diagonal values are all zero are the rows apply_dirichlet
///    eliminated: the same rows and columns of P are zeroed and P_rr = A_rr, so P^-1 A is
///    the identity on them. P is refactorized only when it was replaced or that row set
///    changed; stats().factorizations counts the preconditioner's factorizations.
///  * solve(b, x): PCG from x = 0 to ||b - A x|| <= rtol ||b||; NumericalError naming
///    the iteration count when max_iterations is reached. stats().iterations: last solve.
/// factorize() without a preconditioner matrix throws NumericalError.
class BondPreconditionedCg final : public LinearSolver {
 public:
  explicit BondPreconditionedCg(const LinearSolverOptions& options);
  ~BondPreconditionedCg() override;

  void set_preconditioner_matrix(const CsrMatrix& p);
  void analyze(const CsrMatrix& a) override;
  void factorize(const CsrMatrix& a) override;
  void solve(std::span<const double> b, std::span<double> x) override;
  /// Matrix-free: PCG on `apply` with P's Dirichlet rows set from `eliminated` (diagonal
  /// `diag`); P is refactorized only when it was replaced or that row set changed.
  bool solves_operators() const override { return true; }
  void solve_operator(const LinearOperator& apply, std::span<const std::uint8_t> eliminated,
                      double diag, std::span<const double> b, std::span<double> x,
                      double rtol) override;
  const LinearSolveStats& stats() const override { return stats_; }
  std::string name() const override { return "pcg_bond"; }

 private:
  void refresh_preconditioner();
  void run_pcg(const LinearOperator& apply, std::span<const double> b, std::span<double> x,
               double rtol);

  LinearSolverOptions options_;
  CsrMatrix a_;
  CsrMatrix p_given_, p_eff_;
  std::vector<std::uint8_t> eliminated_;
  std::vector<double> eliminated_diag_;
  std::unique_ptr<LinearSolver> factor_;  ///< CHOLMOD on p_eff_
  bool p_dirty_ = true, analyzed_ = false, factorized_ = false;
  LinearSolveStats stats_;
};

/// Hands P to `solver` when it is a pcg_bond solver (returns true); false otherwise, so
/// callers may call it unconditionally whatever solver the scene picked.
bool set_preconditioner_matrix(LinearSolver& solver, const CsrMatrix& p);

}  // namespace ppm::linalg
