#include "linalg/krylov.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"

namespace ppm::linalg {

namespace {
double dot(const double* a, const double* b, Index n) {
  double s = 0.0;
  for (Index i = 0; i < n; ++i) s += a[i] * b[i];
  return s;
}
}  // namespace

KrylovResult PreconditionedGmres::solve(const CsrMatrix& a, LinearSolver& m,
                                        std::span<const double> b, std::span<double> x, double rtol,
                                        int max_iterations) {
  PPM_ASSERT(static_cast<Index>(b.size()) == a.rows);
  return solve([&a](std::span<const double> in, std::span<double> out) { a.multiply(in, out); }, m,
               b, x, rtol, max_iterations);
}

namespace {
constexpr int kShortCycle = 4;  ///< cycles of at most this many columns trust |g_k|
}  // namespace

KrylovResult PreconditionedGmres::solve(const Operator& a, LinearSolver& m,
                                        std::span<const double> b, std::span<double> x, double rtol,
                                        int max_iterations) {
  const auto n = static_cast<Index>(b.size());
  PPM_ASSERT(static_cast<Index>(b.size()) == n && static_cast<Index>(x.size()) == n);
  const int mr = std::max(1, restart_);
  v_.resize(static_cast<std::size_t>(mr + 1) * n);
  zb_.resize(static_cast<std::size_t>(mr) * n);
  h_.assign(static_cast<std::size_t>(mr + 1) * mr, 0.0);
  cs_.resize(mr);
  sn_.resize(mr);
  g_.resize(mr + 1);
  y_.resize(mr);
  w_.resize(n);
  r_.resize(n);

  KrylovResult out;
  std::fill(x.begin(), x.end(), 0.0);
  const double b_norm = std::sqrt(dot(b.data(), b.data(), n));
  if (b_norm == 0.0) {
    out.converged = true;
    return out;
  }
  if (!std::isfinite(b_norm)) return out;
  const double goal = rtol * b_norm;
  std::copy(b.begin(), b.end(), r_.begin());
  double r_norm = b_norm;

  while (out.iterations < max_iterations) {
    // Arnoldi on A M^-1 from v_0 = r / |r|.
    double* v0 = v_.data();
    for (Index i = 0; i < n; ++i) v0[i] = r_[i] / r_norm;
    std::fill(g_.begin(), g_.end(), 0.0);
    g_[0] = r_norm;
    int k = 0;  // columns built in this cycle
    for (int j = 0; j < mr && out.iterations < max_iterations; ++j) {
      double* vj = v_.data() + static_cast<std::size_t>(j) * n;
      double* vn = v_.data() + static_cast<std::size_t>(j + 1) * n;
      double* zj = zb_.data() + static_cast<std::size_t>(j) * n;
      m.apply_inverse(std::span<const double>(vj, n), std::span<double>(zj, n));
      a(std::span<const double>(zj, n), w_);
      ++out.iterations;
      double* hj = h_.data() + static_cast<std::size_t>(j) * (mr + 1);  // column j
      for (int i = 0; i <= j; ++i) {
        const double* vi = v_.data() + static_cast<std::size_t>(i) * n;
        const double hij = dot(w_.data(), vi, n);
        hj[i] = hij;
        for (Index q = 0; q < n; ++q) w_[q] -= hij * vi[q];
      }
      const double hn = std::sqrt(dot(w_.data(), w_.data(), n));
      hj[j + 1] = hn;
      if (hn > 0.0)
        for (Index q = 0; q < n; ++q) vn[q] = w_[q] / hn;
      // Previous rotations on column j, then the one that zeroes h(j+1, j).
      for (int i = 0; i < j; ++i) {
        const double t = cs_[i] * hj[i] + sn_[i] * hj[i + 1];
        hj[i + 1] = -sn_[i] * hj[i] + cs_[i] * hj[i + 1];
        hj[i] = t;
      }
      const double den = std::hypot(hj[j], hj[j + 1]);
      if (!(den > 0.0) || !std::isfinite(den)) break;  // breakdown: A M^-1 singular here
      cs_[j] = hj[j] / den;
      sn_[j] = hj[j + 1] / den;
      hj[j] = den;
      hj[j + 1] = 0.0;
      g_[j + 1] = -sn_[j] * g_[j];
      g_[j] = cs_[j] * g_[j];
      k = j + 1;
      if (std::abs(g_[j + 1]) <= goal || hn == 0.0) break;
    }
    if (k == 0) break;
    // y = H^-1 g (upper triangular), then x += M^-1 V y = Z y (Z kept: no extra solve).
    for (int i = k - 1; i >= 0; --i) {
      double s = g_[i];
      for (int c = i + 1; c < k; ++c) s -= h_[static_cast<std::size_t>(c) * (mr + 1) + i] * y_[c];
      y_[i] = s / h_[static_cast<std::size_t>(i) * (mr + 1) + i];
    }
    for (int i = 0; i < k; ++i) {
      const double* zi = zb_.data() + static_cast<std::size_t>(i) * n;
      for (Index q = 0; q < n; ++q) x[q] += y_[i] * zi[q];
    }
    // The least-squares residual |g_k| is |b - A x| in exact arithmetic, and to round-off
    // after a short cycle (a basis of a few vectors stays orthogonal): met there, stop
    // without another product (a Newton step on one or two applications saves a third of
    // them; the caller's next nonlinear residual is the real check). Otherwise the true
    // residual, to stop on, restart from, or report when the budget is spent.
    if (k <= kShortCycle && std::abs(g_[k]) <= goal) {
      r_norm = std::abs(g_[k]);
      out.converged = true;
      break;
    }
    a(x, w_);
    for (Index q = 0; q < n; ++q) r_[q] = b[q] - w_[q];
    r_norm = std::sqrt(dot(r_.data(), r_.data(), n));
    if (!std::isfinite(r_norm)) break;
    if (r_norm <= goal) {
      out.converged = true;
      break;
    }
  }
  out.residual = r_norm / b_norm;
  return out;
}

}  // namespace ppm::linalg
