// Iterative solvers on Eigen: preconditioned CG (SPD) and restarted GMRES (general).
// analyze() copies the CSR pattern into an Eigen row-major matrix (64-bit indices) once
// and runs the preconditioner's symbolic phase (AMD ordering for the incomplete
// factorizations); factorize() refreshes the values only and computes the
// preconditioner; solve() iterates from x = 0 to ||b - A x|| <= rtol ||b||.
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCore>
#include <algorithm>
#include <sstream>
#include <string>
#include <unsupported/Eigen/IterativeSolvers>
#include <vector>

#include "core/error.hpp"
#include "linalg/linear_solver_impl.hpp"

namespace ppm::linalg {
namespace {

using EigenCsr = Eigen::SparseMatrix<double, Eigen::RowMajor, Index>;

using CgIc = Eigen::ConjugateGradient<
    EigenCsr, Eigen::Lower | Eigen::Upper,
    Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::AMDOrdering<Index>>>;
using CgJacobi = Eigen::ConjugateGradient<EigenCsr, Eigen::Lower | Eigen::Upper,
                                          Eigen::DiagonalPreconditioner<double>>;
/// Eigen 3.4's IncompleteLUT sets m_info only in factorize(), but GMRES::analyzePattern()
/// reads the preconditioner's info() right after its symbolic phase: a load of an
/// indeterminate ComputationInfo (UBSan: "not a valid value for type 'ComputationInfo'").
/// Starting from Success (what later Eigen versions set in analyzePattern) removes the
/// undefined read; factorize() overwrites it with the real outcome.
class IncompleteLut : public Eigen::IncompleteLUT<double, Index> {
 public:
  IncompleteLut() { m_info = Eigen::Success; }
};

using GmresIlut = Eigen::GMRES<EigenCsr, IncompleteLut>;
using GmresJacobi = Eigen::GMRES<EigenCsr, Eigen::DiagonalPreconditioner<double>>;

/// Restart length of GMRES: Eigen's default of 30 stalls on convection-dominated
/// problems; 100 Krylov vectors cost 100 n doubles.
constexpr Index kGmresRestart = 100;

template <class EigenSolver>
class IterativeSolver final : public LinearSolver {
 public:
  IterativeSolver(const LinearSolverOptions& options, std::string name)
      : options_(options), name_(std::move(name)) {
    solver_.setTolerance(options.rtol);
    solver_.setMaxIterations(options.max_iterations);
    if constexpr (std::is_same_v<EigenSolver, GmresIlut> ||
                  std::is_same_v<EigenSolver, GmresJacobi>)
      solver_.set_restart(static_cast<int>(kGmresRestart));
  }

  void analyze(const CsrMatrix& a) override {
    detail::ScopedTimer timer(stats_.analyze_seconds);
    if (a.rows < 0 || static_cast<Index>(a.row_ptr.size()) != a.rows + 1 ||
        a.row_ptr[a.rows] != a.nnz() || a.val.size() != a.col.size())
      throw NumericalError(name_ + ": malformed CSR matrix");
    matrix_ = EigenCsr(a.rows, a.rows);
    matrix_.resizeNonZeros(a.nnz());
    std::copy(a.row_ptr.begin(), a.row_ptr.end(), matrix_.outerIndexPtr());
    std::copy(a.col.begin(), a.col.end(), matrix_.innerIndexPtr());
    std::copy(a.val.begin(), a.val.end(), matrix_.valuePtr());
    solver_.analyzePattern(matrix_);
    analyzed_ = true;
    factorized_ = false;
    ++stats_.analyses;
  }

  void factorize(const CsrMatrix& a) override {
    if (!analyzed_) analyze(a);
    detail::ScopedTimer timer(stats_.factorize_seconds);
    if (a.rows != matrix_.rows() || a.nnz() != matrix_.nonZeros())
      throw NumericalError(name_ + ": factorize called with a pattern other than the analyzed one");
    std::copy(a.val.begin(), a.val.end(), matrix_.valuePtr());
    factorized_ = false;
    solver_.factorize(matrix_);
    ++stats_.factorizations;
    if (solver_.info() != Eigen::Success)
      throw NumericalError(name_ + ": preconditioner could not be computed (singular matrix)");
    factorized_ = true;
  }

  void solve(std::span<const double> b, std::span<double> x) override {
    detail::ScopedTimer timer(stats_.solve_seconds);
    if (!factorized_) throw NumericalError(name_ + ": solve called without a valid factorization");
    const Index n = matrix_.rows();
    if (static_cast<Index>(b.size()) != n || static_cast<Index>(x.size()) != n)
      throw NumericalError(name_ + ": right-hand side or solution has the wrong size");
    Eigen::Map<const Eigen::VectorXd> bm(b.data(), n);
    Eigen::Map<Eigen::VectorXd> xm(x.data(), n);
    if (b.data() == x.data()) {
      rhs_ = bm;
      xm = solver_.solve(rhs_);
    } else {
      xm = solver_.solve(bm);
    }
    stats_.iterations = static_cast<int>(solver_.iterations());
    stats_.residual = solver_.error();
    if (solver_.info() != Eigen::Success) {
      std::ostringstream msg;
      msg << name_ << ": no convergence after " << stats_.iterations
          << " iterations (relative residual " << stats_.residual << ", rtol " << options_.rtol
          << ")";
      throw NumericalError(msg.str());
    }
  }

  const LinearSolveStats& stats() const override { return stats_; }
  std::string name() const override { return name_; }

 private:
  LinearSolverOptions options_;
  std::string name_;
  EigenCsr matrix_;
  EigenSolver solver_;
  Eigen::VectorXd rhs_;
  bool analyzed_ = false, factorized_ = false;
  LinearSolveStats stats_;
};

}  // namespace

namespace detail {

std::unique_ptr<LinearSolver> make_iterative_solver(const LinearSolverOptions& options) {
  const bool ilu = options.preconditioner == Preconditioner::ilu;
  if (options.kind == LinearSolverKind::cg) {
    if (ilu) return std::make_unique<IterativeSolver<CgIc>>(options, "cg");
    return std::make_unique<IterativeSolver<CgJacobi>>(options, "cg");
  }
  if (ilu) return std::make_unique<IterativeSolver<GmresIlut>>(options, "gmres");
  return std::make_unique<IterativeSolver<GmresJacobi>>(options, "gmres");
}

}  // namespace detail
}  // namespace ppm::linalg
