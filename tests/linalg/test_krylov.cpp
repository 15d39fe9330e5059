// GMRES right-preconditioned by a kept factorization (linalg/krylov.hpp): with the exact
// factorization it converges in one application; with the factorization of a nearby
// matrix (a stiffer or a less convective operator, as after bonds break or the water
// coupling moves) it reaches 1e-10 on the true residual in a few, far fewer than
// unpreconditioned; a zero right-hand side gives x = 0 at no cost; restarts work.
#include <gtest/gtest.h>

#include "linalg/krylov.hpp"
#include "linalg/linear_solver.hpp"
#include "test_matrices.hpp"

namespace ppm::linalg {
namespace {

std::unique_ptr<LinearSolver> umfpack_of(const CsrMatrix& a) {
  LinearSolverOptions o;
  o.kind = LinearSolverKind::umfpack;
  auto s = make_linear_solver(o);
  s->analyze(a);
  s->factorize(a);
  return s;
}

TEST(PreconditionedGmres, ExactFactorizationConvergesInOneApplication) {
  const auto a = test::grid_operator(30, 0.4);  // nonsymmetric convection-diffusion
  auto m = umfpack_of(a);
  const auto x_ref = test::sin_pattern(a.rows);
  std::vector<double> b(a.rows), x(a.rows, 1.0);
  a.multiply(x_ref, b);
  PreconditionedGmres gmres;
  const auto r = gmres.solve(a, *m, b, x, 1e-10, 50);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 1);
  EXPECT_LT(r.residual, 1e-10);
  EXPECT_LT(test::relative_error(x, x_ref), 1e-9);
}

TEST(PreconditionedGmres, NearbyFactorizationConvergesInAFewApplications) {
  const auto a = test::grid_operator(40, 0.5, 0.05);    // the current matrix
  const auto near = test::grid_operator(40, 0.3, 0.0);  // a stale one
  auto m = umfpack_of(near);
  const auto x_ref = test::sin_pattern(a.rows);
  std::vector<double> b(a.rows), x(a.rows);
  a.multiply(x_ref, b);
  PreconditionedGmres gmres;
  const auto r = gmres.solve(a, *m, b, x, 1e-10, 60);
  ASSERT_TRUE(r.converged) << r.residual;
  EXPECT_LE(r.iterations, 15);
  EXPECT_LT(test::relative_residual(a, x, b), 1e-10);
  EXPECT_LT(test::relative_error(x, x_ref), 1e-7);
  // A budget too small for 1e-10 is reported as not converged, with the true residual.
  const auto short_run = gmres.solve(a, *m, b, x, 1e-14, 2);
  EXPECT_FALSE(short_run.converged);
  EXPECT_EQ(short_run.iterations, 2);
  EXPECT_GT(short_run.residual, 1e-14);
  EXPECT_LT(short_run.residual, 1.0);
  // Restarted GMRES(3) gets there too, in more applications.
  PreconditionedGmres small(3);
  const auto rr = small.solve(a, *m, b, x, 1e-10, 200);
  ASSERT_TRUE(rr.converged);
  EXPECT_GE(rr.iterations, r.iterations);
  EXPECT_LT(test::relative_residual(a, x, b), 1e-10);
}

// Products: a short cycle (at most 4 columns) that meets the tolerance on its
// least-squares residual stops without a true-residual product; a longer one checks the
// true residual once more (|b - A x| met either way).
TEST(PreconditionedGmres, ShortCyclesStopWithoutATrueResidualProduct) {
  const auto a = test::grid_operator(30, 0.4);
  const auto x_ref = test::sin_pattern(a.rows);
  std::vector<double> b(a.rows), x(a.rows);
  a.multiply(x_ref, b);
  int products = 0;
  auto op = [&](std::span<const double> in, std::span<double> out) {
    ++products;
    a.multiply(in, out);
  };
  PreconditionedGmres gmres;
  auto exact = umfpack_of(a);
  const auto r1 = gmres.solve(op, *exact, b, x, 1e-10, 50);
  ASSERT_TRUE(r1.converged);
  EXPECT_EQ(r1.iterations, 1);
  EXPECT_EQ(products, 1);
  EXPECT_LT(test::relative_residual(a, x, b), 1e-10);
  auto stale = umfpack_of(test::grid_operator(30, 0.0));  // diffusion only: many columns
  products = 0;
  const auto r2 = gmres.solve(op, *stale, b, x, 1e-10, 100);
  ASSERT_TRUE(r2.converged);
  EXPECT_GT(r2.iterations, 4);
  EXPECT_EQ(products, r2.iterations + 1);
  EXPECT_LT(test::relative_residual(a, x, b), 1e-10);
}

TEST(PreconditionedGmres, ZeroRightHandSideGivesZero) {
  const auto a = test::grid_operator(10, 0.2);
  auto m = umfpack_of(a);
  std::vector<double> b(a.rows, 0.0), x(a.rows, 3.0);
  PreconditionedGmres gmres;
  const auto r = gmres.solve(a, *m, b, x, 1e-10, 10);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 0);
  for (double v : x) EXPECT_EQ(v, 0.0);
}

}  // namespace
}  // namespace ppm::linalg
