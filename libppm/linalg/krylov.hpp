// Krylov acceleration of a stale factorization: GMRES on the current matrix, right
// preconditioned by a direct factorization of a nearby one (an earlier Newton iteration,
// step or bond set). This is how Newton reuses a factorization while the tangent moves
// (issue 8): a few triangular solves instead of a new factorization.
#pragma once

#include <functional>
#include <span>
#include <vector>

#include "linalg/csr_matrix.hpp"
#include "linalg/linear_solver.hpp"

namespace ppm::linalg {

struct KrylovResult {
  bool converged = false;
  int iterations = 0;  ///< preconditioner applications (= matrix products) used
  /// Relative residual |b - A x| / |b| at return: GMRES's least-squares estimate when
  /// converged on it, the true residual otherwise.
  double residual = 0.0;
};

/// Restarted GMRES(m) with modified Gram-Schmidt and Givens rotations, right
/// preconditioned: A M^-1 y = b, x = M^-1 y, from x = 0. The workspace is kept between
/// calls (no allocation once sized). Deterministic: fixed-order dot products, and the
/// matrix product sums each row in CSR order.
class PreconditionedGmres {
 public:
  explicit PreconditionedGmres(int restart = 30) : restart_(restart) {}

  /// Solves A x = b until |b - A x| <= rtol |b| or `max_iterations` preconditioner
  /// applications. Converged on the Arnoldi least-squares residual (equal to the true one
  /// in exact arithmetic: no product beyond the applications'); the true residual is
  /// computed at each restart and when the budget runs out. `m` must
  /// hold a factorization of some matrix of A's size (its solve() is M^-1).
  KrylovResult solve(const CsrMatrix& a, LinearSolver& m, std::span<const double> b,
                     std::span<double> x, double rtol, int max_iterations);
  /// The same with the matrix given as its product y = A x (a matrix-free Jacobian: a
  /// directional difference of the residual, solver::Newton).
  using Operator = LinearOperator;
  KrylovResult solve(const Operator& a, LinearSolver& m, std::span<const double> b,
                     std::span<double> x, double rtol, int max_iterations);

 private:
  int restart_;
  std::vector<double> v_, zb_, h_, cs_, sn_, g_, y_, w_, r_;  // zb_: M^-1 v_j
};

}  // namespace ppm::linalg
