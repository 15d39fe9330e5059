#include "simulation/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>

#include "core/error.hpp"
#include "core/timer.hpp"
#include "linalg/linear_solver.hpp"
#include "linalg/preconditioned_cg.hpp"
#include "physics/bond_stiffness.hpp"
#include "physics/flow.hpp"
#include "physics/fracture_flow.hpp"
#include "physics/mechanics.hpp"
#include "simulation/resources.hpp"
#include "simulation/scene_physics.hpp"
#include "solver/newton.hpp"
#include "solver/predictor.hpp"

namespace ppm::simulation {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct DofCondition {
  Index dof;
  const Expression* value;
  double x, y, z;
};

solver::FactorizationReuse reuse_of(io::FactorizationReuseChoice c) {
  switch (c) {
    case io::FactorizationReuseChoice::exact:
      return solver::FactorizationReuse::exact;
    case io::FactorizationReuseChoice::none:
      return solver::FactorizationReuse::none;
    case io::FactorizationReuseChoice::krylov:
      break;
  }
  return solver::FactorizationReuse::krylov;
}

}  // namespace

/// The mechanical stage as a NonlinearSystem: R(u) = f_int(u) + M a(u) - f_ext(t).
class MechanicalSystem final : public solver::NonlinearSystem {
 public:
  MechanicalSystem(physics::Mechanics& mech, std::span<const double> mass, bool inertia,
                   bool depends_on_x)
      : mech_(mech), mass_(mass), inertia_(inertia), depends_on_x_(depends_on_x) {
    constrained_.assign(mech.num_dofs(), 0);
  }
  Index size() const override { return mech_.num_dofs(); }
  void residual(std::span<const double> x, std::span<double> r) override {
    if (water_fn_) water_ = (*water_fn_)(x);
    mech_.internal_force(x, water_, r);
    const Index n = size();
    if (inertia_) {
      for (Index i = 0; i < n; ++i) r[i] += mass_[i] * acceleration(x, i);
    }
    for (Index i = 0; i < n; ++i) r[i] -= (*f_ext_)[i];
    if (hook_ && *hook_) (*hook_)(hook_step_, r);
  }
  void jacobian(std::span<const double> x, linalg::CsrMatrix& a) override {
    if (water_fn_) water_ = (*water_fn_)(x);
    mech_.tangent(x, water_, a);
    if (inertia_) {
      const double c = 2.0 / (beta1_ * dt_ * dt_);
      for (Index i = 0; i < a.rows; ++i) {
        const Index p = a.find(i, i);
        a.val[p] += c * mass_[i];
      }
    }
  }
  /// Built on first use: a matrix-free pcg_bond run never needs the 2 delta pattern.
  const linalg::CsrMatrix& pattern() const override {
    if (pattern_.rows == 0 && mech_.num_dofs() > 0) pattern_ = mech_.tangent_pattern();
    return pattern_;
  }
  std::uint64_t jacobian_version() const override { return version_; }
  bool jacobian_depends_on_x() const override { return depends_on_x_ || water_nonlinear_; }
  /// The water load as a function of the trial displacement (undrained predictor).
  void set_water(const std::function<physics::WaterLoad(std::span<const double>)>* fn,
                 bool nonlinear) {
    water_fn_ = fn;
    water_nonlinear_ = nonlinear;
  }
  std::span<const std::uint8_t> constrained() const override { return constrained_; }
  double dirichlet_diagonal() const override { return diag_; }

  /// Newmark acceleration (65) of dof i at trial displacement x.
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
  void set_version(std::uint64_t v) { version_ = v; }
  void set_hook(const std::function<void(Index, std::span<double>)>* hook, Index step) {
    hook_ = hook;
    hook_step_ = step;
  }
  std::vector<std::uint8_t>& constrained_mut() { return constrained_; }
  void set_diagonal(double d) { diag_ = d; }

 private:
  physics::Mechanics& mech_;
  std::span<const double> mass_;
  bool inertia_;
  bool depends_on_x_;
  physics::WaterLoad water_{};
  mutable linalg::CsrMatrix pattern_;
  std::vector<std::uint8_t> constrained_;
  std::uint64_t version_ = 1;
  double diag_ = 1.0;
  double dt_ = 0.0, beta1_ = 0.6;
  const std::vector<double>* u_n_ = nullptr;
  const std::vector<double>* v_n_ = nullptr;
  const std::vector<double>* a_n_ = nullptr;
  const std::vector<double>* f_ext_ = nullptr;
  const std::function<void(Index, std::span<double>)>* hook_ = nullptr;
  Index hook_step_ = 0;
  const std::function<physics::WaterLoad(std::span<const double>)>* water_fn_ = nullptr;
  bool water_nonlinear_ = false;  // unsaturated: S(p~) p~ is nonlinear in u
};

/// The flow stage (84)-(90) as a NonlinearSystem in the pressures: x = p (N), or with
/// fracture flow x = [p; p_f] (N + P_f, (87)), the size growing with the fracture set.
class FlowSystem final : public solver::NonlinearSystem {
 public:
  FlowSystem(physics::Flow& flow, bool depends_on_x) : flow_(flow), depends_on_x_(depends_on_x) {
    constrained_.assign(flow.num_dofs(), 0);
  }
  Index size() const override { return ff_ ? ff_->num_unknowns() : flow_.num_dofs(); }
  void residual(std::span<const double> p, std::span<double> r) override {
    if (ff_)
      ff_->residual(flow_, p, step_, fstep_, r);
    else
      flow_.residual(p, step_, r);
  }
  void jacobian(std::span<const double> p, linalg::CsrMatrix& a) override {
    if (sub_) {
      // The conductance preconditioner: the short-bond matrix at p (approximate).
      linearize(p);
      if (ff_) {
        flow_.conductance_matrix(*sub_, *sub_parent_, block_);
        ff_->couple(block_, a);
      } else {
        flow_.conductance_matrix(*sub_, *sub_parent_, a);
      }
    } else if (ff_) {
      ff_->tangent(flow_, p, step_, fstep_, a);
    } else {
      flow_.tangent(p, step_, a);
    }
  }
  const linalg::CsrMatrix& pattern() const override {
    if (sub_) return ff_ ? ff_->coupled_pattern(flow_, block_) : block_;
    if (ff_) return ff_->tangent_pattern(flow_);
    if (pattern_.rows == 0) pattern_ = flow_.tangent_pattern();  // 2 delta: built on first use
    return pattern_;
  }
  /// Factorize the short-bond conductance matrix on `sub` (bond k of it is bond parent[k]
  /// of the family; both must outlive the system) instead of the 2 delta tangent: an
  /// approximate Jacobian, so every solve is GMRES on the exact product.
  void set_conductance_preconditioner(const discretization::Family& sub,
                                      const std::vector<Index>& parent) {
    sub_ = &sub;
    sub_parent_ = &parent;
    block_ = flow_.conductance_pattern(sub);
  }
  bool jacobian_is_approximate() const override { return sub_ != nullptr; }
  /// GMRES on a kept factorization multiplies by the exact tangent without assembling it.
  bool has_jacobian_product() const override { return true; }
  void linearize(std::span<const double> p) override {
    if (ff_)
      ff_->linearize(flow_, p, step_, fstep_);
    else
      flow_.linearize(p, step_);
  }
  void jacobian_product(std::span<const double> v, std::span<double> out) override {
    if (ff_)
      ff_->tangent_product(flow_, v, out);
    else
      flow_.tangent_product(v, out);
  }
  std::uint64_t jacobian_version() const override { return version_; }
  /// With fracture flow the tangent moves with the apertures of every step: refactorize.
  bool jacobian_depends_on_x() const override { return depends_on_x_ || ff_ != nullptr; }
  void set_fracture(physics::FractureFlow* ff) { ff_ = ff; }
  void set_fracture_step(const physics::FractureStep& fs) { fstep_ = fs; }
  std::span<const std::uint8_t> constrained() const override { return constrained_; }
  double dirichlet_diagonal() const override { return diag_; }
  void set_step(const physics::FlowStep& step) {
    if (step.dt != step_.dt) ++version_;
    step_ = step;
  }
  void bump_version() { ++version_; }
  void set_version(std::uint64_t v) { version_ = v; }
  std::vector<std::uint8_t>& constrained_mut() { return constrained_; }
  void set_diagonal(double d) { diag_ = d; }

 private:
  physics::Flow& flow_;
  physics::FractureFlow* ff_ = nullptr;
  physics::FractureStep fstep_{};
  const discretization::Family* sub_ = nullptr;  // conductance preconditioner's bonds
  const std::vector<Index>* sub_parent_ = nullptr;
  linalg::CsrMatrix block_;  // its pattern / values (the bulk block with fracture flow)
  bool depends_on_x_;
  mutable linalg::CsrMatrix pattern_;
  std::vector<std::uint8_t> constrained_;
  physics::FlowStep step_{};
  std::uint64_t version_ = 1;
  double diag_ = 1.0;
};

struct Simulation::Impl {
  const io::Scene& scene;
  const io::Model& model;
  int dim;
  Index n_points, n_dofs, n_bonds;
  Layout layout;

  std::unique_ptr<physics::Mechanics> mech;
  std::unique_ptr<linalg::LinearSolver> linear;
  std::unique_ptr<MechanicalSystem> system;
  std::unique_ptr<solver::Newton> newton;
  // solver.newton.predictor: the accepted displacements, extrapolated to the next step's
  // time as the mechanical Newton's initial guess (solver/predictor.hpp); checkpointed.
  // (The flow stage starts from the undrained pressure p~: extrapolated pressures gain
  // no iteration there and leave the water balance at the tolerance instead of below it.)
  solver::Extrapolator u_pred;
  std::vector<double> guess_u;
  // The mechanical Newton's secant memory (solver/predictor.hpp): pairs of the first
  // solves of earlier steps, cleared when bonds break (and, with inertia, when dt changes:
  // the Jacobian holds the mass over dt^2); checkpointed.
  solver::SecantMemory u_secant;
  double u_secant_dt = 0.0;
  // Reused between the end of an accepted step and the start of the next (no state of
  // their own: a restored run recomputes them): fbuf = F(u) (begin_flow_step's tr F), and
  // the bulk water of the committed state [kg] (< 0: not known).
  bool fbuf_at_u = false;
  double bulk_mass_n = -1.0, bulk_mass_new = -1.0;
  bool inertia = false;
  bool fracture = false;
  bool rigid = false;  // flow only on a rigid skeleton: no displacement unknowns (design §7)
  // pcg_bond: the bond-based stiffness that preconditions CG (issue 8), on the bonds no
  // longer than solver.pcg_bond_radius lattice spacings (pre_family; its bond k is bond
  // pre_parent[k] of the family), with the micromodulus of that radius as horizon.
  std::vector<double> micro;
  linalg::CsrMatrix bond_k;
  discretization::Family pre_family;
  std::vector<Index> pre_parent;
  std::vector<std::uint8_t> pre_broken;
  void update_preconditioner() {
    if (micro.empty()) return;
    discretization::FamilyOptions fo;
    fo.horizon_ratio = model.horizon / model.points.spacing;
    fo.periodic = model.periodic;
    fo.period = model.period;
    for (std::size_t k = 0; k < pre_parent.size(); ++k) pre_broken[k] = broken[pre_parent[k]];
    physics::bond_stiffness(model.points, pre_family, fo, pre_broken, micro, bond_k, mech_threads);
    linalg::set_preconditioner_matrix(*linear, bond_k);
  }
  int mech_threads = 1;
  bool tensile_rule = true;

  // State at t_n.
  double t = 0.0;
  Index step = 0;
  std::vector<double> u, v, a;
  std::vector<std::uint8_t> broken;  // [nnz], pre-cut included
  std::vector<double> bond_energy;   // [nnz] accumulated w (36)
  std::vector<double> pair_force;    // [nnz*dim] effective pair force at t_n
  std::vector<double> dissipated;    // [N] J/m^3
  std::vector<double> wcr;           // [N] critical energy of each point's material
  std::vector<double> mass;          // [N*dim]
  std::vector<double> f_ext_n;       // [N*dim] external force at t_n
  std::vector<double> residual_n;    // [N*dim] residual (reactions) at t_n
  std::vector<double> omega_v;       // [nnz] omega * V_j (damage weights)
  double w_ext = 0.0;
  double force_peak = 0.0;  // largest |reaction| or |external force| of the run [N]
  double e_stored = 0.0;
  double e_trial = 0.0;  // stored energy at the x of the last break_bonds()
  double e_kin = 0.0;
  double d_total = 0.0;
  Index broken_count = 0;
  Index isolated = 0;  // points frozen: every bond broken, or on a detached fragment
  // Fragments (update_fragments): per point, a prescribed displacement component / cut
  // off from every such point by broken bonds.
  std::vector<std::uint8_t> anchored, detached;
  Index detached_count = 0;
  StepReport last;
  RunSummary::Phases phases;       // wall time per part of the steps (RunSummary::phases)
  using PhaseTimer = ScopedTimer;  // adds the seconds of its scope to a phase

  // Step scratch (sized once; assign() keeps the capacity).
  std::vector<double> x, f_ext, r, pair_new, w_trial;
  std::vector<double> x_start;             // x at the start of the step (explicit-load retry)
  std::vector<std::uint8_t> broken_start;  // bond state at the start of the step
  std::vector<std::uint8_t> newly;
  std::vector<DofCondition> dirichlet;
  std::vector<DofCondition> forces;  // force density * V per dof
  Vec3 gravity{0, 0, 0};
  std::function<void(Index, std::span<double>)> hook;

  // Fluid (design §6.3, §6.4): pressure per point, undrained split.
  bool fluid = false;
  std::unique_ptr<physics::Flow> flow;
  std::unique_ptr<FlowSystem> flow_system;
  // solver.flow_linear: conductance: the short bonds of the flow preconditioner.
  discretization::Family flow_sub;
  std::vector<Index> flow_sub_parent;
  std::unique_ptr<linalg::LinearSolver> flow_linear;
  std::unique_ptr<solver::Newton> flow_newton;
  std::vector<double> p, pdot, eps_v, vdot;  // state at t_n
  // physics.volume_rate: paper: the volumetric acceleration of the Newmark rule (65) at t_n
  // and its update (empty otherwise).
  std::vector<double> vddot, vddot_new;
  std::vector<double> trf_n;  // tr F(u_n) with the bonds of step n
  // Fixed-stress split: the flow stage's extra volume S_n^2 (p - p_ref)/K_p that the
  // displacement has not yet realized (eps_v = tr F(u) - 1 + lag); zero otherwise.
  io::SplitScheme split = io::SplitScheme::undrained;
  std::vector<double> lag, lag_new, inv_kp, comp, deps_flow, sat_n;
  std::vector<double> base, slope, p_tilde, sp, dsp, deps, fbuf, source, source_n, p_new, vdot_new,
      flow_r;
  std::vector<DofCondition> pressure_bc, flux_bc;
  std::function<physics::WaterLoad(std::span<const double>)> water_fn;
  double rho_w = 1000.0;
  double mass_error = 0.0;
  static constexpr double p_scale = 1.0;  // pressure floor of the coupling test [Pa]  // last
                                          // step's water balance error, relative to the water mass
  int flow_iterations = 0;
  int flow_factorizations = 0;     // of the last flow stage
  int flow_linear_iterations = 0;  // GMRES iterations of the last flow stage
  std::vector<physics::FlowMaterial> flow_mats;
  std::vector<std::uint8_t> flow_cons_bulk;  // Dirichlet pressure points [N]

  // Fracture flow (design §6.2, §6.3): one fracture pressure per fracture point, in the
  // order the points became fracture points (FractureFlow's numbering).
  std::unique_ptr<physics::FractureFlow> ff;
  std::vector<double> pf, pfdot, af;  // state at t_n [P_f]: p_f, pdot_f, flow aperture a_f,n
  double fracture_mass_n = 0.0;       // fracture water at t_n [kg]
  std::vector<Index> fpoints_start;   // fracture set at the start of the step (for revert)
  std::vector<double> pf_tilde;       // predictor (74) (fixed_stress: latest iterate)
  std::vector<double> fsp;            // [N] S_f p~_f at fracture points (mechanical stage)
  std::vector<std::uint8_t> gforce;   // [nnz] Gamma_force of the mechanical stage
  // Implicit fracture predictor (physics.fracture_predictor: implicit, undrained split):
  // per unknown the local water balance of the step, a Dirichlet value or NaN, the raw
  // trial aperture; per point d(S_f p~_f)/d a_f; per bond d a_f / d u.
  bool fracture_undrained = false;
  std::vector<physics::FractureFlow::FractureBalance> fbalance;
  bool fracture_load_frozen = false;  // after the mechanical stage: keep its converged load
  std::vector<double> fpf_fixed, af_trial, fdq, fagrad, finflow;
  std::vector<double> fx, fx_r, pf_new, pf_n_step, af_n_step, af_new, af_raw;
  std::vector<std::uint8_t> fcreated;
  std::vector<DofCondition> fracture_bc;   // dof = point index
  std::vector<Index> fbc_of_point;         // [N] index into fracture_bc or -1
  std::vector<double> sat_mass, phi_mass;  // scratch of update_mass()
  std::vector<DofCondition> fracture_inj;  // fracture_injection [kg/(m^3 s)], dof = point
  std::vector<Index> finj_of_point;        // [N] index into fracture_inj or -1
  std::vector<double> fsource;             // [P_f] s_f of the flow stage [1/s]
  double fracture_mass_new = 0.0;
  Index flow_pattern_version = -1;
  // Step controller (part of the checkpointed state).
  double dt_current = 0.0;
  int level = 0;
  int successes_at_level = 0;
  // Adaptive steps (time.adaptive, run()): base steps in the next step (checkpointed), and,
  // set by run() for each step, the longest step that may break bonds or exceed the
  // pressure tolerance without being rejected (advance()), and the tolerance [Pa].
  Index adapt_k = 1;
  double adapt_dt_limit = std::numeric_limits<double>::infinity();
  double pressure_tolerance = 0.0;
  // Why advance() rejected its last step under adapt_dt_limit, and the error ratio then.
  enum class Rejected { no, breakage, pressure_error };
  Rejected rejected = Rejected::no;
  double rejected_error_ratio = 0.0;
  // The last step rejected for its pressure error: its start time, length and error ratio
  // (accept_pressure_error's carried-over-transient rule; not checkpointed: a restart
  // happens between steps, where run() has cleared it).
  double error_retry_t = -1.0, error_retry_dt = 0.0, error_retry_ratio = 0.0;

  Impl(const io::Scene& s, const io::Model& m, int threads) : scene(s), model(m) {
    dim = s.dimension;
    n_points = m.points.size();
    n_dofs = n_points * dim;
    n_bonds = m.family.num_bonds();
    fluid = s.physics.fluid != io::FluidPhysics::none;
    rigid = s.physics.rigid_skeleton;
    if (rigid && s.physics.fracture_flow)
      throw InputError({Diagnostic{s.file, 0, 0, "physics.fracture_flow",
                                   "fracture flow needs a deforming skeleton (apertures come "
                                   "from displacements); not with rigid_skeleton"}});
    inertia = s.physics.inertia;
    gravity = s.physics.gravity;

    std::vector<physics::MechanicsMaterial> mats;
    bool nonlinear = false;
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
    mo.family.horizon_ratio = m.horizon / m.points.spacing;
    mo.family.periodic = m.periodic;
    mo.family.period = m.period;
    mo.threads = threads;
    mo.stabilization = s.physics.stabilization;
    mo.paper_water_force = s.physics.water_force == io::WaterForceRule::paper;
    mech_threads = threads;
    mech = std::make_unique<physics::Mechanics>(m.points, m.family, mats, m.points.region, mo);

    // State.
    u.assign(n_dofs, 0.0);
    v.assign(n_dofs, 0.0);
    a.assign(n_dofs, 0.0);
    broken.assign(m.family.precut.begin(), m.family.precut.end());
    mech->update_bonds(broken);
    dissipated.assign(n_points, 0.0);
    x.assign(n_dofs, 0.0);
    f_ext.assign(n_dofs, 0.0);
    f_ext_n.assign(n_dofs, 0.0);
    r.assign(n_dofs, 0.0);
    residual_n.assign(n_dofs, 0.0);

    // Fracture.
    wcr.assign(n_points, 0.0);
    for (const auto& ms : s.materials) fracture = fracture || ms.fracture.has_value();
    if (fracture) {
      for (Index i = 0; i < n_points; ++i) {
        const auto& ms = s.materials[m.points.region[i]];
        wcr[i] = ms.fracture ? critical_energy(ms, dim, m.horizon, m.points.spacing,
                                               s.geometry.horizon_ratio)
                             : std::numeric_limits<double>::infinity();
      }
      for (const auto& ms : s.materials)
        if (ms.fracture && ms.fracture->rule == io::BreakageRule::paper) tensile_rule = false;
      bond_energy.assign(n_bonds, 0.0);
      pair_force.assign(n_bonds * dim, 0.0);
      pair_new.assign(n_bonds * dim, 0.0);
      w_trial.assign(n_bonds, 0.0);
      newly.assign(n_bonds, 0);
      mech->bond_pair_forces(u, pair_force);
    }
    // Damage weights omega * V_j over all bonds (38).
    omega_v.assign(n_bonds, 0.0);
    const auto& fam = m.family;
    const double delta = m.horizon;
    for (Index i = 0; i < n_points; ++i) {
      const auto infl = std::visit([](const auto& mm) { return mm.influence; },
                                   s.materials[m.points.region[i]].model);
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        double xi[3] = {0, 0, 0};
        discretization::bond_vector(m.points, mo.family, i, fam.neighbors[b], xi);
        const double len = std::sqrt(xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2]);
        omega_v[b] = material::influence(infl, len, delta) * m.points.volume[fam.neighbors[b]];
      }
    }

    // Mass (92): rho_s (1 - phi) V dry; update_mass() adds the pore water with fluid.
    mass.assign(n_dofs, 0.0);
    for (Index i = 0; i < n_points; ++i) {
      const auto& ms = s.materials[m.points.region[i]];
      const double rho = ms.solid_density * (1.0 - ms.porosity);
      for (int c = 0; c < dim; ++c) mass[i * dim + c] = rho * m.points.volume[i];
    }

    // Boundary conditions.
    system = std::make_unique<MechanicalSystem>(*mech, mass, inertia, nonlinear);
    auto& cons = system->constrained_mut();
    anchored.assign(n_points, 0);
    detached.assign(n_points, 0);
    for (const auto& bc : s.boundary_conditions) {
      const auto& members = m.sets.at(bc.set);
      for (int c = 0; c < dim; ++c) {
        if (bc.displacement[c]) {
          for (Index p : members) {
            const double* xp = m.points.coords(p);
            dirichlet.push_back(
                {p * dim + c, &*bc.displacement[c], xp[0], xp[1], dim == 3 ? xp[2] : 0.0});
            cons[p * dim + c] = 1;
            anchored[p] = 1;
          }
        }
        if (bc.force_density[c]) {
          for (Index p : members) {
            const double* xp = m.points.coords(p);
            forces.push_back(
                {p * dim + c, &*bc.force_density[c], xp[0], xp[1], dim == 3 ? xp[2] : 0.0});
          }
        }
      }
    }
    // Diagonal for eliminated rows: the mean diagonal of the tangent at u = 0 (with a
    // matrix-free pcg_bond, which never assembles the tangent, of the bond stiffness below).
    // pcg_bond: chosen, or picked by auto for a dry scene whose direct factor would not fit
    // (simulation/resources.hpp).
    const bool pcg = !rigid && uses_pcg_bond(s, n_points);
    const bool operator_mechanics = pcg && s.solver.matrix_free;
    if (!rigid && !operator_mechanics) {
      linalg::CsrMatrix k = mech->tangent_pattern();
      mech->tangent(u, physics::WaterLoad{}, k);
      double s_diag = 0.0;
      for (Index i = 0; i < k.rows; ++i) s_diag += std::abs(k.val[k.find(i, i)]);
      system->set_diagonal(k.rows > 0 && s_diag > 0 ? s_diag / static_cast<double>(k.rows) : 1.0);
    }

    linalg::LinearSolverOptions lo;
    lo.rtol = s.solver.linear_rtol;
    lo.threads = threads;
    // auto: CHOLMOD reads one triangle, so it needs a symmetric tangent. With water the
    // mechanical tangent is non-symmetric when the water kernel (omega on every bond,
    // W = J F^-T) differs from the strain gradient (rho omega, intact bonds) that the
    // undrained slope multiplies, or from the skeleton's own kernel: an undrained split
    // with cut or breakable bonds, or finite-strain / ordinary points. Then UMFPACK (a
    // pre-cracked saturated plate is "not positive definite" under CHOLMOD).
    bool precut = false;
    for (const auto c : m.family.precut) precut = precut || c != 0;
    const bool coupled_nonsymmetric =
        fluid && !rigid && (s.physics.split == io::SplitScheme::undrained || nonlinear) &&
        (fracture || precut || nonlinear);
    switch (s.solver.linear) {
      case io::LinearSolverChoice::automatic:
        lo.kind = pcg                    ? linalg::LinearSolverKind::pcg_bond
                  : coupled_nonsymmetric ? linalg::LinearSolverKind::cholmod_symmetric
                                         : linalg::LinearSolverKind::cholmod;
        break;
      case io::LinearSolverChoice::cholmod_symmetric:
        lo.kind = linalg::LinearSolverKind::cholmod_symmetric;
        break;
      case io::LinearSolverChoice::cholmod:
        lo.kind = linalg::LinearSolverKind::cholmod;
        break;
      case io::LinearSolverChoice::umfpack:
        lo.kind = linalg::LinearSolverKind::umfpack;
        break;
      case io::LinearSolverChoice::cg:
        lo.kind = linalg::LinearSolverKind::cg;
        break;
      case io::LinearSolverChoice::gmres:
        lo.kind = linalg::LinearSolverKind::gmres;
        break;
      case io::LinearSolverChoice::pcg_bond:
        lo.kind = linalg::LinearSolverKind::pcg_bond;
        break;
    }
    // Dry tangents are symmetric (all models are hyperelastic): CHOLMOD.
    linear = linalg::make_linear_solver(lo);
    if (lo.kind == linalg::LinearSolverKind::pcg_bond) {
      // The reduced stencil (docs/numerics.md, "Bond preconditioner"): in 3D at m = 3 the
      // 26-neighbour cube (1.75 d) factors 7x and applies 5x faster than the delta stencil
      // for 1.1x the CG iterations.
      const double radius = std::min(s.solver.pcg_bond_radius * m.points.spacing, m.horizon);
      discretization::FamilyOptions fo;
      fo.horizon_ratio = m.horizon / m.points.spacing;
      fo.periodic = m.periodic;
      fo.period = m.period;
      pre_family = discretization::sub_family(m.points, m.family, fo, radius, pre_parent);
      pre_broken.assign(pre_parent.size(), 0);
      micro.assign(n_points, 0.0);
      for (Index i = 0; i < n_points; ++i) {
        const auto& mod =
            std::visit([](const auto& mm) -> const material::ElasticModuli& { return mm.moduli; },
                       s.materials[m.points.region[i]].model);
        micro[i] = material::micromodulus(mod, dim, radius);
      }
      bond_k = physics::bond_stiffness_pattern(m.points, pre_family);
      update_preconditioner();
      if (operator_mechanics) {
        double s_diag = 0.0;
        for (Index i = 0; i < bond_k.rows; ++i) s_diag += std::abs(bond_k.val[bond_k.find(i, i)]);
        system->set_diagonal(
            bond_k.rows > 0 && s_diag > 0 ? s_diag / static_cast<double>(bond_k.rows) : 1.0);
      }
    }
    solver::NewtonOptions no;
    no.rtol = s.solver.rtol;
    no.max_iterations = s.solver.max_iterations;
    no.line_search = s.solver.line_search;
    no.reuse = reuse_of(s.solver.reuse);
    no.refactorize_after = s.solver.refactorize_after;
    no.matrix_free = s.solver.matrix_free;
    newton = std::make_unique<solver::Newton>(no, *linear);
    u_pred = solver::Extrapolator(predictor_order(s.solver.predictor));
    u_secant = solver::SecantMemory(s.solver.secant_memory);

    if (fluid) setup_flow(threads, mo.family);
    if (fluid && s.physics.fracture_flow) setup_fracture_flow(threads, mo.family);
    if (!rigid) update_fragments();
    update_mass();
    evaluate_external(0.0, f_ext_n);
    if (!rigid) e_stored = mech->stored_energy(u);

    layout.points = n_points;
    layout.displacement_unknowns = rigid ? 0 : n_dofs;
    layout.stages.push_back(rigid     ? "rigid skeleton (flow only)"
                            : inertia ? "mechanics (implicit Newmark)"
                                      : "mechanics (quasi-static)");
    if (fracture)
      layout.stages.push_back("bond breakage (energy, " +
                              std::string(tensile_rule ? "tensile" : "paper") + " rule)");
  }

  void setup_flow(int threads, const discretization::FamilyOptions& fo) {
    const auto& s = scene;
    const auto& m = model;
    std::vector<physics::FlowMaterial> mats;
    bool nonlinear = s.physics.fluid == io::FluidPhysics::unsaturated;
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
      mats.push_back(fm);
    }
    flow_mats = mats;
    physics::FlowOptions opt;
    opt.horizon = m.horizon;
    opt.family = fo;
    opt.gravity = {s.physics.gravity[0], s.physics.gravity[1], s.physics.gravity[2]};
    opt.threads = threads;
    opt.paper_storage = s.physics.storage == io::StorageForm::paper;
    opt.stabilization = s.physics.stabilization;
    flow = std::make_unique<physics::Flow>(m.points, m.family, mats, m.points.region, opt);
    flow->update_bonds(broken);
    flow_system = std::make_unique<FlowSystem>(*flow, nonlinear);
    // solver.flow_linear: in 3D the 2 delta flow tangent (~900 entries a row at m = 3) is
    // too dense to factorize often; the short-bond conductance matrix preconditions GMRES
    // on the exact product instead (docs/numerics.md, "Flow preconditioner").
    const bool conductance = uses_flow_conductance(s);
    if (conductance) {
      discretization::FamilyOptions fo3;
      fo3.horizon_ratio = m.horizon / m.points.spacing;
      fo3.periodic = m.periodic;
      fo3.period = m.period;
      const double radius = std::min(s.solver.pcg_bond_radius * m.points.spacing, m.horizon);
      flow_sub = discretization::sub_family(m.points, m.family, fo3, radius, flow_sub_parent);
      flow_system->set_conductance_preconditioner(flow_sub, flow_sub_parent);
    }
    linalg::LinearSolverOptions lo;
    lo.kind = linalg::LinearSolverKind::umfpack;
    lo.threads = threads;
    flow_linear = linalg::make_linear_solver(lo);
    solver::NewtonOptions no;
    no.rtol = s.solver.rtol;
    no.max_iterations = s.solver.max_iterations;
    no.line_search = s.solver.line_search;
    no.reuse = reuse_of(s.solver.reuse);
    no.refactorize_after = s.solver.refactorize_after;
    // The flow tangent (2 delta stencil, one dof per point) is assembled to factorize; the
    // GMRES products on a kept factorization use its exact product (FlowSystem::
    // jacobian_product), never directional differences, whose storage terms sit near
    // round-off.
    no.matrix_free = false;
    // The first solve on a fresh conductance factorization may take 100+ iterations
    // (example 3's last smoke step, where many fracture points appear at once): full GMRES,
    // whose restarts would stall there (GMRES(30) reached 1e-3 in 200 iterations).
    if (conductance) no.krylov_max_iterations = no.krylov_restart = 200;
    flow_newton = std::make_unique<solver::Newton>(no, *flow_linear);

    const Index n = n_points;
    p.assign(n, s.initial.pore_pressure);
    for (auto* v : {&pdot,   &eps_v, &vdot,    &trf_n,  &base,     &slope,     &p_tilde,
                    &sp,     &dsp,   &deps,    &source, &source_n, &p_new,     &vdot_new,
                    &flow_r, &lag,   &lag_new, &inv_kp, &comp,     &deps_flow, &sat_n})
      v->assign(n, 0.0);
    if (s.physics.volume_rate == io::VolumeRateRule::paper) {
      vddot.assign(n, 0.0);
      vddot_new.assign(n, 0.0);
    }
    split = s.physics.split;
    for (Index i = 0; i < n; ++i) {
      const auto& mod =
          std::visit([](const auto& mm) -> const material::ElasticModuli& { return mm.moduli; },
                     s.materials[m.points.region[i]].model);
      inv_kp[i] = 1.0 / (mod.bulk + 4.0 * mod.shear / 3.0);  // constrained modulus
    }
    fbuf.assign(n * dim * dim, 0.0);
    auto& cons = flow_system->constrained_mut();
    for (const auto& bc : s.boundary_conditions) {
      const auto& members = m.sets.at(bc.set);
      for (Index q : members) {
        const double* xq = m.points.coords(q);
        const double z = dim == 3 ? xq[2] : 0.0;
        if (bc.pressure) {
          pressure_bc.push_back({q, &*bc.pressure, xq[0], xq[1], z});
          cons[q] = 1;
        }
        if (bc.water_flux) flux_bc.push_back({q, &*bc.water_flux, xq[0], xq[1], z});
      }
    }
    for (const auto& pc : pressure_bc) p[pc.dof] = (*pc.value)(0.0, pc.x, pc.y, pc.z);
    flow_cons_bulk = cons;
    {
      // Eliminated rows get the mean diagonal of the flow tangent (of the conductance
      // matrix when that preconditions: never the 2 delta assembly in 3D).
      physics::FlowStep fs;
      fs.dt = s.time.step;
      fs.pressure_n = p;
      fs.volumetric_strain_n = eps_v;
      fs.volumetric_rate = vdot;
      fs.source = source;
      linalg::CsrMatrix k;
      if (conductance) {
        k = flow->conductance_pattern(flow_sub);
        flow->linearize(p, fs);
        flow->conductance_matrix(flow_sub, flow_sub_parent, k);
      } else {
        k = flow->tangent_pattern();
        flow->tangent(p, fs, k);
      }
      double sd = 0.0;
      for (Index i = 0; i < k.rows; ++i) sd += std::abs(k.val[k.find(i, i)]);
      flow_system->set_diagonal(k.rows > 0 && sd > 0 ? sd / static_cast<double>(k.rows) : 1.0);
    }
    evaluate_sources(0.0, source_n);
    // Water load of the mechanical stage: p~ = base + slope * (tr F(u) - tr F(u_n)).
    water_fn = [this](std::span<const double> x) {
      mech->deformation_gradient(x, fbuf);
      for (Index i = 0; i < n_points; ++i) {
        double tr = 0.0;
        for (int c = 0; c < dim; ++c) tr += fbuf[(i * dim + c) * dim + c];
        deps[i] = tr - trf_n[i];
        p_tilde[i] = base[i] + slope[i] * (deps[i] - lag[i]);
      }
      flow->saturation_pressure(p_tilde, slope, sp, dsp);
      for (const auto& pc : pressure_bc) dsp[pc.dof] = 0.0;
      physics::WaterLoad w;
      w.saturation_pressure = sp;
      w.d_saturation_pressure_d_volumetric_strain = dsp;
      w.deformation_gradient = fbuf;  // F(x): the residual's pass 1 copies it
      if (ff) {
        if (fracture_undrained && !fracture_load_frozen) undrained_fracture_load(x);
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
    layout.pressure_unknowns = n;
    const char* split_name = split == io::SplitScheme::undrained      ? "undrained split"
                             : split == io::SplitScheme::fixed_stress ? "fixed-stress split"
                                                                      : "drained split";
    layout.stages.push_back(
        std::string(s.physics.fluid == io::FluidPhysics::saturated ? "saturated" : "unsaturated") +
        " flow (" + split_name + ", beta3 = " + std::to_string(s.time.beta3) + ")");
  }

  /// Fracture flow on top of the bulk flow: the same materials, fracture points of the
  /// pre-cut bonds from the start with p_f = p_w and the floor aperture, fracture-pressure
  /// conditions on the members of their sets that are (or become) fracture points.
  void setup_fracture_flow(int threads, const discretization::FamilyOptions& fo) {
    const auto& s = scene;
    const auto& m = model;
    physics::FractureFlowOptions opt;
    opt.horizon = m.horizon;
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
    ff = std::make_unique<physics::FractureFlow>(m.points, m.family, flow_mats, m.points.region,
                                                 opt);
    ff->update_bonds(broken);
    fbc_of_point.assign(n_points, -1);
    finj_of_point.assign(n_points, -1);
    for (const auto& bc : s.boundary_conditions) {
      for (Index q : m.sets.at(bc.set)) {
        const double* xq = m.points.coords(q);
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
    }
    const auto& fp = ff->fracture_points();
    const Index nf = static_cast<Index>(fp.size());
    pf.assign(nf, 0.0);
    pfdot.assign(nf, 0.0);
    af.assign(nf, ff->flow_aperture(0.0));
    for (Index f = 0; f < nf; ++f) pf[f] = fracture_value(fp[f], 0.0, p[fp[f]]);
    ff->set_aperture(af);
    fracture_mass_n = ff->fracture_water_mass(pf);
    fsp.assign(n_points, 0.0);
    gforce.assign(n_bonds, 0);
    // The implicit fracture predictor also serves the fixed-stress split's mechanical
    // stages (couple()): at a fixed aperture the fracture pressure is too stiff for the
    // pass-to-pass iteration (example 1: passes alternating 1e3 - 1.2e6 Pa).
    fracture_undrained = (s.physics.split == io::SplitScheme::undrained ||
                          s.physics.split == io::SplitScheme::fixed_stress) &&
                         s.physics.fracture_predictor == io::FracturePredictor::implicit;
    if (fracture_undrained) {
      fdq.assign(n_points, 0.0);
      fagrad.assign(n_bonds * dim, 0.0);
      // The fracture load is nonlinear in u (1/a_f, S_f(p, a_f)): Newton refactorizes.
      system->set_water(&water_fn, true);
    }
    flow_system->set_fracture(ff.get());
    layout.fracture_pressure_unknowns = nf;
    std::ostringstream os;
    os << "fracture flow (phi_cr = " << ff->damage_threshold() << ", h_b = " << ff->band_thickness()
       << " m)";
    layout.stages.push_back(os.str());
  }

  /// s_f [1/s] of every fracture unknown at `time` (fracture_injection / rho_w; 0 where none).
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

  /// The prescribed fracture pressure of point q at `time`, or `otherwise`.
  double fracture_value(Index q, double time, double otherwise) const {
    const Index k = fbc_of_point[q];
    if (k < 0) return otherwise;
    const auto& c = fracture_bc[k];
    return (*c.value)(time, c.x, c.y, c.z);
  }

  /// The implicit fracture predictor at trial displacement x (scene key
  /// physics.fracture_predictor): each fracture point of the step's set solves its local
  /// water balance of the step at the trial aperture a_f(x) (FractureFlow::
  /// undrained_fracture; a fracture-pressure condition fixes p~_f instead) — the fracture
  /// analogue of the bulk's undrained predictor (69)-(73), with leak-off implicit. Fills
  /// pf_tilde, fsp and the slope fdq (zero where the aperture sits on its floor).
  /// begin_flow_step() set fbalance and fagrad.
  void undrained_fracture_load(std::span<const double> x_trial) {
    const Index nf = static_cast<Index>(fbalance.size());
    if (nf == 0) return;
    const auto& fp = ff->fracture_points();
    ff->aperture(x_trial, af_trial);
    for (Index f = 0; f < nf; ++f) {
      const double raw = af_trial[f];
      const double a = ff->flow_aperture(raw);
      const double* fixed = std::isnan(fpf_fixed[f]) ? nullptr : &fpf_fixed[f];
      const auto r = ff->undrained_fracture(f, fbalance[f], a, pf_tilde[f], fixed);
      pf_tilde[f] = r.pressure;
      fsp[fp[f]] = r.load;
      fdq[fp[f]] = r.d_load_d_aperture * ff->flow_aperture_slope(raw);  // 0 on the floor
    }
  }

  /// The fracture water load of the mechanical stage from p~_f (current fracture set).
  void set_fracture_load() {
    ff->fracture_saturation_pressure(pf_tilde, fsp);
    const auto& g = scene.physics.fracture_force == io::FractureForce::paper
                        ? ff->gamma_force()
                        : ff->crossing_load_bonds();
    gforce.assign(g.begin(), g.end());
  }

  void evaluate_sources(double time, std::vector<double>& out) const {
    std::fill(out.begin(), out.end(), 0.0);
    for (const auto& fc : flux_bc) out[fc.dof] += (*fc.value)(time, fc.x, fc.y, fc.z) / rho_w;
  }

  void trace_f(std::span<const double> u_at, std::vector<double>& out) {
    mech->deformation_gradient(u_at, fbuf);
    for (Index i = 0; i < n_points; ++i) {
      double tr = 0.0;
      for (int c = 0; c < dim; ++c) tr += fbuf[(i * dim + c) * dim + c];
      out[i] = tr;
    }
  }

  /// Start of a step with fluid: the undrained predictor's coefficients (71)-(73) and
  /// tr F(u_n) with the bonds of step n.
  void begin_flow_step(double dt, double t1) {
    physics::UndrainedStep us;
    us.dt = dt;
    us.beta3 = scene.time.beta3;
    us.pressure_n = p;
    us.pressure_rate_n = pdot;
    us.volumetric_strain_n = eps_v;
    us.volumetric_rate_n = vdot;
    us.source_n = source_n;
    us.newmark_volume_rate = scene.physics.volume_rate == io::VolumeRateRule::paper;
    us.beta1 = scene.time.beta1;
    us.beta2 = scene.time.beta2;
    us.volumetric_acceleration_n = vddot;
    // undrained: the paper's (71), the step-n flux in the predictor: with stiff water
    // (M >> K_v) the mechanical stage is nearly isochoric, so this term is what lets the
    // skeleton consolidate (without it Terzaghi is 67 % off). fixed_stress / drained: the
    // mechanics sees the latest pressure; fixed_stress relaxes the skeleton at fixed
    // total stress in the flow stage (comp) and iterates the two stages.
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
      us.pressure_bounds[0] = lo;
      us.pressure_bounds[1] = hi;
    }
    flow->undrained_coefficients(us, base, slope);
    // S(p_n): update_mass() evaluated it at this very p when the last step was accepted.
    if (sat_mass.size() == static_cast<std::size_t>(n_points))
      std::copy(sat_mass.begin(), sat_mass.end(), sat_n.begin());
    else
      flow->saturation(p, sat_n);
    for (Index i = 0; i < n_points; ++i) {
      comp[i] = split == io::SplitScheme::fixed_stress ? sat_n[i] * sat_n[i] * inv_kp[i] : 0.0;
      if (split == io::SplitScheme::drained || split == io::SplitScheme::fixed_stress) {
        base[i] = p[i];
        slope[i] = 0.0;
      }
    }
    // The coupling slope moves with the porosity: refactor once (the slope is zero in
    // the drained and fixed-stress splits, whose mechanical tangent does not change).
    if (split == io::SplitScheme::undrained) system->bump_version();
    for (const auto& pc : pressure_bc) {
      base[pc.dof] = (*pc.value)(t1, pc.x, pc.y, pc.z);
      slope[pc.dof] = 0.0;
    }
    // tr F(u_n): the last water load of the accepted step was evaluated at u_n (fbuf holds
    // its F) unless bonds changed since (fbuf_at_u).
    if (fbuf_at_u) {
      for (Index i = 0; i < n_points; ++i) {
        double tr = 0.0;
        for (int c = 0; c < dim; ++c) tr += fbuf[(i * dim + c) * dim + c];
        trf_n[i] = tr;
      }
    } else {
      trace_f(u, trf_n);
    }
    fbuf_at_u = false;
    if (ff) {
      // Fracture pressure of the mechanical stage: the predictor (74) (undrained), or
      // p_f,n when the mechanics sees the latest pressure (drained, fixed_stress).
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
        // Each point's local water balance for the mechanical stage, and d a_f/d u of the
        // step's bonds (FractureFlow's bond state is fixed until the flow stage).
        fbalance.resize(nf);
        fpf_fixed.assign(nf, std::numeric_limits<double>::quiet_NaN());
        af_trial.resize(nf);
        finflow.resize(nf);
        ff->fracture_divergence(pf, finflow);  // along-crack flow at t_n (explicit)
        fracture_sources(t1);
        for (Index f = 0; f < nf; ++f) {
          auto& b = fbalance[f];
          b.mass_n = ff->fracture_mass_density(f, pf[f], af[f]);
          b.dt = dt;
          b.bulk_pressure = p[fp[f]];
          // Outflow along the crack at t_n less the injection at t_n+1 [m^3/s].
          b.inflow_n = finflow[f] - model.points.volume[fp[f]] * fsource[f];
          if (fbc_of_point[fp[f]] >= 0) fpf_fixed[f] = pf_tilde[f];
        }
        ff->aperture_gradient(fagrad);
        std::fill(fdq.begin(), fdq.end(), 0.0);
      }
      fpoints_start = fp;
    }
  }

  /// The flow stage (84)-(90) on the updated configuration x. False when Newton fails.
  /// vdot_n+1 (and vddot_n+1) of the volume change deps_flow (physics::volume_rates).
  void volume_rates(double dt) {
    physics::volume_rates(deps_flow, dt, scene.time.beta1, scene.time.beta2, scene.time.beta3, vdot,
                          vddot, vdot_new, vddot_new);
  }

  bool flow_stage(double dt, double t1, std::string* why) {
    const double b3 = scene.time.beta3;
    for (Index i = 0; i < n_points; ++i)
      deps_flow[i] = deps[i] - lag[i];  // volume change of the flow state in this stage
    volume_rates(dt);
    evaluate_sources(t1, source);
    physics::FlowStep fs;
    fs.dt = dt;
    fs.pressure_n = p;
    fs.volumetric_strain_n = eps_v;
    fs.volumetric_rate = vdot_new;
    fs.source = source;
    if (split == io::SplitScheme::fixed_stress) {
      fs.drained_compliance = comp;
      fs.pressure_reference = p_tilde;
      fs.beta3 = b3;
    }
    flow_system->set_step(fs);
    p_new = p_tilde;
    for (const auto& pc : pressure_bc) p_new[pc.dof] = (*pc.value)(t1, pc.x, pc.y, pc.z);
    if (ff) prepare_fracture_stage(t1);
    auto no = flow_newton->options();
    double scale = 0.0;
    for (Index i = 0; i < n_points; ++i) scale += model.points.volume[i];
    no.atol = 1e-14 * scale;  // m^3 of water per step: far below any physical imbalance
    no.roundoff_rtol = 1e-3;
    // The water at the step's start [kg]. Newton's rtol is relative to |R_0|, which a few
    // new fracture points can make orders of magnitude larger than all the water there is:
    // example 3 with the paper's breakage rule "converged" to |R| = 1e-3 m^3 from 1.4e3
    // with 6.5e-3 m^3 of water, and the water did not balance (by exactly the sum of the
    // residuals). The converged residual is measured against the water's volume instead
    // when that is smaller (NewtonOptions::reference_max).
    // The bulk water at t_n: the accepted step's m1 (the same p and eps_v) when there is one.
    if (!(bulk_mass_n >= 0.0)) bulk_mass_n = flow->water_mass(p, eps_v);
    const double m0 = bulk_mass_n + (ff ? fracture_mass_n : 0.0);
    no.reference_max = std::max(std::abs(m0) / rho_w, no.atol);
    flow_newton->set_options(no);
    const auto nr =
        flow_newton->solve(*flow_system, ff ? std::span<double>(fx) : std::span<double>(p_new));
    flow_iterations = nr.iterations;
    flow_factorizations = nr.factorizations;
    flow_linear_iterations = nr.linear_iterations;
    if (!nr.converged) {
      if (why) {
        std::ostringstream os;
        os << "flow Newton at t = " << t1 << " (dt = " << dt << "): " << nr.failure;
        if (nr.worst_dof >= n_points && ff)
          os << "; worst residual at the fracture pressure of point "
             << ff->fracture_points()[nr.worst_dof - n_points];
        else if (nr.worst_dof >= 0)
          os << "; worst residual at point " << nr.worst_dof;
        os << "; residual history:";
        for (double rr : nr.residuals) os << " " << rr;
        *why = os.str();
      }
      return false;
    }
    // Water balance (design §6.3): mass change = sources + what the Dirichlet points
    // supplied; the difference is bounded by the Newton tolerance. With fracture flow the
    // water is bulk + fracture (FractureFlow::water_mass), the fracture water at t_n that
    // of the old fracture points (a new one takes its water from its own bulk).
    double m1_fracture = 0.0, supplied_fracture = 0.0;
    if (ff) {
      const Index nf = ff->num_fracture_points();
      std::copy_n(fx.begin(), n_points, p_new.begin());
      pf_new.assign(fx.begin() + n_points, fx.end());
      {  // the converged residual: the flow Newton's last, at fx
        const auto rn = flow_newton->last_residual();
        fx_r.assign(rn.begin(), rn.end());
      }
      std::copy_n(fx_r.begin(), n_points, flow_r.begin());
      const auto& cons = flow_system->constrained();
      for (Index f = 0; f < nf; ++f) {
        if (cons[n_points + f]) supplied_fracture += rho_w * fx_r[n_points + f];
        supplied_fracture +=
            dt * rho_w * model.points.volume[ff->fracture_points()[f]] * fsource[f];
      }
      m1_fracture = ff->fracture_water_mass(pf_new);
      fracture_mass_new = m1_fracture;
    } else {
      const auto rn = flow_newton->last_residual();
      std::copy(rn.begin(), rn.end(), flow_r.begin());
    }
    for (Index i = 0; i < n_points; ++i) {
      lag_new[i] = comp[i] * (p_new[i] - p_tilde[i]);
      deps_flow[i] += lag_new[i];
    }
    volume_rates(dt);
    std::vector<double> eps1(eps_v);
    for (Index i = 0; i < n_points; ++i) eps1[i] += deps_flow[i];
    bulk_mass_new = flow->water_mass(p_new, eps1);
    const double m1 = bulk_mass_new + m1_fracture;
    double supplied = supplied_fracture;
    const auto& cons = flow_system->constrained();
    for (Index i = 0; i < n_points; ++i) {
      supplied += dt * rho_w * model.points.volume[i] * source[i];
      if (cons[i]) supplied += rho_w * flow_r[i];
    }
    mass_error = (m1 - m0 - supplied) / std::max(std::abs(m1), 1e-300);
    return water_balance_acceptable(scene, mass_error, t1, dt, why);
  }

  /// The fracture part of a flow stage (re-entrant: reads only the state at t_n and the
  /// current fracture set): p_f,n (p_w,n for new unknowns, flagged created), a_f,n (the
  /// floored aperture of u_n for new ones), a_f,n+1 from the mechanical stage's x, the
  /// Dirichlet rows N + f of fracture-pressure conditions, and the start [p~; p~_f].
  void prepare_fracture_stage(double t1) {
    const Index n = n_points, nf = ff->num_fracture_points();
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
    ff->aperture(x, af_raw);
    for (Index f = 0; f < nf; ++f) af_new[f] = ff->flow_aperture(af_raw[f]);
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
    // A fracture set that changed since the last solve: a fresh Newton analyses the new
    // pattern (the symbolic analysis is per pattern, not only per size).
    flow_system->pattern();  // the fracture set's pattern (builds it when the set changed)
    if (ff->pattern_version() != flow_pattern_version) {
      auto fresh = std::make_unique<solver::Newton>(flow_newton->options(), *flow_linear);
      fresh->add_times(flow_newton->times());
      flow_newton = std::move(fresh);
      flow_pattern_version = ff->pattern_version();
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
      layout.fracture_pressure_unknowns = nf;
    }
    for (Index i = 0; i < n_points; ++i) {
      pdot[i] = physics::beta3_rate(p_new[i] - p[i], dt, b3, pdot[i]);
      eps_v[i] += deps_flow[i];
    }
    bulk_mass_n = bulk_mass_new;  // water_mass(p, eps_v) of the state committed here
    lag.swap(lag_new);
    p.swap(p_new);
    vdot.swap(vdot_new);
    vddot.swap(vddot_new);
    source_n = source;
  }

  /// Mixture mass (2), (92) with fluid: [rho_s (1 - phi_i) + rho_w S_r,i phi_i] V_i from the
  /// state at t_n (porosity (12) from eps_v), used by the inertia and the weight of the
  /// next step (explicit in the step, so the mechanical tangent keeps its form). In place:
  /// MechanicalSystem holds a span of `mass`. A changed mass with inertia changes the
  /// Newmark tangent: its version is bumped.
  void update_mass() {
    if (!fluid || rigid) return;
    sat_mass.resize(n_points);
    phi_mass.resize(n_points);
    flow->saturation(p, sat_mass);
    flow->porosity(eps_v, phi_mass);
    bool changed = false;
    for (Index i = 0; i < n_points; ++i) {
      const auto& ms = scene.materials[model.points.region[i]];
      const double rho = ms.solid_density * (1.0 - phi_mass[i]) + rho_w * sat_mass[i] * phi_mass[i];
      const double mi = rho * model.points.volume[i];
      for (int c = 0; c < dim; ++c) {
        changed = changed || mass[i * dim + c] != mi;
        mass[i * dim + c] = mi;
      }
    }
    if (changed && inertia) system->bump_version();
  }

  void evaluate_external(double time, std::vector<double>& f) const {
    std::fill(f.begin(), f.end(), 0.0);
    for (const auto& fc : forces) {
      const Index p = fc.dof / dim;
      f[fc.dof] += (*fc.value)(time, fc.x, fc.y, fc.z) * model.points.volume[p];
    }
    if (gravity[0] != 0 || gravity[1] != 0 || gravity[2] != 0) {
      for (Index i = 0; i < n_points; ++i)
        for (int c = 0; c < dim; ++c) f[i * dim + c] += mass[i * dim + c] * gravity[c];
    }
  }

  /// Absolute Newton floor (design §6.4): relative to a reference force scale, so a
  /// step with no load change converges at once and the floor scales with the problem.
  double absolute_floor() const {
    if (scene.solver.atol > 0) return scene.solver.atol;
    double ref = 0.0;
    for (Index i = 0; i < n_dofs; ++i) ref = std::max(ref, std::abs(residual_n[i]));
    for (Index i = 0; i < n_dofs; ++i) ref = std::max(ref, std::abs(f_ext_n[i]));
    // Reference: the typical diagonal stiffness times a strain of 1e-8 times d, and the
    // largest force of the run so far: after a crack carries the load away the current
    // reactions fall below the round-off of the internal forces built up earlier.
    const double k_scale = system->dirichlet_diagonal() * 1e-8 * model.points.spacing;
    return 1e-10 * std::max({ref, k_scale, force_peak});
  }

  /// A step of a flow-only scene (rigid skeleton): no volume change, the flow stage only.
  bool advance_rigid(double dt, std::string* why) {
    const auto t0 = Clock::now();
    const double t1 = t + dt;
    std::fill(comp.begin(), comp.end(), 0.0);  // nothing relaxes
    p_tilde = p;                               // initial guess
    for (const auto& pc : pressure_bc) p_tilde[pc.dof] = (*pc.value)(t1, pc.x, pc.y, pc.z);
    std::fill(deps.begin(), deps.end(), 0.0);
    if (!flow_stage(dt, t1, why)) return false;
    StepReport rep;
    if (pressure_tolerance > 0.0 && !accept_pressure_error(dt, rep, why)) return false;
    commit_flow(dt);
    t = t1;
    rep.newton_iterations_flow = flow_iterations;
    rep.factorizations = flow_factorizations;
    rep.linear_iterations = flow_linear_iterations;
    rep.time = t;
    rep.dt = dt;
    rep.wall_seconds = seconds_since(t0);
    last = rep;
    return true;
  }

  bool advance(double dt, std::string* why) {
    rejected = Rejected::no;
    if (rigid) return advance_rigid(dt, why);
    const auto t0 = Clock::now();
    const double t1 = t + dt;
    StepReport rep;
    x = u;
    for (const auto& dc : dirichlet) x[dc.dof] = (*dc.value)(t1, dc.x, dc.y, dc.z);
    evaluate_external(t1, f_ext);
    system->set_step(dt, scene.time.beta1, &u, &v, &a, &f_ext);
    system->set_hook(&hook, step + 1);
    auto no = newton->options();
    no.atol = absolute_floor();
    newton->set_options(no);

    if (fluid) {
      // A non-positive storage (porosity driven to zero by a runaway step) rejects the
      // step, so the controller cuts it back instead of aborting the run.
      PhaseTimer pt(phases.flow_predictor);
      try {
        begin_flow_step(dt, t1);
      } catch (const NumericalError& e) {
        if (why)
          *why = std::string("flow predictor at t = ") + std::to_string(t1) + ": " + e.what();
        return false;
      }
    }
    const bool staggered = scene.time.staggered && fracture;
    if (fracture) broken_start.assign(broken.begin(), broken.end());  // kept capacity
    auto revert_bonds = [&] {
      if (fracture && broken != broken_start) {
        broken = broken_start;
        std::fill(newly.begin(), newly.end(), 0);
        mech->update_bonds(broken);
        mech->set_detached_points(detached);
        update_preconditioner();
        system->bump_version();
        if (fluid) flow->update_bonds(broken);
        if (ff) {
          // The fracture set is irreversible inside FractureFlow: put back the step's.
          ff->update_bonds(broken);
          ff->set_fracture_points(fpoints_start);
        }
      }
    };
    Index new_total = 0;
    if (fracture_undrained) x_start.assign(x.begin(), x.end());
    double r0_step = 0.0;  // |R_0| of the step's first mechanical solve (couple())
    if (u_pred.size() == 0) u_pred.push(t, u);
    guess_u.resize(n_dofs);
    const bool predicted = u_pred.predict(t1, guess_u);
    if (inertia && dt != u_secant_dt) u_secant.clear();
    u_secant_dt = dt;
    auto t_mech = Clock::now();
    for (int pass = 0;; ++pass) {
      // The first pass (and its explicit-load retry) from the predictor; re-solves after
      // bonds broke from the last pass.
      auto nr = newton->solve(
          *system, x,
          pass == 0 && predicted ? std::span<const double>(guess_u) : std::span<const double>(),
          pass == 0 ? &u_secant : nullptr);
      if (r0_step == 0.0) r0_step = nr.initial_residual;
      rep.newton_iterations += nr.iterations;
      rep.factorizations += nr.factorizations;
      rep.linear_iterations += nr.linear_iterations;
      rep.residual = nr.final_residual;
      if (!nr.converged && pass == 0 && fracture_undrained && !fracture_load_frozen &&
          !pf.empty()) {
        // The implicit fracture load S_f(p~, a) p~ of a capillary fracture has a peak
        // suction in the aperture (the fracture desaturates as it opens at fixed water):
        // past it the crack snaps open and the quasi-static Newton stagnates at a local
        // minimum of |R| whatever dt. Retry this step once with the load frozen at the
        // explicit predictor (74) (the paper's scheme); the flow stage then balances the
        // water at the new aperture and the next step is implicit again.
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
            const Index p = nr.worst_dof / dim;
            os << "; worst residual at point " << p << " (x = " << model.points.coords(p)[0]
               << ", y = " << model.points.coords(p)[1];
            if (dim == 3) os << ", z = " << model.points.coords(p)[2];
            os << "), component " << nr.worst_dof % dim;
          }
          os << "; residual history:";
          for (double rr : nr.residuals) os << " " << rr;
          *why = os.str();
        }
        phases.mechanics += seconds_since(t_mech);
        revert_bonds();
        return false;
      }
      if (!fracture) break;
      phases.mechanics += seconds_since(t_mech);
      PhaseTimer pt(phases.bonds);
      const Index n_new = break_bonds();
      new_total += n_new;
      if (n_new > 0 && dt > adapt_dt_limit) {
        // time.adaptive: breakage is resolved at the base step (run() redoes this one).
        if (why) {
          std::ostringstream os;
          os << n_new << " bonds broke in a step of " << dt << " s longer than the base step";
          *why = os.str();
        }
        rejected = Rejected::breakage;
        revert_bonds();
        return false;
      }
      if (n_new == 0 || !staggered || pass + 1 >= scene.time.max_staggered) {
        t_mech = Clock::now();
        break;
      }
      rep.staggered_solves++;
      mech->update_bonds(broken);
      // A fragment cut off by this pass carries no water load in the next (held in place
      // only once the step is accepted; the Newton's regularization pins it meanwhile).
      mech->set_detached_points(find_detached());
      update_preconditioner();
      system->bump_version();
      t_mech = Clock::now();
    }
    phases.mechanics += seconds_since(t_mech);
    if (fluid) {
      PhaseTimer pt(phases.flow);
      // Flow stage on the updated configuration and bonds (Algorithm 1, lines 18-31).
      water_fn(x);  // Delta eps_v and p~ at the converged displacement
      // The fracture set and bonds may grow below: later residuals (reactions) keep the
      // fracture load of the converged mechanical stage.
      fracture_load_frozen = true;
      if (new_total > 0) {
        flow->update_bonds(broken);
        // New fracture points get unknowns; flow_stage starts them at p_f = p_w,n.
        if (ff) ff->update_bonds(broken);
      }
      if (!flow_stage(dt, t1, why)) {
        revert_bonds();
        return false;
      }
      rep.newton_iterations_flow = flow_iterations;
      rep.factorizations += flow_factorizations;
      rep.linear_iterations += flow_linear_iterations;
      if (split == io::SplitScheme::fixed_stress && !couple(dt, t1, r0_step, rep, why)) {
        revert_bonds();
        return false;
      }
      if (pressure_tolerance > 0.0 && !accept_pressure_error(dt, rep, why)) {
        revert_bonds();
        return false;
      }
    }
    if (fracture) {
      PhaseTimer pt(phases.bonds);
      commit_bonds(new_total);
    }
    const auto t_accept = Clock::now();
    // Accept the step: reactions and energies from the converged residual. Without the
    // fixed-stress iteration (whose passes move the water load after the last mechanical
    // solve) that is the last mechanical solve's, evaluated at x with this very water load
    // (the flow stage's water_fn(x) recomputes the same p~; the fracture load is frozen):
    // a recomputation agrees with it to round-off (example 3's smoke run: 1e-16 of the
    // largest entry, free rows only), one residual per step saved.
    if (split != io::SplitScheme::fixed_stress || !fluid) {
      const auto rn = newton->last_residual();
      PPM_ASSERT(static_cast<Index>(rn.size()) == n_dofs);
      std::copy(rn.begin(), rn.end(), r.begin());
    } else {
      system->residual(x, r);
    }
    double dw = 0.0;
    const auto& cons = system->constrained();
    for (Index i = 0; i < n_dofs; ++i) {
      const double du = x[i] - u[i];
      if (cons[i])
        dw += 0.5 * (residual_n[i] + r[i]) * du;
      else
        dw += 0.5 * (f_ext_n[i] + f_ext[i]) * du;
    }
    w_ext += dw;
    if (inertia) {
      const double b1 = scene.time.beta1, b2 = scene.time.beta2;
      e_kin = 0.0;
      for (Index i = 0; i < n_dofs; ++i) {
        const double du = x[i] - u[i];
        const double a1 = system->acceleration(x, i);
        const double v1 = 2.0 * b2 / (b1 * dt) * du - (2.0 * b2 / b1 - 1.0) * v[i] -
                          dt * (b2 / b1 - 1.0) * a[i];  // (64)
        a[i] = a1;
        v[i] = v1;
        e_kin += 0.5 * mass[i] * v1 * v1;
      }
    } else {
      for (Index i = 0; i < n_dofs; ++i) v[i] = (x[i] - u[i]) / dt;
    }
    u.swap(x);
    u_pred.push(t1, u);
    residual_n = r;
    for (Index i = 0; i < n_dofs; ++i)
      force_peak = std::max({force_peak, std::abs(r[i]), std::abs(f_ext[i])});
    if (fluid) {
      commit_flow(dt);
      update_mass();
    }
    f_ext_n = f_ext;
    t = t1;
    phases.accept += seconds_since(t_accept);
    if (fracture && new_total > 0) {
      PhaseTimer pt(phases.bonds);
      u_secant.clear();  // a new operator: the earlier corrections no longer fit it
      mech->update_bonds(broken);
      update_preconditioner();
      system->bump_version();
      update_fragments();
    }
    // fbuf holds F(u): the flow stage's water_fn(x) (or the fixed-stress acceptance's
    // residual) was the last water load evaluated, at the accepted x, on these bonds.
    fbuf_at_u = fluid && !(fracture && new_total > 0);
    // The stored energy at the accepted u: the last bond check's, at this x on these bonds,
    // unless bonds broke or the fixed-stress iteration moved x after it.
    const bool checked_here =
        fracture && new_total == 0 && !(fluid && split == io::SplitScheme::fixed_stress);
    e_stored = checked_here ? e_trial : mech->stored_energy(u);
    rep.detached_points = detached_count;
    rep.new_broken_bonds = new_total;
    rep.broken_bonds = broken_count;
    rep.time = t;
    rep.dt = dt;
    rep.wall_seconds = seconds_since(t0);
    last = rep;
    return true;
  }

  /// time.adaptive: the local error of the step's pressures over the tolerance. The
  /// beta3 rule is first order (backward Euler at beta3 = 1), its local error about
  /// dt^2 |p''| / 2 = dt |pdot_n+1 - pdot_n| / 2: half the gap between the new pressure
  /// and its linear extrapolation p_n + dt pdot_n, the largest over the free bulk unknowns
  /// and the fracture unknowns that existed at t_n (docs/numerics.md, "Adaptive time
  /// steps"). Called after the flow stage, before commit_flow().
  double pressure_error_ratio(double dt) const {
    double e = 0.0;
    for (Index i = 0; i < n_points; ++i)
      if (!flow_cons_bulk[i]) e = std::max(e, std::abs(p_new[i] - p[i] - dt * pdot[i]));
    if (ff) {
      const Index nf0 = std::min(static_cast<Index>(pf.size()), static_cast<Index>(pf_new.size()));
      const auto& fp = ff->fracture_points();
      for (Index f = 0; f < nf0; ++f)
        if (fbc_of_point[fp[f]] < 0)
          e = std::max(e, std::abs(pf_new[f] - pf_n_step[f] - dt * pfdot[f]));
    }
    return 0.5 * e / pressure_tolerance;
  }

  /// time.adaptive: the step's error ratio into rep; false (rejected) when a step longer
  /// than adapt_dt_limit misses the tolerance. A retry of a rejected step that is shorter
  /// by dt'/dt but whose estimate fell by less than 0.9 dt'/dt (a local error falls as
  /// (dt'/dt)^2) is accepted and flagged rep.error_held: the estimate then measures the
  /// transient the step started with (the undrained split's mechanical stage
  /// re-equilibrating after a long step, or a rate taken over a short landing step), which
  /// no shorter step removes (docs/numerics.md, "Adaptive time steps").
  bool accept_pressure_error(double dt, StepReport& rep, std::string* why) {
    rep.error_ratio = pressure_error_ratio(dt);
    if (dt <= adapt_dt_limit || rep.error_ratio <= 1.0) return true;
    if (error_retry_t == t && dt < error_retry_dt &&
        rep.error_ratio >= 0.9 * error_retry_ratio * dt / error_retry_dt) {
      rep.error_held = true;
      return true;
    }
    error_retry_t = t;
    error_retry_dt = dt;
    error_retry_ratio = rep.error_ratio;
    if (why) {
      std::ostringstream os;
      os << "local pressure error " << rep.error_ratio * pressure_tolerance
         << " Pa above the tolerance " << pressure_tolerance << " Pa (dt = " << dt << " s)";
      *why = os.str();
    }
    rejected = Rejected::pressure_error;
    rejected_error_ratio = rep.error_ratio;
    return false;
  }

  /// Fixed-stress coupling iterations on the updated bonds: mechanics at the latest flow
  /// pressure, then the flow stage relaxed about it, until the pressure stops moving
  /// (max |p_k+1 - p_k| <= rtol max(max |p|, q_scale)). Converged, the step is the fully
  /// implicit one. False (step rejected) when it does not converge.
  /// Each pass's mechanical Newton solves to rtol of the step's first |R_0| (r0_step), not
  /// of its own |R_0|: a pass only moves the load by the last pressure change, and a tenth
  /// of a residual that small is below round-off (the mechanical Newton then stalls just
  /// above its target, 1.5e-7 against 1.4e-7 in example 1's first step).
  bool couple(double dt, double t1, double r0_step, StepReport& rep, std::string* why) {
    const solver::NewtonOptions step_options = newton->options();
    struct Restore {
      solver::Newton& n;
      solver::NewtonOptions o;
      ~Restore() { n.set_options(o); }
    } restore{*newton, step_options};
    {
      auto no = step_options;
      no.atol = std::max(no.atol, no.rtol * r0_step);
      newton->set_options(no);
    }
    const double tol = scene.solver.coupling_rtol;
    double change = 0.0;
    // Aitken's dynamic relaxation of the pressures the mechanics sees (bulk, and fracture
    // while the fracture set is unchanged): with stiff water the plain iteration contracts
    // by ~1 - K_p/M per pass on its slowest mode; the secant factor omega removes that mode
    // (Irons & Tuck 1969). A fracture set that grew restarts the relaxation.
    std::vector<double> res, res_prev;
    double omega = 1.0;
    // Set when a pass's implicit fracture load stagnated (a crack past its capillary peak
    // suction, as in advance()): the step's remaining passes use the relaxed frozen load.
    bool explicit_f = false;
    for (int k = 1;; ++k) {
      double pmax = 0.0;
      change = 0.0;
      res.assign(n_points, 0.0);
      for (Index i = 0; i < n_points; ++i) {
        pmax = std::max({pmax, std::abs(p_new[i]), std::abs(p[i])});
        res[i] = p_new[i] - p_tilde[i];
        change = std::max(change, std::abs(res[i]));
      }
      // Fracture pressures count too; a fracture set that grew needs one more pass. With
      // the implicit fracture predictor on the step's fracture set the mechanical stage
      // finds p~_f itself (each point's water balance at its trial aperture, with the
      // latest bulk pressure and along-crack flow): not relaxed.
      bool same_set = true;
      const bool implicit_f = ff && fracture_undrained && !explicit_f &&
                              pf_new.size() == fbalance.size() && !fbalance.empty();
      if (ff) {
        same_set = pf_new.size() == pf_tilde.size();
        for (std::size_t f = 0; f < std::min(pf_new.size(), pf_tilde.size()); ++f) {
          pmax = std::max(pmax, std::abs(pf_new[f]));
          change = std::max(change, std::abs(pf_new[f] - pf_tilde[f]));
          if (same_set && !implicit_f) res.push_back(pf_new[f] - pf_tilde[f]);
        }
      }
      const double scale = std::max({pmax, p_scale, 1e-300});
      if (same_set && change <= tol * scale) return true;
      if (k >= scene.solver.coupling_max_iterations) break;
      if (!same_set || res.size() != res_prev.size()) {
        res_prev.clear();
        omega = 1.0;
      }
      if (!res_prev.empty()) {
        double num = 0.0, den = 0.0;  // serial sums in a fixed order (deterministic)
        for (std::size_t q = 0; q < res.size(); ++q) {
          const double dr = res[q] - res_prev[q];
          num += res_prev[q] * dr;
          den += dr * dr;
        }
        if (den > 0.0) omega = std::clamp(-omega * num / den, 0.05, 50.0);
      }
      res_prev = same_set ? res : std::vector<double>{};
      for (Index i = 0; i < n_points; ++i) base[i] = p_tilde[i] + omega * res[i];
      for (const auto& pc : pressure_bc) base[pc.dof] = p_tilde[pc.dof];
      if (implicit_f) {
        // The local balances at the latest bulk pressure and along-crack flow (the load
        // and its slope follow the trial aperture inside the Newton).
        const auto& fp = ff->fracture_points();
        ff->fracture_divergence(pf_new, finflow);
        for (std::size_t f = 0; f < fbalance.size(); ++f) {
          fbalance[f].bulk_pressure = p_new[fp[f]];
          fbalance[f].inflow_n = finflow[f] - model.points.volume[fp[f]] * fsource[f];
        }
        pf_tilde = pf_new;
        set_fracture_load();
        fracture_load_frozen = false;
        system->bump_version();
      } else if (ff) {
        // The mechanics at the latest fracture set and the relaxed fracture pressure.
        if (same_set) {
          for (std::size_t f = 0; f < pf_new.size(); ++f)
            pf_tilde[f] += omega * (pf_new[f] - pf_tilde[f]);
        } else {
          pf_tilde = pf_new;
        }
        set_fracture_load();
        if (fracture_undrained) {
          // A fracture set grown in this step: the frozen load of the plain iteration.
          std::fill(fdq.begin(), fdq.end(), 0.0);
          fracture_load_frozen = true;
          system->bump_version();
        }
      }
      // Without the implicit fracture load the slope is zero: the tangent is unchanged,
      // only the load moves.
      if (implicit_f) x_start.assign(x.begin(), x.end());
      auto nr = newton->solve(*system, x);
      fracture_load_frozen = true;
      rep.newton_iterations += nr.iterations;
      rep.factorizations += nr.factorizations;
      rep.linear_iterations += nr.linear_iterations;
      rep.coupling_iterations++;
      if (!nr.converged && implicit_f) {
        // advance()'s explicit-load retry, in a coupling pass: the fracture load frozen at
        // the flow stage's p_f, the pass solved again from where it started.
        explicit_f = true;
        rep.explicit_fracture_load = true;
        set_fracture_load();
        std::fill(fdq.begin(), fdq.end(), 0.0);
        system->bump_version();
        x.assign(x_start.begin(), x_start.end());
        nr = newton->solve(*system, x);
        rep.newton_iterations += nr.iterations;
        rep.factorizations += nr.factorizations;
        rep.linear_iterations += nr.linear_iterations;
      }
      if (!nr.converged) {
        if (why)
          *why = "mechanical Newton in coupling iteration " + std::to_string(k) +
                 " at t = " + std::to_string(t1) + ": " + nr.failure;
        return false;
      }
      water_fn(x);
      if (!flow_stage(dt, t1, why)) return false;
      rep.newton_iterations_flow += flow_iterations;
      rep.factorizations += flow_factorizations;
      rep.linear_iterations += flow_linear_iterations;
    }
    if (why) {
      std::ostringstream os;
      os << "fixed-stress coupling did not converge in " << scene.solver.coupling_max_iterations
         << " iterations at t = " << t1 << " (dt = " << dt << "): max pressure change " << change
         << " Pa";
      *why = os.str();
    }
    return false;
  }

  /// Trapezoidal bond energy (design §6.2) from the start-of-step state to the trial
  /// solution x; marks bonds that reach w_cr (tensile rule: effective pair force with a
  /// positive component along Y). Returns the number of newly broken pairs. Bonds
  /// broken here stay broken (irreversible); w_trial holds the energies.
  Index break_bonds() {
    mech->bond_pair_forces(x, pair_new, &e_trial);
    const auto& fam = model.family;
    const auto& pts = model.points;
    discretization::FamilyOptions fo;
    fo.horizon_ratio = model.horizon / pts.spacing;
    fo.periodic = model.periodic;
    fo.period = model.period;
    Index count = 0;
    // Each pair once, by its lower point: the thread of point i writes the flags of i's
    // bonds to j > i and of their reverses, and reads no flag another thread writes (a
    // bond to a lower neighbour is skipped before its flag is read). The count is an
    // integer sum: the result does not depend on the threads.
#pragma omp parallel for num_threads(mech_threads) schedule(static) reduction(+ : count)
    for (Index i = 0; i < n_points; ++i) {
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        const Index j = fam.neighbors[b];
        if (j < i || broken[b]) continue;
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
        const double crit = 0.5 * (wcr[i] + wcr[j]);
        // The pair force is the force on i from the bond (T_ij - T_ji): a tensile
        // bond pulls i toward j, i.e. along +Y.
        if (w >= crit && (!tensile_rule || y_dot_f > 0.0)) {
          const Index rb = fam.reverse[b];
          broken[b] = broken[rb] = 1;
          newly[b] = 1;
          ++count;
        }
      }
    }
    return count;
  }

  /// Fragments (issue 3) of the current bonds: the points no unbroken path of bonds joins
  /// to a point with a prescribed displacement (discretization::detached_points).
  std::vector<std::uint8_t> find_detached() const {
    return discretization::detached_points(model.family, broken, anchored);
  }

  /// Makes the fragments of the current (accepted) bonds official: their points carry no
  /// water force (Mechanics::set_detached_points: a piece surrounded by water feels no net
  /// force, the argument of the hanging points), and in a quasi-static run they have no
  /// equilibrium position, so they are held where they are (their dofs become
  /// constrained), as is a point whose bonds are all broken. Returns the number of points
  /// newly held.
  Index update_fragments() {
    detached = find_detached();
    detached_count = static_cast<Index>(std::count(detached.begin(), detached.end(), 1));
    mech->set_detached_points(detached);
    if (inertia) return 0;
    const auto& fam = model.family;
    auto& cons = system->constrained_mut();
    Index count = 0;
    for (Index i = 0; i < n_points; ++i) {
      bool held = true;
      for (int c = 0; c < dim; ++c) held = held && cons[i * dim + c];
      if (held) continue;
      bool intact = false;
      for (Index b = fam.begin(i); b < fam.end(i) && !intact; ++b) intact = !broken[b];
      if (intact && !detached[i]) continue;
      for (int c = 0; c < dim; ++c) cons[i * dim + c] = 1;
      ++count;
    }
    if (count > 0) system->bump_version();
    isolated += count;
    return count;
  }

  /// Makes the trial bond energies of the step permanent and books dissipation.
  void commit_bonds(Index newly_broken) {
    const auto& fam = model.family;
    // The bonds newly broken: their energy dissipated (serially, in bond order: the sums
    // do not depend on the threads), when there are any.
    if (newly_broken > 0) {
      for (Index i = 0; i < n_points; ++i) {
        for (Index b = fam.begin(i); b < fam.end(i); ++b) {
          const Index j = fam.neighbors[b];
          if (j < i || !newly[b]) continue;
          // Half of the bond's energy w V_i V_j to each end, as densities (J/m^3).
          dissipated[i] += 0.5 * w_trial[b] * model.points.volume[j];
          dissipated[j] += 0.5 * w_trial[b] * model.points.volume[i];
          d_total += w_trial[b] * model.points.volume[i] * model.points.volume[j];
          ++broken_count;
          newly[b] = 0;
        }
      }
    }
    // Each pair once, by its lower point (as break_bonds: the thread of i writes only the
    // flags of i's bonds to j > i and of their reverses).
#pragma omp parallel for num_threads(mech_threads) schedule(static)
    for (Index i = 0; i < n_points; ++i) {
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        const Index j = fam.neighbors[b];
        if (j < i) continue;
        const Index rb = fam.reverse[b];
        if (!broken[b]) {
          bond_energy[b] = bond_energy[rb] = w_trial[b];
        } else {
          bond_energy[rb] = bond_energy[b] = std::max(bond_energy[b], w_trial[b]);
        }
      }
    }
    pair_force.swap(pair_new);
  }

  /// The complete state at a step boundary (issue: restart bitwise equal to an
  /// uninterrupted run).
  io::CheckpointData make_checkpoint(const std::string& note) const {
    io::CheckpointData c;
    c.note = note;
    c.reals["u"] = u;
    c.reals["v"] = v;
    c.reals["a"] = a;
    c.reals["dissipated"] = dissipated;
    c.reals["f_ext_n"] = f_ext_n;
    c.reals["residual_n"] = residual_n;
    c.flags["broken"] = broken;
    if (fluid) {
      c.reals["p"] = p;
      c.reals["pdot"] = pdot;
      c.reals["eps_v"] = eps_v;
      c.reals["vdot"] = vdot;
      if (!vddot.empty()) c.reals["vddot"] = vddot;
      c.reals["source_n"] = source_n;
      c.reals["volume_lag"] = lag;
    }
    if (ff) {
      const auto& fp = ff->fracture_points();
      c.reals["fracture_points"] = std::vector<double>(fp.begin(), fp.end());
      c.reals["p_f"] = pf;
      c.reals["pdot_f"] = pfdot;
      c.reals["aperture_f"] = af;
    }
    if (fracture) {
      c.reals["bond_energy"] = bond_energy;
      c.reals["pair_force"] = pair_force;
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
    c.scalars["adaptive_k"] = static_cast<double>(adapt_k);
    // The kept factorizations (Krylov reuse: the iterates depend on them), so that a
    // restarted run refactorizes the same matrices and continues bitwise.
    put_predictor(c, "predictor_u", u_pred);
    c.reals["secant_u_dt"] = {u_secant_dt};
    for (int k = 0; k < u_secant.size(); ++k) {
      c.reals["secant_u_s_" + std::to_string(k)] = u_secant.s(k);
      c.reals["secant_u_y_" + std::to_string(k)] = u_secant.y(k);
    }
    put_newton(c, "newton_mech", *newton, system->jacobian_version());
    if (fluid) put_newton(c, "newton_flow", *flow_newton, flow_system->jacobian_version());
    return c;
  }

  static void put_predictor(io::CheckpointData& c, const std::string& key,
                            const solver::Extrapolator& e) {
    std::vector<double> times;
    for (int k = 0; k < e.size(); ++k) {
      times.push_back(e.time(k));
      c.reals[key + "_" + std::to_string(k)] = e.state(k);
    }
    c.reals[key + "_times"] = times;
  }

  /// Restores what put_predictor wrote (an older checkpoint without it: no history, the
  /// next steps predict from the states they accept).
  static void get_predictor(const io::CheckpointData& c, const std::string& key,
                            solver::Extrapolator& e) {
    e.reset();
    const auto t = c.reals.find(key + "_times");
    if (t == c.reals.end()) return;
    for (std::size_t k = 0; k < t->second.size(); ++k) {
      const auto x = c.reals.find(key + "_" + std::to_string(k));
      if (x == c.reals.end()) {
        e.reset();
        return;
      }
      e.push(t->second[k], x->second);
    }
  }

  static void put_newton(io::CheckpointData& c, const std::string& key, const solver::Newton& nt,
                         std::uint64_t system_version) {
    const auto st = nt.state();
    c.scalars[key + "_system_version"] = static_cast<double>(system_version);
    c.scalars[key + "_factorized"] = st.factorized ? 1.0 : 0.0;
    c.scalars[key + "_exact"] = st.exact ? 1.0 : 0.0;
    c.scalars[key + "_refactor_next"] = st.refactor_next ? 1.0 : 0.0;
    c.scalars[key + "_version"] = static_cast<double>(st.version);
    c.scalars[key + "_krylov_excess"] = st.krylov_excess;
    c.scalars[key + "_krylov_first"] = st.krylov_first;
    c.scalars[key + "_krylov_failures"] = st.krylov_failures;
    c.scalars[key + "_krylov_skip"] = st.krylov_skip;
    if (st.factorized) c.reals[key + "_matrix"] = st.values;
  }

  /// Restores what put_newton wrote; false (nothing restored) for a checkpoint without
  /// it or a state that no longer fits the pattern (the caller then invalidates).
  template <class System>
  static bool get_newton(const io::CheckpointData& c, const std::string& key, solver::Newton& nt,
                         System& system) {
    const auto f = c.scalars.find(key + "_factorized");
    const auto sv = c.scalars.find(key + "_system_version");
    if (f == c.scalars.end() || sv == c.scalars.end()) return false;
    auto scalar = [&](const std::string& name) {
      const auto it = c.scalars.find(key + name);
      return it == c.scalars.end() ? 0.0 : it->second;
    };
    solver::NewtonState st;
    st.factorized = f->second != 0.0;
    st.exact = scalar("_exact") != 0.0;
    st.refactor_next = scalar("_refactor_next") != 0.0;
    st.version = static_cast<std::uint64_t>(scalar("_version"));
    st.krylov_excess = static_cast<int>(scalar("_krylov_excess"));
    st.krylov_first = static_cast<int>(scalar("_krylov_first"));
    st.krylov_failures = static_cast<int>(scalar("_krylov_failures"));
    st.krylov_skip = static_cast<int>(scalar("_krylov_skip"));
    if (st.factorized) {
      const auto m = c.reals.find(key + "_matrix");
      if (m == c.reals.end()) return false;
      st.values = m->second;
    }
    try {
      nt.restore(system, st);
    } catch (const NumericalError&) {
      return false;
    }
    system.set_version(static_cast<std::uint64_t>(sv->second));
    return true;
  }

  void restore(const io::CheckpointData& c, const std::string& file) {
    fbuf_at_u = false;
    bulk_mass_n = -1.0;
    auto real = [&](const char* name, std::vector<double>& dst) {
      auto it = c.reals.find(name);
      if (it == c.reals.end() || it->second.size() != dst.size())
        throw InputError(file, std::string("/checkpoint/") + name +
                                   ": missing or of the wrong length for this scene");
      dst = it->second;
    };
    auto scalar = [&](const char* name) {
      auto it = c.scalars.find(name);
      if (it == c.scalars.end())
        throw InputError(file, std::string("/checkpoint: scalar '") + name + "' missing");
      return it->second;
    };
    real("u", u);
    real("v", v);
    real("a", a);
    real("dissipated", dissipated);
    real("f_ext_n", f_ext_n);
    real("residual_n", residual_n);
    auto it = c.flags.find("broken");
    if (it == c.flags.end() || it->second.size() != broken.size())
      throw InputError(file, "/checkpoint/broken: missing or of the wrong length");
    broken = it->second;
    if (fluid) {
      real("p", p);
      real("pdot", pdot);
      real("eps_v", eps_v);
      real("vdot", vdot);
      if (!vddot.empty()) real("vddot", vddot);
      real("source_n", source_n);
      real("volume_lag", lag);
      flow->update_bonds(broken);
      flow_newton->invalidate();
    }
    if (ff) {
      auto list = [&](const char* name) -> const std::vector<double>& {
        auto f = c.reals.find(name);
        if (f == c.reals.end())
          throw InputError(file, std::string("/checkpoint/") + name + ": missing");
        return f->second;
      };
      const auto& fp = list("fracture_points");
      std::vector<Index> points(fp.size());
      for (std::size_t k = 0; k < fp.size(); ++k) {
        if (!(fp[k] >= 0.0 && fp[k] < static_cast<double>(n_points)) || fp[k] != std::floor(fp[k]))
          throw InputError(file, "/checkpoint/fracture_points: not point indices of this model");
        points[k] = static_cast<Index>(fp[k]);
      }
      pf.assign(points.size(), 0.0);
      pfdot.assign(points.size(), 0.0);
      af.assign(points.size(), 0.0);
      real("p_f", pf);
      real("pdot_f", pfdot);
      real("aperture_f", af);
      ff->update_bonds(broken);
      try {
        ff->set_fracture_points(points);
        ff->set_aperture(af);
      } catch (const Error& e) {
        throw InputError(file, std::string("/checkpoint: fracture state: ") + e.what());
      }
      fracture_mass_n = ff->fracture_water_mass(pf);
      layout.fracture_pressure_unknowns = static_cast<Index>(points.size());
      flow_pattern_version = -1;
    }
    if (fracture) {
      real("bond_energy", bond_energy);
      real("pair_force", pair_force);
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
    // Checkpoints written before time.adaptive existed have no adaptive_k: start at 1.
    adapt_k = c.scalars.count("adaptive_k") ? static_cast<Index>(scalar("adaptive_k")) : 1;
    mech->update_bonds(broken);
    update_preconditioner();
    update_fragments();
    update_mass();  // from the restored p, eps_v (before the Newton state sets the version)
    get_predictor(c, "predictor_u", u_pred);
    u_secant.clear();
    if (const auto d = c.reals.find("secant_u_dt"); d != c.reals.end() && d->second.size() == 1)
      u_secant_dt = d->second[0];
    const std::vector<std::uint8_t> none(static_cast<std::size_t>(n_dofs), 0);
    for (int k = 0;; ++k) {
      const auto sk = c.reals.find("secant_u_s_" + std::to_string(k));
      const auto yk = c.reals.find("secant_u_y_" + std::to_string(k));
      if (sk == c.reals.end() || yk == c.reals.end()) break;
      if (static_cast<Index>(sk->second.size()) != n_dofs || yk->second.size() != sk->second.size())
        throw InputError(file, "/checkpoint/secant_u_s_" + std::to_string(k) +
                                   ": not a displacement vector of this model");
      u_secant.push(sk->second, yk->second, none);
    }
    if (rigid || !get_newton(c, "newton_mech", *newton, *system)) {
      system->bump_version();
      newton->invalidate();
    }
    if (fluid) {
      if (ff) {
        flow_system->pattern();  // the fracture set's pattern, as the flow stage builds it
        auto fresh = std::make_unique<solver::Newton>(flow_newton->options(), *flow_linear);
        fresh->add_times(flow_newton->times());
        flow_newton = std::move(fresh);
        flow_pattern_version = ff->pattern_version();
      }
      if (!get_newton(c, "newton_flow", *flow_newton, *flow_system)) {
        flow_system->bump_version();
        flow_newton->invalidate();
      }
    }
  }

  std::vector<double> damage() const {
    std::vector<double> d(n_points, 0.0);
    const auto& fam = model.family;
    for (Index i = 0; i < n_points; ++i) {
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
    for (Index p : model.sets.at(set))
      for (int c = 0; c < dim; ++c) out[c] += residual_n[p * dim + c];
    return out;
  }
};

Simulation::Simulation(const io::Scene& scene, const io::Model& model, int threads)
    : impl_(std::make_unique<Impl>(scene, model, threads)) {}
Simulation::~Simulation() = default;
const Layout& Simulation::layout() const {
  return impl_->layout;
}
bool Simulation::advance(double dt, std::string* why) {
  return impl_->advance(dt, why);
}
double Simulation::time() const {
  return impl_->t;
}
std::span<const double> Simulation::displacement() const {
  return impl_->u;
}
std::span<const double> Simulation::velocity() const {
  return impl_->v;
}
std::span<const std::uint8_t> Simulation::broken() const {
  return impl_->broken;
}
std::span<const std::uint8_t> Simulation::detached() const {
  return impl_->detached;
}
std::span<const double> Simulation::bond_energy() const {
  return impl_->bond_energy;
}
std::vector<double> Simulation::damage() const {
  return impl_->damage();
}
std::span<const double> Simulation::pressure() const {
  return impl_->p;
}
std::vector<double> Simulation::effective_stress() const {
  const auto& s = *impl_;
  if (s.rigid) return {};
  std::vector<double> out(s.n_points * s.dim * s.dim);
  s.mech->stress(s.u, out);
  return out;
}
std::vector<double> Simulation::saturation() const {
  if (!impl_->fluid) return {};
  std::vector<double> out(impl_->n_points);
  impl_->flow->saturation(impl_->p, out);
  return out;
}
std::vector<double> Simulation::fracture_pressure() const {
  const auto& s = *impl_;
  if (!s.ff) return {};
  std::vector<double> out(s.n_points, std::numeric_limits<double>::quiet_NaN());
  const auto& fp = s.ff->fracture_points();
  for (std::size_t f = 0; f < s.pf.size(); ++f) out[fp[f]] = s.pf[f];
  return out;
}
std::vector<double> Simulation::aperture() const {
  const auto& s = *impl_;
  if (!s.ff) return {};
  std::vector<double> out(s.n_points, 0.0);
  const auto& fp = s.ff->fracture_points();
  for (std::size_t f = 0; f < s.af.size(); ++f) out[fp[f]] = s.af[f];
  return out;
}
Index Simulation::fracture_pressure_unknowns() const {
  return impl_->ff ? impl_->ff->num_fracture_points() : 0;
}
double Simulation::water_balance_error() const {
  return impl_->mass_error;
}
std::span<const double> Simulation::dissipated_energy() const {
  return impl_->dissipated;
}
std::vector<double> Simulation::reaction(const std::string& set) const {
  return impl_->reaction(set);
}
double Simulation::external_work() const {
  return impl_->w_ext;
}
double Simulation::stored_energy() const {
  return impl_->e_stored;
}
double Simulation::kinetic_energy() const {
  return impl_->e_kin;
}
double Simulation::dissipated_energy_total() const {
  return impl_->d_total;
}
Index Simulation::broken_bond_count() const {
  return impl_->broken_count;
}
double Simulation::critical_bond_energy(Index point) const {
  return impl_->wcr[point];
}
const StepReport& Simulation::last_step() const {
  return impl_->last;
}
void Simulation::set_residual_hook(std::function<void(Index, std::span<double>)> hook) {
  impl_->hook = std::move(hook);
}

std::string fragment_warning(Index count, bool inertia) {
  return std::to_string(count) +
         " points are on fragments cut off from every support by broken bonds: no water force "
         "on them" +
         (inertia ? std::string() : std::string("; held in place (quasi-static)"));
}

RunSummary Simulation::run(const RunOptions& options) {
  auto& s = *impl_;
  const auto& scene = s.scene;
  const auto t_start = Clock::now();
  RunSummary summary;
  Observer none;
  Observer& obs = options.observer ? *options.observer : none;

  std::unique_ptr<io::ResultsWriter> writer;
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
    if (!writer) return;
    io::StepData sd;
    sd.step = step_index;
    sd.time = s.t;
    if (wants(io::FieldName::displacement)) sd.fields["displacement"] = {s.u, s.dim};
    if (wants(io::FieldName::velocity)) sd.fields["velocity"] = {s.v, s.dim};
    if (wants(io::FieldName::damage)) sd.fields["damage"] = {s.damage(), 1};
    if (s.fluid && wants(io::FieldName::pressure)) sd.fields["pressure"] = {s.p, 1};
    if (s.fluid && wants(io::FieldName::saturation))
      sd.fields["saturation"] = {this->saturation(), 1};
    if (s.ff && wants(io::FieldName::fracture_pressure))
      sd.fields["fracture_pressure"] = {this->fracture_pressure(), 1};
    if (s.ff && wants(io::FieldName::aperture)) sd.fields["aperture"] = {this->aperture(), 1};
    if (wants(io::FieldName::dissipated_energy) && s.fracture)
      sd.fields["dissipated_energy"] = {s.dissipated, 1};
    if (!s.rigid && wants(io::FieldName::stress))
      sd.fields["stress"] = {this->effective_stress(), s.dim * s.dim};
    if (wants(io::FieldName::broken) || s.fracture) sd.broken = s.broken;
    writer->write_step(sd);
  };

  std::string stages;
  for (const auto& st : s.layout.stages) stages += (stages.empty() ? "" : ", ") + st;
  obs.on_start("stages: " + stages +
               "; unknowns: " + std::to_string(s.layout.displacement_unknowns) + " displacement, " +
               std::to_string(s.layout.pressure_unknowns) + " pressure, " +
               std::to_string(s.layout.fracture_pressure_unknowns) +
               " fracture pressure; points: " + std::to_string(s.n_points) +
               ", bonds: " + std::to_string(s.n_bonds));
  // Degenerate points (design §6.1): reported at the start and whenever their number grows.
  auto degenerate_count = [&]() -> Index {
    return s.rigid ? 0 : static_cast<Index>(s.mech->degenerate_points().points.size());
  };
  auto warn_degenerate = [&](Index count) {
    obs.on_warning(std::to_string(count) +
                   " points have a degenerate shape tensor (too few unbroken or non-coplanar "
                   "bonds): bond-based springs replace their correspondence part");
  };
  Index degenerate_reported = degenerate_count();
  if (degenerate_reported > 0) warn_degenerate(degenerate_reported);
  auto warn_detached = [&](Index count) { obs.on_warning(fragment_warning(count, s.inertia)); };
  Index detached_reported = s.detached_count;
  if (detached_reported > 0) warn_detached(detached_reported);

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
    if (options.output_path.empty()) throw Error("restart needs the results file");
    {
      io::ResultsReader previous(options.output_path);
      s.restore(previous.checkpoint(), options.output_path);
      const auto old = previous.history();
      // Keep the history columns this scene writes, in this scene's order.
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
    }
    writer = io::ResultsWriter::resume(options.output_path, s.step);
    obs.on_warning("restarting from the checkpoint at step " + std::to_string(s.step) +
                   " (t = " + std::to_string(s.t) + " s)");
  } else if (!options.output_path.empty()) {
    writer = std::make_unique<io::ResultsWriter>(options.output_path, s.model,
                                                 io::resolved_scene_yaml(scene));
    write_output(0);
  }
  double& dt = s.dt_current;
  int& level = s.level;  // number of halvings in effect
  int& successes_at_level = s.successes_at_level;
  auto last_checkpoint = Clock::now();
  auto checkpoint = [&](const std::string& note) {
    if (!writer) return;
    // The checkpoint holds the kept factorizations' matrices: a restarted run continues
    // with the same ones, so nothing is invalidated here (bitwise restarts).
    writer->checkpoint(history, s.make_checkpoint(note));
    last_checkpoint = Clock::now();
  };
  // time.adaptive: steps of k base steps (k <= k_max) at cut-back level 0, landing on the
  // output, checkpoint and last steps; the controller (after each accepted step below)
  // grows k by the pressure's error estimate, and a longer step that breaks bonds or
  // misses the tolerance is rejected in advance() and redone shorter.
  const bool adaptive = scene.time.adaptive_max_step > 0.0;
  const Index k_max =
      adaptive
          ? std::max<Index>(
                1, static_cast<Index>(std::floor(scene.time.adaptive_max_step / dt_nominal + 1e-9)))
          : 1;
  if (adaptive && s.fluid) {
    s.pressure_tolerance = scene.time.adaptive_pressure_tolerance;
    if (!(s.pressure_tolerance > 0.0)) {
      double pmax = 0.0;
      for (const double v : s.p) pmax = std::max(pmax, std::abs(v));
      s.pressure_tolerance = 1e-3 * std::max(pmax, 1e3);
    }
  }
  if (adaptive) {
    std::ostringstream os;
    os << "adaptive steps: 1 to " << k_max << " base steps of " << dt_nominal << " s";
    if (s.fluid) os << ", local pressure error <= " << s.pressure_tolerance << " Pa";
    os << "; bonds break only in base steps";
    obs.on_start(os.str());
  }
  while (s.step < n_steps) {
    Index k = 1;  // base steps in this step
    if (adaptive && level == 0) {
      const Index every = std::max<Index>(1, scene.output.every);
      k = std::min(
          {std::max<Index>(1, s.adapt_k), k_max, n_steps - s.step, every - s.step % every});
      if (scene.output.checkpoint_every > 0)
        k = std::min<Index>(k, scene.output.checkpoint_every -
                                   s.step % static_cast<Index>(scene.output.checkpoint_every));
    }
    s.adapt_dt_limit =
        adaptive ? dt_nominal * (1.0 + 1e-9) : std::numeric_limits<double>::infinity();
    const double t_next_grid = std::min(t_end, static_cast<double>(s.step + k) * dt_nominal);
    const double dt_try = k > 1 ? t_next_grid - s.t : std::min(dt, t_next_grid - s.t);
    std::string why;
    const bool ok = s.advance(dt_try, &why);
    if (!ok && k > 1) {
      // A longer step rejected: bonds broke in it (redo at the base step) or its error
      // or a stage failed (halve it, or shrink by the error estimate when there is one).
      ++summary.rejected_steps;
      using Rejected = Impl::Rejected;
      Index next = s.rejected == Rejected::breakage ? 1 : k / 2;
      if (s.rejected == Rejected::pressure_error)
        next = static_cast<Index>(std::floor(
            static_cast<double>(k) * std::max(0.25, 0.8 / std::sqrt(s.rejected_error_ratio))));
      s.adapt_k = std::max<Index>(1, next);
      obs.on_rejected(s.t, static_cast<double>(s.adapt_k) * dt_nominal, why);
      continue;
    }
    if (!ok) {
      ++summary.cutbacks;
      ++level;
      if (level > scene.time.max_cutbacks) {
        // Last good state (restartable) and a failure report, then exit 1.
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
    StepReport rep = s.last;
    rep.cutbacks = level;
    rep.degenerate_points = degenerate_count();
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
    if (rep.detached_points > detached_reported) warn_detached(rep.detached_points);
    detached_reported = std::max(detached_reported, rep.detached_points);
    const bool on_grid = std::abs(s.t - t_next_grid) <= 1e-9 * dt_nominal;
    if (on_grid) {
      s.step += k;
    }
    if (adaptive && level == 0 && on_grid) {
      // The step controller: back to the base step after breakage; otherwise the error
      // ratio r ~ dt^2 of the first-order scheme sets the next k = k 0.8 / sqrt(r) (dry
      // scenes have no time error: r = 0), at most doubling or quartering per step. A step
      // shortened to land on an output step keeps the k it was planned with.
      // A step accepted with its estimate held (accept_pressure_error) keeps its k.
      Index next = 1;
      if (rep.new_broken_bonds == 0) {
        const double r = rep.error_ratio;
        const double grow = r > 0.0 ? std::clamp(0.8 / std::sqrt(r), 0.25, 2.0) : 2.0;
        next = static_cast<Index>(std::floor(static_cast<double>(k) * grow));
        if (k < s.adapt_k && r <= 1.0) next = std::max(next, s.adapt_k);
        if (rep.error_held) next = k;
      }
      s.adapt_k = std::clamp<Index>(next, 1, k_max);
      s.error_retry_t = -1.0;
      if (rep.error_held) ++summary.held_steps;
    }
    rep.step = s.step;
    s.last = rep;
    ++summary.steps;
    summary.newton_iterations += rep.newton_iterations;
    summary.factorizations += rep.factorizations;
    summary.linear_iterations += rep.linear_iterations;
    const auto t_output = Clock::now();
    // History row.
    auto push = [&](const char* name, double value) { history.scalars[name].push_back(value); };
    push("time", s.t);
    push("dt", rep.dt);
    push("step_wall_time", rep.wall_seconds);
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
      const auto& members = s.model.sets.at(rs);
      for (int c = 0; c < s.dim; ++c) {
        double mean = 0.0;
        for (Index p : members) mean += s.u[p * s.dim + c];
        history.scalars["mean_displacement_" + rs + "_" + "xyz"[c]].push_back(
            mean / static_cast<double>(members.size()));
      }
    }
    obs.on_step(rep, t_end);
    if (on_grid && (s.step % scene.output.every == 0 || s.step == n_steps)) write_output(s.step);
    s.phases.output += seconds_since(t_output);
    // Grow back toward the nominal step after two successes at a cut-back level.
    if (level > 0 && ++successes_at_level >= 2) {
      --level;
      dt = std::min(dt_nominal, dt * 2.0);
      successes_at_level = 0;
    }
    if (level == 0) dt = dt_nominal;
    if (options.stop && options.stop->load()) {
      checkpoint("interrupted");
      throw Interrupted("interrupted at step " + std::to_string(s.step) +
                        " (t = " + std::to_string(s.t) + " s); checkpoint written to " +
                        options.output_path + "; continue with --restart " + options.output_path);
    }
    if (s.step < n_steps && on_grid &&
        ((scene.output.checkpoint_every > 0 && s.step % scene.output.checkpoint_every == 0) ||
         (scene.output.checkpoint_minutes > 0 &&
          seconds_since(last_checkpoint) >= 60.0 * scene.output.checkpoint_minutes))) {
      Impl::PhaseTimer pt(s.phases.output);
      checkpoint("periodic");
    }
  }
  if (writer) writer->close(history);
  summary.end_time = s.t;
  summary.broken_bonds = s.broken_count;
  summary.detached_points = s.detached_count;
  summary.wall_seconds = seconds_since(t_start);
  summary.external_work = s.w_ext;
  summary.stored_energy = s.e_stored;
  summary.kinetic_energy = s.e_kin;
  summary.dissipated_energy = s.d_total;
  summary.phases = s.phases;
  if (s.newton) summary.mechanics_times = s.newton->times();
  if (s.flow_newton) summary.flow_times = s.flow_newton->times();
  return summary;
}

std::string RunSummary::Phases::describe(double wall) const {
  std::ostringstream os;
  os << std::fixed << std::setprecision(2);
  auto item = [&](const char* name, double v) { os << name << " " << v << " s, "; };
  if (flow_predictor > 0.0) item("flow predictor", flow_predictor);
  item("mechanical stage", mechanics);
  if (bonds > 0.0) item("bond checks", bonds);
  if (flow > 0.0) item("flow stage", flow);
  item("acceptance", accept);
  item("output", output);
  os << "rest " << wall - (flow_predictor + mechanics + bonds + flow + accept + output) << " s";
  return os.str();
}

}  // namespace ppm::simulation
