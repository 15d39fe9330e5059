// Every solver behind make_linear_solver against known solutions x = sin pattern on a
// 50 x 50 Laplacian (SPD) and a convection-diffusion operator (nonsymmetric), plus
// failure detection (indefinite, singular, no convergence) and the analyze-once contract.
#include <gtest/gtest.h>

#include <string>

#include "core/error.hpp"
#include "linalg/linear_solver.hpp"
#include "test_matrices.hpp"

namespace ppm::linalg {
namespace {

struct Case {
  LinearSolverKind kind;
  Preconditioner preconditioner;
  const char* label;
  bool direct;
};

std::string label(const testing::TestParamInfo<Case>& info) {
  return info.param.label;
}

LinearSolverOptions options_for(const Case& c) {
  LinearSolverOptions o;
  o.kind = c.kind;
  o.preconditioner = c.preconditioner;
  o.rtol = 1e-12;  // margin below the 1e-10 asserted on the true residual
  o.max_iterations = 5000;
  return o;
}

/// Solves A x = A x* and checks the true residual and the error against x*.
void expect_solves(LinearSolver& s, const CsrMatrix& a, bool direct) {
  const auto x_ref = test::sin_pattern(a.rows);
  std::vector<double> b(a.rows), x(a.rows, 0.0);
  a.multiply(x_ref, b);
  s.solve(b, x);
  EXPECT_LT(test::relative_residual(a, x, b), 1e-10) << s.name();
  // cond(A) ~ 1e3 for the 50 x 50 grid: error <= cond * residual.
  EXPECT_LT(test::relative_error(x, x_ref), direct ? 1e-12 : 1e-8) << s.name();
  if (!direct) {
    EXPECT_GT(s.stats().iterations, 0);
    EXPECT_LE(s.stats().residual, 1e-12);
  } else {
    EXPECT_EQ(s.stats().iterations, 0);
  }
}

class SpdSolvers : public testing::TestWithParam<Case> {};

TEST_P(SpdSolvers, SolvesLaplacian) {
  const CsrMatrix a = test::grid_operator(50);
  auto s = make_linear_solver(options_for(GetParam()));
  s->analyze(a);
  s->factorize(a);
  expect_solves(*s, a, GetParam().direct);
  EXPECT_EQ(s->stats().analyses, 1);
  EXPECT_EQ(s->stats().factorizations, 1);
  EXPECT_GE(s->stats().factorize_seconds, 0.0);
}

TEST_P(SpdSolvers, AnalyzeOnceFactorizeTwice) {
  // Analyze a zero-valued pattern (as assembly hands it over), then factorize two
  // different value sets on it.
  CsrMatrix a = test::grid_operator(30);
  const CsrMatrix shifted = test::grid_operator(30, 0.0, 3.0);
  CsrMatrix pattern = a;
  pattern.set_zero();
  auto s = make_linear_solver(options_for(GetParam()));
  s->analyze(pattern);
  s->factorize(a);
  expect_solves(*s, a, GetParam().direct);
  a.val = shifted.val;
  s->factorize(a);
  expect_solves(*s, a, GetParam().direct);
  EXPECT_EQ(s->stats().analyses, 1);
  EXPECT_EQ(s->stats().factorizations, 2);
}

TEST_P(SpdSolvers, SolvesDirichletEliminatedSystemInPlace) {
  // Dirichlet rows become d * x_i = b_i; b and x may be the same array.
  CsrMatrix a = test::grid_operator(20);
  std::vector<std::uint8_t> fixed(a.rows, 0);
  for (Index i = 0; i < 20; ++i) fixed[i] = 1;  // bottom row of the grid
  apply_dirichlet(a, fixed, 7.0);
  auto s = make_linear_solver(options_for(GetParam()));
  s->factorize(a);  // analyzes on first use
  const auto x_ref = test::sin_pattern(a.rows);
  std::vector<double> bx(a.rows);
  a.multiply(x_ref, bx);
  const auto b = bx;
  s->solve(bx, bx);
  EXPECT_LT(test::relative_residual(a, bx, b), 1e-10);
  EXPECT_LT(test::relative_error(bx, x_ref), 1e-8);
  EXPECT_NEAR(bx[3], b[3] / 7.0, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(
    Linalg, SpdSolvers,
    testing::Values(Case{LinearSolverKind::cholmod, Preconditioner::ilu, "cholmod", true},
                    Case{LinearSolverKind::umfpack, Preconditioner::ilu, "umfpack", true},
                    Case{LinearSolverKind::cholmod_symmetric, Preconditioner::ilu,
                         "cholmod_symmetric", true},
                    Case{LinearSolverKind::cg, Preconditioner::ilu, "cg_ic", false},
                    Case{LinearSolverKind::cg, Preconditioner::jacobi, "cg_jacobi", false},
                    Case{LinearSolverKind::gmres, Preconditioner::ilu, "gmres_ilut", false},
                    Case{LinearSolverKind::gmres, Preconditioner::jacobi, "gmres_jacobi", false}),
    label);

class GeneralSolvers : public testing::TestWithParam<Case> {};

TEST_P(GeneralSolvers, SolvesConvectionDiffusion) {
  const CsrMatrix a = test::grid_operator(50, 1.5);  // cell Peclet 0.75
  ASSERT_NE(a.val[a.find(1, 0)], a.val[a.find(0, 1)]);
  auto s = make_linear_solver(options_for(GetParam()));
  s->analyze(a);
  s->factorize(a);
  expect_solves(*s, a, GetParam().direct);
}

INSTANTIATE_TEST_SUITE_P(
    Linalg, GeneralSolvers,
    testing::Values(Case{LinearSolverKind::umfpack, Preconditioner::ilu, "umfpack", true},
                    Case{LinearSolverKind::gmres, Preconditioner::ilu, "gmres_ilut", false},
                    Case{LinearSolverKind::gmres, Preconditioner::jacobi, "gmres_jacobi", false}),
    label);

TEST(Cholmod, IndefiniteMatrixThrowsAndSolverRecovers) {
  // Diagonal 4 - 10 < 0: the shifted Laplacian's eigenvalues lie in (-10, -2), so the
  // factorization fails at its first pivot.
  const CsrMatrix bad = test::grid_operator(10, 0.0, -10.0);
  LinearSolverOptions o;
  o.kind = LinearSolverKind::cholmod;
  auto s = make_linear_solver(o);
  s->analyze(bad);
  try {
    s->factorize(bad);
    FAIL() << "no exception for an indefinite matrix";
  } catch (const NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("cholmod: matrix not positive definite at column"),
              std::string::npos)
        << e.what();
  }
  std::vector<double> b(bad.rows, 1.0), x(bad.rows);
  EXPECT_THROW(s->solve(b, x), NumericalError);
  const CsrMatrix good = test::grid_operator(10);
  s->factorize(good);
  expect_solves(*s, good, true);
}

TEST(Cholmod, MildlyIndefiniteMatrixThrows) {
  // Shift -0.1 moves only the smallest eigenvalue 8 sin^2(pi/(2*31)) ~ 0.0205 below
  // zero: every diagonal stays positive, the failure shows deep inside the factor.
  const CsrMatrix a = test::grid_operator(30, 0.0, -0.1);
  LinearSolverOptions o;
  o.kind = LinearSolverKind::cholmod;
  auto s = make_linear_solver(o);
  s->analyze(a);
  EXPECT_THROW(s->factorize(a), NumericalError);
}

// CHOLMOD's apply_inverse: the single-precision supernodal sweeps (two groups of subtrees
// on two threads). Against the exact solve: the error of a preconditioner whose factor is
// rounded to float (~ sqrt(cond) 6e-8; cond ~ 1.5e3 here); bitwise the same result on one
// thread and two; CHOLMOD's own solve when switched off.
TEST(Cholmod, SinglePrecisionSweepsApproximateTheSolveAndDoNotDependOnThreads) {
  const CsrMatrix a = test::grid_operator(60, 0.0, 0.01);
  const auto x_ref = test::sin_pattern(a.rows);
  std::vector<double> b(a.rows);
  a.multiply(x_ref, b);
  std::vector<double> x1(a.rows), x2(a.rows), xe(a.rows), xo(a.rows);
  LinearSolverOptions o;
  o.kind = LinearSolverKind::cholmod;
  o.threads = 1;
  auto s1 = make_linear_solver(o);
  s1->factorize(a);
  s1->apply_inverse(b, x1);
  s1->solve(b, xe);
  o.threads = 2;
  auto s2 = make_linear_solver(o);
  s2->factorize(a);
  s2->apply_inverse(b, x2);
  EXPECT_EQ(x1, x2) << "the same with one thread and two";
  const double err = test::relative_error(x1, xe);
  EXPECT_LT(err, 1e-5);
  EXPECT_GT(err, 1e-12) << "single precision: not the double solve";
  EXPECT_LT(test::relative_error(xe, x_ref), 1e-12);
  // Refactorized with other values: the sweeps follow.
  const CsrMatrix shifted = test::grid_operator(60, 0.0, 2.0);
  s2->factorize(shifted);
  shifted.multiply(x_ref, b);
  s2->apply_inverse(b, x2);
  EXPECT_LT(test::relative_error(x2, x_ref), 1e-5);
  o.single_precision_preconditioner = false;
  auto s3 = make_linear_solver(o);
  s3->factorize(shifted);
  s3->apply_inverse(b, xo);
  s3->solve(b, xe);
  EXPECT_EQ(xo, xe);
}

TEST(CholmodSymmetric, FactorsTheSymmetricPartOfANonsymmetricMatrix) {
  // Convection-diffusion: A = L + C with C skew, so (A + A^T) / 2 is the Laplacian L.
  const CsrMatrix a = test::grid_operator(30, 1.5);
  const CsrMatrix lap = test::grid_operator(30);
  LinearSolverOptions o;
  o.kind = LinearSolverKind::cholmod_symmetric;
  auto s = make_linear_solver(o);
  s->analyze(a);
  s->factorize(a);
  EXPECT_FALSE(s->factors_exactly());
  EXPECT_TRUE(s->is_direct());
  EXPECT_EQ(s->name(), "cholmod_symmetric");
  const auto x_ref = test::sin_pattern(a.rows);
  std::vector<double> b(a.rows), x(a.rows);
  lap.multiply(x_ref, b);
  s->apply_inverse(b, x);  // L^-1 (L x*) = x*: it factored L, not A (single precision)
  EXPECT_LT(test::relative_error(x, x_ref), 1e-5);
  a.multiply(x_ref, b);
  s->solve(b, x);
  EXPECT_GT(test::relative_error(x, x_ref), 1e-3);  // a preconditioner, not A^-1
  // A symmetric matrix: exact.
  s->factorize(lap);
  EXPECT_TRUE(s->factors_exactly());
  expect_solves(*s, lap, true);
  EXPECT_EQ(s->stats().analyses, 1);
  EXPECT_EQ(s->stats().factorizations, 2);
}

TEST(CholmodSymmetric, IndefiniteSymmetricPartFallsBackToUmfpackOnA) {
  // L - 10 I + skew: an indefinite symmetric part, a nonsingular A.
  const CsrMatrix a = test::grid_operator(10, 40.0, -10.0);
  LinearSolverOptions o;
  o.kind = LinearSolverKind::cholmod_symmetric;
  auto s = make_linear_solver(o);
  s->analyze(a);
  s->factorize(a);
  EXPECT_TRUE(s->factors_exactly());
  EXPECT_EQ(s->name(), "umfpack");
  expect_solves(*s, a, true);
  // It stays with UMFPACK: a symmetric positive definite matrix next is solved too.
  const CsrMatrix lap = test::grid_operator(10);
  s->factorize(lap);
  EXPECT_EQ(s->name(), "umfpack");
  expect_solves(*s, lap, true);
  EXPECT_THROW(s->factorize(test::grid_operator(11)), NumericalError);
}

TEST(CholmodSymmetric, NonsymmetricPatternIsFactorizedByUmfpack) {
  // [[4 1 0],[0 4 1],[0 0 4]]: entry (0,1) has no mirror.
  CsrMatrix a;
  a.rows = 3;
  a.row_ptr = {0, 2, 4, 5};
  a.col = {0, 1, 1, 2, 2};
  a.val = {4, 1, 4, 1, 4};
  LinearSolverOptions o;
  o.kind = LinearSolverKind::cholmod_symmetric;
  auto s = make_linear_solver(o);
  s->factorize(a);
  EXPECT_TRUE(s->factors_exactly());
  std::vector<double> b = {5, 5, 4}, x(3);
  s->solve(b, x);
  for (double v : x) EXPECT_NEAR(v, 1.0, 1e-14);
}

TEST(Umfpack, SingularMatricesThrow) {
  LinearSolverOptions o;
  o.kind = LinearSolverKind::umfpack;
  {
    // A stored-but-zero row.
    CsrMatrix a = test::grid_operator(10, 0.5);
    for (Index k = a.row_ptr[17]; k < a.row_ptr[18]; ++k) a.val[k] = 0.0;
    auto s = make_linear_solver(o);
    s->analyze(a);
    EXPECT_THROW(s->factorize(a), NumericalError);
  }
  {
    // Two equal rows: [[1 2 0],[1 2 0],[0 1 3]].
    CsrMatrix a;
    a.rows = 3;
    a.row_ptr = {0, 3, 6, 9};
    a.col = {0, 1, 2, 0, 1, 2, 0, 1, 2};
    a.val = {1, 2, 0, 1, 2, 0, 0, 1, 3};
    auto s = make_linear_solver(o);
    s->analyze(a);
    try {
      s->factorize(a);
      FAIL() << "no exception for a singular matrix";
    } catch (const NumericalError& e) {
      EXPECT_NE(std::string(e.what()).find("umfpack"), std::string::npos);
      EXPECT_NE(std::string(e.what()).find("singular"), std::string::npos);
    }
  }
}

TEST(Iterative, NonConvergenceNamesIterationsAndResidual) {
  const CsrMatrix a = test::grid_operator(50);
  LinearSolverOptions o;
  o.kind = LinearSolverKind::cg;
  o.preconditioner = Preconditioner::jacobi;
  o.max_iterations = 3;
  auto s = make_linear_solver(o);
  s->factorize(a);
  const auto x_ref = test::sin_pattern(a.rows);
  std::vector<double> b(a.rows), x(a.rows);
  a.multiply(x_ref, b);
  try {
    s->solve(b, x);
    FAIL() << "no exception after 3 CG iterations";
  } catch (const NumericalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("cg: no convergence after 3 iterations"), std::string::npos) << what;
    EXPECT_NE(what.find("relative residual"), std::string::npos) << what;
  }
  EXPECT_EQ(s->stats().iterations, 3);
  EXPECT_GT(s->stats().residual, 1e-3);
}

TEST(LinearSolver, PatternChangeWithoutAnalyzeIsRejected) {
  for (auto kind : {LinearSolverKind::cholmod, LinearSolverKind::umfpack, LinearSolverKind::cg,
                    LinearSolverKind::cholmod_symmetric}) {
    LinearSolverOptions o;
    o.kind = kind;
    auto s = make_linear_solver(o);
    s->analyze(test::grid_operator(10));
    EXPECT_THROW(s->factorize(test::grid_operator(11)), NumericalError) << s->name();
  }
}

TEST(LinearSolver, InvalidOptionsAreInputErrors) {
  LinearSolverOptions o;
  o.rtol = 0.0;
  EXPECT_THROW(make_linear_solver(o), InputError);
  o.rtol = 1e-8;
  o.max_iterations = 0;
  EXPECT_THROW(make_linear_solver(o), InputError);
}

}  // namespace
}  // namespace ppm::linalg
