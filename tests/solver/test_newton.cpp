// Newton on small systems with known solutions: quadratic convergence, the absolute
// floor (a step with no load change converges in zero iterations), factorization reuse
// for a Jacobian constant in x, Dirichlet dofs, and failure reports for NaN/divergence.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "linalg/linear_solver.hpp"
#include "solver/newton.hpp"
#include "solver/predictor.hpp"

namespace ppm::solver {
namespace {

/// Chain of n dofs: R_i = k (2x_i - x_{i-1} - x_{i+1}) + c x_i^3 - f_i, x_0 = x_{n+1} = 0.
/// With c = 0 the Jacobian is constant (tridiagonal SPD).
class Chain final : public NonlinearSystem {
 public:
  Chain(Index n, double k, double c, double f) : n_(n), k_(k), c_(c), f_(f) {
    std::vector<Index> off{0}, adj;
    for (Index i = 0; i < n; ++i) {
      for (Index j = std::max<Index>(0, i - 1); j <= std::min(n - 1, i + 1); ++j) adj.push_back(j);
      off.push_back(static_cast<Index>(adj.size()));
    }
    pattern_ = linalg::block_pattern(off, adj, 1);
    constrained_.assign(n, 0);
  }
  Index size() const override { return n_; }
  void residual(std::span<const double> x, std::span<double> r) override {
    ++residual_calls;
    for (Index i = 0; i < n_; ++i) {
      const double left = i > 0 ? x[i - 1] : 0.0, right = i + 1 < n_ ? x[i + 1] : 0.0;
      r[i] = k_ * (2 * x[i] - left - right) + c_ * x[i] * x[i] * x[i] - f_ + skew * (right - left);
      if (poison_ && i == 3) r[i] = std::numeric_limits<double>::quiet_NaN();
      // A floor (round-off stand-in): noise_ times a function of x that no Newton step
      // can follow (it changes sign over 1e-12 of x).
      if (noise_ != 0.0) r[i] += noise_ * std::sin(1e12 * x[i] + static_cast<double>(i));
    }
  }
  void jacobian(std::span<const double> x, linalg::CsrMatrix& a) override {
    // approximate: the preconditioner drops the cubic term and halves the coupling.
    const double off = approximate ? 0.5 : 1.0, cubic = approximate ? 0.0 : 3 * c_;
    for (Index i = 0; i < n_; ++i)
      for (Index p = a.row_ptr[i]; p < a.row_ptr[i + 1]; ++p)
        a.val[p] = a.col[p] == i ? 2 * k_ + cubic * x[i] * x[i]
                                 : -off * k_ + (a.col[p] > i ? skew : -skew);
  }
  bool jacobian_is_approximate() const override { return approximate; }
  const linalg::CsrMatrix& pattern() const override { return pattern_; }
  // The exact product, when offered: J(x_lin) v.
  bool has_jacobian_product() const override { return offer_product; }
  void linearize(std::span<const double> x) override { x_lin.assign(x.begin(), x.end()); }
  void jacobian_product(std::span<const double> v, std::span<double> out) override {
    ++products;
    for (Index i = 0; i < n_; ++i) {
      const double left = i > 0 ? v[i - 1] : 0.0, right = i + 1 < n_ ? v[i + 1] : 0.0;
      out[i] = k_ * (2 * v[i] - left - right) + 3 * c_ * x_lin[i] * x_lin[i] * v[i] +
               skew * (right - left);
    }
  }
  std::uint64_t jacobian_version() const override { return version; }
  bool jacobian_depends_on_x() const override { return c_ != 0.0; }
  std::span<const std::uint8_t> constrained() const override { return constrained_; }
  double dirichlet_diagonal() const override { return 2 * k_; }

  std::uint64_t version = 1;
  int residual_calls = 0;
  bool offer_product = false;
  bool approximate = false;  // with offer_product: jacobian() is only a preconditioner
  double skew = 0.0;         // + skew (x_{i+1} - x_{i-1}): a non-symmetric Jacobian
  int products = 0;
  std::vector<double> x_lin;
  bool poison_ = false;
  double noise_ = 0.0;
  std::vector<std::uint8_t> constrained_;

 private:
  Index n_;
  double k_, c_;

 public:
  double f_;

 private:
  linalg::CsrMatrix pattern_;
};

// The preconditioner applications in double (CHOLMOD's solve): these tests count GMRES
// iterations on factorizations that are exact at the start (one application suffices),
// which the default single-precision sweeps meet only to ~1e-7 per application.
linalg::LinearSolverOptions cholmod() {
  linalg::LinearSolverOptions o;
  o.kind = linalg::LinearSolverKind::cholmod;
  o.single_precision_preconditioner = false;
  return o;
}

TEST(Newton, QuadraticConvergenceOnCubicChain) {
  Chain sys(20, 1.0, 5.0, 0.7);
  auto lin = linalg::make_linear_solver(cholmod());
  NewtonOptions o;
  o.rtol = 1e-13;
  o.line_search = true;
  o.reuse = FactorizationReuse::exact;
  Newton newton(o, *lin);
  std::vector<double> x(20, 0.0);
  const auto rep = newton.solve(sys, x);
  ASSERT_TRUE(rep.converged) << rep.failure;
  // Observed order from the last three residuals: log(r_{k+1}/r_k)/log(r_k/r_{k-1}).
  const auto& r = rep.residuals;
  ASSERT_GE(r.size(), 4u);
  const std::size_t k = r.size() - 2;
  const double order = std::log(r[k + 1] / r[k]) / std::log(r[k] / r[k - 1]);
  if (r[k + 1] > 1e-15) {
    EXPECT_GE(order, 1.8);
  }
  EXPECT_EQ(rep.factorizations, rep.iterations);  // Jacobian depends on x
  std::vector<double> res(20);
  sys.residual(x, res);
  for (double v : res) EXPECT_LT(std::abs(v), 1e-12);
}

// reference_max caps the |R_0| that rtol is relative to: a start far from the solution
// (|R_0| ~ 1e3, a few new fracture points in the flow stage) no longer loosens the
// converged residual to rtol |R_0|.
TEST(Newton, ReferenceMaxCapsTheRelativeTolerance) {
  for (const double cap : {std::numeric_limits<double>::infinity(), 1.0}) {
    Chain sys(20, 1.0, 5.0, 0.7);
    auto lin = linalg::make_linear_solver(cholmod());
    NewtonOptions o;
    o.rtol = 1e-4;
    o.reference_max = cap;
    o.reuse = FactorizationReuse::exact;
    Newton newton(o, *lin);
    std::vector<double> x(20, 3.0);  // |R_0| = 600
    const auto rep = newton.solve(sys, x);
    ASSERT_TRUE(rep.converged) << rep.failure;
    EXPECT_GT(rep.initial_residual, 500.0);
    if (std::isinf(cap)) {
      EXPECT_LE(rep.final_residual, 1e-4 * rep.initial_residual);
      EXPECT_GT(rep.final_residual, 1e-4);  // stopped above the capped target
    } else {
      EXPECT_LE(rep.final_residual, 1e-4);
    }
  }
}

TEST(Newton, ZeroLoadChangeConvergesInZeroIterations) {
  Chain sys(10, 1.0, 0.0, 0.0);
  auto lin = linalg::make_linear_solver(cholmod());
  NewtonOptions o;
  o.atol = 1e-14;
  Newton newton(o, *lin);
  std::vector<double> x(10, 0.0);
  const auto rep = newton.solve(sys, x);
  EXPECT_TRUE(rep.converged);
  EXPECT_EQ(rep.iterations, 0);
  EXPECT_EQ(rep.factorizations, 0);
}

TEST(Newton, ReusesFactorizationWhileJacobianUnchanged) {
  Chain sys(50, 2.0, 0.0, 1.0);
  auto lin = linalg::make_linear_solver(cholmod());
  NewtonOptions o;
  o.rtol = 1e-12;
  o.reuse = FactorizationReuse::exact;
  Newton newton(o, *lin);
  std::vector<double> x(50, 0.0);
  auto rep = newton.solve(sys, x);
  ASSERT_TRUE(rep.converged);
  EXPECT_EQ(rep.iterations, 1);  // linear system: one exact Newton step
  EXPECT_EQ(rep.factorizations, 1);
  // Second "time step" with a new load: same Jacobian, no refactorization.
  sys.f_ = 2.0;
  rep = newton.solve(sys, x);
  ASSERT_TRUE(rep.converged);
  EXPECT_EQ(rep.factorizations, 0);
  EXPECT_EQ(lin->stats().analyses, 1);
  EXPECT_EQ(lin->stats().factorizations, 1);
  // A changed Jacobian version (bonds broke) forces one refactorization.
  ++sys.version;
  sys.f_ = 3.0;
  rep = newton.solve(sys, x);
  EXPECT_EQ(rep.factorizations, 1);
  // Exact solution of the discrete Poisson chain: x_i = f/(2k) * (i+1)(n-i).
  for (Index i = 0; i < 50; ++i) EXPECT_NEAR(x[i], 3.0 / (2 * 2.0) * (i + 1) * (50 - i), 1e-8);
}

// Krylov reuse (the default): one factorization serves a Jacobian that moves with x;
// GMRES on the kept factorization keeps Newton's quadratic convergence.
TEST(Newton, KrylovReuseKeepsQuadraticConvergenceWithOneFactorization) {
  Chain sys(20, 1.0, 5.0, 0.7);
  auto lin = linalg::make_linear_solver(cholmod());
  NewtonOptions o;
  o.rtol = 1e-13;
  o.krylov_budget = 1000;  // these chains are so small that a factorization costs ~2 solves
  Newton newton(o, *lin);
  std::vector<double> x(20, 0.0);
  const auto rep = newton.solve(sys, x);
  ASSERT_TRUE(rep.converged) << rep.failure;
  EXPECT_EQ(rep.factorizations, 1);
  EXPECT_EQ(rep.krylov_solves, rep.iterations - 1);
  EXPECT_GT(rep.linear_iterations, 0);
  // Same iteration count as exact Newton (the forcing term keeps the linear error at a
  // tenth of the target), and the same solution.
  Chain ref_sys(20, 1.0, 5.0, 0.7);
  auto lin2 = linalg::make_linear_solver(cholmod());
  o.reuse = FactorizationReuse::exact;
  Newton exact(o, *lin2);
  std::vector<double> xr(20, 0.0);
  const auto ref = exact.solve(ref_sys, xr);
  ASSERT_TRUE(ref.converged);
  EXPECT_LE(rep.iterations, ref.iterations + 1);
  for (Index i = 0; i < 20; ++i) EXPECT_NEAR(x[i], xr[i], 1e-12 * std::abs(xr[i]) + 1e-14);
}

// A system with an exact Jacobian product: GMRES on the kept factorization multiplies with
// it at any forcing term (here rtol 1e-13, far below what differences can meet), so the
// tangent is assembled once, to factorize; the same iterations and solution as with the
// assembled products, and Dirichlet dofs keep their values.
TEST(Newton, ExactJacobianProductReplacesTheAssembledTangent) {
  auto run = [](bool product, std::vector<double>& x, NewtonReport& rep, long& tangents,
                int& products) {
    Chain sys(30, 1.0, 5.0, 0.7);
    sys.offer_product = product;
    sys.constrained_[0] = 1;
    auto lin = linalg::make_linear_solver(cholmod());
    NewtonOptions o;
    o.rtol = 1e-13;
    o.krylov_budget = 1000;
    o.matrix_free = false;  // no directional differences: the product or the assembly
    Newton newton(o, *lin);
    x.assign(30, 0.0);
    x[0] = 0.25;
    rep = newton.solve(sys, x);
    tangents = newton.times().jacobians;
    products = sys.products;
  };
  std::vector<double> xp, xa;
  NewtonReport rp, ra;
  long tp = 0, ta = 0;
  int np = 0, na = 0;
  run(true, xp, rp, tp, np);
  run(false, xa, ra, ta, na);
  ASSERT_TRUE(rp.converged) << rp.failure;
  ASSERT_TRUE(ra.converged) << ra.failure;
  EXPECT_EQ(rp.iterations, ra.iterations);
  EXPECT_EQ(rp.factorizations, ra.factorizations);
  EXPECT_EQ(rp.krylov_solves, ra.krylov_solves);
  EXPECT_GT(rp.krylov_solves, 2);
  EXPECT_EQ(rp.linear_iterations, ra.linear_iterations);
  EXPECT_EQ(tp, rp.factorizations) << "the product: tangents only to factorize";
  EXPECT_EQ(ta, ra.iterations) << "assembled: one tangent per iteration";
  EXPECT_LT(tp, ta);
  EXPECT_GE(np, rp.linear_iterations - rp.factorizations);
  EXPECT_EQ(na, 0);
  EXPECT_EQ(xp[0], 0.25);
  for (Index i = 0; i < 30; ++i) EXPECT_NEAR(xp[i], xa[i], 1e-12 * std::abs(xa[i]) + 1e-14);
}

// An approximate Jacobian (a preconditioner: here without the cubic term and with half the
// coupling) with the exact product: every solve is GMRES, none direct; Newton converges to
// the exact solution in about exact Newton's iterations, and a factorization serves many
// solves (refactorized by the staleness budget only, not by the iteration count).
TEST(Newton, ApproximateJacobianPreconditionsGmresOnTheExactProduct) {
  Chain sys(40, 1.0, 5.0, 0.7);
  sys.offer_product = true;
  sys.approximate = true;
  auto lin = linalg::make_linear_solver(cholmod());
  NewtonOptions o;
  o.rtol = 1e-12;
  o.refactorize_after = 2;  // ignored here: the preconditioner always needs more
  o.krylov_budget = 1000;
  Newton newton(o, *lin);
  std::vector<double> x(40, 0.0);
  const auto rep = newton.solve(sys, x);
  ASSERT_TRUE(rep.converged) << rep.failure;
  EXPECT_EQ(rep.factorizations, 1);
  EXPECT_EQ(rep.krylov_solves, rep.iterations - 1);
  EXPECT_EQ(newton.times().solves, 0) << "no direct solve with an approximate factorization";
  EXPECT_GT(rep.linear_iterations, 3 * rep.iterations);
  Chain ref_sys(40, 1.0, 5.0, 0.7);
  auto lin2 = linalg::make_linear_solver(cholmod());
  o.reuse = FactorizationReuse::exact;
  Newton exact(o, *lin2);
  std::vector<double> xr(40, 0.0);
  const auto ref = exact.solve(ref_sys, xr);
  ASSERT_TRUE(ref.converged);
  EXPECT_LE(rep.iterations, ref.iterations + 1);
  for (Index i = 0; i < 40; ++i) EXPECT_NEAR(x[i], xr[i], 1e-10 * std::abs(xr[i]) + 1e-13);
  // Too few GMRES iterations for the fresh preconditioner: a clear failure, no direct solve.
  Chain hard(40, 1.0, 5.0, 0.7);
  hard.offer_product = true;
  hard.approximate = true;
  auto lin3 = linalg::make_linear_solver(cholmod());
  NewtonOptions o3 = o;
  o3.reuse = FactorizationReuse::krylov;
  o3.krylov_max_iterations = 2;
  Newton capped(o3, *lin3);
  std::vector<double> y(40, 0.0);
  const auto bad = capped.solve(hard, y);
  EXPECT_FALSE(bad.converged);
  EXPECT_NE(bad.failure.find("GMRES on the fresh preconditioner"), std::string::npos)
      << bad.failure;
}

// A solver that factorizes only the symmetric part of a non-symmetric Jacobian
// (cholmod_symmetric): every solve is GMRES on the assembled Jacobian or its matrix-free
// product, none direct; the solution and iteration count of exact Newton with UMFPACK.
TEST(Newton, SymmetricPartFactorizationPreconditionsGmresOnTheJacobian) {
  for (const bool matrix_free : {false, true}) {
    Chain sys(40, 1.0, 5.0, 0.7);
    sys.skew = 0.3;
    linalg::LinearSolverOptions lo;
    lo.kind = linalg::LinearSolverKind::cholmod_symmetric;
    auto lin = linalg::make_linear_solver(lo);
    NewtonOptions o;
    o.rtol = 1e-10;
    o.krylov_budget = 1000;
    o.matrix_free = matrix_free;
    Newton newton(o, *lin);
    std::vector<double> x(40, 0.0);
    const auto rep = newton.solve(sys, x);
    ASSERT_TRUE(rep.converged) << rep.failure;
    EXPECT_FALSE(lin->factors_exactly());
    EXPECT_EQ(rep.factorizations, 1);
    EXPECT_EQ(newton.times().solves, 0) << "no direct solve with the symmetric part's factor";
    EXPECT_EQ(rep.krylov_solves, rep.iterations - 1);
    EXPECT_GT(rep.linear_iterations, rep.iterations);
    Chain ref_sys(40, 1.0, 5.0, 0.7);
    ref_sys.skew = 0.3;
    linalg::LinearSolverOptions uo;
    uo.kind = linalg::LinearSolverKind::umfpack;
    auto lin2 = linalg::make_linear_solver(uo);
    o.reuse = FactorizationReuse::exact;
    Newton exact(o, *lin2);
    std::vector<double> xr(40, 0.0);
    const auto ref = exact.solve(ref_sys, xr);
    ASSERT_TRUE(ref.converged);
    EXPECT_LE(rep.iterations, ref.iterations + 1);
    for (Index i = 0; i < 40; ++i) EXPECT_NEAR(x[i], xr[i], 1e-8 * std::abs(xr[i]) + 1e-12);
  }
}

// A sequence of solves under a load that moves along a fixed shape with a cubic time
// history (which the quadratic extrapolation of the caller cannot follow exactly): with a
// secant memory the later steps start at the solution to within the tolerance (no Newton
// iteration); the solutions agree with those without memory to the tolerance.
TEST(Newton, SecantMemoryMovesTheStartOntoTheSolutionOfASmoothSequence) {
  auto run = [](int memory, std::vector<std::vector<double>>& xs, int& iterations,
                int& secant_starts) {
    Chain sys(30, 1.0, 0.0, 0.0);  // linear: the secants are exact
    auto lin = linalg::make_linear_solver(cholmod());
    NewtonOptions o;
    o.rtol = 1e-8;
    Newton newton(o, *lin);
    SecantMemory mem(memory);
    Extrapolator pred(2);
    std::vector<double> x(30, 0.0), guess(30);
    iterations = secant_starts = 0;
    for (int step = 1; step <= 12; ++step) {
      const double t = 0.1 * step;
      sys.f_ = 1.0 + t * t * t;  // a uniform load with a cubic history
      const bool predicted = pred.predict(t, guess);
      const auto rep = newton.solve(
          sys, x, predicted ? std::span<const double>(guess) : std::span<const double>(), &mem);
      ASSERT_TRUE(rep.converged) << rep.failure;
      if (step > 6) iterations += rep.iterations;
      if (rep.secant) ++secant_starts;
      pred.push(t, x);
      xs.push_back(x);
    }
  };
  std::vector<std::vector<double>> with, without;
  int it_with = 0, it_without = 0, sec_with = 0, sec_without = 0;
  run(4, with, it_with, sec_with);
  run(0, without, it_without, sec_without);
  EXPECT_EQ(sec_without, 0);
  EXPECT_GT(sec_with, 5);
  EXPECT_GT(it_without, 4) << "the quadratic predictor alone misses the tolerance";
  EXPECT_EQ(it_with, 0) << "the secant step lands within the tolerance";
  for (std::size_t s = 0; s < with.size(); ++s)
    for (Index i = 0; i < 30; ++i)
      EXPECT_NEAR(with[s][i], without[s][i], 1e-6 * std::abs(without[s][i]));
}

TEST(Newton, KrylovReuseSurvivesAJacobianChangeWithoutRefactorizing) {
  Chain sys(50, 2.0, 0.0, 1.0);
  auto lin = linalg::make_linear_solver(cholmod());
  NewtonOptions o;
  o.rtol = 1e-12;
  o.krylov_budget = 1000;
  Newton newton(o, *lin);
  std::vector<double> x(50, 0.0);
  ASSERT_TRUE(newton.solve(sys, x).converged);
  // The "bonds broke" change: stiffer chain, new version. GMRES on the old factor.
  Chain stiff(50, 2.5, 0.0, 3.0);
  stiff.version = 2;
  std::vector<double> y = x;
  const auto rep = newton.solve(stiff, y);
  ASSERT_TRUE(rep.converged) << rep.failure;
  EXPECT_EQ(rep.factorizations, 0);
  EXPECT_EQ(rep.krylov_solves, rep.iterations);
  for (Index i = 0; i < 50; ++i)
    EXPECT_NEAR(y[i], 3.0 / (2 * 2.5) * (i + 1) * (50 - i), 1e-9 * 3.0 / 5.0 * 625);
}

TEST(Newton, KrylovReuseRefactorizesAfterASlowSolveAndNoneRefactorizesAlways) {
  Chain sys(200, 1.0, 0.0, 1.0);
  auto lin = linalg::make_linear_solver(cholmod());
  NewtonOptions o;
  o.rtol = 1e-12;
  o.refactorize_after = 1;  // any GMRES solve that needs 2+ applications is "slow"
  o.krylov_budget = 1000;
  Newton newton(o, *lin);
  std::vector<double> x(200, 0.0);
  ASSERT_TRUE(newton.solve(sys, x).converged);
  // A Jacobian far from the factorized one (a stiff cubic term): the first GMRES solve
  // needs several applications, so the next Newton iteration refactorizes.
  Chain soft(200, 1.0, 40.0, 1.0);
  soft.version = 2;
  std::fill(x.begin(), x.end(), 0.0);
  auto rep = newton.solve(soft, x);
  ASSERT_TRUE(rep.converged) << rep.failure;
  ASSERT_GE(rep.iterations, 2);
  EXPECT_GE(rep.krylov_solves, 1);
  EXPECT_GT(rep.linear_iterations, 1);
  EXPECT_GE(rep.factorizations, 1);
  std::vector<double> res(200);
  soft.residual(x, res);
  for (double v : res) EXPECT_LT(std::abs(v), 1e-10);
  Chain softer(200, 1.0, 40.0, 1.0);
  // reuse = none: every iteration refactorizes, even with an unchanged Jacobian.
  o.reuse = FactorizationReuse::none;
  newton.set_options(o);
  softer.f_ = 2.0;
  rep = newton.solve(softer, x);
  ASSERT_TRUE(rep.converged);
  EXPECT_EQ(rep.factorizations, rep.iterations);
  EXPECT_GE(rep.iterations, 1);
}

// GMRES that misses on every stale factorization (one application allowed, a stiff cubic
// that moves the tangent at every iteration): the misses back off, so after the k-th the
// next 2^(k-1) - 1 stale solves refactorize without trying (misses 5 of 21 here). Without the
// back-off every iteration would spend a failed application before refactorizing.
TEST(Newton, FailedKrylovAttemptsBackOff) {
  Chain sys(100, 1.0, 0.0, 1.0);
  auto lin = linalg::make_linear_solver(cholmod());
  NewtonOptions o;
  o.rtol = 1e-12;
  o.krylov_budget = 1000;
  o.krylov_max_iterations = 1;
  o.line_search = true;
  Newton newton(o, *lin);
  std::vector<double> x(100, 0.0);
  ASSERT_TRUE(newton.solve(sys, x).converged);
  Chain nl(100, 1.0, 500.0, 40.0);
  nl.version = 2;
  std::fill(x.begin(), x.end(), 0.0);
  const auto rep = newton.solve(nl, x);
  ASSERT_TRUE(rep.converged) << rep.failure;
  ASSERT_GE(rep.iterations, 8);
  // The first iteration (at x = 0, the tangent of the factorized linear chain) is GMRES's;
  // every later one refactorizes.
  EXPECT_EQ(rep.krylov_solves, 1);
  EXPECT_EQ(rep.factorizations, rep.iterations - 1);
  // Attempts k, k + 1, k + 3, k + 7, k + 15, ...: about log2 of the iterations, where
  // without the back-off every stale iteration would attempt (and miss) first.
  EXPECT_GE(rep.krylov_misses, 3);
  EXPECT_LE(rep.krylov_misses, 2 + static_cast<int>(std::log2(rep.iterations)))
      << rep.iterations << " iterations";
  std::vector<double> res(100);
  nl.residual(x, res);
  for (double v : res) EXPECT_LT(std::abs(v), 1e-8);
}

// The default budget: GMRES applications worth one factorization, from the flop counts.
// A 1D chain's Cholesky costs about as much as a solve, so the budget is its floor of 2:
// on one kept factorization the first GMRES solve may use 2 applications and later ones
// at most 2 more than the first in total, i.e. at most 4 + 2 per factorization.
TEST(Newton, KrylovBudgetFromFlopsRefactorizesCheapFactorizations) {
  Chain sys(100, 1.0, 0.0, 1.0);
  auto lin = linalg::make_linear_solver(cholmod());
  NewtonOptions o;
  o.rtol = 1e-12;
  Newton newton(o, *lin);
  std::vector<double> x(100, 0.0);
  ASSERT_TRUE(newton.solve(sys, x).converged);
  EXPECT_GT(lin->stats().factorization_flops, 0.0);
  EXPECT_GT(lin->stats().solve_flops, 0.0);
  Chain nl(100, 1.0, 30.0, 1.0);
  nl.version = 2;
  std::fill(x.begin(), x.end(), 0.0);
  const auto rep = newton.solve(nl, x);
  ASSERT_TRUE(rep.converged) << rep.failure;
  EXPECT_GE(rep.factorizations, 1);
  EXPECT_LE(rep.linear_iterations, 6 * (rep.factorizations + 1));
  EXPECT_LT(rep.linear_iterations, 3 * rep.iterations);
}

TEST(Newton, DirichletDofsKeepTheirValues) {
  Chain sys(10, 1.0, 0.0, 0.0);
  sys.constrained_[0] = 1;
  sys.constrained_[9] = 1;
  auto lin = linalg::make_linear_solver(cholmod());
  Newton newton({}, *lin);
  std::vector<double> x(10, 0.0);
  x[0] = 1.0;
  x[9] = 1.0;  // the interior must become linear between... plus the wall at 0 outside
  const auto rep = newton.solve(sys, x);
  ASSERT_TRUE(rep.converged);
  EXPECT_EQ(x[0], 1.0);
  EXPECT_EQ(x[9], 1.0);
  // Interior equation 2x_i - x_{i-1} - x_{i+1} = 0 with x_0 = x_9 = 1: x_i = 1.
  for (Index i = 1; i < 9; ++i) EXPECT_NEAR(x[i], 1.0, 1e-8);
}

TEST(Newton, ReportsNaNWithTheOffendingDof) {
  Chain sys(10, 1.0, 0.0, 1.0);
  sys.poison_ = true;
  auto lin = linalg::make_linear_solver(cholmod());
  Newton newton({}, *lin);
  std::vector<double> x(10, 0.0);
  const auto rep = newton.solve(sys, x);
  EXPECT_FALSE(rep.converged);
  EXPECT_NE(rep.failure.find("NaN"), std::string::npos);
  EXPECT_EQ(rep.worst_dof, 3);
}

TEST(Newton, ReportsNonConvergenceAfterMaxIterations) {
  Chain sys(10, 1.0, 50.0, 100.0);
  auto lin = linalg::make_linear_solver(cholmod());
  NewtonOptions o;
  o.max_iterations = 2;
  o.rtol = 1e-14;
  Newton newton(o, *lin);
  std::vector<double> x(10, 0.0);
  const auto rep = newton.solve(sys, x);
  EXPECT_FALSE(rep.converged);
  EXPECT_EQ(rep.iterations, 2);
  EXPECT_NE(rep.failure.find("no convergence"), std::string::npos);
}

TEST(Newton, RoundoffFloorIsAcceptedOnlyWhenAskedAndOnlyAfterTheReduction) {
  // R0 ~ 100 (f = 100 per dof); a floor of 1e-7 per dof sits above rtol |R0| = 1e-12.
  Chain exact(10, 1.0, 50.0, 100.0);
  auto lin = linalg::make_linear_solver(cholmod());
  NewtonOptions o;
  o.rtol = 1e-14;
  o.max_iterations = 40;
  std::vector<double> x_exact(10, 0.0);
  ASSERT_TRUE(Newton(o, *lin).solve(exact, x_exact).converged);

  Chain noisy(10, 1.0, 50.0, 100.0);
  noisy.noise_ = 1e-7;
  std::vector<double> x(10, 0.0);
  auto rep = Newton(o, *lin).solve(noisy, x);
  EXPECT_FALSE(rep.converged);  // off by default: the floor is a failure

  o.roundoff_rtol = 1e-3;
  x.assign(10, 0.0);
  rep = Newton(o, *lin).solve(noisy, x);
  ASSERT_TRUE(rep.converged);
  EXPECT_TRUE(rep.roundoff);
  EXPECT_LE(rep.final_residual, 1e-3 * rep.initial_residual);
  for (int i = 0; i < 10; ++i) EXPECT_NEAR(x[i], x_exact[i], 1e-6 * std::abs(x_exact[i]));

  // A floor above roundoff_rtol |R0| is still a failure.
  noisy.noise_ = 1.0;
  o.roundoff_rtol = 1e-3;
  x.assign(10, 0.0);
  rep = Newton(o, *lin).solve(noisy, x);
  EXPECT_FALSE(rep.converged);
}

// solver.newton.predictor's start: a guess that is the solution converges in zero
// iterations with the tolerance still relative to the plain start; a worse guess is
// ignored (the same iterates as without it).
TEST(Newton, GuessIsTakenOnlyWhenItLowersTheResidual) {
  Chain sys(30, 1.0, 0.0, 1.0);
  auto lin = linalg::make_linear_solver(cholmod());
  NewtonOptions o;
  o.rtol = 1e-10;
  Newton newton(o, *lin);
  std::vector<double> x1(30, 0.0);
  ASSERT_TRUE(newton.solve(sys, x1).converged);
  // Load doubled: the exact solution is 2 x1 (linear chain).
  sys.f_ = 2.0;
  std::vector<double> guess(30), x = x1;
  for (Index i = 0; i < 30; ++i) guess[i] = 2.0 * x1[i];
  std::vector<double> r(30);
  sys.residual(x1, r);
  const double plain = free_norm(r, sys.constrained());
  auto rep = newton.solve(sys, x, guess);
  ASSERT_TRUE(rep.converged);
  EXPECT_TRUE(rep.predicted);
  EXPECT_EQ(rep.iterations, 0);
  EXPECT_DOUBLE_EQ(rep.initial_residual, plain);
  EXPECT_LT(rep.residuals[0], 1e-10 * plain);
  for (Index i = 0; i < 30; ++i) EXPECT_EQ(x[i], guess[i]);
  // A guess farther off than the plain start: ignored.
  std::vector<double> y = x1, z = x1;
  for (Index i = 0; i < 30; ++i) guess[i] = -10.0 * x1[i];
  sys.f_ = 2.5;
  const auto with = newton.solve(sys, y, guess);
  const auto without = newton.solve(sys, z);
  ASSERT_TRUE(with.converged && without.converged);
  EXPECT_FALSE(with.predicted);
  EXPECT_EQ(with.iterations, without.iterations);
  for (Index i = 0; i < 30; ++i) EXPECT_EQ(y[i], z[i]);
}

// Krylov reuse, matrix-free (the default): from a start near the solution (forcing term
// >= 1e-6) GMRES multiplies by directional differences of the residual and the tangent
// is not assembled; the converged state equals exact Newton's to the tolerance. Off, the
// same solve assembles it.
TEST(Newton, MatrixFreeKrylovSolvesWithoutAssemblingTheTangent) {
  // The solution at the second load (exact Newton), perturbed by 1e-4: the start.
  std::vector<double> ref(40, 0.0);
  {
    Chain sys(40, 1.0, 5.0, 0.72);
    auto lin = linalg::make_linear_solver(cholmod());
    NewtonOptions o;
    o.rtol = 1e-13;
    o.reuse = FactorizationReuse::exact;
    Newton exact(o, *lin);
    ASSERT_TRUE(exact.solve(sys, ref).converged);
  }
  auto run = [&ref](bool matrix_free, std::vector<double>& x, NewtonReport& second,
                    long& tangents) {
    Chain sys(40, 1.0, 5.0, 0.7);
    auto lin = linalg::make_linear_solver(cholmod());
    NewtonOptions o;
    o.rtol = 1e-6;
    o.krylov_budget = 1000;
    o.matrix_free = matrix_free;
    Newton newton(o, *lin);
    x.assign(40, 0.0);
    EXPECT_TRUE(newton.solve(sys, x).converged);  // factorizes
    const long before = newton.times().jacobians;
    // A slightly larger load, from a start close to its solution: a forcing term of
    // 0.1 target / |R| well above 1e-6.
    sys.f_ = 0.72;
    std::vector<double> guess(ref);
    for (std::size_t i = 0; i < guess.size(); ++i)
      guess[i] *= 1.0 + 1e-4 * std::sin(static_cast<double>(i));
    second = newton.solve(sys, x, guess);
    tangents = newton.times().jacobians - before;
  };
  std::vector<double> xf, xa;
  NewtonReport rf, ra;
  long tf = -1, ta = -1;
  run(true, xf, rf, tf);
  run(false, xa, ra, ta);
  ASSERT_TRUE(rf.converged) << rf.failure;
  ASSERT_TRUE(ra.converged) << ra.failure;
  EXPECT_TRUE(rf.predicted);
  EXPECT_GE(rf.iterations, 1);
  EXPECT_EQ(rf.factorizations, 0);
  EXPECT_EQ(rf.krylov_solves, rf.iterations);
  EXPECT_EQ(tf, 0) << "matrix-free: no tangent assembly";
  EXPECT_EQ(ta, ra.iterations) << "assembled: one tangent per iteration";
  // Both converged to rtol 1e-6 of |R_0|: each within 1e-6 of the exact solution (the
  // start was 1e-4 off).
  double scale = 0.0, df = 0.0, da = 0.0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    scale = std::max(scale, std::abs(ref[i]));
    df = std::max(df, std::abs(xf[i] - ref[i]));
    da = std::max(da, std::abs(xa[i] - ref[i]));
  }
  EXPECT_GT(scale, 0.1);
  EXPECT_LT(df, 1e-6 * scale);
  EXPECT_LT(da, 1e-6 * scale);
}

}  // namespace
}  // namespace ppm::solver
