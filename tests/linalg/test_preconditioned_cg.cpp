// Preconditioned CG and the pcg_bond solver (linalg/preconditioned_cg.hpp): CG on the
// grid Laplacian converges to the known solution; with the exact inverse as
// preconditioner it takes one iteration; pcg_bond with P = A takes one iteration and
// matches CHOLMOD; Dirichlet rows eliminated in A are eliminated in P automatically;
// the result does not depend on the thread count; missing P is an error.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/error.hpp"
#include "linalg/preconditioned_cg.hpp"
#include "test_matrices.hpp"

namespace {

using ppm::Index;
using namespace ppm::linalg;
using ppm::linalg::test::grid_operator;
using ppm::linalg::test::relative_error;
using ppm::linalg::test::relative_residual;
using ppm::linalg::test::sin_pattern;

LinearOperator csr_operator(const CsrMatrix& a) {
  return [&a](std::span<const double> x, std::span<double> y) { a.multiply(x, y); };
}

TEST(PreconditionedCg, PlainCgSolvesLaplacian) {
  const CsrMatrix a = grid_operator(30);
  const auto x_true = sin_pattern(a.rows);
  std::vector<double> b(a.rows), x(a.rows);
  a.multiply(x_true, b);
  const PcgResult r = preconditioned_cg(csr_operator(a), {}, b, x, 1e-12, 2000);
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.residual, 1e-12);
  EXPECT_LT(relative_error(x, x_true), 1e-9);
  // Unpreconditioned CG on the 30 x 30 Laplacian (condition ~ 400) needs O(sqrt(kappa))
  // = tens of iterations, far fewer than n = 900.
  EXPECT_GT(r.iterations, 20);
  EXPECT_LT(r.iterations, 200);
}

TEST(PreconditionedCg, ExactPreconditionerTakesOneIteration) {
  const CsrMatrix a = grid_operator(20);
  auto direct = make_linear_solver({});
  direct->factorize(a);
  const auto x_true = sin_pattern(a.rows);
  std::vector<double> b(a.rows), x(a.rows);
  a.multiply(x_true, b);
  const PcgResult r = preconditioned_cg(
      csr_operator(a),
      [&](std::span<const double> in, std::span<double> out) { direct->solve(in, out); }, b, x,
      1e-10, 50);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 1);
  EXPECT_LT(relative_error(x, x_true), 1e-12);
}

TEST(PreconditionedCg, ZeroRightHandSide) {
  const CsrMatrix a = grid_operator(5);
  std::vector<double> b(a.rows, 0.0), x(a.rows, 1.0);
  const PcgResult r = preconditioned_cg(csr_operator(a), {}, b, x, 1e-10, 10);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 0);
  for (double v : x) EXPECT_EQ(v, 0.0);
}

TEST(PreconditionedCg, ThreadCountDoesNotChangeTheResult) {
  const CsrMatrix a = grid_operator(120, 0.0, 0.01);
  const auto x_true = sin_pattern(a.rows);
  std::vector<double> b(a.rows), x1(a.rows), x2(a.rows);
  a.multiply(x_true, b);
  auto op = [&](int t) {
    return
        [&a, t](std::span<const double> x, std::span<double> y) { multiply_threaded(a, x, y, t); };
  };
  const PcgResult r1 = preconditioned_cg(op(1), {}, b, x1, 1e-10, 5000, 1);
  const PcgResult r2 = preconditioned_cg(op(2), {}, b, x2, 1e-10, 5000, 2);
  EXPECT_TRUE(r1.converged);
  EXPECT_EQ(r1.iterations, r2.iterations);
  for (Index i = 0; i < a.rows; ++i) ASSERT_EQ(x1[i], x2[i]) << i;
}

TEST(PcgBond, PreconditionerEqualToMatrixTakesOneIterationAndMatchesCholmod) {
  const CsrMatrix a = grid_operator(25, 0.0, 0.05);
  LinearSolverOptions o;
  o.rtol = 1e-12;
  BondPreconditionedCg pcg(o);
  EXPECT_EQ(pcg.name(), "pcg_bond");
  pcg.set_preconditioner_matrix(a);
  pcg.analyze(a);
  pcg.factorize(a);
  const auto x_true = sin_pattern(a.rows);
  std::vector<double> b(a.rows), x(a.rows);
  a.multiply(x_true, b);
  pcg.solve(b, x);
  // The preconditioner's single-precision sweeps meet rtol 1e-12 in two iterations (each
  // gains ~1e-7); its exact double solve in one.
  EXPECT_EQ(pcg.stats().iterations, 2);
  EXPECT_LT(relative_error(x, x_true), 1e-12);
  EXPECT_EQ(pcg.stats().factorizations, 1);
  {
    LinearSolverOptions od = o;
    od.single_precision_preconditioner = false;
    BondPreconditionedCg exact(od);
    exact.set_preconditioner_matrix(a);
    exact.factorize(a);
    std::vector<double> xd(a.rows);
    exact.solve(b, xd);
    EXPECT_EQ(exact.stats().iterations, 1);
    EXPECT_LT(relative_error(xd, x_true), 1e-12);
  }
  // Refactorizing A with the same values and the same P does not refactor P.
  pcg.factorize(a);
  EXPECT_EQ(pcg.stats().factorizations, 1);
  // b aliasing x.
  std::vector<double> bx = b;
  pcg.solve(bx, bx);
  EXPECT_LT(relative_error(bx, x_true), 1e-12);
}

TEST(PcgBond, EliminatedRowsCarryOverToThePreconditioner) {
  // A: Laplacian with a shift, Dirichlet on every 7th dof; P: the unshifted Laplacian
  // (a different, spectrally equivalent SPD matrix) with no elimination.
  CsrMatrix a = grid_operator(30, 0.0, 0.3);
  const CsrMatrix p = grid_operator(30);
  std::vector<std::uint8_t> fixed(a.rows, 0);
  for (Index i = 0; i < a.rows; i += 7) fixed[i] = 1;
  apply_dirichlet(a, fixed, 5.0);
  LinearSolverOptions o;
  o.rtol = 1e-11;
  auto direct = make_linear_solver(o);
  direct->factorize(a);
  std::vector<double> b(a.rows), x_ref(a.rows), x(a.rows);
  for (Index i = 0; i < a.rows; ++i) b[i] = fixed[i] ? 0.0 : std::sin(0.3 * i) + 1.0;
  direct->solve(b, x_ref);
  BondPreconditionedCg pcg(o);
  pcg.set_preconditioner_matrix(p);
  pcg.factorize(a);
  pcg.solve(b, x);
  EXPECT_LT(relative_error(x, x_ref), 1e-9);
  for (Index i = 0; i < a.rows; ++i)
    if (fixed[i]) {
      EXPECT_EQ(x[i], 0.0) << i;
    }
  // P differs from A by 0.3 on the diagonal (kappa(P^-1 A) <= 1.3 / 1): a handful of
  // iterations, against ~70 for unpreconditioned CG.
  EXPECT_LE(pcg.stats().iterations, 15);
  EXPECT_EQ(pcg.stats().factorizations, 1);
  // A new Dirichlet set refactors P once.
  fixed[1] = 1;
  apply_dirichlet(a, fixed, 5.0);
  pcg.factorize(a);
  EXPECT_EQ(pcg.stats().factorizations, 2);
}

TEST(PcgBond, WithoutPreconditionerMatrixThrows) {
  const CsrMatrix a = grid_operator(4);
  BondPreconditionedCg pcg({});
  EXPECT_THROW(pcg.factorize(a), ppm::NumericalError);
  auto other = make_linear_solver({});
  EXPECT_FALSE(set_preconditioner_matrix(*other, a));
  EXPECT_TRUE(set_preconditioner_matrix(pcg, a));
  EXPECT_NO_THROW(pcg.factorize(a));
}

TEST(PcgBond, NoConvergenceIsANumericalError) {
  const CsrMatrix a = grid_operator(30);
  LinearSolverOptions o;
  o.max_iterations = 2;
  BondPreconditionedCg pcg(o);
  pcg.set_preconditioner_matrix(grid_operator(30, 0.0, 3.0));
  pcg.factorize(a);
  std::vector<double> b(a.rows, 1.0), x(a.rows);
  EXPECT_THROW(pcg.solve(b, x), ppm::NumericalError);
}

}  // namespace
