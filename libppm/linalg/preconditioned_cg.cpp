// Preconditioned CG and the pcg_bond solver (preconditioned_cg.hpp). The preconditioner's
// factorization goes through make_linear_solver (CHOLMOD), so this file does not include
// SuiteSparse.
#include "linalg/preconditioned_cg.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.hpp"
#include "linalg/linear_solver_impl.hpp"

namespace ppm::linalg {
namespace {

/// Block length of the deterministic dot product: partial sums per block, added in order.
constexpr Index kDotBlock = 4096;

double dot_blocked(std::span<const double> a, std::span<const double> b,
                   std::vector<double>& partial, int threads) {
  const Index n = static_cast<Index>(a.size());
  const Index blocks = (n + kDotBlock - 1) / kDotBlock;
  partial.assign(static_cast<std::size_t>(blocks), 0.0);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (Index k = 0; k < blocks; ++k) {
    const Index lo = k * kDotBlock, hi = std::min(n, lo + kDotBlock);
    double s = 0.0;
    for (Index i = lo; i < hi; ++i) s += a[i] * b[i];
    partial[k] = s;
  }
  double s = 0.0;
  for (double v : partial) s += v;
  return s;
}

}  // namespace

void multiply_threaded(const CsrMatrix& a, std::span<const double> x, std::span<double> y,
                       int threads) {
  const int nt = std::max(1, threads);
  const Index* rp = a.row_ptr.data();
  const Index* ci = a.col.data();
  const double* v = a.val.data();
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index r = 0; r < a.rows; ++r) {
    double s = 0.0;
    for (Index k = rp[r]; k < rp[r + 1]; ++k) s += v[k] * x[ci[k]];
    y[r] = s;
  }
}

PcgResult preconditioned_cg(const LinearOperator& apply_a, const LinearOperator& precondition,
                            std::span<const double> b, std::span<double> x, double rtol,
                            int max_iterations, int threads) {
  const int nt = std::max(1, threads);
  const Index n = static_cast<Index>(b.size());
  if (static_cast<Index>(x.size()) != n)
    throw NumericalError("preconditioned_cg: solution and right-hand side differ in size");
  std::vector<double> r(b.begin(), b.end()), z(n), p(n), q(n), partial;
  std::fill(x.begin(), x.end(), 0.0);
  PcgResult out;
  const double bnorm = std::sqrt(dot_blocked(b, b, partial, nt));
  if (!(bnorm > 0.0)) {
    out.converged = std::isfinite(bnorm);
    return out;
  }
  auto apply_m = [&](std::span<const double> in, std::span<double> res) {
    if (precondition)
      precondition(in, res);
    else
      std::copy(in.begin(), in.end(), res.begin());
  };
  apply_m(r, z);
  std::copy(z.begin(), z.end(), p.begin());
  double rz = dot_blocked(r, z, partial, nt);
  double rnorm = bnorm;
  while (out.iterations < max_iterations) {
    apply_a(p, q);
    const double pq = dot_blocked(p, q, partial, nt);
    if (!(pq > 0.0) || !std::isfinite(pq)) break;  // not SPD along p (or NaN)
    const double alpha = rz / pq;
#pragma omp parallel for num_threads(nt) schedule(static)
    for (Index i = 0; i < n; ++i) {
      x[i] += alpha * p[i];
      r[i] -= alpha * q[i];
    }
    ++out.iterations;
    rnorm = std::sqrt(dot_blocked(r, r, partial, nt));
    if (rnorm <= rtol * bnorm) break;
    apply_m(r, z);
    const double rz_new = dot_blocked(r, z, partial, nt);
    const double beta = rz_new / rz;
    rz = rz_new;
#pragma omp parallel for num_threads(nt) schedule(static)
    for (Index i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
  }
  out.residual = rnorm / bnorm;
  out.converged = rnorm <= rtol * bnorm;
  return out;
}

BondPreconditionedCg::BondPreconditionedCg(const LinearSolverOptions& options) : options_(options) {
  LinearSolverOptions direct = options;
  direct.kind = LinearSolverKind::cholmod;
  factor_ = detail::make_direct_solver(direct);
}

BondPreconditionedCg::~BondPreconditionedCg() = default;

void BondPreconditionedCg::set_preconditioner_matrix(const CsrMatrix& p) {
  if (p.rows < 0 || static_cast<Index>(p.row_ptr.size()) != p.rows + 1 ||
      p.row_ptr[p.rows] != p.nnz() || p.val.size() != p.col.size())
    throw NumericalError("pcg_bond: malformed preconditioner matrix");
  for (Index r = 0; r < p.rows; ++r)
    if (p.find(r, r) < 0)
      throw NumericalError("pcg_bond: preconditioner pattern lacks diagonal entry " +
                           std::to_string(r));
  const bool same_pattern =
      p.rows == p_given_.rows && p.row_ptr == p_given_.row_ptr && p.col == p_given_.col;
  p_given_ = p;
  p_eff_ = p;
  if (!same_pattern) factor_->analyze(p_eff_);
  p_dirty_ = true;
  factorized_ = false;
}

void BondPreconditionedCg::analyze(const CsrMatrix& a) {
  detail::ScopedTimer timer(stats_.analyze_seconds);
  if (a.rows < 0 || static_cast<Index>(a.row_ptr.size()) != a.rows + 1 ||
      a.row_ptr[a.rows] != a.nnz() || a.val.size() != a.col.size())
    throw NumericalError("pcg_bond: malformed CSR matrix");
  a_ = a;
  eliminated_.assign(static_cast<std::size_t>(a.rows), 0);
  eliminated_diag_.assign(static_cast<std::size_t>(a.rows), 0.0);
  analyzed_ = true;
  factorized_ = false;
  p_dirty_ = true;
  ++stats_.analyses;
}

void BondPreconditionedCg::refresh_preconditioner() {
  // Eliminated (Dirichlet) rows of P: zero rows and columns, diagonal A_rr.
  p_eff_.val = p_given_.val;
  for (Index r = 0; r < p_eff_.rows; ++r) {
    for (Index k = p_eff_.row_ptr[r]; k < p_eff_.row_ptr[r + 1]; ++k) {
      const Index c = p_eff_.col[k];
      if (eliminated_[r] || eliminated_[c]) p_eff_.val[k] = c == r ? eliminated_diag_[r] : 0.0;
    }
  }
  try {
    factor_->factorize(p_eff_);
  } catch (const NumericalError&) {
    // A bond network with a mechanism (a point left with collinear bonds): shift the
    // free diagonal by 1e-8 of its mean, which keeps P^-1 A bounded on the rest.
    double mean = 0.0;
    Index free = 0;
    for (Index r = 0; r < p_eff_.rows; ++r)
      if (!eliminated_[r]) {
        mean += std::abs(p_eff_.val[p_eff_.find(r, r)]);
        ++free;
      }
    mean = free > 0 ? mean / static_cast<double>(free) : 1.0;
    for (Index r = 0; r < p_eff_.rows; ++r)
      if (!eliminated_[r]) p_eff_.val[p_eff_.find(r, r)] += 1e-8 * mean;
    factor_->factorize(p_eff_);
  }
  ++stats_.factorizations;
  p_dirty_ = false;
}

void BondPreconditionedCg::factorize(const CsrMatrix& a) {
  if (!analyzed_) analyze(a);
  detail::ScopedTimer timer(stats_.factorize_seconds);
  if (a.rows != a_.rows || a.nnz() != a_.nnz())
    throw NumericalError("pcg_bond: factorize called with a pattern other than the analyzed one");
  if (p_given_.rows != a.rows)
    throw NumericalError(
        "pcg_bond: no preconditioner matrix of the system's size (call "
        "set_preconditioner_matrix with the bond stiffness first)");
  std::copy(a.val.begin(), a.val.end(), a_.val.begin());
  factorized_ = false;
  bool changed = false;
  for (Index r = 0; r < a.rows; ++r) {
    bool off_zero = true;
    double diag = 0.0;
    for (Index k = a.row_ptr[r]; k < a.row_ptr[r + 1]; ++k) {
      if (a.col[k] == r)
        diag = a.val[k];
      else if (a.val[k] != 0.0)
        off_zero = false;
    }
    const std::uint8_t e = off_zero ? 1 : 0;
    if (e != eliminated_[r] || (e && diag != eliminated_diag_[r])) changed = true;
    eliminated_[r] = e;
    eliminated_diag_[r] = e ? diag : 0.0;
  }
  if (changed || p_dirty_) refresh_preconditioner();
  factorized_ = true;
}

void BondPreconditionedCg::solve(std::span<const double> b, std::span<double> x) {
  detail::ScopedTimer timer(stats_.solve_seconds);
  if (!factorized_) throw NumericalError("pcg_bond: solve called without a valid factorization");
  if (static_cast<Index>(b.size()) != a_.rows || static_cast<Index>(x.size()) != a_.rows)
    throw NumericalError("pcg_bond: right-hand side or solution has the wrong size");
  const int nt = std::max(1, options_.threads);
  run_pcg([&](std::span<const double> in,
              std::span<double> out) { multiply_threaded(a_, in, out, nt); },
          b, x, options_.rtol);
}

void BondPreconditionedCg::solve_operator(const LinearOperator& apply,
                                          std::span<const std::uint8_t> eliminated, double diag,
                                          std::span<const double> b, std::span<double> x,
                                          double rtol) {
  detail::ScopedTimer timer(stats_.solve_seconds);
  const Index n = p_given_.rows;
  if (n <= 0)
    throw NumericalError(
        "pcg_bond: no preconditioner matrix (call set_preconditioner_matrix with the bond "
        "stiffness first)");
  if (static_cast<Index>(b.size()) != n || static_cast<Index>(x.size()) != n ||
      static_cast<Index>(eliminated.size()) != n)
    throw NumericalError(
        "pcg_bond: right-hand side, solution or Dirichlet flags of the wrong size");
  // The Dirichlet rows as factorize() reads them off an assembled A.
  bool changed = static_cast<Index>(eliminated_.size()) != n;
  eliminated_.resize(static_cast<std::size_t>(n), 0);
  eliminated_diag_.resize(static_cast<std::size_t>(n), 0.0);
  for (Index r = 0; r < n; ++r) {
    const std::uint8_t e = eliminated[r] ? 1 : 0;
    const double d = e ? diag : 0.0;
    if (e != eliminated_[r] || d != eliminated_diag_[r]) changed = true;
    eliminated_[r] = e;
    eliminated_diag_[r] = d;
  }
  if (changed || p_dirty_) refresh_preconditioner();
  run_pcg(apply, b, x, rtol);
}

void BondPreconditionedCg::run_pcg(const LinearOperator& apply, std::span<const double> b,
                                   std::span<double> x, double rtol) {
  std::vector<double> rhs(b.begin(), b.end());  // b may alias x
  const int nt = std::max(1, options_.threads);
  // The bond stiffness only preconditions: its factor's single-precision sweeps on two
  // threads (LinearSolver::apply_inverse; docs/numerics.md, "Preconditioner sweeps").
  const PcgResult res = preconditioned_cg(
      apply,
      [&](std::span<const double> in, std::span<double> out) { factor_->apply_inverse(in, out); },
      rhs, x, rtol, options_.max_iterations, nt);
  stats_.iterations = res.iterations;
  stats_.residual = res.residual;
  if (!res.converged) {
    std::ostringstream msg;
    msg << "pcg_bond: no convergence after " << res.iterations << " iterations (relative residual "
        << res.residual << ", rtol " << rtol << ")";
    throw NumericalError(msg.str());
  }
}

bool set_preconditioner_matrix(LinearSolver& solver, const CsrMatrix& p) {
  auto* pcg = dynamic_cast<BondPreconditionedCg*>(&solver);
  if (!pcg) return false;
  pcg->set_preconditioner_matrix(p);
  return true;
}

}  // namespace ppm::linalg
