// Distributed linear algebra of the MPI path (issue 10, docs/parallel.md): the dof map of
// a field on a rank's sub-model, the ghost refresh (PETSc VecScatter), the linear solver
// (PETSc KSP on a MatMPIAIJ assembled from the owned rows of the local tangent) and a
// Newton that mirrors solver::Newton step by step on distributed vectors, so a run on N
// ranks takes the same decisions as the serial run (same convergence test, line search
// and factorization reuse; global norms by MPI reduction).
//
// Vectors are local arrays over the sub-model's dofs (owned and ghost, local order);
// owned entries are authoritative, ghosts are refreshed from their owners by Halo.
#pragma once

#include <petscksp.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "linalg/csr_matrix.hpp"
#include "parallel/partition.hpp"
#include "solver/newton.hpp"
#include "solver/predictor.hpp"

namespace ppm::parallel {

/// Throws ppm::NumericalError naming `what` when a PETSc call failed.
void petsc_check(PetscErrorCode code, const char* what);

/// Dofs of one field (`block` per point) on a rank's sub-model.
struct DofMap {
  int block = 1;
  Index local_dofs = 0;             ///< n_local * block
  Index owned_dofs = 0;             ///< n_owned * block
  Index global_dofs = 0;            ///< N * block
  Index first = 0;                  ///< first PETSc dof owned by this rank
  std::vector<PetscInt> petsc_dof;  ///< [local_dofs] PETSc (global) dof
  std::vector<std::uint8_t> owned;  ///< [local_dofs]
  std::vector<Index> serial_dof;    ///< [local_dofs] dof in the serial numbering
  std::vector<Index> owned_local;   ///< owned local dofs in PETSc order
};
DofMap make_dof_map(const LocalModel& lm, const Numbering& num, int rank, int block);

/// Ghost refresh: update() overwrites the ghost entries of a local array with their
/// owners' values (one VecScatter). Counts what this rank receives.
class Halo {
 public:
  explicit Halo(const DofMap& map);
  ~Halo();
  Halo(const Halo&) = delete;
  Halo& operator=(const Halo&) = delete;
  void update(std::span<double> local);
  void update_flags(std::vector<std::uint8_t>& local);
  long updates() const { return updates_; }
  /// Bytes this rank receives per update (8 per ghost dof).
  double bytes_per_update() const;

 private:
  const DofMap& map_;
  Vec global_ = nullptr, local_ = nullptr;
  VecScatter scatter_ = nullptr;
  long updates_ = 0;
  std::vector<double> scratch_;
};

enum class KrylovKind { direct, cg, gmres };

/// Preconditioner of the Krylov kinds (scene solver.preconditioner). automatic: BoomerAMG
/// when this PETSc has hypre (robust on the nearly singular tangents of a cracking body,
/// where GAMG's default Chebyshev smoother made CG fail with DIVERGED_INDEFINITE_PC),
/// else gamg. gamg: smoothed aggregation with the rigid-body near null space and a
/// Richardson/SOR level smoother (not Chebyshev, for the same reason). Options given in
/// PETSC_OPTIONS (prefix mech_ / flow_) override these choices.
enum class PcKind { automatic, gamg, hypre, jacobi, none };

/// Whether PCHYPRE can be used in this process (compiled in and registered).
bool hypre_available();

struct LinearConfig {
  KrylovKind kind = KrylovKind::direct;  ///< direct: MUMPS LU (preonly)
  PcKind pc = PcKind::automatic;         ///< Krylov kinds only
  double rtol = 1e-10;
  int max_iterations = 10000;
  std::string prefix;  ///< PETSc options prefix ("mech_", "flow_"), for PETSC_OPTIONS
  /// Coordinates of the owned points in PETSc order (block = dim): the rigid-body modes
  /// become GAMG's near null space (mechanics). Empty: none.
  std::vector<double> coordinates;
};

/// KSP on a MatMPIAIJ whose pattern is the owned rows of a local CSR pattern.
class DistributedLinearSolver {
 public:
  DistributedLinearSolver(const DofMap& map, const linalg::CsrMatrix& local_pattern,
                          LinearConfig config);
  ~DistributedLinearSolver();
  DistributedLinearSolver(const DistributedLinearSolver&) = delete;
  DistributedLinearSolver& operator=(const DistributedLinearSolver&) = delete;
  /// Copies the owned rows of `a` (local pattern) into the PETSc matrix and sets up the
  /// preconditioner (the factorization for direct). False (on every rank) when the
  /// factorization hit a zero pivot.
  bool factorize(const linalg::CsrMatrix& a);
  /// x = A^-1 b on the owned entries of local arrays. Throws NumericalError when the
  /// Krylov method diverges or the preconditioner failed.
  void solve(std::span<const double> b, std::span<double> x);
  int iterations() const { return iterations_; }
  std::string name() const;

 private:
  const DofMap& map_;
  LinearConfig config_;
  Mat a_ = nullptr;
  Vec b_ = nullptr, x_ = nullptr, coords_ = nullptr;
  KSP ksp_ = nullptr;
  std::vector<PetscInt> row_ptr_, cols_;  // owned rows (PETSc order), PETSc columns
  std::vector<Index> src_;                // position in the local CSR of each entry
  std::vector<PetscScalar> vals_;
  int iterations_ = 0;
};

/// A square nonlinear system on a rank's sub-model (cf. solver::NonlinearSystem).
class DistributedSystem {
 public:
  virtual ~DistributedSystem() = default;
  /// Residual at x (ghosts valid) into r; only owned entries are read.
  virtual void residual(std::span<const double> x, std::span<double> r) = 0;
  /// Local tangent at x into `a` (pattern()); only owned rows are read.
  virtual void jacobian(std::span<const double> x, linalg::CsrMatrix& a) = 0;
  virtual const linalg::CsrMatrix& pattern() const = 0;
  virtual std::uint64_t jacobian_version() const = 0;
  virtual bool jacobian_depends_on_x() const = 0;
  /// Local dof flags (ghosts valid).
  virtual std::span<const std::uint8_t> constrained() const = 0;
  virtual double dirichlet_diagonal() const = 0;
};

/// solver::Newton on distributed vectors: every branch of solver::Newton::solve, with
/// norms reduced over ranks. worst_dof is in the serial numbering.
class DistributedNewton {
 public:
  DistributedNewton(solver::NewtonOptions options, const DofMap& map, Halo& halo,
                    DistributedLinearSolver& linear);
  solver::NewtonReport solve(DistributedSystem& system, std::span<double> x);
  /// solver::Newton::solve's predictor start: from `guess` (local dofs, ghosts consistent)
  /// when its global |R| is below that of x; the tolerance stays relative to |R(x)|.
  solver::NewtonReport solve(DistributedSystem& system, std::span<double> x,
                             std::span<const double> guess);
  /// The same with solver::Newton's secant memory (its least squares on global inner
  /// products; the pairs hold local dofs, ghosts consistent).
  solver::NewtonReport solve(DistributedSystem& system, std::span<double> x,
                             std::span<const double> guess, solver::SecantMemory* secant);
  void invalidate() { have_factorization_ = false; }
  const solver::NewtonOptions& options() const { return options_; }
  void set_options(const solver::NewtonOptions& o) { options_ = o; }

 private:
  double norm(std::span<const double> r, std::span<const std::uint8_t> constrained) const;
  Index worst(std::span<const double> r, std::span<const std::uint8_t> constrained) const;
  solver::NewtonOptions options_;
  const DofMap& map_;
  Halo& halo_;
  DistributedLinearSolver& linear_;
  linalg::CsrMatrix jacobian_;
  bool analyzed_ = false;
  bool have_factorization_ = false;
  std::uint64_t factorized_version_ = 0;
  std::vector<double> r_, dx_, x_trial_, r_trial_, x_start_, r_start_;
};

// Small MPI helpers on PETSC_COMM_WORLD.
double sum_all(double local);
double max_all(double local);
/// Collective: the message of the lowest rank whose `local` is not empty, prefixed with
/// "rank r: " when the job has several ranks (its point numbers are that rank's local
/// ones); empty when every rank's is.
std::string first_message(const std::string& local);
Index sum_all(Index local);

}  // namespace ppm::parallel
