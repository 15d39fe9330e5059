#include "solver/newton.hpp"

#include <iomanip>
#include <sstream>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/error.hpp"

namespace ppm::solver {

double free_norm(std::span<const double> r, std::span<const std::uint8_t> constrained) {
  double s = 0.0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (constrained[i]) continue;
    if (!std::isfinite(r[i])) return std::numeric_limits<double>::quiet_NaN();
    s += r[i] * r[i];
  }
  return std::sqrt(s);
}

NewtonTimes& NewtonTimes::operator+=(const NewtonTimes& o) {
  residual += o.residual;
  jacobian += o.jacobian;
  factorize += o.factorize;
  solve += o.solve;
  krylov += o.krylov;
  residuals += o.residuals;
  jacobians += o.jacobians;
  factorizations += o.factorizations;
  solves += o.solves;
  krylov_iterations += o.krylov_iterations;
  return *this;
}

std::string NewtonTimes::describe() const {
  std::ostringstream os;
  os << std::fixed << std::setprecision(2) << "residual " << residual << " s (" << residuals
     << "), tangent " << jacobian << " s (" << jacobians << "), factorize " << factorize << " s ("
     << factorizations << "), direct solves " << solve << " s (" << solves << "), Krylov " << krylov
     << " s (" << krylov_iterations << " it.)";
  return os.str();
}

namespace {
using Clock = std::chrono::steady_clock;
/// Adds the seconds since construction to `sum` (and 1 to `count`) when it goes.
class Timed {
 public:
  Timed(double& sum, long& count) : sum_(sum), t0_(Clock::now()) { ++count; }
  ~Timed() { sum_ += std::chrono::duration<double>(Clock::now() - t0_).count(); }
  Timed(const Timed&) = delete;
  Timed& operator=(const Timed&) = delete;

 private:
  double& sum_;
  Clock::time_point t0_;
};

Index worst_entry(std::span<const double> r, std::span<const std::uint8_t> constrained) {
  Index worst = -1;
  double w = -1.0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (constrained[i]) continue;
    if (!std::isfinite(r[i])) return static_cast<Index>(i);
    if (std::abs(r[i]) > w) {
      w = std::abs(r[i]);
      worst = static_cast<Index>(i);
    }
  }
  return worst;
}
}  // namespace

bool at_roundoff_floor(const NewtonOptions& options, const NewtonReport& report) {
  const auto& r = report.residuals;
  const std::size_t n = r.size();
  return options.roundoff_rtol > 0.0 && n >= 3 &&
         r[n - 1] <=
             options.roundoff_rtol * std::min(report.initial_residual, options.reference_max) &&
         r[n - 1] > 0.9 * r[n - 2] && r[n - 2] > 0.9 * r[n - 3];
}

std::string no_convergence_message(const NewtonOptions& options, const NewtonReport& report,
                                   double norm, double target) {
  std::ostringstream os;
  os << std::setprecision(6) << "no convergence in " << options.max_iterations
     << " iterations (|R| = " << norm << ", |R0| = " << report.initial_residual << ", target "
     << target << ")";
  return os.str();
}

Newton::Newton(NewtonOptions options, linalg::LinearSolver& linear_solver)
    : options_(options), linear_(linear_solver), gmres_(options.krylov_restart) {}

int Newton::krylov_budget() const {
  // Ski rental: GMRES on the kept factorization until the applications it needs beyond
  // its first solve (the cost of staleness) add up to one factorization. A factorization's flops
  // run faster than the memory-bound triangular sweeps and products, by a factor that grows
  // with its fronts: BLAS-3 speed, about 10x (example 1's UMFPACK factorization of the 2D
  // tangent: 10 s = 200 solves), needs large ones. The factorization's flops per solve flop q
  // measure them; the speed-up is taken as q / 9, at most 10: example 1's 2D tangent (q = 324,
  // CHOLMOD) keeps 10, its flow conductance matrix (q = 36, UMFPACK: one 33 ms factorization
  // costs ~7 GMRES iterations with their 2 delta products) gets 4 (a budget of 7, not 3: 248
  // -> 107 factorizations in the paper run, the same Krylov time). Counts of flops and
  // iterations only: deterministic.
  if (options_.krylov_budget > 0) return options_.krylov_budget;
  const auto& st = linear_.stats();
  const double apply = st.solve_flops + 2.0 * static_cast<double>(jacobian_.nnz());
  if (!(st.factorization_flops > 0.0) || !(apply > 0.0) || !(st.solve_flops > 0.0))
    return options_.krylov_max_iterations;
  const double speed = std::clamp(st.factorization_flops / st.solve_flops / 9.0, 1.0, 10.0);
  const double ratio = st.factorization_flops / (speed * apply);
  return static_cast<int>(std::clamp(ratio, 2.0, 1e6));
}

NewtonState Newton::state() const {
  NewtonState s;
  s.krylov_failures = krylov_failures_;
  s.krylov_skip = krylov_skip_;
  if (!have_factorization_) return s;
  s.factorized = true;
  s.exact = factorization_exact_;
  s.refactor_next = refactor_next_;
  s.krylov_excess = krylov_excess_;
  s.krylov_first = krylov_first_;
  s.version = factorized_version_;
  s.values = factorized_values_;
  return s;
}

void Newton::restore(NonlinearSystem& system, const NewtonState& state) {
  invalidate();
  krylov_failures_ = state.krylov_failures;
  krylov_skip_ = state.krylov_skip;
  if (!state.factorized) return;
  jacobian_ = system.pattern();
  if (static_cast<Index>(state.values.size()) != jacobian_.nnz())
    throw NumericalError("Newton state: " + std::to_string(state.values.size()) +
                         " matrix values for a pattern of " + std::to_string(jacobian_.nnz()));
  linear_.analyze(jacobian_);
  analyzed_ = true;
  jacobian_.val = state.values;
  linear_.factorize(jacobian_);
  factorized_values_ = state.values;
  have_factorization_ = true;
  factorization_exact_ = state.exact;
  refactor_next_ = state.refactor_next;
  krylov_excess_ = state.krylov_excess;
  krylov_first_ = state.krylov_first;
  factorized_version_ = state.version;
}

NewtonReport Newton::solve(NonlinearSystem& system, std::span<double> x) {
  return solve(system, x, {});
}

NewtonReport Newton::solve(NonlinearSystem& system, std::span<double> x,
                           std::span<const double> guess) {
  return solve(system, x, guess, nullptr);
}

NewtonReport Newton::solve(NonlinearSystem& system, std::span<double> x,
                           std::span<const double> guess, SecantMemory* secant) {
  const Index n = system.size();
  const auto constrained = system.constrained();
  r_.assign(n, 0.0);
  dx_.assign(n, 0.0);
  x_trial_.assign(n, 0.0);
  r_trial_.assign(n, 0.0);
  // Matrix-free with a solver that takes operators (pcg_bond): the tangent is never
  // assembled, nor its pattern built.
  const bool operator_solve = options_.matrix_free && linear_.solves_operators();
  if (!operator_solve && (!analyzed_ || jacobian_.rows != n)) {
    jacobian_ = system.pattern();
    linear_.analyze(jacobian_);
    analyzed_ = true;
    have_factorization_ = false;
  }

  NewtonReport report;
  {
    Timed tm(times_.residual, times_.residuals);
    system.residual(x, r_);
  }
  double norm = free_norm(r_, constrained);
  report.initial_residual = norm;
  report.residuals.push_back(norm);
  const double target =
      std::max(options_.rtol * std::min(norm, options_.reference_max), options_.atol);
  // A start in x_trial_ replaces x when its residual is lower (the tolerance stays).
  auto try_start = [&](bool& flag) {
    {
      Timed tm(times_.residual, times_.residuals);
      system.residual(x_trial_, r_trial_);
    }
    const double g = free_norm(r_trial_, constrained);
    if (std::isfinite(g) && g < norm) {
      std::copy(x_trial_.begin(), x_trial_.end(), x.begin());
      std::swap(r_, r_trial_);
      norm = g;
      report.residuals[0] = g;
      flag = true;
    }
  };
  if (!guess.empty() && std::isfinite(norm) && norm > target) {
    PPM_ASSERT(static_cast<Index>(guess.size()) == n);
    for (Index i = 0; i < n; ++i) x_trial_[i] = constrained[i] ? x[i] : guess[i];
    try_start(report.predicted);
  }
  if (secant && secant->size() > 0 && std::isfinite(norm) && norm > target) {
    std::copy(x.begin(), x.end(), x_trial_.begin());
    if (secant->correct(x_trial_, r_, constrained)) try_start(report.secant);
  }
  if (secant) {
    x_start_.assign(x.begin(), x.end());
    r_start_.assign(r_.begin(), r_.end());
  }
  int since_factorization = 0;

  for (int k = 0;; ++k) {
    if (!std::isfinite(norm)) {
      report.failure = "residual is not finite (NaN/Inf)";
      report.worst_dof = worst_entry(r_, constrained);
      break;
    }
    if (norm <= target) {
      report.converged = true;
      break;
    }
    if (at_roundoff_floor(options_, report)) {
      report.converged = true;
      report.roundoff = true;
      break;
    }
    if (k >= options_.max_iterations) {
      report.failure = no_convergence_message(options_, report, norm, target);
      report.worst_dof = worst_entry(r_, constrained);
      break;
    }
    // Which solve: (1) the kept factorization is the exact Jacobian -> direct solve;
    // (2) krylov reuse -> assemble, GMRES preconditioned by the kept factorization;
    // (3) otherwise, or when GMRES fails -> assemble, refactorize, direct solve.
    // Approximate factorizations (never a direct solve, every solve GMRES): the system's
    // preconditioner matrix (with its exact product), or a solver that factorizes only a
    // matrix near the one assembled (cholmod_symmetric; GMRES on the assembled one).
    const bool inexact_solver = !linear_.factors_exactly();
    const bool approximate =
        (system.jacobian_is_approximate() && system.has_jacobian_product()) || inexact_solver;
    const bool depends = system.jacobian_depends_on_x() || approximate;
    const bool forced =
        options_.refactorize_every > 0 && since_factorization >= options_.refactorize_every;
    const bool current = have_factorization_ && factorization_exact_ && !depends &&
                         factorized_version_ == system.jacobian_version() &&
                         options_.reuse != FactorizationReuse::none && !forced;
    bool krylov = options_.reuse == FactorizationReuse::krylov && linear_.is_direct() &&
                  have_factorization_ && !refactor_next_ && !forced;
    if (krylov && !current && krylov_skip_ > 0) {
      // Backing off after failed GMRES attempts: refactorize without trying.
      --krylov_skip_;
      krylov = false;
    }
    try {
      for (Index i = 0; i < n; ++i) r_trial_[i] = constrained[i] ? 0.0 : -r_[i];
      bool solved = false, assembled = false;
      // Forcing term: the linear error alone stays a tenth of the Newton target, so the
      // iterates are those of exact Newton to well within the tolerance (a start near the
      // target, the predictor's, needs a reduction of only 10 target / |R|).
      const double eta = std::clamp(0.1 * target / norm, 1e-12, 1e-1);
      // A directional difference is good to ~sqrt(eps) of the product: matrix-free only
      // for forcing terms it can meet with margin.
      // An exact product (the system's tangent-linear) has no such limit.
      const bool exact_product = krylov && !current && system.has_jacobian_product();
      const bool matrix_free = krylov && (exact_product || (options_.matrix_free && eta >= 1e-6));
      auto assemble = [&] {
        Timed tm(times_.jacobian, times_.jacobians);
        system.jacobian(x, jacobian_);
        linalg::apply_dirichlet(jacobian_, constrained, system.dirichlet_diagonal());
        assembled = true;
      };
      // The matrix-free Jacobian: J v = (R(x + h v) - R(x)) / h on the free rows (one
      // residual per product, no assembly), the Dirichlet rows' diagonal on the others, as
      // linalg::apply_dirichlet leaves the assembled one. h: sqrt(eps) (1 + |x|) / |v|.
      const double diag = system.dirichlet_diagonal();
      double xn = 0.0;  // |x| on the free dofs: fixed during this iteration's solve
      if (exact_product) {
        long calls = 0;  // part of the Krylov time, like the products
        Timed tm(times_.krylov, calls);
        system.linearize(x);
        x_fd_.resize(n);
      } else if (operator_solve || matrix_free) {
        for (Index i = 0; i < n; ++i)
          if (!constrained[i]) xn += x[i] * x[i];
        x_fd_.resize(n);
        r_fd_.resize(n);
      }
      // The exact product: columns of the constrained dofs dropped, their rows the
      // diagonal, as linalg::apply_dirichlet leaves the assembled matrix.
      auto jv_exact = [&](std::span<const double> v, std::span<double> out) {
        for (Index i = 0; i < n; ++i) x_fd_[i] = constrained[i] ? 0.0 : v[i];
        system.jacobian_product(x_fd_, out);
        for (Index i = 0; i < n; ++i)
          if (constrained[i]) out[i] = diag * v[i];
      };
      auto jv = [&](std::span<const double> v, std::span<double> out) {
        if (exact_product) {
          jv_exact(v, out);
          return;
        }
        double vn = 0.0;
        for (Index i = 0; i < n; ++i)
          if (!constrained[i]) vn += v[i] * v[i];
        vn = std::sqrt(vn);
        if (!(vn > 0.0)) {
          for (Index i = 0; i < n; ++i) out[i] = constrained[i] ? diag * v[i] : 0.0;
          return;
        }
        const double h = 1.4901161193847656e-8 * (1.0 + std::sqrt(xn)) / vn;
        for (Index i = 0; i < n; ++i) x_fd_[i] = constrained[i] ? x[i] : x[i] + h * v[i];
        system.residual(x_fd_, r_fd_);
        for (Index i = 0; i < n; ++i)
          out[i] = constrained[i] ? diag * v[i] : (r_fd_[i] - r_[i]) / h;
      };
      if (operator_solve) {
        // CG on the differences to the forcing term, floored at 1e-6 (what a difference
        // can meet): a tight Newton target takes one more iteration instead.
        long calls = 0;
        Timed tm(times_.krylov, calls);
        linear_.solve_operator(jv, constrained, diag, r_trial_, dx_, std::max(eta, 1e-6));
        report.linear_iterations += linear_.stats().iterations;
        times_.krylov_iterations += linear_.stats().iterations;
        solved = true;
      } else if (current) {
        Timed tm(times_.solve, times_.solves);
        linear_.solve(r_trial_, dx_);
        report.linear_iterations += linear_.stats().iterations;
        solved = true;
      } else if (!matrix_free) {
        assemble();
      }
      if (!solved && krylov) {
        linalg::KrylovResult kr;
        long krylov_calls = 0;
        Timed tm(times_.krylov, krylov_calls);
        try {
          // Cap: what the kept factorization can still afford beyond the iterations its
          // first solve needed (or one factorization's worth for that first solve).
          const int left = krylov_budget() - krylov_excess_;
          const int cap = krylov_first_ > 0 ? krylov_first_ + left : left;
          const int max_it = std::max(1, std::min(cap, options_.krylov_max_iterations));
          if (matrix_free) {
            kr = gmres_.solve(jv, linear_, r_trial_, dx_, eta, max_it);
          } else {
            kr = gmres_.solve(jacobian_, linear_, r_trial_, dx_, eta, max_it);
          }
        } catch (const NumericalError&) {
          kr.converged = false;
        }
        report.linear_iterations += kr.iterations;
        times_.krylov_iterations += kr.iterations;
        if (krylov_first_ == 0) krylov_first_ = std::max(1, kr.iterations);
        // Excess over the first solve: what the factorization's staleness costs (a
        // fresh one would not do better than the first solve after it did).
        const int excess = std::max(0, kr.iterations - krylov_first_);
        krylov_excess_ += excess;
        if (!kr.converged) {
          krylov_skip_ = (1 << std::min(krylov_failures_, 4)) - 1;  // 0, 1, 3, 7, 15
          ++report.krylov_misses;
          ++krylov_failures_;
        }
        if (kr.converged) {
          krylov_failures_ = 0;
          solved = true;
          ++report.krylov_solves;
          // Refactorize next time if another solve like this one would overrun the budget.
          if ((!approximate && kr.iterations > options_.refactorize_after) ||
              krylov_excess_ + excess > krylov_budget())
            refactor_next_ = true;
        }
      }
      if (!solved) {
        if (!assembled) assemble();
        const auto t_factor = Clock::now();
        ++times_.factorizations;
        try {
          linear_.factorize(jacobian_);
        } catch (const NumericalError&) {
          // A positive semidefinite tangent with a null space (a fragment detached from
          // every support): shift the diagonal by 1e-10 of the typical stiffness, which
          // pins the free modes without changing the solution of the rest visibly.
          const double shift = 1e-10 * system.dirichlet_diagonal();
          for (Index i = 0; i < n; ++i)
            if (!constrained[i]) jacobian_.val[jacobian_.find(i, i)] += shift;
          linear_.factorize(jacobian_);
          ++report.regularized;
        }
        times_.factorize += std::chrono::duration<double>(Clock::now() - t_factor).count();
        factorized_values_ = jacobian_.val;
        krylov_excess_ = 0;
        krylov_first_ = 0;
        have_factorization_ = true;
        factorization_exact_ = !depends;
        refactor_next_ = false;
        factorized_version_ = system.jacobian_version();
        since_factorization = 0;
        ++report.factorizations;
        if (approximate) {
          // The factorization preconditions GMRES on the exact product at x.
          long calls = 0;
          Timed tm(times_.krylov, calls);
          const int max_it = std::max(1, options_.krylov_max_iterations);
          linalg::KrylovResult kr;
          if (inexact_solver && !system.jacobian_is_approximate()) {
            // The assembled Jacobian is exact at x (factorize leaves it as it was).
            kr = gmres_.solve(jacobian_, linear_, r_trial_, dx_, eta, max_it);
          } else {
            system.linearize(x);
            x_fd_.resize(n);
            kr = gmres_.solve(jv_exact, linear_, r_trial_, dx_, eta, max_it);
          }
          report.linear_iterations += kr.iterations;
          times_.krylov_iterations += kr.iterations;
          krylov_first_ = std::max(1, kr.iterations);
          if (!kr.converged) {
            have_factorization_ = false;
            report.failure = "GMRES on the fresh preconditioner did not converge in " +
                             std::to_string(kr.iterations) + " iterations (relative residual " +
                             std::to_string(kr.residual) + ")";
            break;
          }
        } else {
          Timed ts(times_.solve, times_.solves);
          linear_.solve(r_trial_, dx_);
          report.linear_iterations += linear_.stats().iterations;
        }
      }
    } catch (const NumericalError& e) {
      have_factorization_ = false;
      report.failure = std::string("linear solve failed: ") + e.what();
      break;
    }
    ++since_factorization;
    for (Index i = 0; i < n; ++i)
      if (constrained[i]) dx_[i] = 0.0;

    // Backtracking line search on |R| (Armijo with c = 1e-4), full step first.
    double alpha = 1.0;
    double trial_norm = 0.0;
    const int max_halvings = options_.line_search ? 8 : 0;
    for (int h = 0;; ++h) {
      for (Index i = 0; i < n; ++i) x_trial_[i] = x[i] + alpha * dx_[i];
      Timed tm(times_.residual, times_.residuals);
      system.residual(x_trial_, r_trial_);
      trial_norm = free_norm(r_trial_, constrained);
      if ((std::isfinite(trial_norm) && trial_norm <= (1.0 - 1e-4 * alpha) * norm) ||
          h >= max_halvings)
        break;
      alpha *= 0.5;
    }
    std::copy(x_trial_.begin(), x_trial_.end(), x.begin());
    std::swap(r_, r_trial_);
    norm = trial_norm;
    report.iterations = k + 1;
    report.residuals.push_back(norm);
  }
  report.final_residual = norm;
  if (secant && report.converged && report.iterations > 0) {
    for (Index i = 0; i < n; ++i) {
      x_trial_[i] = x[i] - x_start_[i];
      r_trial_[i] = r_[i] - r_start_[i];
    }
    secant->push(x_trial_, r_trial_, constrained);
  }
  return report;
}

}  // namespace ppm::solver
