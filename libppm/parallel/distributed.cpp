#include "parallel/distributed.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "core/error.hpp"

namespace ppm::parallel {

void petsc_check(PetscErrorCode code, const char* what) {
  if (code == 0) return;
  const char* text = nullptr;
  PetscErrorMessage(code, &text, nullptr);
  throw NumericalError(std::string("PETSc: ") + what + " failed" +
                       (text ? std::string(": ") + text : std::string()));
}

double sum_all(double local) {
  double out = 0.0;
  MPI_Allreduce(&local, &out, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  return out;
}
double max_all(double local) {
  double out = 0.0;
  MPI_Allreduce(&local, &out, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
  return out;
}
std::string first_message(const std::string& local) {
  int rank = 0, size = 1;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  int mine = local.empty() ? size : rank, first = size;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, PETSC_COMM_WORLD);
  if (first == size) return {};
  long long n = rank == first ? static_cast<long long>(local.size()) : 0;
  MPI_Bcast(&n, 1, MPI_LONG_LONG, first, PETSC_COMM_WORLD);
  std::string out(static_cast<std::size_t>(n), '\0');
  if (rank == first) out = local;
  MPI_Bcast(out.data(), static_cast<int>(n), MPI_CHAR, first, PETSC_COMM_WORLD);
  return size > 1 ? "rank " + std::to_string(first) + ": " + out : out;
}

Index sum_all(Index local) {
  long long in = local, out = 0;
  MPI_Allreduce(&in, &out, 1, MPI_LONG_LONG, MPI_SUM, PETSC_COMM_WORLD);
  return static_cast<Index>(out);
}

DofMap make_dof_map(const LocalModel& lm, const Numbering& num, int rank, int block) {
  DofMap m;
  m.block = block;
  const Index nl = lm.num_local();
  m.local_dofs = nl * block;
  m.owned_dofs = lm.num_owned() * block;
  m.global_dofs = static_cast<Index>(num.petsc_of_global.size()) * block;
  m.first = num.first[rank] * block;
  m.petsc_dof.resize(m.local_dofs);
  m.owned.resize(m.local_dofs);
  m.serial_dof.resize(m.local_dofs);
  for (Index l = 0; l < nl; ++l) {
    const Index g = lm.global_point[l];
    for (int c = 0; c < block; ++c) {
      const Index k = l * block + c;
      m.petsc_dof[k] = static_cast<PetscInt>(num.petsc_of_global[g] * block + c);
      m.owned[k] = lm.owned[l];
      m.serial_dof[k] = g * block + c;
    }
  }
  // Owned points are sorted by global index, as the PETSc numbering of this rank.
  for (Index l : lm.owned_points)
    for (int c = 0; c < block; ++c) m.owned_local.push_back(l * block + c);
  return m;
}

Halo::Halo(const DofMap& map) : map_(map) {
  const MPI_Comm comm = PETSC_COMM_WORLD;
  petsc_check(VecCreateMPI(comm, static_cast<PetscInt>(map.owned_dofs),
                           static_cast<PetscInt>(map.global_dofs), &global_),
              "VecCreateMPI");
  petsc_check(VecCreateSeq(PETSC_COMM_SELF, static_cast<PetscInt>(map.local_dofs), &local_),
              "VecCreateSeq");
  IS from = nullptr;
  petsc_check(ISCreateGeneral(PETSC_COMM_SELF, static_cast<PetscInt>(map.local_dofs),
                              map.petsc_dof.data(), PETSC_COPY_VALUES, &from),
              "ISCreateGeneral");
  petsc_check(VecScatterCreate(global_, from, local_, nullptr, &scatter_), "VecScatterCreate");
  ISDestroy(&from);
  scratch_.resize(map.local_dofs);
}

Halo::~Halo() {
  VecScatterDestroy(&scatter_);
  VecDestroy(&local_);
  VecDestroy(&global_);
}

double Halo::bytes_per_update() const {
  return 8.0 * static_cast<double>(map_.local_dofs - map_.owned_dofs);
}

void Halo::update(std::span<double> local) {
  PetscScalar* g = nullptr;
  petsc_check(VecGetArray(global_, &g), "VecGetArray");
  for (std::size_t q = 0; q < map_.owned_local.size(); ++q) g[q] = local[map_.owned_local[q]];
  petsc_check(VecRestoreArray(global_, &g), "VecRestoreArray");
  petsc_check(VecScatterBegin(scatter_, global_, local_, INSERT_VALUES, SCATTER_FORWARD),
              "VecScatterBegin");
  petsc_check(VecScatterEnd(scatter_, global_, local_, INSERT_VALUES, SCATTER_FORWARD),
              "VecScatterEnd");
  const PetscScalar* l = nullptr;
  petsc_check(VecGetArrayRead(local_, &l), "VecGetArrayRead");
  for (Index k = 0; k < map_.local_dofs; ++k)
    if (!map_.owned[k]) local[k] = l[k];
  petsc_check(VecRestoreArrayRead(local_, &l), "VecRestoreArrayRead");
  ++updates_;
}

void Halo::update_flags(std::vector<std::uint8_t>& local) {
  for (Index k = 0; k < map_.local_dofs; ++k) scratch_[k] = local[k];
  update(scratch_);
  for (Index k = 0; k < map_.local_dofs; ++k) local[k] = scratch_[k] != 0.0 ? 1 : 0;
}

bool hypre_available() {
#ifdef PETSC_HAVE_HYPRE
  static const bool ok = [] {
    // A PC on PETSC_COMM_SELF: PCSetType fails for a type that is not registered.
    PC pc = nullptr;
    if (PCCreate(PETSC_COMM_SELF, &pc) != 0) return false;
    PetscPushErrorHandler(PetscIgnoreErrorHandler, nullptr);
    const PetscErrorCode e = PCSetType(pc, PCHYPRE);
    PetscPopErrorHandler();
    PCDestroy(&pc);
    return e == 0;
  }();
  return ok;
#else
  return false;
#endif
}

namespace {

/// Sets `pc` to the chosen preconditioner; a PETSC_OPTIONS entry under `prefix` wins
/// (KSPSetFromOptions runs afterwards, and the level smoother is set only when the user
/// did not choose one).
void set_preconditioner(PC pc, PcKind kind, const std::string& prefix) {
  if (kind == PcKind::automatic) kind = hypre_available() ? PcKind::hypre : PcKind::gamg;
  switch (kind) {
    case PcKind::hypre:
      if (!hypre_available())
        throw InputError({Diagnostic{"", 0, 0, "solver.preconditioner",
                                     "hypre is not available in this PETSc build (use gamg)"}});
      petsc_check(PCSetType(pc, PCHYPRE), "PCSetType(hypre)");
      petsc_check(PCHYPRESetType(pc, "boomeramg"), "PCHYPRESetType");
      break;
    case PcKind::gamg: {
      petsc_check(PCSetType(pc, PCGAMG), "PCSetType(gamg)");
      for (const auto& [key, value] :
           {std::pair<std::string, const char*>{"mg_levels_ksp_type", "richardson"},
            {"mg_levels_pc_type", "sor"}}) {
        const std::string name = "-" + prefix + key;
        PetscBool set = PETSC_FALSE;
        petsc_check(PetscOptionsHasName(nullptr, nullptr, name.c_str(), &set),
                    "PetscOptionsHasName");
        if (!set)
          petsc_check(PetscOptionsSetValue(nullptr, name.c_str(), value), "PetscOptionsSetValue");
      }
      break;
    }
    case PcKind::jacobi:
      petsc_check(PCSetType(pc, PCJACOBI), "PCSetType(jacobi)");
      break;
    case PcKind::none:
    case PcKind::automatic:
      petsc_check(PCSetType(pc, PCNONE), "PCSetType(none)");
      break;
  }
}

}  // namespace

DistributedLinearSolver::DistributedLinearSolver(const DofMap& map,
                                                 const linalg::CsrMatrix& pattern,
                                                 LinearConfig config)
    : map_(map), config_(std::move(config)) {
  const MPI_Comm comm = PETSC_COMM_WORLD;
  const PetscInt m = static_cast<PetscInt>(map.owned_dofs);
  const PetscInt lo = static_cast<PetscInt>(map.first), hi = lo + m;
  std::vector<PetscInt> d_nnz(m, 0), o_nnz(m, 0);
  row_ptr_.assign(1, 0);
  for (PetscInt q = 0; q < m; ++q) {
    const Index row = map.owned_local[q];
    for (Index p = pattern.row_ptr[row]; p < pattern.row_ptr[row + 1]; ++p) {
      const PetscInt c = map.petsc_dof[pattern.col[p]];
      (c >= lo && c < hi ? d_nnz : o_nnz)[q]++;
      cols_.push_back(c);
      src_.push_back(p);
    }
    row_ptr_.push_back(static_cast<PetscInt>(cols_.size()));
  }
  vals_.resize(cols_.size());
  petsc_check(MatCreate(comm, &a_), "MatCreate");
  petsc_check(MatSetSizes(a_, m, m, static_cast<PetscInt>(map.global_dofs),
                          static_cast<PetscInt>(map.global_dofs)),
              "MatSetSizes");
  petsc_check(MatSetType(a_, MATAIJ), "MatSetType");
  petsc_check(MatSetBlockSize(a_, map.block), "MatSetBlockSize");
  petsc_check(MatSeqAIJSetPreallocation(a_, 0, d_nnz.data()), "MatSeqAIJSetPreallocation");
  petsc_check(MatMPIAIJSetPreallocation(a_, 0, d_nnz.data(), 0, o_nnz.data()),
              "MatMPIAIJSetPreallocation");
  petsc_check(MatSetOption(a_, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_TRUE), "MatSetOption");
  petsc_check(MatCreateVecs(a_, &x_, &b_), "MatCreateVecs");
  petsc_check(KSPCreate(comm, &ksp_), "KSPCreate");
  petsc_check(KSPSetOptionsPrefix(ksp_, config_.prefix.c_str()), "KSPSetOptionsPrefix");
  PC pc = nullptr;
  petsc_check(KSPGetPC(ksp_, &pc), "KSPGetPC");
  switch (config_.kind) {
    case KrylovKind::direct:
      petsc_check(KSPSetType(ksp_, KSPPREONLY), "KSPSetType");
      petsc_check(PCSetType(pc, PCLU), "PCSetType");
      petsc_check(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS), "PCFactorSetMatSolverType");
      break;
    case KrylovKind::cg:
    case KrylovKind::gmres:
      petsc_check(KSPSetType(ksp_, config_.kind == KrylovKind::cg ? KSPCG : KSPGMRES),
                  "KSPSetType");
      set_preconditioner(pc, config_.pc, config_.prefix);
      petsc_check(
          KSPSetTolerances(ksp_, config_.rtol, 1e-300, PETSC_DEFAULT, config_.max_iterations),
          "KSPSetTolerances");
      if (config_.kind == KrylovKind::gmres)
        petsc_check(KSPGMRESSetRestart(ksp_, 200), "KSPGMRESSetRestart");
      break;
  }
  if (!config_.coordinates.empty()) {
    petsc_check(VecCreateMPIWithArray(comm, map.block, m, PETSC_DECIDE, nullptr, &coords_),
                "VecCreateMPIWithArray");
    petsc_check(VecPlaceArray(coords_, config_.coordinates.data()), "VecPlaceArray");
    MatNullSpace nsp = nullptr;
    petsc_check(MatNullSpaceCreateRigidBody(coords_, &nsp), "MatNullSpaceCreateRigidBody");
    petsc_check(MatSetNearNullSpace(a_, nsp), "MatSetNearNullSpace");
    MatNullSpaceDestroy(&nsp);
  }
  petsc_check(KSPSetFromOptions(ksp_), "KSPSetFromOptions");
}

DistributedLinearSolver::~DistributedLinearSolver() {
  KSPDestroy(&ksp_);
  if (coords_) {
    VecResetArray(coords_);
    VecDestroy(&coords_);
  }
  VecDestroy(&b_);
  VecDestroy(&x_);
  MatDestroy(&a_);
}

std::string DistributedLinearSolver::name() const {
  KSPType kt = nullptr;
  PCType pt = nullptr;
  PC pc = nullptr;
  KSPGetType(ksp_, &kt);
  KSPGetPC(ksp_, &pc);
  PCGetType(pc, &pt);
  std::string s = std::string(kt ? kt : "?") + "+" + (pt ? pt : "?");
  if (config_.kind == KrylovKind::direct) s += "(mumps)";
  return s;
}

bool DistributedLinearSolver::factorize(const linalg::CsrMatrix& a) {
  for (std::size_t e = 0; e < vals_.size(); ++e) vals_[e] = a.val[src_[e]];
  const PetscInt m = static_cast<PetscInt>(map_.owned_dofs);
  for (PetscInt q = 0; q < m; ++q) {
    const PetscInt row = static_cast<PetscInt>(map_.first) + q;
    petsc_check(MatSetValues(a_, 1, &row, row_ptr_[q + 1] - row_ptr_[q], cols_.data() + row_ptr_[q],
                             vals_.data() + row_ptr_[q], INSERT_VALUES),
                "MatSetValues");
  }
  petsc_check(MatAssemblyBegin(a_, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
  petsc_check(MatAssemblyEnd(a_, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
  petsc_check(KSPSetOperators(ksp_, a_, a_), "KSPSetOperators");
  petsc_check(KSPSetUp(ksp_), "KSPSetUp");
  PC pc = nullptr;
  petsc_check(KSPGetPC(ksp_, &pc), "KSPGetPC");
  PCFailedReason reason = PC_NOERROR;
  petsc_check(PCGetFailedReasonRank(pc, &reason), "PCGetFailedReasonRank");
  const bool ok = max_all(reason != PC_NOERROR ? 1.0 : 0.0) == 0.0;
  // A failed factorization must not be kept: MUMPS would be asked to solve with it
  // (INFOG(1) = -3) when the retry's set-up skips the refactorization.
  if (!ok) petsc_check(PCReset(pc), "PCReset");
  return ok;
}

void DistributedLinearSolver::solve(std::span<const double> b, std::span<double> x) {
  PetscScalar* pb = nullptr;
  petsc_check(VecGetArray(b_, &pb), "VecGetArray");
  for (std::size_t q = 0; q < map_.owned_local.size(); ++q) pb[q] = b[map_.owned_local[q]];
  petsc_check(VecRestoreArray(b_, &pb), "VecRestoreArray");
  petsc_check(KSPSolve(ksp_, b_, x_), "KSPSolve");
  KSPConvergedReason reason;
  petsc_check(KSPGetConvergedReason(ksp_, &reason), "KSPGetConvergedReason");
  PetscInt its = 0;
  KSPGetIterationNumber(ksp_, &its);
  iterations_ = static_cast<int>(its);
  if (reason < 0)
    throw NumericalError("PETSc " + name() + ": diverged (KSPConvergedReason " +
                         std::string(KSPConvergedReasons[reason]) + ") after " +
                         std::to_string(its) + " iterations");
  const PetscScalar* px = nullptr;
  petsc_check(VecGetArrayRead(x_, &px), "VecGetArrayRead");
  for (std::size_t q = 0; q < map_.owned_local.size(); ++q) x[map_.owned_local[q]] = px[q];
  petsc_check(VecRestoreArrayRead(x_, &px), "VecRestoreArrayRead");
}

DistributedNewton::DistributedNewton(solver::NewtonOptions options, const DofMap& map, Halo& halo,
                                     DistributedLinearSolver& linear)
    : options_(options), map_(map), halo_(halo), linear_(linear) {}

double DistributedNewton::norm(std::span<const double> r,
                               std::span<const std::uint8_t> constrained) const {
  double local[2] = {0.0, 0.0};  // sum of squares, non-finite flag
  for (Index k : map_.owned_local) {
    if (constrained[k]) continue;
    if (!std::isfinite(r[k]))
      local[1] = 1.0;
    else
      local[0] += r[k] * r[k];
  }
  double global[2] = {0.0, 0.0};
  MPI_Allreduce(local, global, 2, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  return global[1] > 0 ? std::numeric_limits<double>::quiet_NaN() : std::sqrt(global[0]);
}

Index DistributedNewton::worst(std::span<const double> r,
                               std::span<const std::uint8_t> constrained) const {
  // As solver::Newton's worst_entry in the serial numbering: the first non-finite dof,
  // else the largest |R| (first in dof order on ties).
  double mine[3] = {0.0, -1.0, -1.0};  // non-finite, |R|, dof
  for (Index k : map_.owned_local) {
    if (constrained[k]) continue;
    const double d = static_cast<double>(map_.serial_dof[k]);
    if (!std::isfinite(r[k])) {
      if (mine[0] == 0.0 || d < mine[2]) {
        mine[0] = 1.0;
        mine[2] = d;
      }
      continue;
    }
    if (mine[0] != 0.0) continue;
    const double a = std::abs(r[k]);
    if (a > mine[1] || (a == mine[1] && d < mine[2])) {
      mine[1] = a;
      mine[2] = d;
    }
  }
  int size = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  std::vector<double> all(3 * static_cast<std::size_t>(size));
  MPI_Allgather(mine, 3, MPI_DOUBLE, all.data(), 3, MPI_DOUBLE, PETSC_COMM_WORLD);
  double best[3] = {0.0, -1.0, -1.0};
  for (int q = 0; q < size; ++q) {
    const double* c = &all[3 * static_cast<std::size_t>(q)];
    if (c[2] < 0) continue;
    const bool better =
        best[2] < 0 || c[0] > best[0] ||
        (c[0] == best[0] &&
         (c[0] != 0.0 ? c[2] < best[2] : (c[1] > best[1] || (c[1] == best[1] && c[2] < best[2]))));
    if (better) std::copy(c, c + 3, best);
  }
  return static_cast<Index>(best[2]);
}

solver::NewtonReport DistributedNewton::solve(DistributedSystem& system, std::span<double> x) {
  return solve(system, x, {});
}

solver::NewtonReport DistributedNewton::solve(DistributedSystem& system, std::span<double> x,
                                              std::span<const double> guess) {
  return solve(system, x, guess, nullptr);
}

solver::NewtonReport DistributedNewton::solve(DistributedSystem& system, std::span<double> x,
                                              std::span<const double> guess,
                                              solver::SecantMemory* secant) {
  const Index n = map_.local_dofs;
  const auto constrained = system.constrained();
  r_.assign(n, 0.0);
  dx_.assign(n, 0.0);
  x_trial_.assign(n, 0.0);
  r_trial_.assign(n, 0.0);
  if (!analyzed_ || jacobian_.rows != n) {
    jacobian_ = system.pattern();
    analyzed_ = true;
    have_factorization_ = false;
  }
  solver::NewtonReport report;
  system.residual(x, r_);
  double nrm = norm(r_, constrained);
  report.initial_residual = nrm;
  report.residuals.push_back(nrm);
  const double target =
      std::max(options_.rtol * std::min(nrm, options_.reference_max), options_.atol);
  // A start in x_trial_ replaces x when its global |R| is lower (one decision on every
  // rank; the tolerance stays).
  auto try_start = [&](bool& flag) {
    system.residual(x_trial_, r_trial_);
    const double g = norm(r_trial_, constrained);
    if (std::isfinite(g) && g < nrm) {
      std::copy(x_trial_.begin(), x_trial_.end(), x.begin());
      std::swap(r_, r_trial_);
      nrm = g;
      report.residuals[0] = g;
      flag = true;
    }
  };
  if (!guess.empty() && std::isfinite(nrm) && nrm > target) {
    for (Index i = 0; i < n; ++i) x_trial_[i] = constrained[i] ? x[i] : guess[i];
    try_start(report.predicted);
  }
  if (secant && secant->size() > 0 && std::isfinite(nrm) && nrm > target) {
    // As solver::Newton: the least-squares secant step on global inner products.
    const solver::SecantMemory::Dot dot = [&](std::span<const double> u,
                                              std::span<const double> v) {
      double local = 0.0;
      for (Index k : map_.owned_local)
        if (!constrained[k]) local += u[k] * v[k];
      return sum_all(local);
    };
    std::copy(x.begin(), x.end(), x_trial_.begin());
    if (secant->correct(x_trial_, r_, constrained, dot)) try_start(report.secant);
  }
  if (secant) {
    x_start_.assign(x.begin(), x.end());
    r_start_.assign(r_.begin(), r_.end());
  }
  int since_factorization = 0;
  for (int k = 0;; ++k) {
    if (!std::isfinite(nrm)) {
      report.failure = "residual is not finite (NaN/Inf)";
      report.worst_dof = worst(r_, constrained);
      break;
    }
    if (nrm <= target) {
      report.converged = true;
      break;
    }
    if (solver::at_roundoff_floor(options_, report)) {  // global norms: the same on every rank
      report.converged = true;
      report.roundoff = true;
      break;
    }
    if (k >= options_.max_iterations) {
      report.failure = solver::no_convergence_message(options_, report, nrm, target);
      report.worst_dof = worst(r_, constrained);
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
        if (!linear_.factorize(jacobian_)) {
          // As solver::Newton: a null space (a detached fragment) gets a diagonal shift of
          // 1e-10 of the typical stiffness on the free dofs.
          const double shift = 1e-10 * system.dirichlet_diagonal();
          for (Index i = 0; i < n; ++i)
            if (!constrained[i]) jacobian_.val[jacobian_.find(i, i)] += shift;
          if (!linear_.factorize(jacobian_))
            throw NumericalError("PETSc " + linear_.name() +
                                 ": factorization failed (zero pivot) after a diagonal shift");
          ++report.regularized;
        }
        have_factorization_ = true;
        factorized_version_ = system.jacobian_version();
        since_factorization = 0;
        ++report.factorizations;
      }
      for (Index i = 0; i < n; ++i) r_trial_[i] = constrained[i] ? 0.0 : -r_[i];
      linear_.solve(r_trial_, dx_);
      report.linear_iterations += linear_.iterations();
    } catch (const NumericalError& e) {
      have_factorization_ = false;
      report.failure = std::string("linear solve failed: ") + e.what();
      break;
    }
    ++since_factorization;
    for (Index i = 0; i < n; ++i)
      if (constrained[i]) dx_[i] = 0.0;
    halo_.update(dx_);  // ghosts take their owners' update: x stays consistent
    double alpha = 1.0;
    double trial_norm = 0.0;
    const int max_halvings = options_.line_search ? 8 : 0;
    for (int h = 0;; ++h) {
      for (Index i = 0; i < n; ++i) x_trial_[i] = x[i] + alpha * dx_[i];
      system.residual(x_trial_, r_trial_);
      trial_norm = norm(r_trial_, constrained);
      if ((std::isfinite(trial_norm) && trial_norm <= (1.0 - 1e-4 * alpha) * nrm) ||
          h >= max_halvings)
        break;
      alpha *= 0.5;
    }
    std::copy(x_trial_.begin(), x_trial_.end(), x.begin());
    std::swap(r_, r_trial_);
    nrm = trial_norm;
    report.iterations = k + 1;
    report.residuals.push_back(nrm);
  }
  report.final_residual = nrm;
  if (secant && report.converged && report.iterations > 0) {
    for (Index i = 0; i < n; ++i) {
      x_trial_[i] = x[i] - x_start_[i];
      r_trial_[i] = r_[i] - r_start_[i];
    }
    secant->push(x_trial_, r_trial_, constrained);
  }
  return report;
}

}  // namespace ppm::parallel
