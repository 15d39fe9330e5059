// Newton's method (Algorithm 1, lines 7-16 and 21-31) for any residual/Jacobian pair:
// the solver sees a NonlinearSystem, never the physics (style.md).
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "linalg/csr_matrix.hpp"
#include "linalg/krylov.hpp"
#include "linalg/linear_solver.hpp"
#include "solver/predictor.hpp"

namespace ppm::solver {

/// A square nonlinear system R(x) = 0 with Dirichlet dofs.
class NonlinearSystem {
 public:
  virtual ~NonlinearSystem() = default;
  virtual Index size() const = 0;
  /// Full residual at x (constrained entries are ignored by Newton, but reactions are
  /// read from them). Must not throw on NaN: Newton checks finiteness.
  virtual void residual(std::span<const double> x, std::span<double> r) = 0;
  /// Jacobian dR/dx at x into `a` (which has pattern()).
  virtual void jacobian(std::span<const double> x, linalg::CsrMatrix& a) = 0;
  virtual const linalg::CsrMatrix& pattern() const = 0;
  /// A counter that changes whenever the Jacobian may have changed for reasons other
  /// than x (bonds broke, the step size changed). With jacobian_depends_on_x() false
  /// Newton refactorizes only when this counter changes (factorization reuse).
  virtual std::uint64_t jacobian_version() const = 0;
  virtual bool jacobian_depends_on_x() const = 0;
  /// 1 for each constrained dof (Dirichlet).
  virtual std::span<const std::uint8_t> constrained() const = 0;
  /// Scale for the diagonal of eliminated rows (keeps the matrix well conditioned).
  virtual double dirichlet_diagonal() const = 0;
  /// Systems that can multiply by their exact Jacobian without assembling it (the flow
  /// stage: Flow::tangent_product) say so here. Newton then calls linearize(x) once per
  /// iteration and jacobian_product(v, out) = J(x) v (all rows; Newton zeroes v's
  /// constrained entries first and overwrites their rows) for the GMRES products on a kept
  /// factorization, assembling only to refactorize. Residual calls in between must not
  /// disturb the linearization.
  virtual bool has_jacobian_product() const { return false; }
  /// With has_jacobian_product(): jacobian() assembles only an approximation of J, a
  /// preconditioner cheap to factorize (the flow stage's short-bond conductance matrix in
  /// 3D). Newton then never solves with the factorization directly: every solve is GMRES
  /// on the exact product preconditioned by it, the first after a factorization allowed
  /// NewtonOptions::krylov_max_iterations, and it refactorizes when staleness costs more
  /// applications than a factorization is worth (never for the iteration count alone).
  virtual bool jacobian_is_approximate() const { return false; }
  virtual void linearize(std::span<const double> /*x*/) {}
  virtual void jacobian_product(std::span<const double> /*v*/, std::span<double> /*out*/) {}
};

/// When Newton refactorizes the Jacobian (docs/numerics.md, "Factorization reuse").
enum class FactorizationReuse {
  /// Default. A factorization is kept while it is a good preconditioner: a Jacobian
  /// that may have changed (x-dependent, bonds broke, dt changed) is assembled and solved
  /// by GMRES right-preconditioned with the kept factorization, to the forcing tolerance
  /// below; refactorize when GMRES fails, or next time after a solve that needed more
  /// than `refactorize_after` iterations. Direct solvers only (else as `exact`).
  krylov,
  /// Refactorize whenever the Jacobian may have changed; reuse only while it cannot.
  exact,
  /// Refactorize every iteration (the straightforward baseline of issue 8).
  none,
};

struct NewtonOptions {
  double rtol = 1e-6;  ///< |R_k| <= rtol min(|R_0|, reference_max)
  /// Cap on the |R_0| that rtol and roundoff_rtol are relative to: the scale of a
  /// converged residual in the equations' own units (the flow stage: the water volume of
  /// the step's start, since a few new fracture points can make |R_0| orders of magnitude
  /// larger than all the water there is). Infinite: plain relative tolerance.
  double reference_max = std::numeric_limits<double>::infinity();
  double atol = 0.0;  ///< absolute floor: |R_k| <= atol converges at once
  int max_iterations = 25;
  bool line_search = true;  ///< backtracking on |R| (Armijo, halving, up to 8 times)
  /// Refactorize at least every this many iterations even when the Jacobian is
  /// constant in x (0 = never forced).
  int refactorize_every = 0;
  FactorizationReuse reuse = FactorizationReuse::krylov;
  /// krylov: a solve that needed more preconditioner applications than this makes the
  /// next iteration refactorize (deterministic: counts, not timings).
  int refactorize_after = 20;
  /// krylov: GMRES multiplies by the Jacobian matrix-free (a directional difference of the
  /// residual: one residual per product) instead of assembling it, when the forcing term is
  /// at least 1e-6 (a start near the target: the predictor's); the tangent is assembled
  /// to refactorize and for tighter solves. A system with an exact product
  /// (NonlinearSystem::has_jacobian_product) uses that for every GMRES solve instead,
  /// whatever this says.
  bool matrix_free = true;
  /// krylov: GMRES gives up (and Newton refactorizes at once) after this many.
  int krylov_max_iterations = 60;
  /// GMRES's restart length (basis vectors kept, two per iteration: v and M^-1 v); fixed
  /// when the Newton is constructed.
  int krylov_restart = 30;
  /// krylov: GMRES applications beyond the first solve's (the staleness cost) between
  /// factorizations; 0 = what one factorization is
  /// worth, from the solver's flop counts (newton.cpp, krylov_budget()).
  int krylov_budget = 0;
  /// Accept a residual stuck at round-off: |R_k| <= roundoff_rtol |R_0| and each of the
  /// last two iterations reduced |R| by less than 10 % (0 = off; the flow stage uses it,
  /// whose fracture rows can floor above rtol |R_0| when |R_0| itself is tiny).
  double roundoff_rtol = 0.0;
};

struct NewtonReport {
  bool converged = false;
  int iterations = 0;
  int factorizations = 0;
  int linear_iterations = 0;  ///< iterative solver / GMRES iterations, summed
  int krylov_solves = 0;      ///< solves done by GMRES on a kept factorization
  int krylov_misses = 0;      ///< GMRES attempts that missed (then Newton refactorized)
  int regularized = 0;        ///< factorizations that needed a diagonal shift (null space)
  double initial_residual = 0.0;
  double final_residual = 0.0;
  bool roundoff = false;          ///< converged by NewtonOptions::roundoff_rtol
  bool predicted = false;         ///< started from the guess (residuals[0] is |R(guess)|)
  bool secant = false;            ///< the start was moved by the secant memory's correction
  std::vector<double> residuals;  ///< |R_k| per iteration, k = 0 first
  std::string failure;            ///< why it failed (empty when converged)
  Index worst_dof = -1;           ///< dof with the largest |R| (or the first NaN) at failure
};

/// NewtonOptions::roundoff_rtol's test on report.residuals (the current |R| last): reduced
/// by roundoff_rtol from |R_0| and each of the last two full steps gained less than 10 %
/// (exact Newton near a root gains orders per step). Shared by solver::Newton and the
/// distributed Newton (whose norms are global, so every rank decides the same).
bool at_roundoff_floor(const NewtonOptions& options, const NewtonReport& report);

/// The failure message after options.max_iterations: |R|, |R_0| and the target to six
/// significant digits.
std::string no_convergence_message(const NewtonOptions& options, const NewtonReport& report,
                                   double norm, double target);

/// What Newton keeps between solves: the factorized matrix (values on the system's
/// pattern, after Dirichlet elimination) and the reuse flags. Part of a checkpoint, so a
/// restarted run refactorizes the very same matrix and continues bitwise like the
/// uninterrupted one (the Krylov reuse makes the iterates depend on it).
struct NewtonState {
  bool factorized = false;
  bool exact = false;          ///< the factorization is the Jacobian at `version`
  bool refactor_next = false;  ///< the last GMRES solve was slow
  int krylov_excess = 0;       ///< GMRES applications beyond the first solve's since then
  int krylov_first = 0;        ///< applications of the first GMRES solve on it
  int krylov_failures = 0;     ///< GMRES attempts in a row that failed (back-off)
  int krylov_skip = 0;         ///< stale solves left to refactorize without trying GMRES
  std::uint64_t version = 0;   ///< the system's jacobian_version() when factorized
  std::vector<double> values;  ///< [nnz of the pattern] the factorized matrix
};

/// Where a Newton's wall time went, summed over all its solves (seconds and counts; for
/// the run log and the benchmarks, never for decisions: timings are not deterministic).
struct NewtonTimes {
  double residual = 0.0, jacobian = 0.0, factorize = 0.0, solve = 0.0, krylov = 0.0;
  long residuals = 0, jacobians = 0, factorizations = 0, solves = 0, krylov_iterations = 0;
  NewtonTimes& operator+=(const NewtonTimes& o);
  double total() const { return residual + jacobian + factorize + solve + krylov; }
  /// "residual 1.23 s (40), tangent 0.50 s (20), factorize ..., Krylov 0.80 s (60 it.)"
  /// (Krylov: GMRES on a kept factorization, or matrix-free CG).
  std::string describe() const;
};

/// Newton with an exact Jacobian, optional line search and factorization reuse. The
/// linear solver's symbolic analysis is done once per pattern and kept.
class Newton {
 public:
  Newton(NewtonOptions options, linalg::LinearSolver& linear_solver);

  /// Solves from x (constrained entries already hold their prescribed values; they are
  /// not changed). Never throws on divergence: the report says what happened. Linear
  /// solver failures (singular, not SPD) are reported the same way.
  NewtonReport solve(NonlinearSystem& system, std::span<double> x);
  /// The same from the better of x and `guess` (a predictor, solver::Extrapolator): the
  /// tolerance stays relative to |R(x)|, and Newton starts from the guess (its constrained
  /// entries replaced by x's) only when |R(guess)| < |R(x)|. An empty guess is solve(x).
  NewtonReport solve(NonlinearSystem& system, std::span<double> x, std::span<const double> guess);
  /// The same, and with a secant memory (solver/predictor.hpp): the start is then moved by
  /// the memory's least-squares correction when that lowers |R| further, and a converged
  /// solve adds its pair (x_end - x_start, R(x_end) - R(x_start)) to it.
  NewtonReport solve(NonlinearSystem& system, std::span<double> x, std::span<const double> guess,
                     SecantMemory* secant);

  /// Forget the current factorization (next solve refactorizes), e.g. at checkpoints.
  void invalidate() {
    have_factorization_ = false;
    refactor_next_ = false;
    krylov_excess_ = 0;
    krylov_first_ = 0;
  }
  /// The kept factorization, to checkpoint (empty values when there is none).
  NewtonState state() const;
  /// Refactorizes a checkpointed matrix on `system`'s pattern and takes its flags; an
  /// empty state is invalidate(). ppm::NumericalError if the values do not fit.
  void restore(NonlinearSystem& system, const NewtonState& state);
  const NewtonOptions& options() const { return options_; }
  /// R at the last solve's final x, every row (the constrained ones hold the reactions):
  /// the caller's system state unchanged, it is what system.residual(x) would give again.
  std::span<const double> last_residual() const { return r_; }
  /// Wall time by kind since construction (plus what add_times() carried over).
  const NewtonTimes& times() const { return times_; }
  /// Carry a replaced Newton's times over (a fresh Newton for a new pattern).
  void add_times(const NewtonTimes& t) { times_ += t; }
  void set_options(const NewtonOptions& o) { options_ = o; }

 private:
  NewtonOptions options_;
  linalg::LinearSolver& linear_;
  linalg::CsrMatrix jacobian_;
  bool analyzed_ = false;
  bool have_factorization_ = false;
  std::uint64_t factorized_version_ = 0;
  bool factorization_exact_ = false;  // of the Jacobian at factorized_version_ (x-independent)
  bool refactor_next_ = false;        // the last GMRES solve needed too many iterations
  /// GMRES applications one factorization is worth (flop ratio; see newton.cpp).
  int krylov_budget() const;
  std::vector<double> factorized_values_;  // the matrix behind the factorization
  int krylov_excess_ = 0;  // GMRES applications beyond the first solve's, on the kept one
  int krylov_first_ = 0;   // applications of the first GMRES solve on it (0: none yet)
  // Back-off after GMRES attempts that failed in a row (each wastes a factorization's
  // worth): after the k-th, the next 2^(k-1) - 1 stale solves (at most 15) refactorize
  // without trying; a success resets it (a tangent that moves a lot between iterations,
  // e.g. the fracture load of a crack leaving its floor).
  int krylov_failures_ = 0;
  int krylov_skip_ = 0;
  linalg::PreconditionedGmres gmres_;
  NewtonTimes times_;
  std::vector<double> r_, dx_, x_trial_, r_trial_;
  std::vector<double> x_fd_, r_fd_;        // the matrix-free product's perturbed state and residual
  std::vector<double> x_start_, r_start_;  // the start of a solve with a secant memory
};

/// Euclidean norm over unconstrained dofs; NaN if any entry is not finite.
double free_norm(std::span<const double> r, std::span<const std::uint8_t> constrained);

}  // namespace ppm::solver
