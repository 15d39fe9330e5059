#include "solver/newton.hpp"

#include <algorithm>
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

namespace {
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

Newton::Newton(NewtonOptions options, linalg::LinearSolver& linear_solver)
    : options_(options), linear_(linear_solver) {}

NewtonReport Newton::solve(NonlinearSystem& system, std::span<double> x) {
  const Index n = system.size();
  const auto constrained = system.constrained();
  r_.assign(n, 0.0);
  dx_.assign(n, 0.0);
  x_trial_.assign(n, 0.0);
  r_trial_.assign(n, 0.0);
  if (!analyzed_ || jacobian_.rows != n) {
    jacobian_ = system.pattern();
    linear_.analyze(jacobian_);
    analyzed_ = true;
    have_factorization_ = false;
  }

  NewtonReport report;
  system.residual(x, r_);
  double norm = free_norm(r_, constrained);
  report.initial_residual = norm;
  report.residuals.push_back(norm);
  const double target = std::max(options_.rtol * norm, options_.atol);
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
    if (k >= options_.max_iterations) {
      report.failure = "no convergence in " + std::to_string(options_.max_iterations) +
                       " iterations (|R| = " + std::to_string(norm) +
                       ", |R0| = " + std::to_string(report.initial_residual) + ")";
      report.worst_dof = worst_entry(r_, constrained);
      break;
    }
    const bool stale =
        !have_factorization_ || system.jacobian_depends_on_x() ||
        factorized_version_ != system.jacobian_version() ||
        (options_.refactorize_every > 0 && since_factorization >= options_.refactorize_every);
    try {
      if (stale) {
        system.jacobian(x, jacobian_);
        linalg::apply_dirichlet(jacobian_, constrained, system.dirichlet_diagonal());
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
        have_factorization_ = true;
        factorized_version_ = system.jacobian_version();
        since_factorization = 0;
        ++report.factorizations;
      }
      for (Index i = 0; i < n; ++i) r_trial_[i] = constrained[i] ? 0.0 : -r_[i];
      linear_.solve(r_trial_, dx_);
      report.linear_iterations += linear_.stats().iterations;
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
  return report;
}

}  // namespace ppm::solver
