#include "parallel/parallel_simulation.hpp"

#include <petscsys.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <sstream>
#include <unordered_map>

#include "core/error.hpp"
#include "io/results_file.hpp"
#include "parallel/distributed.hpp"
#include "parallel/partition.hpp"
#include "physics/flow.hpp"
#include "physics/fracture_flow.hpp"
#include "physics/mechanics.hpp"
#include "simulation/scene_physics.hpp"
#include "solver/predictor.hpp"

namespace ppm::parallel {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

InputError unsupported(const io::Scene& s, const std::string& key, const std::string& what) {
  return InputError({Diagnostic{s.file, 0, 0, key,
                                what + " is not supported by the distributed (MPI) path; run "
                                       "with one process (docs/parallel.md)"}});
}

using simulation::critical_energy;
using simulation::initial_effective_stress;
using simulation::retention_of;
using simulation::water_balance_acceptable;

PcKind pc_of(io::PreconditionerChoice c) {
  switch (c) {
    case io::PreconditionerChoice::gamg:
      return PcKind::gamg;
    case io::PreconditionerChoice::hypre:
      return PcKind::hypre;
    case io::PreconditionerChoice::jacobi:
      return PcKind::jacobi;
    case io::PreconditionerChoice::none:
      return PcKind::none;
    case io::PreconditionerChoice::automatic:
      break;
  }
  return PcKind::automatic;
}

struct DofCondition {
  Index dof;  // local dof
  const Expression* value;
  double x, y, z;
};

KrylovKind krylov_of(io::LinearSolverChoice c, bool symmetric) {
  switch (c) {
    case io::LinearSolverChoice::cg:
      return symmetric ? KrylovKind::cg : KrylovKind::gmres;
    case io::LinearSolverChoice::gmres:
      return KrylovKind::gmres;
    default:
      return KrylovKind::direct;
  }
}

int world_rank_() {
  int r = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &r);
  return r;
}
int world_size_() {
  int s = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &s);
  return s;
}

}  // namespace

void check_supported(const io::Scene& s, bool /*restart: supported (the serial schema)*/) {
  if (s.physics.fluid != io::FluidPhysics::none && !s.physics.rigid_skeleton &&
      s.physics.split == io::SplitScheme::fixed_stress)
    throw unsupported(s, "physics.split",
                      "the fixed_stress split (use undrained, the default, or drained)");
  if (s.solver.linear == io::LinearSolverChoice::pcg_bond)
    throw unsupported(s, "solver.linear", "pcg_bond (use cg: CG with GAMG)");
  if (s.solver.preconditioner == io::PreconditionerChoice::hypre && !hypre_available())
    throw InputError({Diagnostic{s.file, 0, 0, "solver.preconditioner",
                                 "hypre is not available in this PETSc build (use gamg)"}});
}

/// The mechanical stage on the sub-model: R(u) = f_int(u) + M a(u) - f_ext(t).
class LocalMechanicalSystem final : public DistributedSystem {
 public:
  LocalMechanicalSystem(physics::Mechanics& mech, std::span<const double> mass, bool inertia,
                        bool depends_on_x)
      : mech_(mech), mass_(mass), inertia_(inertia), depends_on_x_(depends_on_x) {
    pattern_ = mech.tangent_pattern();
    constrained_.assign(mech.num_dofs(), 0);
  }
  void residual(std::span<const double> x, std::span<double> r) override {
    if (water_fn_) water_ = (*water_fn_)(x);
    mech_.internal_force(x, water_, r);
    const Index n = static_cast<Index>(r.size());
    if (inertia_)
      for (Index i = 0; i < n; ++i) r[i] += mass_[i] * acceleration(x, i);
    for (Index i = 0; i < n; ++i) r[i] -= (*f_ext_)[i];
  }
  void jacobian(std::span<const double> x, linalg::CsrMatrix& a) override {
    if (water_fn_) water_ = (*water_fn_)(x);
    mech_.tangent(x, water_, a);
    if (inertia_) {
      const double c = 2.0 / (beta1_ * dt_ * dt_);
      for (Index i = 0; i < a.rows; ++i) a.val[a.find(i, i)] += c * mass_[i];
    }
  }
  const linalg::CsrMatrix& pattern() const override { return pattern_; }
  std::uint64_t jacobian_version() const override { return version_; }
  bool jacobian_depends_on_x() const override { return depends_on_x_ || water_nonlinear_; }
  std::span<const std::uint8_t> constrained() const override { return constrained_; }
  double dirichlet_diagonal() const override { return diag_; }
  /// The water load as a function of the trial displacement (undrained predictor), as
  /// simulation.cpp's MechanicalSystem; nonlinear: unsaturated (S(p~) p~ nonlinear in u).
  void set_water(const std::function<physics::WaterLoad(std::span<const double>)>* fn,
                 bool nonlinear) {
    water_fn_ = fn;
    water_nonlinear_ = nonlinear;
  }
  double acceleration(std::span<const double> x, Index i) const {
    const double du = x[i] - (*u_n_)[i];
    return 2.0 / (beta1_ * dt_ * dt_) * du - 2.0 / (beta1_ * dt_) * (*v_n_)[i] -
           (1.0 / beta1_ - 1.0) * (*a_n_)[i];
  }
  void set_step(double dt, double beta1, const std::vector<double>* u_n,
                const std::vector<double>* v_n, const std::vector<double>* a_n,
                const std::vector<double>* f_ext) {
    if (inertia_ && dt != dt_) ++version_;
    dt_ = dt;
    beta1_ = beta1;
    u_n_ = u_n;
    v_n_ = v_n;
    a_n_ = a_n;
    f_ext_ = f_ext;
  }
  void bump_version() { ++version_; }
  std::vector<std::uint8_t>& constrained_mut() { return constrained_; }
  void set_diagonal(double d) { diag_ = d; }

 private:
  physics::Mechanics& mech_;
  std::span<const double> mass_;
  bool inertia_, depends_on_x_;
  linalg::CsrMatrix pattern_;
  std::vector<std::uint8_t> constrained_;
  std::uint64_t version_ = 1;
  double diag_ = 1.0, dt_ = 0.0, beta1_ = 0.6;
  const std::vector<double>*u_n_ = nullptr, *v_n_ = nullptr, *a_n_ = nullptr, *f_ext_ = nullptr;
  const std::function<physics::WaterLoad(std::span<const double>)>* water_fn_ = nullptr;
  physics::WaterLoad water_{};
  bool water_nonlinear_ = false;
};

/// The flow stage on the sub-model: R(p) of physics::Flow, or with fracture flow R([p; p_f])
/// of physics::FractureFlow (simulation.cpp's FlowSystem): local unknowns [p (local points);
/// p_f (local fracture unknowns, in the global order)].
class LocalFlowSystem final : public DistributedSystem {
 public:
  LocalFlowSystem(physics::Flow& flow, bool depends_on_x) : flow_(flow), depends_(depends_on_x) {
    pattern_ = flow.tangent_pattern();
    constrained_.assign(flow.num_dofs(), 0);
  }
  void residual(std::span<const double> p, std::span<double> r) override {
    if (ff_)
      ff_->residual(flow_, p, step_, fstep_, r);
    else
      flow_.residual(p, step_, r);
  }
  void jacobian(std::span<const double> p, linalg::CsrMatrix& a) override {
    if (ff_)
      ff_->tangent(flow_, p, step_, fstep_, a);
    else
      flow_.tangent(p, step_, a);
  }
  const linalg::CsrMatrix& pattern() const override {
    return ff_ ? ff_->tangent_pattern(flow_) : pattern_;
  }
  std::uint64_t jacobian_version() const override { return version_; }
  /// With fracture flow the tangent moves with the apertures of every step: refactorize.
  bool jacobian_depends_on_x() const override { return depends_ || ff_ != nullptr; }
  void set_fracture(physics::FractureFlow* ff) { ff_ = ff; }
  void set_fracture_step(const physics::FractureStep& fs) { fstep_ = fs; }
  std::span<const std::uint8_t> constrained() const override { return constrained_; }
  double dirichlet_diagonal() const override { return diag_; }
  void set_step(const physics::FlowStep& step) {
    if (step.dt != step_.dt) ++version_;
    step_ = step;
  }
  std::vector<std::uint8_t>& constrained_mut() { return constrained_; }
  void set_diagonal(double d) { diag_ = d; }

 private:
  physics::Flow& flow_;
  physics::FractureFlow* ff_ = nullptr;
  physics::FractureStep fstep_{};
  bool depends_;
  linalg::CsrMatrix pattern_;
  std::vector<std::uint8_t> constrained_;
  physics::FlowStep step_{};
  std::uint64_t version_ = 1;
  double diag_ = 1.0;
};

struct ParallelSimulation::Impl {
  const io::Scene& scene;
  const io::Model& model;
  int rank = 0, size = 1, dim = 2;
  Partition partition;
  Numbering numbering;
  LocalModel lm;
  Index nl = 0, nld = 0, nb = 0;  // local points, local dofs, local bonds
  simulation::Layout layout;
  std::unordered_map<Index, Index> local_bond_of_global;

  bool inertia = false, fracture = false, rigid = false, fluid = false, tensile_rule = true;
  std::unique_ptr<physics::Mechanics> mech;
  std::unique_ptr<LocalMechanicalSystem> system;
  std::unique_ptr<DofMap> map_u, map_p;
  std::unique_ptr<Halo> halo_u, halo_p;
  std::unique_ptr<DistributedLinearSolver> linear, flow_linear;
  std::unique_ptr<DistributedNewton> newton, flow_newton;
  solver::Extrapolator u_pred;    // solver.newton.predictor (as the serial runner's)
  solver::SecantMemory u_secant;  // solver.newton.secant_memory (as the serial runner's)
  double u_secant_dt = 0.0;
  std::vector<double> guess_u;

  // State at t_n (local arrays, ghosts valid).
  double t = 0.0;
  std::vector<double> u, v, a, x, f_ext, f_ext_n, r, residual_n, mass, dissipated, wcr, omega_v;
  std::vector<std::uint8_t> broken, newly;
  // Fragments (Simulation::update_fragments): per global point a prescribed displacement
  // component; per local point cut off from every such point; the global count.
  std::vector<std::uint8_t> anchored_global, detached;
  Index detached_count = 0;
  std::vector<double> bond_energy, pair_force, pair_new, w_trial;
  double w_ext = 0.0, force_peak = 0.0, e_stored = 0.0, e_kin = 0.0;
  double d_total = 0.0;  // global
  Index broken_count = 0;
  simulation::StepReport last;
  std::vector<DofCondition> dirichlet, forces;
  Vec3 gravity{0, 0, 0};
  long bond_bytes = 0;

  // Rigid-skeleton flow.
  std::unique_ptr<physics::Flow> flow;
  std::unique_ptr<LocalFlowSystem> flow_system;
  std::vector<physics::FlowMaterial> flow_mats;
  std::vector<double> p, pdot, eps_v, vdot, source, source_n, p_new, vdot_new, flow_r, ghost_mask;
  std::vector<double> vddot, vddot_new;  // physics.volume_rate: paper (Newmark (65)); else empty
  std::vector<double> inv_kp;  // [local points] 1/K_p, K_p = K + 4G/3 (the predictor's limiter)
  std::vector<DofCondition> pressure_bc, flux_bc;
  double rho_w = 1000.0, mass_error = 0.0, volume_total = 0.0;
  std::vector<double> sat_mass, phi_mass;  // scratch of update_mass()
  int flow_iterations = 0, flow_factorizations = 0, flow_linear_iterations = 0;

  // Coupled flow-deformation (undrained or drained split, simulation.cpp's begin_flow_step
  // / flow_stage / commit_flow on the sub-model). Per-point arrays over the local points;
  // ghosts hold their owners' values after every refresh (halo_p) noted below.
  io::SplitScheme split = io::SplitScheme::undrained;
  std::vector<double> trf_n, base, slope, p_tilde, sp, dsp, deps, deps_flow, fbuf;
  std::function<physics::WaterLoad(std::span<const double>)> water_fn;
  std::vector<std::uint8_t> flow_cons_bulk;  // Dirichlet pressure points [local points]
  LinearConfig flow_lc;                      // the flow stage's linear solver

  // Fracture flow (simulation.cpp's fracture members on the sub-model). The fracture set is
  // global and ordered as the serial one (fglobal: global point of each fracture unknown,
  // the same on every rank); the local FractureFlow holds its local members in that order
  // (funknown_global: global unknown of each local one). Per-unknown arrays are local and
  // refreshed from the owners (halo_f) where a ghost's own value would be truncated.
  std::unique_ptr<physics::FractureFlow> ff;
  std::vector<Index> fglobal, fglobal_start, funknown_global;
  std::vector<std::uint8_t> fglobal_flag;  // [N] 1: fracture point
  std::unique_ptr<DofMap> map_f, map_x;    // fracture unknowns; flow unknowns [p; p_f]
  std::unique_ptr<Halo> halo_f, halo_x;
  std::unique_ptr<DistributedLinearSolver> x_linear;
  std::unique_ptr<DistributedNewton> x_newton;
  long fracture_bytes = 0;                                // fracture-point lists received
  std::vector<double> pf, pfdot, af;                      // state at t_n [local P_f]
  double fracture_mass_n = 0.0, fracture_mass_new = 0.0;  // global [kg]
  std::vector<double> pf_tilde, fsp, fpf_fixed, af_trial, fdq, fagrad, finflow;
  std::vector<std::uint8_t> gforce, fcreated;
  bool fracture_undrained = false, fracture_load_frozen = false;
  std::vector<physics::FractureFlow::FractureBalance> fbalance;
  std::vector<double> fx, fx_r, pf_new, pf_n_step, af_n_step, af_new, af_raw, fsource;
  std::vector<DofCondition> fracture_bc, fracture_inj;  // dof = local point
  std::vector<Index> fbc_of_point, finj_of_point;       // [local points]

  double dt_current = 0.0;
  int level = 0, successes_at_level = 0;
  Index step = 0;

  Impl(const io::Scene& s, const io::Model& m, int threads) : scene(s), model(m) {
    check_supported(s, false);
    rank = world_rank_();
    size = world_size_();
    dim = s.dimension;
    fluid = s.physics.fluid != io::FluidPhysics::none;
    rigid = s.physics.rigid_skeleton;
    if (rigid && s.physics.fracture_flow)
      throw InputError({Diagnostic{s.file, 0, 0, "physics.fracture_flow",
                                   "fracture flow needs a deforming skeleton (apertures come "
                                   "from displacements); not with rigid_skeleton"}});
    inertia = s.physics.inertia;
    gravity = s.physics.gravity;
    partition = partition_rcb(m.points, size);
    numbering = make_numbering(partition);
    lm = build_local_model(m.points, m.family, partition, rank, 2);
    nl = lm.num_local();
    nld = nl * dim;
    nb = lm.family.num_bonds();
    for (Index b = 0; b < nb; ++b) local_bond_of_global.emplace(lm.global_bond[b], b);
    const auto& pts = lm.points;
    const auto& fam = lm.family;

    discretization::FamilyOptions fo;
    fo.horizon_ratio = m.horizon / m.points.spacing;
    fo.periodic = m.periodic;
    fo.period = m.period;
    fo = discretization::resolved_options(m.points, fo);  // periods of the whole lattice

    u.assign(nld, 0.0);
    v.assign(nld, 0.0);
    a.assign(nld, 0.0);
    x.assign(nld, 0.0);
    f_ext.assign(nld, 0.0);
    f_ext_n.assign(nld, 0.0);
    r.assign(nld, 0.0);
    residual_n.assign(nld, 0.0);
    dissipated.assign(nl, 0.0);
    broken.assign(fam.precut.begin(), fam.precut.end());
    wcr.assign(nl, 0.0);
    for (const auto& ms : s.materials) fracture = fracture || ms.fracture.has_value();

    bool nonlinear = false;
    if (!rigid) {
      std::vector<physics::MechanicsMaterial> mats;
      for (const auto& ms : s.materials) {
        physics::MechanicsMaterial mm;
        mm.model = ms.model;
        for (int c = 0; c < dim; ++c)
          mm.initial_stress[c * dim + c] = initial_effective_stress(s, ms);
        if (std::holds_alternative<material::OrdinaryElastic>(ms.model)) nonlinear = true;
        if (const auto* ce = std::get_if<material::CorrespondenceElastic>(&ms.model))
          if (ce->strain != material::StrainMeasure::small) nonlinear = true;
        mats.push_back(mm);
      }
      physics::MechanicsOptions mo;
      mo.horizon = m.horizon;
      mo.family = fo;
      mo.threads = threads;
      mo.stabilization = s.physics.stabilization;
      mo.paper_water_force = s.physics.water_force == io::WaterForceRule::paper;
      mech = std::make_unique<physics::Mechanics>(pts, fam, mats, pts.region, mo);
      mech->update_bonds(broken);
    }
    map_u = std::make_unique<DofMap>(make_dof_map(lm, numbering, rank, dim));
    halo_u = std::make_unique<Halo>(*map_u);

    if (fracture && !rigid) {
      for (Index i = 0; i < nl; ++i) {
        const auto& ms = s.materials[pts.region[i]];
        wcr[i] = ms.fracture ? critical_energy(ms, dim, m.horizon, m.points.spacing,
                                               s.geometry.horizon_ratio)
                             : std::numeric_limits<double>::infinity();
      }
      for (const auto& ms : s.materials)
        if (ms.fracture && ms.fracture->rule == io::BreakageRule::paper) tensile_rule = false;
      bond_energy.assign(nb, 0.0);
      pair_force.assign(nb * dim, 0.0);
      pair_new.assign(nb * dim, 0.0);
      w_trial.assign(nb, 0.0);
      newly.assign(nb, 0);
      mech->bond_pair_forces(u, pair_force);
    }
    omega_v.assign(nb, 0.0);
    for (Index i = 0; i < nl; ++i) {
      const auto infl =
          std::visit([](const auto& mm) { return mm.influence; }, s.materials[pts.region[i]].model);
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        double xi[3] = {0, 0, 0};
        discretization::bond_vector(pts, fo, i, fam.neighbors[b], xi);
        const double len = std::sqrt(xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2]);
        omega_v[b] = material::influence(infl, len, m.horizon) * pts.volume[fam.neighbors[b]];
      }
    }
    mass.assign(nld, 0.0);
    for (Index i = 0; i < nl; ++i) {
      const auto& ms = s.materials[pts.region[i]];
      const double rho = ms.solid_density * (1.0 - ms.porosity);
      for (int c = 0; c < dim; ++c) mass[i * dim + c] = rho * pts.volume[i];
    }

    if (!rigid) {
      system = std::make_unique<LocalMechanicalSystem>(*mech, mass, inertia, nonlinear);
      auto& cons = system->constrained_mut();
      anchored_global.assign(m.points.size(), 0);
      detached.assign(nl, 0);
      for (const auto& bc : s.boundary_conditions) {
        for (Index g : m.sets.at(bc.set)) {
          for (int c = 0; c < dim; ++c) anchored_global[g] |= bc.displacement[c] ? 1 : 0;
          const Index l = lm.local_of_global[g];
          if (l < 0) continue;
          const double* xp = pts.coords(l);
          for (int c = 0; c < dim; ++c) {
            if (bc.displacement[c]) {
              dirichlet.push_back(
                  {l * dim + c, &*bc.displacement[c], xp[0], xp[1], dim == 3 ? xp[2] : 0.0});
              cons[l * dim + c] = 1;
            }
            if (bc.force_density[c])
              forces.push_back(
                  {l * dim + c, &*bc.force_density[c], xp[0], xp[1], dim == 3 ? xp[2] : 0.0});
          }
        }
      }
      // The serial order of the dirichlet list is per condition, component, member; the
      // values do not depend on it. Eliminated rows: the mean |diagonal| at u = 0.
      linalg::CsrMatrix k = mech->tangent_pattern();
      mech->tangent(u, physics::WaterLoad{}, k);
      double s_diag = 0.0;
      for (Index q : map_u->owned_local) s_diag += std::abs(k.val[k.find(q, q)]);
      s_diag = sum_all(s_diag);
      const double rows = static_cast<double>(map_u->global_dofs);
      system->set_diagonal(rows > 0 && s_diag > 0 ? s_diag / rows : 1.0);

      // As simulation.cpp's auto rule: with water the undrained tangent is non-symmetric
      // when bonds are cut or breakable or a model is nonlinear; cg then runs as GMRES.
      bool precut = false;
      for (const auto c : m.family.precut) precut = precut || c != 0;
      const bool coupled_nonsymmetric =
          fluid && (s.physics.split == io::SplitScheme::undrained || nonlinear) &&
          (fracture || precut || nonlinear);
      LinearConfig lc;
      lc.kind = krylov_of(s.solver.linear, !coupled_nonsymmetric);
      lc.pc = pc_of(s.solver.preconditioner);
      lc.rtol = s.solver.linear_rtol;
      lc.prefix = "mech_";
      if (lc.kind != KrylovKind::direct)
        for (Index l : lm.owned_points)
          for (int c = 0; c < dim; ++c) lc.coordinates.push_back(pts.coords(l)[c]);
      linear = std::make_unique<DistributedLinearSolver>(*map_u, system->pattern(), lc);
      solver::NewtonOptions no;
      no.rtol = s.solver.rtol;
      no.max_iterations = s.solver.max_iterations;
      no.line_search = s.solver.line_search;
      newton = std::make_unique<DistributedNewton>(no, *map_u, *halo_u, *linear);
      u_pred = solver::Extrapolator(simulation::predictor_order(s.solver.predictor));
      u_secant = solver::SecantMemory(s.solver.secant_memory);
    }
    if (fluid) setup_flow(threads, fo);
    if (fluid && s.physics.fracture_flow) setup_fracture_flow(threads, fo);
    if (!rigid) update_fragments();
    update_mass();
    evaluate_external(0.0, f_ext_n);
    if (!rigid) e_stored = stored_energy_of(u);

    layout.points = m.points.size();
    layout.displacement_unknowns = rigid ? 0 : layout.points * dim;
    layout.stages.push_back(rigid     ? "rigid skeleton (flow only)"
                            : inertia ? "mechanics (implicit Newmark)"
                                      : "mechanics (quasi-static)");
    if (fracture && !rigid)
      layout.stages.push_back("bond breakage (energy, " +
                              std::string(tensile_rule ? "tensile" : "paper") + " rule)");
    if (fluid) {
      layout.pressure_unknowns = layout.points;
      layout.stages.push_back(std::string(s.physics.fluid == io::FluidPhysics::saturated
                                              ? "saturated"
                                              : "unsaturated") +
                              " flow (" +
                              (rigid                                 ? "rigid skeleton"
                               : split == io::SplitScheme::undrained ? "undrained split"
                                                                     : "drained split") +
                              ", beta3 = " + std::to_string(s.time.beta3) + ")");
    }
    if (ff) {
      std::ostringstream os;
      os << "fracture flow (phi_cr = " << ff->damage_threshold()
         << ", h_b = " << ff->band_thickness() << " m)";
      layout.stages.push_back(os.str());
      layout.fracture_pressure_unknowns = static_cast<Index>(fglobal.size());
    }
    layout.stages.push_back("distributed over " + std::to_string(size) + " MPI ranks");
  }

  void setup_flow(int threads, const discretization::FamilyOptions& fo) {
    const auto& s = scene;
    const auto& pts = lm.points;
    inv_kp.assign(nl, 0.0);
    for (Index i = 0; i < nl; ++i) {
      const auto& mod =
          std::visit([](const auto& mm) -> const material::ElasticModuli& { return mm.moduli; },
                     s.materials[pts.region[i]].model);
      inv_kp[i] = 1.0 / (mod.bulk + 4.0 * mod.shear / 3.0);  // as simulation.cpp
    }
    const bool nonlinear = s.physics.fluid == io::FluidPhysics::unsaturated;
    for (const auto& ms : s.materials) {
      physics::FlowMaterial fm;
      const auto& f = *ms.fluid;
      fm.density = f.density;
      fm.viscosity = f.viscosity;
      fm.permeability = f.permeability;
      fm.bulk_modulus = f.bulk_modulus;
      fm.porosity = ms.porosity;
      fm.stabilization = f.stabilization;
      fm.influence = std::visit([](const auto& mm) { return mm.influence; }, ms.model);
      fm.retention = retention_of(s, ms);
      rho_w = f.density;
      flow_mats.push_back(fm);
    }
    physics::FlowOptions opt;
    opt.horizon = model.horizon;
    opt.family = fo;
    opt.gravity = {s.physics.gravity[0], s.physics.gravity[1], s.physics.gravity[2]};
    opt.threads = threads;
    opt.paper_storage = s.physics.storage == io::StorageForm::paper;
    opt.stabilization = s.physics.stabilization;
    flow = std::make_unique<physics::Flow>(pts, lm.family, flow_mats, pts.region, opt);
    flow->update_bonds(broken);
    flow_system = std::make_unique<LocalFlowSystem>(*flow, nonlinear);
    map_p = std::make_unique<DofMap>(make_dof_map(lm, numbering, rank, 1));
    halo_p = std::make_unique<Halo>(*map_p);
    p.assign(nl, s.initial.pore_pressure);
    for (auto* w : {&pdot, &eps_v, &vdot, &source, &source_n, &p_new, &vdot_new, &flow_r})
      w->assign(nl, 0.0);
    if (s.physics.volume_rate == io::VolumeRateRule::paper) {
      vddot.assign(nl, 0.0);
      vddot_new.assign(nl, 0.0);
    }
    // Water of the owned points only: ghosts get eps_v = -phi_0, i.e. no pore space.
    ghost_mask.assign(nl, 0.0);
    for (Index i = 0; i < nl; ++i)
      if (!lm.owned[i]) ghost_mask[i] = -flow_mats[pts.region[i]].porosity;
    auto& cons = flow_system->constrained_mut();
    for (const auto& bc : s.boundary_conditions)
      for (Index g : model.sets.at(bc.set)) {
        const Index q = lm.local_of_global[g];
        if (q < 0) continue;
        const double* xq = pts.coords(q);
        const double z = dim == 3 ? xq[2] : 0.0;
        if (bc.pressure) {
          pressure_bc.push_back({q, &*bc.pressure, xq[0], xq[1], z});
          cons[q] = 1;
        }
        if (bc.water_flux) flux_bc.push_back({q, &*bc.water_flux, xq[0], xq[1], z});
      }
    for (const auto& pc : pressure_bc) p[pc.dof] = (*pc.value)(0.0, pc.x, pc.y, pc.z);
    flow_cons_bulk = cons;
    {
      linalg::CsrMatrix k = flow->tangent_pattern();
      physics::FlowStep fs;
      fs.dt = s.time.step;
      fs.pressure_n = p;
      fs.volumetric_strain_n = eps_v;
      fs.volumetric_rate = vdot;
      fs.source = source;
      flow->tangent(p, fs, k);
      double sd = 0.0;
      for (Index q : map_p->owned_local) sd += std::abs(k.val[k.find(q, q)]);
      sd = sum_all(sd);
      const double rows = static_cast<double>(map_p->global_dofs);
      flow_system->set_diagonal(rows > 0 && sd > 0 ? sd / rows : 1.0);
    }
    evaluate_sources(0.0, source_n);
    double vol = 0.0;
    for (Index l : lm.owned_points) vol += pts.volume[l];
    volume_total = sum_all(vol);
    LinearConfig lc;
    lc.kind = krylov_of(s.solver.linear, false);
    lc.pc = pc_of(s.solver.preconditioner);
    lc.rtol = s.solver.linear_rtol;
    lc.prefix = "flow_";
    flow_lc = lc;
    flow_linear = std::make_unique<DistributedLinearSolver>(*map_p, flow_system->pattern(), lc);
    solver::NewtonOptions no;
    no.rtol = s.solver.rtol;
    no.max_iterations = s.solver.max_iterations;
    no.line_search = s.solver.line_search;
    flow_newton = std::make_unique<DistributedNewton>(no, *map_p, *halo_p, *flow_linear);
    if (!rigid) setup_coupling(nonlinear);
  }

  /// The water load of the mechanical stage (simulation.cpp's water_fn): p~ = base +
  /// slope * (tr F(u) - tr F(u_n)), S(p~) p~ and its slope per point. tr F is right on the
  /// owned points and the first ghost layer (complete families), which is all the owned
  /// rows of the residual and tangent read.
  void setup_coupling(bool nonlinear) {
    split = scene.physics.split;
    for (auto* w : {&trf_n, &base, &slope, &p_tilde, &sp, &dsp, &deps, &deps_flow})
      w->assign(nl, 0.0);
    fbuf.assign(nl * dim * dim, 0.0);
    water_fn = [this](std::span<const double> xx) {
      mech->deformation_gradient(xx, fbuf);
      for (Index i = 0; i < nl; ++i) {
        double tr = 0.0;
        for (int c = 0; c < dim; ++c) tr += fbuf[(i * dim + c) * dim + c];
        deps[i] = tr - trf_n[i];
        p_tilde[i] = base[i] + slope[i] * deps[i];
      }
      flow->saturation_pressure(p_tilde, slope, sp, dsp);
      for (const auto& pc : pressure_bc) dsp[pc.dof] = 0.0;
      physics::WaterLoad w;
      w.saturation_pressure = sp;
      w.d_saturation_pressure_d_volumetric_strain = dsp;
      w.deformation_gradient = fbuf;  // F(xx): the residual's pass 1 copies it
      if (ff) {
        if (fracture_undrained && !fracture_load_frozen) undrained_fracture_load(xx);
        w.fracture_bond = gforce;
        w.fracture_saturation_pressure = fsp;
        if (fracture_undrained) {
          w.d_fracture_saturation_pressure_d_aperture = fdq;
          w.fracture_aperture_gradient = fagrad;
        }
      }
      return w;
    };
    system->set_water(&water_fn, nonlinear);
  }

  /// simulation.cpp's setup_fracture_flow on the sub-model: the same materials, fracture
  /// points of the pre-cut bonds from the start (grow_fracture_set) with p_f = p_w and the
  /// floor aperture, fracture-pressure conditions and injections on the local members of
  /// their sets.
  void setup_fracture_flow(int threads, const discretization::FamilyOptions& fo) {
    const auto& s = scene;
    const auto& pts = lm.points;
    physics::FractureFlowOptions opt;
    opt.horizon = model.horizon;
    opt.family = fo;
    opt.gravity = {s.physics.gravity[0], s.physics.gravity[1], s.physics.gravity[2]};
    opt.threads = threads;
    opt.retention_rule = s.physics.fracture_retention == io::FractureRetentionRule::paper
                             ? physics::FractureRetention::paper
                             : physics::FractureRetention::capillary;
    opt.scale = s.physics.fracture_scale == io::FractureScaleRule::paper
                    ? physics::FractureScale::paper
                    : physics::FractureScale::band;
    opt.aperture_floor = s.physics.aperture_floor;
    opt.aperture_rule = s.physics.aperture == io::ApertureChoice::paper
                            ? physics::ApertureRule::paper
                            : physics::ApertureRule::normal_opening;
    for (const auto& ms : s.materials)
      if (ms.fracture && ms.fracture->damage_threshold) {
        opt.damage_threshold = *ms.fracture->damage_threshold;
        break;
      }
    ff = std::make_unique<physics::FractureFlow>(pts, lm.family, flow_mats, pts.region, opt);
    flow_system->set_fracture(ff.get());
    fglobal_flag.assign(model.points.size(), 0);
    grow_fracture_set();
    fbc_of_point.assign(nl, -1);
    finj_of_point.assign(nl, -1);
    for (const auto& bc : s.boundary_conditions)
      for (Index g : model.sets.at(bc.set)) {
        const Index q = lm.local_of_global[g];
        if (q < 0) continue;
        const double* xq = pts.coords(q);
        const double zq = dim == 3 ? xq[2] : 0.0;
        if (bc.fracture_pressure) {
          fbc_of_point[q] = static_cast<Index>(fracture_bc.size());
          fracture_bc.push_back({q, &*bc.fracture_pressure, xq[0], xq[1], zq});
        }
        if (bc.fracture_injection) {
          finj_of_point[q] = static_cast<Index>(fracture_inj.size());
          fracture_inj.push_back({q, &*bc.fracture_injection, xq[0], xq[1], zq});
        }
      }
    const auto& fp = ff->fracture_points();
    const Index nf = static_cast<Index>(fp.size());
    pf.assign(nf, 0.0);
    pfdot.assign(nf, 0.0);
    af.assign(nf, ff->flow_aperture(0.0));
    for (Index f = 0; f < nf; ++f) pf[f] = fracture_value(fp[f], 0.0, p[fp[f]]);
    ff->set_aperture(af);
    fracture_mass_n = owned_fracture_mass(pf, af);
    fsp.assign(nl, 0.0);
    gforce.assign(nb, 0);
    fracture_undrained = s.physics.split == io::SplitScheme::undrained &&
                         s.physics.fracture_predictor == io::FracturePredictor::implicit;
    if (fracture_undrained) {
      fdq.assign(nl, 0.0);
      fagrad.assign(nb * dim, 0.0);
      system->set_water(&water_fn, true);  // the fracture load is nonlinear in u
    }
  }

  /// Fracture water sum over the owned fracture unknowns of rho_w V_i m_f(p_f, a_f) [kg],
  /// reduced over the ranks (FractureFlow::fracture_water_mass of the serial run).
  double owned_fracture_mass(std::span<const double> pfv, std::span<const double> a) const {
    const auto& fp = ff->fracture_points();
    double mass = 0.0;
    for (std::size_t f = 0; f < fp.size(); ++f)
      if (lm.owned[fp[f]])
        mass += rho_w * ff->fracture_mass_density(static_cast<Index>(f), pfv[f], a[f]) *
                lm.points.volume[fp[f]];
    return sum_all(mass);
  }

  /// Global ids listed by every rank, concatenated in rank order (MPI_Allgatherv).
  std::vector<long long> allgather_ids(const std::vector<long long>& mine, long& bytes) const {
    int count = static_cast<int>(mine.size());
    std::vector<int> counts(size), displs(size, 0);
    MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, PETSC_COMM_WORLD);
    for (int q = 1; q < size; ++q) displs[q] = displs[q - 1] + counts[q - 1];
    const int total = displs[size - 1] + counts[size - 1];
    std::vector<long long> all(total);
    MPI_Allgatherv(mine.data(), count, MPI_LONG_LONG, all.data(), counts.data(), displs.data(),
                   MPI_LONG_LONG, PETSC_COMM_WORLD);
    bytes += 8L * (total - count);
    return all;
  }

  /// New fracture points (Algorithm 3, design §6.2) after a bond update (collective): the
  /// local FractureFlow takes the bond state and updates the damage (38), which is exact on
  /// the owned points (complete families); each owner lists its owned points with
  /// phi >= phi_cr that are not yet fracture points, the lists are exchanged (global ids)
  /// and appended in ascending global index, the serial FractureFlow's order within one
  /// update. The local set is then replaced by the global one's local members (the set the
  /// local FractureFlow derived itself is wrong on the outer ghost layer, whose families
  /// are truncated). Returns the global number of new fracture points.
  Index grow_fracture_set() {
    ff->update_bonds(broken);
    const auto& dmg = ff->damage();
    const double phi = ff->damage_threshold();
    std::vector<long long> mine;
    for (Index l : lm.owned_points) {
      const Index g = lm.global_point[l];
      if (!fglobal_flag[g] && dmg[l] >= phi) mine.push_back(static_cast<long long>(g));
    }
    auto all = allgather_ids(mine, fracture_bytes);
    std::sort(all.begin(), all.end());
    for (const long long g : all) {
      fglobal.push_back(static_cast<Index>(g));
      fglobal_flag[g] = 1;
    }
    apply_fracture_set(!all.empty() || !map_x);
    return static_cast<Index>(all.size());
  }

  /// Gives the local FractureFlow the local members of fglobal in the global order
  /// (FractureFlow::set_fracture_points: fresh geometry, floor apertures until the next
  /// set_aperture, as after the serial update_bonds / revert), and with `rebuild` (the
  /// global set changed; collective) the fracture dof maps and the flow stage's solver.
  void apply_fracture_set(bool rebuild) {
    std::vector<Index> local;
    funknown_global.clear();
    for (std::size_t k = 0; k < fglobal.size(); ++k) {
      const Index l = lm.local_of_global[fglobal[k]];
      if (l < 0) continue;
      local.push_back(l);
      funknown_global.push_back(static_cast<Index>(k));
    }
    ff->set_fracture_points(local);
    if (rebuild) build_fracture_maps();
  }

  /// Dof maps of a fracture set (collective). map_f: the fracture unknowns, owned by the
  /// owner of their point, PETSc numbering rank by rank in the global order. map_x: the
  /// flow unknowns [p; p_f], one MATAIJ over both with each rank's owned fracture rows after
  /// its owned bulk rows; serial_dof is the serial numbering (N + unknown for p_f). A fresh
  /// KSP and Newton per set, as the serial run makes a fresh Newton per pattern.
  void build_fracture_maps() {
    x_newton.reset();
    x_linear.reset();
    halo_x.reset();
    map_x.reset();
    halo_f.reset();
    map_f.reset();
    const Index n_glob = model.points.size();
    const Index n_frac = static_cast<Index>(fglobal.size());
    std::vector<Index> count(size, 0), pos(n_frac);
    for (Index k = 0; k < n_frac; ++k) pos[k] = count[partition.owner[fglobal[k]]]++;
    std::vector<Index> first_f(size + 1, 0), first_x(size + 1, 0);
    for (int q = 0; q < size; ++q) {
      first_f[q + 1] = first_f[q] + count[q];
      first_x[q + 1] = first_x[q] + (numbering.first[q + 1] - numbering.first[q]) + count[q];
    }
    const auto& fp = ff->fracture_points();
    const Index nfl = static_cast<Index>(fp.size());
    DofMap mf;
    mf.local_dofs = nfl;
    mf.global_dofs = n_frac;
    mf.first = first_f[rank];
    mf.petsc_dof.resize(nfl);
    mf.owned.resize(nfl);
    mf.serial_dof.resize(nfl);
    DofMap mx;
    mx.local_dofs = nl + nfl;
    mx.global_dofs = n_glob + n_frac;
    mx.first = first_x[rank];
    mx.petsc_dof.resize(nl + nfl);
    mx.owned.resize(nl + nfl);
    mx.serial_dof.resize(nl + nfl);
    for (Index l = 0; l < nl; ++l) {
      const Index g = lm.global_point[l];
      const int q = partition.owner[g];
      mx.petsc_dof[l] =
          static_cast<PetscInt>(first_x[q] + numbering.petsc_of_global[g] - numbering.first[q]);
      mx.owned[l] = lm.owned[l];
      mx.serial_dof[l] = g;
    }
    mx.owned_local.assign(lm.owned_points.begin(), lm.owned_points.end());
    for (Index f = 0; f < nfl; ++f) {
      const Index k = funknown_global[f];
      const int q = partition.owner[fglobal[k]];
      mf.petsc_dof[f] = static_cast<PetscInt>(first_f[q] + pos[k]);
      mx.petsc_dof[nl + f] =
          static_cast<PetscInt>(first_x[q] + numbering.first[q + 1] - numbering.first[q] + pos[k]);
      mf.owned[f] = mx.owned[nl + f] = lm.owned[fp[f]];
      mf.serial_dof[f] = k;
      mx.serial_dof[nl + f] = n_glob + k;
      if (lm.owned[fp[f]]) {
        mf.owned_local.push_back(f);
        mx.owned_local.push_back(nl + f);
      }
    }
    mf.owned_dofs = static_cast<Index>(mf.owned_local.size());
    mx.owned_dofs = static_cast<Index>(mx.owned_local.size());
    map_f = std::make_unique<DofMap>(std::move(mf));
    if (n_frac > 0) halo_f = std::make_unique<Halo>(*map_f);
    map_x = std::make_unique<DofMap>(std::move(mx));
    halo_x = std::make_unique<Halo>(*map_x);
    x_linear =
        std::make_unique<DistributedLinearSolver>(*map_x, ff->tangent_pattern(*flow), flow_lc);
    x_newton =
        std::make_unique<DistributedNewton>(flow_newton->options(), *map_x, *halo_x, *x_linear);
  }

  /// Ghost entries of a per-fracture-unknown array from their owners (collective).
  void refresh_f(std::vector<double>& v) {
    if (halo_f) halo_f->update(v);
  }

  /// The prescribed fracture pressure of local point q at `time`, or `otherwise`.
  double fracture_value(Index q, double time, double otherwise) const {
    const Index k = fbc_of_point[q];
    if (k < 0) return otherwise;
    const auto& c = fracture_bc[k];
    return (*c.value)(time, c.x, c.y, c.z);
  }

  /// s_f [1/s] of every local fracture unknown at `time` (fracture_injection / rho_w).
  void fracture_sources(double time) {
    const auto& fp = ff->fracture_points();
    fsource.assign(fp.size(), 0.0);
    for (std::size_t f = 0; f < fp.size(); ++f) {
      const Index k = finj_of_point[fp[f]];
      if (k < 0) continue;
      const auto& c = fracture_inj[k];
      fsource[f] = (*c.value)(time, c.x, c.y, c.z) / rho_w;
    }
  }

  /// simulation.cpp's undrained_fracture_load at trial displacement x_trial, on every local
  /// fracture unknown: right on the owned points and the first ghost layer (the aperture
  /// reads the point's broken bonds, its balance the refreshed state), which is what the
  /// owned rows of the mechanics read (a bond's own end or its neighbour).
  void undrained_fracture_load(std::span<const double> x_trial) {
    const Index nf = static_cast<Index>(fbalance.size());
    if (nf == 0) return;
    const auto& fp = ff->fracture_points();
    ff->aperture(x_trial, af_trial);
    for (Index f = 0; f < nf; ++f) {
      const double raw = af_trial[f];
      const double a = ff->flow_aperture(raw);
      const double* fixed = std::isnan(fpf_fixed[f]) ? nullptr : &fpf_fixed[f];
      const auto res = ff->undrained_fracture(f, fbalance[f], a, pf_tilde[f], fixed);
      pf_tilde[f] = res.pressure;
      fsp[fp[f]] = res.load;
      fdq[fp[f]] = res.d_load_d_aperture * ff->flow_aperture_slope(raw);
    }
  }

  /// The fracture water load of the mechanical stage from p~_f (simulation.cpp's).
  void set_fracture_load() {
    ff->fracture_saturation_pressure(pf_tilde, fsp);
    const auto& g = scene.physics.fracture_force == io::FractureForce::paper
                        ? ff->gamma_force()
                        : ff->crossing_load_bonds();
    gforce.assign(g.begin(), g.end());
  }

  /// The fracture part of simulation.cpp's begin_flow_step. The along-crack flow at t_n of
  /// the implicit predictor's balance reads p_f two Gamma hops out, so a ghost's is
  /// refreshed from its owner (as the bulk base). False on every rank when it failed on any.
  bool begin_fracture_step(double dt, double t1, std::string* why) {
    const Index nf = static_cast<Index>(pf.size());
    const auto& fp = ff->fracture_points();
    pf_tilde.resize(nf);
    for (Index f = 0; f < nf; ++f) {
      const double pred = split == io::SplitScheme::undrained && !fracture_undrained
                              ? physics::fracture_predictor(pf[f], pfdot[f], dt)
                              : pf[f];
      pf_tilde[f] = fracture_value(fp[f], t1, pred);
    }
    set_fracture_load();
    fracture_load_frozen = false;
    if (fracture_undrained) {
      fbalance.resize(nf);
      fpf_fixed.assign(nf, std::numeric_limits<double>::quiet_NaN());
      af_trial.resize(nf);
      finflow.resize(nf);
      std::string msg;
      try {
        ff->fracture_divergence(pf, finflow);
      } catch (const NumericalError& e) {
        msg = e.what();
      }
      msg = first_message(msg);  // collective: every rank reports the same
      if (!msg.empty()) {
        if (why) *why = "flow predictor at t = " + std::to_string(t1) + ": " + msg;
        return false;
      }
      refresh_f(finflow);
      fracture_sources(t1);
      for (Index f = 0; f < nf; ++f) {
        auto& b = fbalance[f];
        b.mass_n = ff->fracture_mass_density(f, pf[f], af[f]);
        b.dt = dt;
        b.bulk_pressure = p[fp[f]];
        b.inflow_n = finflow[f] - lm.points.volume[fp[f]] * fsource[f];
        if (fbc_of_point[fp[f]] >= 0) fpf_fixed[f] = pf_tilde[f];
      }
      ff->aperture_gradient(fagrad);
      std::fill(fdq.begin(), fdq.end(), 0.0);
    }
    fglobal_start = fglobal;
    return true;
  }

  /// simulation.cpp's prepare_fracture_stage: p_f,n (p_w,n for new unknowns, flagged
  /// created), a_f,n (the floored aperture of u_n for new ones), a_f,n+1 from the
  /// mechanical stage's x, the Dirichlet rows and the start [p~; p~_f]. The apertures are
  /// refreshed from the owners (an outer ghost's is truncated).
  void prepare_fracture_stage(double t1) {
    const Index n = nl, nf = ff->num_fracture_points();
    const Index nf0 = static_cast<Index>(pf.size());
    const auto& fp = ff->fracture_points();
    pf_n_step.resize(nf);
    af_n_step.resize(nf);
    af_new.resize(nf);
    af_raw.resize(nf);
    fcreated.assign(nf, 0);
    std::copy(pf.begin(), pf.end(), pf_n_step.begin());
    std::copy(af.begin(), af.end(), af_n_step.begin());
    if (nf > nf0) {
      ff->aperture(u, af_raw);
      for (Index f = nf0; f < nf; ++f) {
        pf_n_step[f] = p[fp[f]];
        af_n_step[f] = ff->flow_aperture(af_raw[f]);
        fcreated[f] = 1;
      }
    }
    refresh_f(af_n_step);
    ff->aperture(x, af_raw);
    for (Index f = 0; f < nf; ++f) af_new[f] = ff->flow_aperture(af_raw[f]);
    refresh_f(af_new);
    ff->set_aperture(af_new);
    fracture_sources(t1);
    flow_system->set_fracture_step(fstep_of());
    auto& cons = flow_system->constrained_mut();
    cons.assign(n + nf, 0);
    std::copy(flow_cons_bulk.begin(), flow_cons_bulk.end(), cons.begin());
    fx.resize(n + nf);
    fx_r.resize(n + nf);
    std::copy(p_new.begin(), p_new.end(), fx.begin());
    for (Index f = 0; f < nf; ++f) {
      const double start = f < static_cast<Index>(pf_tilde.size()) ? pf_tilde[f] : p_tilde[fp[f]];
      fx[n + f] = fracture_value(fp[f], t1, start);
      if (fbc_of_point[fp[f]] >= 0) cons[n + f] = 1;
    }
  }

  physics::FractureStep fstep_of() const {
    physics::FractureStep f;
    f.pressure_n = pf_n_step;
    f.aperture_n = af_n_step;
    f.created = fcreated;
    f.source = fsource;
    return f;
  }

  /// simulation.cpp's begin_flow_step: the undrained predictor's coefficients (71)-(73)
  /// and tr F(u_n). The base reads the divergence at p_n, which is right on the owned
  /// points only (a ghost's needs the gradients one layer further out): refreshed from the
  /// owners. False on every rank when a storage coefficient is not positive on any.
  bool begin_flow_step(double dt, double t1, std::string* why) {
    physics::UndrainedStep us;
    us.dt = dt;
    us.beta3 = scene.time.beta3;
    us.pressure_n = p;
    us.pressure_rate_n = pdot;
    us.volumetric_strain_n = eps_v;
    us.volumetric_rate_n = vdot;
    us.source_n = source_n;
    us.newmark_volume_rate = !vddot.empty();
    us.beta1 = scene.time.beta1;
    us.beta2 = scene.time.beta2;
    us.volumetric_acceleration_n = vddot;
    us.explicit_flow = split == io::SplitScheme::undrained;
    us.limit_explicit_flow = scene.physics.flow_predictor == io::FlowPredictor::limited;
    us.skeleton_compliance = inv_kp;
    {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const double v : p) lo = std::min(lo, v), hi = std::max(hi, v);
      for (const auto& pc : pressure_bc) {
        const double v = (*pc.value)(t1, pc.x, pc.y, pc.z);
        lo = std::min(lo, v), hi = std::max(hi, v);
      }
      lo = -max_all(-lo);
      hi = max_all(hi);
      us.pressure_bounds[0] = lo;
      us.pressure_bounds[1] = hi;
    }
    std::string msg;
    try {
      flow->undrained_coefficients(us, base, slope);
    } catch (const NumericalError& e) {
      msg = e.what();
    }
    msg = first_message(msg);  // collective: every rank reports the same
    if (!msg.empty()) {
      if (why) *why = "flow predictor at t = " + std::to_string(t1) + ": " + msg;
      return false;
    }
    halo_p->update(base);
    if (split == io::SplitScheme::drained) {
      base = p;
      std::fill(slope.begin(), slope.end(), 0.0);
    } else {
      system->bump_version();  // the coupling slope moves with the porosity
    }
    for (const auto& pc : pressure_bc) {
      base[pc.dof] = (*pc.value)(t1, pc.x, pc.y, pc.z);
      slope[pc.dof] = 0.0;
    }
    mech->deformation_gradient(u, fbuf);
    for (Index i = 0; i < nl; ++i) {
      double tr = 0.0;
      for (int c = 0; c < dim; ++c) tr += fbuf[(i * dim + c) * dim + c];
      trf_n[i] = tr;
    }
    if (ff) return begin_fracture_step(dt, t1, why);
    return true;
  }

  /// simulation.cpp's flow_stage on the converged displacement x (undrained / drained: no
  /// fixed-stress lag). advance() evaluated d eps_v and p~ (and p~_f) at x and refreshed
  /// them from the owners first (tr F of the outer ghost layer is truncated), so the flow
  /// Newton starts from consistent ghosts. With fracture flow the unknown is [p; p_f]
  /// (map_x) and the water balance adds the fracture water of the owned unknowns.
  bool flow_stage_coupled(double dt, double t1, std::string* why) {
    const double b3 = scene.time.beta3;
    for (Index i = 0; i < nl; ++i) deps_flow[i] = deps[i];
    physics::volume_rates(deps_flow, dt, scene.time.beta1, scene.time.beta2, b3, vdot, vddot,
                          vdot_new, vddot_new);
    evaluate_sources(t1, source);
    physics::FlowStep fs;
    fs.dt = dt;
    fs.pressure_n = p;
    fs.volumetric_strain_n = eps_v;
    fs.volumetric_rate = vdot_new;
    fs.source = source;
    flow_system->set_step(fs);
    p_new = p_tilde;
    for (const auto& pc : pressure_bc) p_new[pc.dof] = (*pc.value)(t1, pc.x, pc.y, pc.z);
    if (ff) prepare_fracture_stage(t1);
    DistributedNewton& nt = ff ? *x_newton : *flow_newton;
    auto no = nt.options();
    no.atol = 1e-14 * volume_total;
    no.roundoff_rtol = 1e-3;  // as simulation.cpp's flow stage
    // Water balance over the owned points (ghosts masked out: no pore space); the water at
    // the step's start caps the reference of rtol, as in simulation.cpp.
    std::vector<double> mask0(nl), mask1(nl);
    for (Index i = 0; i < nl; ++i) mask0[i] = lm.owned[i] ? eps_v[i] : ghost_mask[i];
    const double m0 = sum_all(flow->water_mass(p, mask0)) + (ff ? fracture_mass_n : 0.0);
    no.reference_max = std::max(std::abs(m0) / rho_w, no.atol);
    nt.set_options(no);
    const auto nr = nt.solve(*flow_system, ff ? std::span<double>(fx) : std::span<double>(p_new));
    flow_iterations = nr.iterations;
    flow_factorizations = nr.factorizations;
    flow_linear_iterations = nr.linear_iterations;
    const Index n_glob = model.points.size();
    if (!nr.converged) {
      if (why) {
        std::ostringstream os;
        os << "flow Newton at t = " << t1 << " (dt = " << dt << "): " << nr.failure;
        if (ff && nr.worst_dof >= n_glob)
          os << "; worst residual at the fracture pressure of point "
             << fglobal[nr.worst_dof - n_glob];
        else if (nr.worst_dof >= 0)
          os << "; worst residual at point " << nr.worst_dof;
        *why = os.str();
      }
      return false;
    }
    double m1_fracture = 0.0, supplied_fracture = 0.0;
    if (ff) {
      const Index nf = ff->num_fracture_points();
      const auto& fp = ff->fracture_points();
      std::copy_n(fx.begin(), nl, p_new.begin());
      pf_new.assign(fx.begin() + nl, fx.end());
      ff->residual(*flow, fx, fs, fstep_of(), fx_r);
      std::copy_n(fx_r.begin(), nl, flow_r.begin());
      const auto& cons = flow_system->constrained();
      for (Index f = 0; f < nf; ++f) {
        if (!lm.owned[fp[f]]) continue;
        if (cons[nl + f]) supplied_fracture += rho_w * fx_r[nl + f];
        supplied_fracture += dt * rho_w * lm.points.volume[fp[f]] * fsource[f];
      }
      m1_fracture = owned_fracture_mass(pf_new, af_new);
      fracture_mass_new = m1_fracture;
    } else {
      flow->residual(p_new, fs, flow_r);
    }
    for (Index i = 0; i < nl; ++i) mask1[i] = lm.owned[i] ? eps_v[i] + deps_flow[i] : ghost_mask[i];
    const double m1 = sum_all(flow->water_mass(p_new, mask1)) + m1_fracture;
    double supplied = supplied_fracture;
    const auto& cons = flow_system->constrained();
    for (Index i : lm.owned_points) {
      supplied += dt * rho_w * lm.points.volume[i] * source[i];
      if (cons[i]) supplied += rho_w * flow_r[i];
    }
    supplied = sum_all(supplied);
    mass_error = (m1 - m0 - supplied) / std::max(std::abs(m1), 1e-300);
    return water_balance_acceptable(scene, mass_error, t1, dt, why);
  }

  /// Mixture mass (2), (92) of the owned points from the state at t_n, as the serial
  /// Simulation::update_mass (ghost rows keep the dry mass: only owned rows are used).
  void update_mass() {
    if (!fluid || rigid) return;
    const Index nl = lm.points.size();
    std::vector<double>& sat = sat_mass;
    std::vector<double>& phi = phi_mass;
    sat.resize(nl);
    phi.resize(nl);
    flow->saturation(p, sat);
    flow->porosity(eps_v, phi);
    bool changed = false;
    for (Index i = 0; i < nl; ++i) {
      if (!lm.owned[i]) continue;
      const auto& ms = scene.materials[lm.points.region[i]];
      const double mi =
          (ms.solid_density * (1.0 - phi[i]) + rho_w * sat[i] * phi[i]) * lm.points.volume[i];
      for (int c = 0; c < dim; ++c) {
        changed = changed || mass[i * dim + c] != mi;
        mass[i * dim + c] = mi;
      }
    }
    if (changed && inertia) system->bump_version();
  }

  void commit_flow(double dt) {
    const double b3 = scene.time.beta3;
    if (ff) {
      const Index nf = static_cast<Index>(pf_new.size()), nf0 = static_cast<Index>(pf.size());
      std::vector<double> rate(nf, 0.0);
      for (Index f = 0; f < nf; ++f)
        rate[f] = physics::beta3_rate(pf_new[f] - pf_n_step[f], dt, b3, f < nf0 ? pfdot[f] : 0.0);
      pfdot.swap(rate);
      pf = pf_new;
      af = af_new;
      fracture_mass_n = fracture_mass_new;
      layout.fracture_pressure_unknowns = static_cast<Index>(fglobal.size());
    }
    for (Index i = 0; i < nl; ++i) {
      pdot[i] = physics::beta3_rate(p_new[i] - p[i], dt, b3, pdot[i]);
      eps_v[i] += deps_flow[i];
    }
    p.swap(p_new);
    vdot.swap(vdot_new);
    vddot.swap(vddot_new);
    source_n = source;
  }

  void evaluate_sources(double time, std::vector<double>& out) const {
    std::fill(out.begin(), out.end(), 0.0);
    for (const auto& fc : flux_bc) out[fc.dof] += (*fc.value)(time, fc.x, fc.y, fc.z) / rho_w;
  }

  void evaluate_external(double time, std::vector<double>& f) const {
    std::fill(f.begin(), f.end(), 0.0);
    for (const auto& fc : forces)
      f[fc.dof] += (*fc.value)(time, fc.x, fc.y, fc.z) * lm.points.volume[fc.dof / dim];
    if (gravity[0] != 0 || gravity[1] != 0 || gravity[2] != 0)
      for (Index i = 0; i < nl; ++i)
        for (int c = 0; c < dim; ++c) f[i * dim + c] += mass[i * dim + c] * gravity[c];
  }

  /// sum_i V_i w_i over the owned points (Mechanics::stored_energy restricted), reduced.
  double stored_energy_of(std::span<const double> uu) const {
    std::vector<double> w(nl, 0.0);
    mech->energy_density(uu, w);
    double e = 0.0;
    for (Index l : lm.owned_points) e += lm.points.volume[l] * w[l];
    return sum_all(e);
  }

  double absolute_floor() const {
    if (scene.solver.atol > 0) return scene.solver.atol;
    double ref = 0.0;
    for (Index q : map_u->owned_local)
      ref = std::max({ref, std::abs(residual_n[q]), std::abs(f_ext_n[q])});
    ref = max_all(ref);
    const double k_scale = system->dirichlet_diagonal() * 1e-8 * model.points.spacing;
    return 1e-10 * std::max({ref, k_scale, force_peak});
  }

  /// Simulation::find_detached on the whole model: the broken bonds of the owned rows
  /// (global ids) gathered on every rank, the serial union-find on the global family (every
  /// rank holds it), the flags of the local points. Collective.
  std::vector<std::uint8_t> find_detached(Index* global_count = nullptr) {
    const auto& fam = lm.family;
    std::vector<long long> mine;
    for (Index i : lm.owned_points)
      for (Index b = fam.begin(i); b < fam.end(i); ++b)
        if (broken[b]) mine.push_back(static_cast<long long>(lm.global_bond[b]));
    const auto all = allgather_ids(mine, bond_bytes);
    std::vector<std::uint8_t> gbroken(model.family.num_bonds(), 0);
    for (long long gb : all) gbroken[static_cast<Index>(gb)] = 1;
    const auto g = discretization::detached_points(model.family, gbroken, anchored_global);
    if (global_count) *global_count = static_cast<Index>(std::count(g.begin(), g.end(), 1));
    std::vector<std::uint8_t> out(nl, 0);
    for (Index i = 0; i < nl; ++i) out[i] = g[lm.global_point[i]];
    return out;
  }

  /// Simulation::update_fragments: fragments carry no water force and, quasi-static, the
  /// owned points of fragments and points with every bond broken are held; their owners'
  /// flags reach the ghosts by a halo refresh. Collective.
  void update_fragments() {
    detached = find_detached(&detached_count);
    mech->set_detached_points(detached);
    if (inertia) return;
    const auto& fam = lm.family;
    auto& cons = system->constrained_mut();
    Index count = 0;
    for (Index i : lm.owned_points) {
      bool held = true;
      for (int c = 0; c < dim; ++c) held = held && cons[i * dim + c];
      if (held) continue;
      bool intact = false;
      for (Index b = fam.begin(i); b < fam.end(i) && !intact; ++b) intact = !broken[b];
      if (intact && !detached[i]) continue;
      for (int c = 0; c < dim; ++c) cons[i * dim + c] = 1;
      ++count;
    }
    halo_u->update_flags(cons);
    if (sum_all(count) > 0) system->bump_version();
  }

  /// Bond breakage (serial break_bonds): trial energies on every unbroken bond of an owned
  /// point; the break decision on the bonds whose smaller global end is owned (the side
  /// the serial loop evaluates). Newly broken bonds (global ids) are exchanged and applied
  /// on every rank that holds them. Returns the global count of new pairs.
  Index break_bonds() {
    mech->bond_pair_forces(x, pair_new);
    const auto& fam = lm.family;
    const auto& pts = lm.points;
    discretization::FamilyOptions fo;
    fo.horizon_ratio = model.horizon / pts.spacing;
    fo.periodic = model.periodic;
    fo.period = model.period;
    fo = discretization::resolved_options(model.points, fo);
    std::vector<long long> mine;
    for (Index i : lm.owned_points) {
      const Index gi = lm.global_point[i];
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (broken[b]) continue;
        const Index j = fam.neighbors[b];
        double w = bond_energy[b];
        double y_dot_f = 0.0;
        double xi[3] = {0, 0, 0};
        discretization::bond_vector(pts, fo, i, j, xi);
        for (int c = 0; c < dim; ++c) {
          const double deta = (x[j * dim + c] - x[i * dim + c]) - (u[j * dim + c] - u[i * dim + c]);
          w += 0.5 * (pair_force[b * dim + c] + pair_new[b * dim + c]) * deta;
          const double y = xi[c] + x[j * dim + c] - x[i * dim + c];
          y_dot_f += y * pair_new[b * dim + c];
        }
        w_trial[b] = w;
        if (lm.global_point[j] < gi) continue;  // decided by the smaller end's owner
        const double crit = 0.5 * (wcr[i] + wcr[j]);
        if (w >= crit && (!tensile_rule || y_dot_f > 0.0))
          mine.push_back(static_cast<long long>(lm.global_bond[b]));
      }
    }
    const auto all = allgather_ids(mine, bond_bytes);
    const auto total = static_cast<Index>(all.size());
    for (long long gb : all) {
      const auto it = local_bond_of_global.find(static_cast<Index>(gb));
      if (it == local_bond_of_global.end()) continue;
      const Index b = it->second, rb = fam.reverse[b];
      broken[b] = broken[rb] = 1;
      newly[b] = newly[rb] = 1;
    }
    return total;
  }

  /// Serial commit_bonds on the owned points: dissipation to each owned end, totals of
  /// the pairs whose smaller end is owned (reduced), energies made permanent.
  void commit_bonds() {
    const auto& fam = lm.family;
    double d_local = 0.0;
    Index c_local = 0;
    for (Index i : lm.owned_points) {
      const Index gi = lm.global_point[i];
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        const Index j = fam.neighbors[b];
        if (newly[b]) {
          dissipated[i] += 0.5 * w_trial[b] * lm.points.volume[j];
          if (lm.global_point[j] > gi) {
            d_local += w_trial[b] * lm.points.volume[i] * lm.points.volume[j];
            ++c_local;
          }
        }
        if (!broken[b])
          bond_energy[b] = w_trial[b];
        else
          bond_energy[b] = std::max(bond_energy[b], w_trial[b]);
      }
    }
    std::fill(newly.begin(), newly.end(), 0);
    d_total += sum_all(d_local);
    broken_count += sum_all(c_local);
    pair_force.swap(pair_new);
  }

  bool advance_rigid(double dt, std::string* why) {
    const auto t0 = Clock::now();
    const double t1 = t + dt;
    const double b3 = scene.time.beta3;
    std::vector<double> p_tilde = p;
    for (const auto& pc : pressure_bc) p_tilde[pc.dof] = (*pc.value)(t1, pc.x, pc.y, pc.z);
    for (Index i = 0; i < nl; ++i) vdot_new[i] = physics::beta3_rate(0.0, dt, b3, vdot[i]);
    evaluate_sources(t1, source);
    physics::FlowStep fs;
    fs.dt = dt;
    fs.pressure_n = p;
    fs.volumetric_strain_n = eps_v;
    fs.volumetric_rate = vdot_new;
    fs.source = source;
    flow_system->set_step(fs);
    p_new = p_tilde;
    std::vector<double> mask(nl);
    for (Index i = 0; i < nl; ++i) mask[i] = lm.owned[i] ? eps_v[i] : ghost_mask[i];
    const double m0 = sum_all(flow->water_mass(p, mask));
    auto no = flow_newton->options();
    no.atol = 1e-14 * volume_total;
    no.roundoff_rtol = 1e-3;  // as simulation.cpp's flow stage
    no.reference_max = std::max(std::abs(m0) / rho_w, no.atol);
    flow_newton->set_options(no);
    const auto nr = flow_newton->solve(*flow_system, p_new);
    flow_iterations = nr.iterations;
    if (!nr.converged) {
      if (why) {
        std::ostringstream os;
        os << "flow Newton at t = " << t1 << " (dt = " << dt << "): " << nr.failure;
        if (nr.worst_dof >= 0) os << "; worst residual at point " << nr.worst_dof;
        *why = os.str();
      }
      return false;
    }
    flow->residual(p_new, fs, flow_r);
    const double m1 = sum_all(flow->water_mass(p_new, mask));
    double supplied = 0.0;
    const auto& cons = flow_system->constrained();
    for (Index i : lm.owned_points) {
      supplied += dt * rho_w * lm.points.volume[i] * source[i];
      if (cons[i]) supplied += rho_w * flow_r[i];
    }
    supplied = sum_all(supplied);
    mass_error = (m1 - m0 - supplied) / std::max(std::abs(m1), 1e-300);
    for (Index i = 0; i < nl; ++i) pdot[i] = physics::beta3_rate(p_new[i] - p[i], dt, b3, pdot[i]);
    p.swap(p_new);
    vdot.swap(vdot_new);
    source_n = source;
    t = t1;
    simulation::StepReport rep;
    rep.newton_iterations_flow = flow_iterations;
    rep.factorizations = nr.factorizations;
    rep.linear_iterations = nr.linear_iterations;
    rep.time = t;
    rep.dt = dt;
    rep.wall_seconds = seconds_since(t0);
    last = rep;
    return true;
  }

  bool advance(double dt, std::string* why) {
    if (rigid) return advance_rigid(dt, why);
    const auto t0 = Clock::now();
    const double t1 = t + dt;
    simulation::StepReport rep;
    x = u;
    for (const auto& dc : dirichlet) x[dc.dof] = (*dc.value)(t1, dc.x, dc.y, dc.z);
    evaluate_external(t1, f_ext);
    system->set_step(dt, scene.time.beta1, &u, &v, &a, &f_ext);
    auto no = newton->options();
    no.atol = absolute_floor();
    newton->set_options(no);
    if (fluid && !begin_flow_step(dt, t1, why)) return false;
    std::vector<std::uint8_t> broken_start;
    const bool staggered = scene.time.staggered && fracture;
    if (fracture) broken_start = broken;
    Index new_total = 0;  // global: every rank takes the same branch (refactorizations
                          // are collective)
    auto revert_bonds = [&] {
      if (fracture && new_total > 0) {
        broken = broken_start;
        std::fill(newly.begin(), newly.end(), 0);
        mech->update_bonds(broken);
        mech->set_detached_points(detached);
        system->bump_version();
        if (fluid) flow->update_bonds(broken);
        if (ff) {
          // The fracture set is irreversible inside FractureFlow: put back the step's.
          ff->update_bonds(broken);
          const bool changed = fglobal.size() != fglobal_start.size();
          for (std::size_t k = fglobal_start.size(); k < fglobal.size(); ++k)
            fglobal_flag[fglobal[k]] = 0;
          fglobal = fglobal_start;
          apply_fracture_set(changed);
        }
      }
    };
    const std::vector<double> x_start = fracture_undrained ? x : std::vector<double>{};
    if (u_pred.size() == 0) u_pred.push(t, u);
    guess_u.resize(u.size());
    const bool predicted = u_pred.predict(t1, guess_u);  // as the serial runner
    if (inertia && dt != u_secant_dt) u_secant.clear();
    u_secant_dt = dt;
    for (int pass = 0;; ++pass) {
      auto nr = newton->solve(
          *system, x,
          pass == 0 && predicted ? std::span<const double>(guess_u) : std::span<const double>(),
          pass == 0 ? &u_secant : nullptr);
      rep.newton_iterations += nr.iterations;
      rep.factorizations += nr.factorizations;
      rep.linear_iterations += nr.linear_iterations;
      rep.residual = nr.final_residual;
      if (!nr.converged && pass == 0 && fracture_undrained && !fracture_load_frozen &&
          !fglobal.empty()) {
        // As simulation.cpp: past a capillary peak suction the implicit fracture load
        // stagnates the quasi-static Newton; re-solve once with the explicit load (74).
        // Collective: convergence and the global fracture set are the same on every rank.
        const Index nf = static_cast<Index>(pf.size());
        const auto& fp = ff->fracture_points();
        for (Index f = 0; f < nf; ++f)
          pf_tilde[f] = fracture_value(fp[f], t1, physics::fracture_predictor(pf[f], pfdot[f], dt));
        set_fracture_load();
        std::fill(fdq.begin(), fdq.end(), 0.0);
        fracture_load_frozen = true;
        rep.explicit_fracture_load = true;
        system->bump_version();
        x = x_start;
        --pass;
        continue;
      }
      if (!nr.converged) {
        if (why) {
          std::ostringstream os;
          os << "mechanical Newton at t = " << t1 << " (dt = " << dt << "): " << nr.failure;
          if (nr.worst_dof >= 0) {
            const Index pnt = nr.worst_dof / dim;
            os << "; worst residual at point " << pnt << " (x = " << model.points.coords(pnt)[0]
               << ", y = " << model.points.coords(pnt)[1];
            if (dim == 3) os << ", z = " << model.points.coords(pnt)[2];
            os << "), component " << nr.worst_dof % dim;
          }
          os << "; residual history:";
          for (double rr : nr.residuals) os << " " << rr;
          *why = os.str();
        }
        revert_bonds();
        return false;
      }
      if (!fracture) break;
      const Index n_new = break_bonds();
      new_total += n_new;
      if (n_new == 0 || !staggered || pass + 1 >= scene.time.max_staggered) break;
      rep.staggered_solves++;
      mech->update_bonds(broken);
      mech->set_detached_points(find_detached());  // as simulation.cpp
      system->bump_version();
    }
    if (fluid) {
      // Flow stage on the updated configuration and bonds (Algorithm 1, lines 18-31): d eps_v
      // and p~ (p~_f) at the converged displacement, refreshed from the owners; later
      // residuals (reactions) keep the fracture load of the converged mechanical stage.
      water_fn(x);
      fracture_load_frozen = true;
      halo_p->update(deps);
      halo_p->update(p_tilde);
      if (ff) refresh_f(pf_tilde);
      if (new_total > 0) {
        flow->update_bonds(broken);
        // New fracture points get unknowns; flow_stage starts them at p_f = p_w,n.
        if (ff) grow_fracture_set();
      }
      if (!flow_stage_coupled(dt, t1, why)) {
        revert_bonds();
        return false;
      }
      rep.newton_iterations_flow = flow_iterations;
      rep.factorizations += flow_factorizations;
      rep.linear_iterations += flow_linear_iterations;
    }
    if (fracture) commit_bonds();
    system->residual(x, r);
    double dw = 0.0;
    const auto& cons = system->constrained();
    for (Index i : map_u->owned_local) {
      const double du = x[i] - u[i];
      if (cons[i])
        dw += 0.5 * (residual_n[i] + r[i]) * du;
      else
        dw += 0.5 * (f_ext_n[i] + f_ext[i]) * du;
    }
    w_ext += sum_all(dw);
    if (inertia) {
      const double b1 = scene.time.beta1, b2 = scene.time.beta2;
      double ek = 0.0;
      for (Index i = 0; i < nld; ++i) {
        const double du = x[i] - u[i];
        const double a1 = system->acceleration(x, i);
        const double v1 = 2.0 * b2 / (b1 * dt) * du - (2.0 * b2 / b1 - 1.0) * v[i] -
                          dt * (b2 / b1 - 1.0) * a[i];  // (64)
        a[i] = a1;
        v[i] = v1;
        if (map_u->owned[i]) ek += 0.5 * mass[i] * v1 * v1;
      }
      e_kin = sum_all(ek);
    } else {
      for (Index i = 0; i < nld; ++i) v[i] = (x[i] - u[i]) / dt;
    }
    u.swap(x);
    u_pred.push(t1, u);
    residual_n = r;
    if (fluid) {
      commit_flow(dt);
      update_mass();
    }
    double peak = 0.0;
    for (Index i : map_u->owned_local) peak = std::max({peak, std::abs(r[i]), std::abs(f_ext[i])});
    force_peak = std::max(force_peak, max_all(peak));
    f_ext_n = f_ext;
    t = t1;
    if (fracture && new_total > 0) {
      u_secant.clear();  // a new operator (as the serial runner)
      mech->update_bonds(broken);
      system->bump_version();
      update_fragments();
    }
    e_stored = stored_energy_of(u);
    rep.detached_points = detached_count;
    rep.new_broken_bonds = new_total;
    rep.broken_bonds = broken_count;
    rep.time = t;
    rep.dt = dt;
    rep.wall_seconds = seconds_since(t0);
    last = rep;
    return true;
  }

  /// Owned values (block per point) gathered on every rank in the serial numbering.
  std::vector<double> gather(std::span<const double> local, int block) const {
    std::vector<double> mine;
    mine.reserve(lm.owned_points.size() * block);
    for (Index l : lm.owned_points)
      for (int c = 0; c < block; ++c) mine.push_back(local[l * block + c]);
    std::vector<int> counts(size), displs(size, 0);
    for (int q = 0; q < size; ++q)
      counts[q] = static_cast<int>((numbering.first[q + 1] - numbering.first[q]) * block);
    for (int q = 1; q < size; ++q) displs[q] = displs[q - 1] + counts[q - 1];
    std::vector<double> petsc_order(model.points.size() * block);
    MPI_Allgatherv(mine.data(), static_cast<int>(mine.size()), MPI_DOUBLE, petsc_order.data(),
                   counts.data(), displs.data(), MPI_DOUBLE, PETSC_COMM_WORLD);
    std::vector<double> out(petsc_order.size());
    for (Index pp = 0; pp < model.points.size(); ++pp)
      for (int c = 0; c < block; ++c)
        out[numbering.global_of_petsc[pp] * block + c] = petsc_order[pp * block + c];
    return out;
  }

  /// Per-bond flags of the owned rows (complete rows) gathered into the global family.
  std::vector<std::uint8_t> gather_bonds(std::span<const std::uint8_t> local) const {
    const auto& gf = model.family;
    std::vector<std::uint8_t> mine;
    for (Index l : lm.owned_points)
      for (Index b = lm.family.begin(l); b < lm.family.end(l); ++b) mine.push_back(local[b]);
    std::vector<int> counts(size, 0), displs(size, 0);
    for (int q = 0; q < size; ++q)
      for (Index pp = numbering.first[q]; pp < numbering.first[q + 1]; ++pp) {
        const Index g = numbering.global_of_petsc[pp];
        counts[q] += static_cast<int>(gf.end(g) - gf.begin(g));
      }
    for (int q = 1; q < size; ++q) displs[q] = displs[q - 1] + counts[q - 1];
    std::vector<std::uint8_t> petsc_order(gf.num_bonds());
    MPI_Allgatherv(mine.data(), static_cast<int>(mine.size()), MPI_UINT8_T, petsc_order.data(),
                   counts.data(), displs.data(), MPI_UINT8_T, PETSC_COMM_WORLD);
    std::vector<std::uint8_t> out(gf.num_bonds());
    Index k = 0;
    for (Index pp = 0; pp < model.points.size(); ++pp) {
      const Index g = numbering.global_of_petsc[pp];
      for (Index b = gf.begin(g); b < gf.end(g); ++b) out[b] = petsc_order[k++];
    }
    return out;
  }

  /// Per-bond values (block per bond) of the owned rows gathered into the global family
  /// order, on every rank (collective).
  template <class T>
  std::vector<T> gather_bond_values(std::span<const T> local, int block, MPI_Datatype type) const {
    const auto& gf = model.family;
    std::vector<T> mine;
    for (Index l : lm.owned_points)
      for (Index b = lm.family.begin(l); b < lm.family.end(l); ++b)
        for (int c = 0; c < block; ++c) mine.push_back(local[b * block + c]);
    std::vector<int> counts(size, 0), displs(size, 0);
    for (int q = 0; q < size; ++q)
      for (Index pp = numbering.first[q]; pp < numbering.first[q + 1]; ++pp) {
        const Index g = numbering.global_of_petsc[pp];
        counts[q] += static_cast<int>((gf.end(g) - gf.begin(g)) * block);
      }
    for (int q = 1; q < size; ++q) displs[q] = displs[q - 1] + counts[q - 1];
    std::vector<T> petsc_order(gf.num_bonds() * block);
    MPI_Allgatherv(mine.data(), static_cast<int>(mine.size()), type, petsc_order.data(),
                   counts.data(), displs.data(), type, PETSC_COMM_WORLD);
    std::vector<T> out(petsc_order.size());
    Index k = 0;
    for (Index pp = 0; pp < model.points.size(); ++pp) {
      const Index g = numbering.global_of_petsc[pp];
      for (Index b = gf.begin(g); b < gf.end(g); ++b)
        for (int c = 0; c < block; ++c) out[b * block + c] = petsc_order[k++];
    }
    return out;
  }

  /// A per-fracture-unknown array (local unknowns) gathered in the global fracture order
  /// (fglobal), on every rank, from the owners (collective).
  std::vector<double> gather_fracture(std::span<const double> local) const {
    const auto& fp = ff->fracture_points();
    std::vector<double> mine;
    for (std::size_t f = 0; f < funknown_global.size(); ++f)
      if (lm.owned[fp[f]]) {
        mine.push_back(static_cast<double>(funknown_global[f]));
        mine.push_back(local[f]);
      }
    int count = static_cast<int>(mine.size());
    std::vector<int> counts(size), displs(size, 0);
    MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, PETSC_COMM_WORLD);
    for (int q = 1; q < size; ++q) displs[q] = displs[q - 1] + counts[q - 1];
    std::vector<double> all(displs[size - 1] + counts[size - 1]);
    MPI_Allgatherv(mine.data(), count, MPI_DOUBLE, all.data(), counts.data(), displs.data(),
                   MPI_DOUBLE, PETSC_COMM_WORLD);
    std::vector<double> out(fglobal.size(), 0.0);
    for (std::size_t k = 0; k + 1 < all.size(); k += 2)
      out[static_cast<std::size_t>(all[k])] = all[k + 1];
    return out;
  }

  /// The state at a step boundary in the serial checkpoint's schema (simulation.cpp's
  /// make_checkpoint; global serial order of points, bonds and fracture unknowns), on every
  /// rank (collective; rank 0 writes it). The Newton's kept matrices are not stored: a
  /// restarted distributed run refactorizes at its first step (and a serial restart of this
  /// checkpoint does too: get_newton finds no newton_* keys). volume_lag is zero (no
  /// fixed-stress split here).
  io::CheckpointData make_checkpoint(const std::string& note) const {
    io::CheckpointData c;
    c.note = note;
    c.reals["u"] = gather(u, dim);
    {  // the predictor's history (simulation.cpp's put_predictor)
      std::vector<double> times;
      for (int k = 0; k < u_pred.size(); ++k) {
        times.push_back(u_pred.time(k));
        c.reals["predictor_u_" + std::to_string(k)] = gather(u_pred.state(k), dim);
      }
      c.reals["predictor_u_times"] = times;
      c.reals["secant_u_dt"] = {u_secant_dt};
      for (int k = 0; k < u_secant.size(); ++k) {
        c.reals["secant_u_s_" + std::to_string(k)] = gather(u_secant.s(k), dim);
        c.reals["secant_u_y_" + std::to_string(k)] = gather(u_secant.y(k), dim);
      }
    }
    c.reals["v"] = gather(v, dim);
    c.reals["a"] = gather(a, dim);
    c.reals["dissipated"] = gather(dissipated, 1);
    c.reals["f_ext_n"] = gather(f_ext_n, dim);
    c.reals["residual_n"] = gather(residual_n, dim);
    c.flags["broken"] = gather_bond_values<std::uint8_t>(broken, 1, MPI_UINT8_T);
    if (fluid) {
      c.reals["p"] = gather(p, 1);
      c.reals["pdot"] = gather(pdot, 1);
      c.reals["eps_v"] = gather(eps_v, 1);
      c.reals["vdot"] = gather(vdot, 1);
      if (!vddot.empty()) c.reals["vddot"] = gather(vddot, 1);
      c.reals["source_n"] = gather(source_n, 1);
      c.reals["volume_lag"] = std::vector<double>(model.points.size(), 0.0);
    }
    if (ff) {
      c.reals["fracture_points"] = std::vector<double>(fglobal.begin(), fglobal.end());
      c.reals["p_f"] = gather_fracture(pf);
      c.reals["pdot_f"] = gather_fracture(pfdot);
      c.reals["aperture_f"] = gather_fracture(af);
    }
    if (fracture && !rigid) {
      c.reals["bond_energy"] = gather_bond_values<double>(bond_energy, 1, MPI_DOUBLE);
      c.reals["pair_force"] = gather_bond_values<double>(pair_force, dim, MPI_DOUBLE);
    }
    c.scalars["time"] = t;
    c.scalars["step"] = static_cast<double>(step);
    c.scalars["external_work"] = w_ext;
    c.scalars["force_peak"] = force_peak;
    c.scalars["stored_energy"] = e_stored;
    c.scalars["kinetic_energy"] = e_kin;
    c.scalars["dissipated_total"] = d_total;
    c.scalars["broken_count"] = static_cast<double>(broken_count);
    c.scalars["dt_current"] = dt_current;
    c.scalars["level"] = level;
    c.scalars["successes_at_level"] = successes_at_level;
    // The serial schema's adaptive-step controller: distributed runs take fixed steps.
    c.scalars["adaptive_k"] = 1.0;
    return c;
  }

  /// Restores a checkpoint in the serial schema (written by a serial or a distributed run
  /// of this scene and model) on every rank: the global arrays are scattered to the owned
  /// and ghost points (ghosts get their owners' values, as after a refresh), the fracture
  /// set is rebuilt in its global order. Every rank passes the same `c` (collective);
  /// errors are detected identically on every rank (global sizes). The Newton states are
  /// invalidated (newton_* keys of a serial checkpoint are ignored).
  void restore(const io::CheckpointData& c, const std::string& file) {
    const Index n_glob = model.points.size();
    const Index n_bonds = model.family.num_bonds();
    auto find = [&](const char* name, std::size_t expected) -> const std::vector<double>& {
      auto it = c.reals.find(name);
      if (it == c.reals.end() || it->second.size() != expected)
        throw InputError(file, std::string("/checkpoint/") + name +
                                   ": missing or of the wrong length for this scene");
      return it->second;
    };
    auto points = [&](const char* name, std::vector<double>& dst, int block) {
      const auto& g = find(name, static_cast<std::size_t>(n_glob * block));
      dst.resize(nl * block);
      for (Index l = 0; l < nl; ++l)
        for (int k = 0; k < block; ++k) dst[l * block + k] = g[lm.global_point[l] * block + k];
    };
    auto bonds = [&](const char* name, std::vector<double>& dst, int block) {
      const auto& g = find(name, static_cast<std::size_t>(n_bonds * block));
      dst.resize(nb * block);
      for (Index b = 0; b < nb; ++b)
        for (int k = 0; k < block; ++k) dst[b * block + k] = g[lm.global_bond[b] * block + k];
    };
    auto scalar = [&](const char* name) {
      auto it = c.scalars.find(name);
      if (it == c.scalars.end())
        throw InputError(file, std::string("/checkpoint: scalar '") + name + "' missing");
      return it->second;
    };
    points("u", u, dim);
    u_pred.reset();
    if (const auto pt = c.reals.find("predictor_u_times"); pt != c.reals.end()) {
      std::vector<double> state;
      for (std::size_t k = 0; k < pt->second.size(); ++k) {
        const std::string key = "predictor_u_" + std::to_string(k);
        if (!c.reals.count(key)) {
          u_pred.reset();
          break;
        }
        points(key.c_str(), state, dim);
        u_pred.push(pt->second[k], state);
      }
    }
    u_secant.clear();
    if (const auto d = c.reals.find("secant_u_dt"); d != c.reals.end() && d->second.size() == 1)
      u_secant_dt = d->second[0];
    for (int k = 0;; ++k) {
      const std::string ks = "secant_u_s_" + std::to_string(k);
      const std::string ky = "secant_u_y_" + std::to_string(k);
      if (!c.reals.count(ks) || !c.reals.count(ky)) break;
      std::vector<double> sk, yk;
      points(ks.c_str(), sk, dim);
      points(ky.c_str(), yk, dim);
      u_secant.push(sk, yk, std::vector<std::uint8_t>(sk.size(), 0));
    }
    points("v", v, dim);
    points("a", a, dim);
    points("dissipated", dissipated, 1);
    points("f_ext_n", f_ext_n, dim);
    points("residual_n", residual_n, dim);
    {
      auto it = c.flags.find("broken");
      if (it == c.flags.end() || it->second.size() != static_cast<std::size_t>(n_bonds))
        throw InputError(file, "/checkpoint/broken: missing or of the wrong length");
      for (Index b = 0; b < nb; ++b) broken[b] = it->second[lm.global_bond[b]];
    }
    if (fluid) {
      points("p", p, 1);
      points("pdot", pdot, 1);
      points("eps_v", eps_v, 1);
      points("vdot", vdot, 1);
      if (!vddot.empty()) points("vddot", vddot, 1);
      points("source_n", source_n, 1);
      const auto lag = c.reals.find("volume_lag");
      if (lag != c.reals.end())
        for (double l : lag->second)
          if (l != 0.0)
            throw InputError(file,
                             "/checkpoint/volume_lag: a fixed-stress run's checkpoint (that "
                             "split is not supported by the distributed path)");
      flow->update_bonds(broken);
    }
    if (fracture && !rigid) {
      bonds("bond_energy", bond_energy, 1);
      bonds("pair_force", pair_force, dim);
    }
    if (!rigid) mech->update_bonds(broken);
    if (ff) {
      auto it = c.reals.find("fracture_points");
      if (it == c.reals.end()) throw InputError(file, "/checkpoint/fracture_points: missing");
      const auto& fpl = it->second;
      std::fill(fglobal_flag.begin(), fglobal_flag.end(), 0);
      fglobal.assign(fpl.size(), 0);
      for (std::size_t k = 0; k < fpl.size(); ++k) {
        if (!(fpl[k] >= 0.0 && fpl[k] < static_cast<double>(n_glob)) ||
            fpl[k] != std::floor(fpl[k]) || fglobal_flag[static_cast<Index>(fpl[k])])
          throw InputError(file, "/checkpoint/fracture_points: not point indices of this model");
        fglobal[k] = static_cast<Index>(fpl[k]);
        fglobal_flag[fglobal[k]] = 1;
      }
      const auto& gpf = find("p_f", fpl.size());
      const auto& gpfdot = find("pdot_f", fpl.size());
      const auto& gaf = find("aperture_f", fpl.size());
      ff->update_bonds(broken);
      apply_fracture_set(true);  // collective: fresh dof maps and flow solver of this set
      const std::size_t nfl = funknown_global.size();
      pf.resize(nfl);
      pfdot.resize(nfl);
      af.resize(nfl);
      for (std::size_t f = 0; f < nfl; ++f) {
        pf[f] = gpf[funknown_global[f]];
        pfdot[f] = gpfdot[funknown_global[f]];
        af[f] = gaf[funknown_global[f]];
      }
      ff->set_aperture(af);
      fracture_mass_n = owned_fracture_mass(pf, af);
      layout.fracture_pressure_unknowns = static_cast<Index>(fglobal.size());
    }
    t = scalar("time");
    step = static_cast<Index>(scalar("step"));
    w_ext = scalar("external_work");
    force_peak = scalar("force_peak");
    e_stored = scalar("stored_energy");
    e_kin = scalar("kinetic_energy");
    d_total = scalar("dissipated_total");
    broken_count = static_cast<Index>(scalar("broken_count"));
    dt_current = scalar("dt_current");
    level = static_cast<int>(scalar("level"));
    successes_at_level = static_cast<int>(scalar("successes_at_level"));
    if (!rigid) update_fragments();
    update_mass();
    if (system) system->bump_version();
    if (newton) newton->invalidate();
    if (flow_newton) flow_newton->invalidate();
    if (x_newton) x_newton->invalidate();
  }

  std::vector<double> damage_local() const {
    std::vector<double> d(nl, 0.0);
    const auto& fam = lm.family;
    for (Index i : lm.owned_points) {
      double all = 0.0, intact = 0.0;
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        all += omega_v[b];
        if (!broken[b]) intact += omega_v[b];
      }
      d[i] = all > 0 ? 1.0 - intact / all : 0.0;
    }
    return d;
  }

  std::vector<double> reaction(const std::string& set) const {
    std::vector<double> out(dim, 0.0);
    for (Index g : model.sets.at(set)) {
      const Index l = lm.local_of_global[g];
      if (l < 0 || !lm.owned[l]) continue;
      for (int c = 0; c < dim; ++c) out[c] += residual_n[l * dim + c];
    }
    std::vector<double> sum(dim, 0.0);
    MPI_Allreduce(out.data(), sum.data(), dim, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
    return sum;
  }

  std::vector<double> mean_displacement(const std::string& set) const {
    std::vector<double> out(dim, 0.0);
    const auto& members = model.sets.at(set);
    for (Index g : members) {
      const Index l = lm.local_of_global[g];
      if (l < 0 || !lm.owned[l]) continue;
      for (int c = 0; c < dim; ++c) out[c] += u[l * dim + c];
    }
    std::vector<double> sum(dim, 0.0);
    MPI_Allreduce(out.data(), sum.data(), dim, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
    for (auto& s : sum) s /= static_cast<double>(members.size());
    return sum;
  }

  Index degenerate_count() const {
    if (rigid) return 0;
    Index c = 0;
    for (Index l : mech->degenerate_points().points) c += lm.owned[l] ? 1 : 0;
    return sum_all(c);
  }

  /// Per local point: p_f (NaN where not a fracture point) or a_f (0), from the state.
  std::vector<double> fracture_field_local(bool pressure) const {
    std::vector<double> out(nl, pressure ? std::numeric_limits<double>::quiet_NaN() : 0.0);
    const auto& fp = ff->fracture_points();
    const auto& v = pressure ? pf : af;
    for (std::size_t f = 0; f < v.size(); ++f) out[fp[f]] = v[f];
    return out;
  }

  std::vector<double> saturation_local() const {
    std::vector<double> out(nl);
    flow->saturation(p, out);
    return out;
  }
};

ParallelSimulation::ParallelSimulation(const io::Scene& scene, const io::Model& model, int threads)
    : impl_(std::make_unique<Impl>(scene, model, threads)) {}
ParallelSimulation::~ParallelSimulation() = default;

const simulation::Layout& ParallelSimulation::layout() const {
  return impl_->layout;
}
bool ParallelSimulation::advance(double dt, std::string* why) {
  return impl_->advance(dt, why);
}
double ParallelSimulation::time() const {
  return impl_->t;
}
std::vector<double> ParallelSimulation::displacement() const {
  return impl_->gather(impl_->u, impl_->dim);
}
std::vector<double> ParallelSimulation::velocity() const {
  return impl_->gather(impl_->v, impl_->dim);
}
std::vector<std::uint8_t> ParallelSimulation::broken() const {
  return impl_->gather_bonds(impl_->broken);
}
std::vector<double> ParallelSimulation::damage() const {
  return impl_->gather(impl_->damage_local(), 1);
}
std::vector<double> ParallelSimulation::dissipated_energy() const {
  return impl_->gather(impl_->dissipated, 1);
}
std::vector<double> ParallelSimulation::pressure() const {
  return impl_->fluid ? impl_->gather(impl_->p, 1) : std::vector<double>{};
}
std::vector<double> ParallelSimulation::effective_stress() const {
  const auto& s = *impl_;
  if (s.rigid) return {};
  // Owned points have complete families (two ghost layers): their F and stress are exact.
  std::vector<double> local(static_cast<std::size_t>(s.nl) * s.dim * s.dim);
  s.mech->stress(s.u, local);
  return s.gather(local, s.dim * s.dim);
}
std::vector<double> ParallelSimulation::saturation() const {
  return impl_->fluid ? impl_->gather(impl_->saturation_local(), 1) : std::vector<double>{};
}
std::vector<double> ParallelSimulation::fracture_pressure() const {
  return impl_->ff ? impl_->gather(impl_->fracture_field_local(true), 1) : std::vector<double>{};
}
std::vector<double> ParallelSimulation::aperture() const {
  return impl_->ff ? impl_->gather(impl_->fracture_field_local(false), 1) : std::vector<double>{};
}
Index ParallelSimulation::fracture_pressure_unknowns() const {
  return static_cast<Index>(impl_->fglobal.size());
}
std::vector<double> ParallelSimulation::reaction(const std::string& set) const {
  return impl_->reaction(set);
}
double ParallelSimulation::external_work() const {
  return impl_->w_ext;
}
double ParallelSimulation::stored_energy() const {
  return impl_->e_stored;
}
double ParallelSimulation::dissipated_energy_total() const {
  return impl_->d_total;
}
double ParallelSimulation::water_balance_error() const {
  return impl_->mass_error;
}
Index ParallelSimulation::broken_bond_count() const {
  return impl_->broken_count;
}
const simulation::StepReport& ParallelSimulation::last_step() const {
  return impl_->last;
}
CommStats ParallelSimulation::comm_stats() const {
  const auto& s = *impl_;
  CommStats c;
  c.rank = s.rank;
  c.size = s.size;
  c.owned_points = s.lm.num_owned();
  c.ghost_points = s.lm.num_ghosts();
  c.local_bonds = s.nb;
  const Halo& main = s.rigid && s.halo_p ? *s.halo_p : *s.halo_u;
  c.bytes_per_update = main.bytes_per_update();
  c.halo_updates = s.halo_u->updates() + (s.halo_p ? s.halo_p->updates() : 0);
  c.halo_bytes = s.halo_u->updates() * s.halo_u->bytes_per_update() +
                 (s.halo_p ? s.halo_p->updates() * s.halo_p->bytes_per_update() : 0.0);
  c.bond_exchange_bytes = s.bond_bytes;
  c.fracture_exchange_bytes = s.fracture_bytes;
  c.fracture_unknowns = s.ff ? s.ff->num_fracture_points() : 0;
  if (s.halo_f) {
    c.halo_updates += s.halo_f->updates();
    c.halo_bytes += s.halo_f->updates() * s.halo_f->bytes_per_update();
  }
  return c;
}

simulation::RunSummary ParallelSimulation::run(const simulation::RunOptions& options) {
  auto& s = *impl_;
  const auto& scene = s.scene;
  check_supported(scene, options.restart);
  const auto t_start = Clock::now();
  simulation::RunSummary summary;
  simulation::Observer none;
  simulation::Observer& obs = (options.observer && s.rank == 0) ? *options.observer : none;
  const bool root = s.rank == 0;

  // Rank 0 writes; a failure there is broadcast so every rank throws (no rank hangs).
  std::unique_ptr<io::ResultsWriter> writer;
  auto on_root = [&](const std::function<void()>& fn) {
    int ok = 1;
    std::string msg;
    if (root) {
      try {
        fn();
      } catch (const std::exception& e) {
        ok = 0;
        msg = e.what();
      }
    }
    MPI_Bcast(&ok, 1, MPI_INT, 0, PETSC_COMM_WORLD);
    if (!ok) {
      if (root) throw InputError(options.output_path, msg);
      throw Error("rank 0 failed to write " + options.output_path);
    }
  };

  io::History history;
  history.dim = s.dim;
  history.scalar_names = {"time",
                          "dt",
                          "step_wall_time",
                          "newton_iterations_mech",
                          "factorizations",
                          "linear_iterations",
                          "cutbacks",
                          "broken_bonds",
                          "dissipated_energy_total",
                          "external_work",
                          "stored_energy"};
  if (s.inertia) history.scalar_names.push_back("kinetic_energy");
  if (s.fluid) {
    history.scalar_names.push_back("newton_iterations_flow");
    history.scalar_names.push_back("water_mass_balance_error");
  }
  for (const auto& n : history.scalar_names) history.scalars[n] = {};
  std::vector<std::string> reaction_sets;
  for (const auto& bc : scene.boundary_conditions)
    if (std::any_of(bc.displacement.begin(), bc.displacement.end(),
                    [](const auto& e) { return e.has_value(); }) &&
        std::find(reaction_sets.begin(), reaction_sets.end(), bc.set) == reaction_sets.end())
      reaction_sets.push_back(bc.set);
  for (const auto& rs : reaction_sets) {
    history.reactions[rs] = {};
    for (int c = 0; c < s.dim; ++c) {
      const std::string name = "mean_displacement_" + rs + "_" + "xyz"[c];
      history.scalar_names.push_back(name);
      history.scalars[name] = {};
    }
  }
  auto wants = [&](io::FieldName f) {
    return std::find(scene.output.fields.begin(), scene.output.fields.end(), f) !=
           scene.output.fields.end();
  };
  auto write_output = [&](Index step_index) {
    if (options.output_path.empty()) return;
    // Gathers are collective: every rank takes part, rank 0 writes.
    io::StepData sd;
    sd.step = step_index;
    sd.time = s.t;
    if (wants(io::FieldName::displacement)) sd.fields["displacement"] = {displacement(), s.dim};
    if (wants(io::FieldName::velocity)) sd.fields["velocity"] = {velocity(), s.dim};
    if (wants(io::FieldName::damage)) sd.fields["damage"] = {damage(), 1};
    if (s.fluid && wants(io::FieldName::pressure)) sd.fields["pressure"] = {pressure(), 1};
    if (s.fluid && wants(io::FieldName::saturation)) sd.fields["saturation"] = {saturation(), 1};
    if (s.ff && wants(io::FieldName::fracture_pressure))
      sd.fields["fracture_pressure"] = {fracture_pressure(), 1};
    if (s.ff && wants(io::FieldName::aperture)) sd.fields["aperture"] = {aperture(), 1};
    if (wants(io::FieldName::dissipated_energy) && s.fracture)
      sd.fields["dissipated_energy"] = {dissipated_energy(), 1};
    if (!s.rigid && wants(io::FieldName::stress))
      sd.fields["stress"] = {effective_stress(), s.dim * s.dim};
    if (wants(io::FieldName::broken) || s.fracture) sd.broken = broken();
    on_root([&] { writer->write_step(sd); });
  };

  std::string stages;
  for (const auto& st : s.layout.stages) stages += (stages.empty() ? "" : ", ") + st;
  const Index ghosts = sum_all(s.lm.num_ghosts());
  obs.on_start("stages: " + stages +
               "; unknowns: " + std::to_string(s.layout.displacement_unknowns) + " displacement, " +
               std::to_string(s.layout.pressure_unknowns) + " pressure, " +
               std::to_string(s.layout.fracture_pressure_unknowns) +
               " fracture pressure; points: " + std::to_string(s.layout.points) +
               ", bonds: " + std::to_string(s.model.family.num_bonds()) +
               "; ghost points (all ranks): " + std::to_string(ghosts));
  auto warn_degenerate = [&](Index count) {
    obs.on_warning(std::to_string(count) +
                   " points have a degenerate shape tensor (too few unbroken or non-coplanar "
                   "bonds): bond-based springs replace their correspondence part");
  };
  Index degenerate_reported = s.degenerate_count();
  if (degenerate_reported > 0) warn_degenerate(degenerate_reported);
  Index detached_reported = s.detached_count;
  if (detached_reported > 0)
    obs.on_warning(simulation::fragment_warning(detached_reported, s.inertia));

  const double dt_nominal = scene.time.step;
  const double t_end = scene.time.end;
  const double steps_real = std::ceil(t_end / dt_nominal - 1e-9);
  if (!(steps_real <= 1e10))
    throw InputError({Diagnostic{scene.file, 0, 0, "time.step",
                                 "time.end / time.step asks for " + std::to_string(steps_real) +
                                     " steps (more than 1e10): check the units"}});
  const Index n_steps = static_cast<Index>(std::llround(steps_real));
  s.dt_current = dt_nominal;
  if (options.restart) {
    // simulation.cpp's restart: every rank reads the checkpoint (the same file, so a bad
    // one fails identically everywhere) and takes its part; rank 0 keeps the history and
    // continues the file.
    if (options.output_path.empty()) throw Error("restart needs the results file");
    io::CheckpointData c;
    io::History old;
    {
      io::ResultsReader previous(options.output_path);
      c = previous.checkpoint();
      if (root) old = previous.history();
    }
    s.restore(c, options.output_path);
    MPI_Barrier(PETSC_COMM_WORLD);  // every rank has closed the file before rank 0 copies it
    on_root([&] {
      for (const auto& name : history.scalar_names) {
        auto it = old.scalars.find(name);
        if (it == old.scalars.end())
          throw InputError(options.output_path,
                           "/history/" + name + ": missing; was the file written by this scene?");
        history.scalars[name] = it->second;
      }
      for (auto& [set, col] : history.reactions) {
        auto it = old.reactions.find(set);
        if (it == old.reactions.end())
          throw InputError(options.output_path, "/history/reaction/" + set + ": missing");
        col = it->second;
      }
      writer = io::ResultsWriter::resume(options.output_path, s.step);
    });
    obs.on_warning("restarting from the checkpoint at step " + std::to_string(s.step) +
                   " (t = " + std::to_string(s.t) + " s)");
  } else if (!options.output_path.empty()) {
    on_root([&] {
      writer = std::make_unique<io::ResultsWriter>(options.output_path, s.model,
                                                   io::resolved_scene_yaml(scene));
    });
    write_output(0);
  }
  double& dt = s.dt_current;
  int& level = s.level;
  int& successes_at_level = s.successes_at_level;
  // Checkpoints (simulation.cpp's triggers): the state is gathered on every rank in the
  // serial order, rank 0 writes it atomically (ResultsWriter::checkpoint). Collective.
  const bool writes = !options.output_path.empty();
  auto last_checkpoint = Clock::now();
  auto checkpoint = [&](const std::string& note) {
    if (!writes) return;
    const auto data = s.make_checkpoint(note);
    on_root([&] { writer->checkpoint(history, data); });
    last_checkpoint = Clock::now();
  };
  while (s.step < n_steps) {
    const double t_next_grid = std::min(t_end, static_cast<double>(s.step + 1) * dt_nominal);
    const double dt_try = std::min(dt, t_next_grid - s.t);
    std::string why;
    if (!s.advance(dt_try, &why)) {
      ++summary.cutbacks;
      ++level;
      if (level > scene.time.max_cutbacks) {
        std::ostringstream os;
        os << "step " << s.step + 1 << " failed after " << scene.time.max_cutbacks
           << " cut-backs (smallest dt = " << dt_try << "): " << why;
        const std::string report = os.str();
        --level;
        checkpoint("failure: " + report);
        throw NumericalError(report + "\nlast good state (t = " + std::to_string(s.t) +
                             " s) written to " +
                             (options.output_path.empty() ? "<none>" : options.output_path) +
                             " (/checkpoint; --restart continues from it)");
      }
      dt = dt_try * 0.5;
      successes_at_level = 0;
      obs.on_cutback(s.t, dt, why);
      continue;
    }
    simulation::StepReport rep = s.last;
    rep.cutbacks = level;
    rep.degenerate_points = s.degenerate_count();
    if (rep.degenerate_points > degenerate_reported) warn_degenerate(rep.degenerate_points);
    if (rep.explicit_fracture_load) {
      ++summary.explicit_fracture_steps;
      std::ostringstream os;
      os << "t = " << s.t << " s: the implicit fracture predictor's mechanical Newton stagnated"
         << " (a crack passing its capillary peak suction snaps open); the step was solved with"
         << " the fracture load of the explicit predictor (74)";
      obs.on_warning(os.str());
    }
    degenerate_reported = std::max(degenerate_reported, rep.degenerate_points);
    if (rep.detached_points > detached_reported)
      obs.on_warning(simulation::fragment_warning(rep.detached_points, s.inertia));
    detached_reported = std::max(detached_reported, rep.detached_points);
    const bool on_grid = std::abs(s.t - t_next_grid) <= 1e-9 * dt_nominal;
    if (on_grid) ++s.step;
    rep.step = s.step;
    s.last = rep;
    ++summary.steps;
    summary.newton_iterations += rep.newton_iterations;
    summary.factorizations += rep.factorizations;
    summary.linear_iterations += rep.linear_iterations;
    auto push = [&](const char* name, double value) { history.scalars[name].push_back(value); };
    push("time", s.t);
    push("dt", rep.dt);
    push("step_wall_time", max_all(rep.wall_seconds));
    push("newton_iterations_mech", rep.newton_iterations);
    push("factorizations", rep.factorizations);
    push("linear_iterations", rep.linear_iterations);
    push("cutbacks", level);
    push("broken_bonds", static_cast<double>(s.broken_count));
    push("dissipated_energy_total", s.d_total);
    push("external_work", s.w_ext);
    push("stored_energy", s.e_stored);
    if (s.inertia) push("kinetic_energy", s.e_kin);
    if (s.fluid) {
      push("newton_iterations_flow", rep.newton_iterations_flow);
      push("water_mass_balance_error", s.mass_error);
    }
    for (const auto& rs : reaction_sets) {
      const auto rv = s.reaction(rs);
      auto& col = history.reactions[rs];
      col.insert(col.end(), rv.begin(), rv.end());
      const auto md = s.mean_displacement(rs);
      for (int c = 0; c < s.dim; ++c)
        history.scalars["mean_displacement_" + rs + "_" + "xyz"[c]].push_back(md[c]);
    }
    obs.on_step(rep, t_end);
    if (on_grid && (s.step % scene.output.every == 0 || s.step == n_steps)) write_output(s.step);
    if (level > 0 && ++successes_at_level >= 2) {
      --level;
      dt = std::min(dt_nominal, dt * 2.0);
      successes_at_level = 0;
    }
    if (level == 0) dt = dt_nominal;
    // A stop request on any rank stops every rank at the same step.
    const double stop = options.stop && options.stop->load() ? 1.0 : 0.0;
    if (max_all(stop) > 0) {
      checkpoint("interrupted");
      throw simulation::Interrupted("interrupted at step " + std::to_string(s.step) +
                                    " (t = " + std::to_string(s.t) + " s); checkpoint written to " +
                                    options.output_path + "; continue with --restart " +
                                    options.output_path);
    }
    // The time trigger is rank 0's clock, broadcast: every rank checkpoints at the same step.
    int due = 0;
    if (s.step < n_steps && on_grid) {
      if (scene.output.checkpoint_every > 0 && s.step % scene.output.checkpoint_every == 0) due = 1;
      if (scene.output.checkpoint_minutes > 0) {
        int late = root && seconds_since(last_checkpoint) >= 60.0 * scene.output.checkpoint_minutes;
        MPI_Bcast(&late, 1, MPI_INT, 0, PETSC_COMM_WORLD);
        due = due || late;
      }
    }
    if (due) checkpoint("periodic");
  }
  // Collective (on_root broadcasts): `writer` exists on rank 0 only.
  if (writes) on_root([&] { writer->close(history); });
  summary.end_time = s.t;
  summary.broken_bonds = s.broken_count;
  summary.detached_points = s.detached_count;
  summary.wall_seconds = seconds_since(t_start);
  summary.external_work = s.w_ext;
  summary.stored_energy = s.e_stored;
  summary.kinetic_energy = s.e_kin;
  summary.dissipated_energy = s.d_total;
  return summary;
}

}  // namespace ppm::parallel
