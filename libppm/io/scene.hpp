// The scene file (design §4): parsed once into these typed structs and validated
// completely before anything is allocated. Every key, its default and its range are
// documented in docs/scene.md; the parser (scene.cpp) is table-driven so each
// capability adds its keys in one place. SI units throughout.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/error.hpp"
#include "core/expression.hpp"
#include "core/types.hpp"
#include "discretization/domain.hpp"
#include "discretization/selector.hpp"
#include "material/elastic.hpp"

namespace ppm::io {

/// Where a value came from in the scene file (for messages after parsing).
struct SourceLocation {
  int line = 0;
  int column = 0;
};

// ---------------------------------------------------------------- geometry
struct GmshDomain {
  std::string file;  ///< .geo / .msh / .step / .brep, relative to the scene file
};
using DomainSpec = std::variant<discretization::Domain, GmshDomain>;

struct CrackSpec {
  std::string name;
  std::vector<Vec3> polyline;  ///< 2D polyline
  std::vector<Vec3> polygon;   ///< 3D planar polygon
  std::string gmsh_physical;   ///< crack from a gmsh physical curve/surface
};

/// A node set: a primitive selector, a gmsh physical group, or a union/difference
/// of other sets (by name).
struct SetSpec {
  std::string name;
  std::optional<discretization::Selector> selector;
  std::string gmsh_physical;
  std::vector<std::string> union_of;
  std::vector<std::string> minus;  ///< difference: (selector or union_of) minus these
  SourceLocation where;
};

struct LayerSpec {
  discretization::Side side = discretization::Side::y_max;
  double thickness = 0.0;  ///< 0 -> horizon
  std::string set;         ///< name of the node set the layer's points form
};

struct RegionSpec {
  std::string material;
  std::optional<discretization::Selector> selector;  ///< points inside -> this material
  std::string gmsh_physical;
};

struct GeometrySpec {
  DomainSpec domain;
  double spacing = 0.0;        ///< d [m]
  double horizon_ratio = 3.0;  ///< m = delta/d
  Vec3 origin{0, 0, 0};        ///< lattice origin
  std::array<bool, 3> periodic{false, false, false};
  std::vector<CrackSpec> cracks;
  std::vector<SetSpec> sets;  ///< in file order
  std::vector<LayerSpec> layers;
  std::vector<RegionSpec> regions;  ///< default: every point gets the first material
  double horizon() const { return horizon_ratio * spacing; }
};

// ---------------------------------------------------------------- materials
enum class RetentionModel { van_genuchten, gardner };

struct RetentionSpec {
  RetentionModel model = RetentionModel::van_genuchten;
  double n = 2.0;            ///< van Genuchten n (> 1)
  double air_entry = 1.0e4;  ///< s_a [Pa]
  double residual_saturation = 0.0;
  double saturated_saturation = 1.0;
  double gardner_alpha = 0.0;  ///< alpha_p [1/Pa] (Gardner)
};

struct FluidSpec {
  double density = 1000.0;      ///< rho_w [kg/m^3]
  double viscosity = 1.0e-3;    ///< mu_w [Pa s]
  double permeability = 0.0;    ///< intrinsic k [m^2]
  double bulk_modulus = 2.2e9;  ///< K_w [Pa]
  double stabilization = 1.0;   ///< G for the flow state, dimensionless (§6.1)
  RetentionSpec retention;
};

enum class BreakageRule { tensile, paper };  ///< design §6.2
enum class CriticalEnergySource { energy_release_rate, toughness };

struct FractureSpec {
  double energy_release_rate = 0.0;   ///< G_c [J/m^2]
  double toughness = 0.0;             ///< K_Ic [Pa sqrt(m)] (alternative to G_c, (41)-(42))
  bool calibrate_on_lattice = false;  ///< scale w_cr by the lattice count (§6.2)
  BreakageRule rule = BreakageRule::tensile;
  std::optional<double> damage_threshold;  ///< phi_cr; default phi_cr(m) (§6.2)
};

struct MaterialSpec {
  std::string name;
  material::MechanicalModel model;  ///< moduli, stabilization, influence, strain measure
  double solid_density = 2000.0;    ///< rho_s [kg/m^3]
  double porosity = 0.0;            ///< phi_0
  std::optional<FractureSpec> fracture;
  std::optional<FluidSpec> fluid;
  SourceLocation where;
};

// ---------------------------------------------------------------- physics
enum class FluidPhysics { none, saturated, unsaturated };
/// Fractional-step split (design §6.3, §6.4, docs/numerics.md):
/// undrained — Algorithm 1: undrained mechanical stage with the predictor (71)-(73) (the
///   step-n flux in it), then the flow stage at the mechanical stage's volume; stable
///   for every coupling strength, but with stiff water (M >> K_p) early consolidation
///   lags (Terzaghi 12 % off at T_v = 0.05, dt = 0.0025 t_c);
/// fixed_stress — mechanics at the latest pressure, then a flow stage in which the
///   skeleton relaxes at fixed total stress (volume change + S^2 (p - p_ref)/K_p),
///   iterated to solver.coupling.rtol: the fully implicit (monolithic backward-Euler)
///   answer, for consolidation with stiff water;
/// drained — mechanics at the frozen pressure p_n, then the flow stage at that volume
///   (stable only for tau = b^2 M / K_dr < 1; for comparison only).
enum class SplitScheme { undrained, drained, fixed_stress };

/// Retention of the fracture space (physics.fracture_retention; design §6.3, issue 4):
/// capillary — air enters an open fracture at the Young-Laplace entry suction of its
///   aperture, 2 gamma / a_f (the material's curve with its suction scale replaced);
/// paper — the material's retention curve as is ((59), (16)).
enum class FractureRetentionRule { capillary, paper };

/// Fracture pressure the mechanical stage sees (physics.fracture_predictor; issue 4):
/// implicit — at each trial displacement, p~_f from each fracture point's local water
///   balance over the step: storage at the trial aperture a_f(u) and leak-off to its bulk
///   (at p_w,n) implicit, the along-crack flow of t_n explicit
///   (FractureFlow::undrained_fracture), with its tangent through a_f(u). The fracture
///   pressure thus answers the trial opening inside the mechanical Newton instead of one
///   step later;
/// explicit — the paper's (72), (74), p~_f = p_f,n + dt pdot_f,n, fixed during the stage
///   (a lag like the drained split's: unstable when crack compliance x fracture stiffness
///   is large, issue 4).
/// Only the undrained split uses it; drained and fixed_stress show p_f,n / the iterate.
enum class FracturePredictor { implicit, explicit_rate };

/// Bonds that carry the fracture water force (physics.fracture_force; issue 4):
/// crossing (default) — every broken bond with a fracture-point end (the rows behind the
///   fracture points take their fracture neighbour's S_f p_f), so a pressurized crack gets
///   31/34 of its pressure's traction at m = 3 (Sneddon within ~20 %);
/// paper — Gamma_force of design §6.2 (both ends fracture points, the bond broken): only
///   the crossing bonds between the first rows, 5/34 of the traction at m = 3.
enum class FractureForce { crossing, paper };

/// The step-n flux in the undrained split's predictor (71) (physics.flow_predictor):
/// limited (default) — the pressure the flux alone gives where the skeleton relaxes
///   drained, p_n - beta3 dt D_n / (storage + S^2/K_p), kept within the range of every
///   p_n and the pressure conditions (physics::UndrainedStep::limit_explicit_flow), so a
///   step with dt k M / (mu d^2) >> 1 does not show the mechanics GPa pressures;
/// paper — (71) as written.
enum class FlowPredictor { limited, paper };

/// Storage of the flow stage (physics.storage, design §6.3): conservative (default) — the
/// water-mass difference, which closes the balance to the Newton tolerance; paper — the
/// capacity form of (84), (97), C(p_n+1) (p_n+1 - p_n), for comparison (its balance error
/// is recorded, and does not reject the step).
enum class StorageForm { conservative, paper };

/// Scale of the fracture transmissivity and storage (physics.fracture_scale, design §6.3):
/// band (default) — a_f/h_b, so a band of fracture points carries the cubic law once;
/// paper — 1, the paper's (56), (60) taken literally (the whole point volume gets the
/// fracture's permeability a^2/12 and storage phi = 1).
enum class FractureScaleRule { band, paper };

/// The volume-coupling rate of the undrained predictor (71) and the flow stage (84), (99)
/// (physics.volume_rate, design §6.4): beta3 (default) — the pressure's rule, beta3 dt
/// vdot_n+1 = d eps_v - (1 - beta3) dt vdot_n, exact for an undrained step at every beta3;
/// paper — the Newmark velocity (64) with time.beta1, beta2 (the first undrained step then
/// sees 2 beta2 beta3 / beta1 times its volume change; its balance error is recorded, and
/// does not reject the step).
enum class VolumeRateRule { beta3, paper };

/// The aperture a_f of a fracture point (physics.aperture, design §6.2): normal (default) —
/// the mean displacement jump of its broken bonds projected on the crack normal estimated
/// from them (a uniform opening w gives w); paper — (43)-(44), the mean over its broken bonds
/// of c = |Y| cos psi - |xi| (the jump along each bond: a uniform opening w gives w times the
/// bonds. mean |cos| to the normal, 0.774 at m = 3 in 2D).
enum class ApertureChoice { normal, paper };

/// The water force on the skeleton (physics.water_force, design §6.1): consistent (default)
/// — T_w = omega p_w K^-1 xi on every bond, total T - S_r T_w, so the zero-total-stress
/// state cancels bond by bond; paper — (46), (49), (52) as printed: the opposite sign, and
/// the ordinary kernel (dim omega |xi|/m_v) p xi/|xi| on broken bonds
/// (physics::MechanicsOptions::paper_water_force; small strain only).
enum class WaterForceRule { consistent, paper };

struct PhysicsSpec {
  FluidPhysics fluid = FluidPhysics::none;
  bool fracture_flow = false;
  bool inertia = false;
  bool rigid_skeleton = false;  ///< flow only, no displacement unknowns
  SplitScheme split = SplitScheme::undrained;
  FractureRetentionRule fracture_retention = FractureRetentionRule::capillary;
  FracturePredictor fracture_predictor = FracturePredictor::implicit;
  FractureForce fracture_force = FractureForce::crossing;
  FlowPredictor flow_predictor = FlowPredictor::limited;
  StorageForm storage = StorageForm::conservative;
  FractureScaleRule fracture_scale = FractureScaleRule::band;
  /// physics.stabilization (design §6.1): dimensionless (default) or paper ((7), (13) as
  /// printed, G with units); material::StabilizationForm.
  material::StabilizationForm stabilization = material::StabilizationForm::dimensionless;
  VolumeRateRule volume_rate = VolumeRateRule::beta3;
  ApertureChoice aperture = ApertureChoice::normal;
  /// physics.aperture_floor: the residual aperture of a closed fracture in the flow, a_f >=
  /// aperture_floor * d (physics::FractureFlowOptions::aperture_floor; docs/numerics.md).
  double aperture_floor = 1e-4;
  WaterForceRule water_force = WaterForceRule::consistent;
  Vec3 gravity{0, 0, 0};  ///< [m/s^2]
};

struct InitialSpec {
  double effective_stress = 0.0;   ///< isotropic sigma'_0 [Pa] (tension positive)
  double pore_pressure = 0.0;      ///< p_w0 [Pa]
  std::optional<double> suction;   ///< s_0 [Pa]; sets p_w0 = -s_0
  bool zero_total_stress = false;  ///< derive sigma'_0 = -S(s_0) s_0 (§6.3)
};

// ---------------------------------------------------------------- boundary conditions
/// One entry of boundary_conditions. Exactly one kind of value is set.
struct BoundaryConditionSpec {
  std::string set;
  /// Prescribed displacement per component (x, y, z); unset components are free.
  std::array<std::optional<Expression>, 3> displacement;
  /// Prescribed force density per component [N/m^3].
  std::array<std::optional<Expression>, 3> force_density;
  std::optional<Expression> pressure;           ///< Dirichlet water pressure [Pa]
  std::optional<Expression> water_flux;         ///< [kg/(m^3 s)] through a layer, inflow positive
  std::optional<Expression> fracture_pressure;  ///< prescribed fracture pressure [Pa]
  /// Injection into the fracture space of the set's fracture points [kg/(m^3 s)] per point
  /// volume, inflow positive (fluid-driven fracture; points that are not, or not yet,
  /// fracture points receive nothing).
  std::optional<Expression> fracture_injection;
  SourceLocation where;
};

// ---------------------------------------------------------------- time, solver, output
struct TimeSpec {
  double end = 1.0;                 ///< [s]
  double step = 1.0;                ///< Delta t [s]
  double beta1 = 0.6, beta2 = 0.6;  ///< Newmark (63)-(65), beta1 >= beta2 >= 0.5
  double beta3 = 1.0;               ///< pressure rule, >= 0.5
  int max_cutbacks = 6;             ///< halvings of a failing step
  bool staggered = false;           ///< re-solve after bonds break until none breaks
  int max_staggered = 50;
  /// time.adaptive (design §6.4; docs/numerics.md, "Adaptive time steps"): 0 = fixed
  /// steps. Otherwise each step spans k base steps, 1 <= k <= max_step / step, k grown or
  /// shrunk by the pressure's local error estimate, back to 1 whenever bonds break (a longer
  /// step that breaks bonds is redone at the base step), and every step lands on the
  /// output and checkpoint steps of the base grid. Quasi-static scenes only.
  double adaptive_max_step = 0.0;            ///< [s], a multiple of step (rounded down)
  double adaptive_pressure_tolerance = 0.0;  ///< [Pa]; 0: 1e-3 max(max |p_0|, 1 kPa)
};

enum class LinearSolverChoice {
  automatic,
  cholmod,
  umfpack,
  cg,
  gmres,
  pcg_bond,
  cholmod_symmetric
};
/// The flow stage's linear solves (solver.flow_linear): auto = conductance in 3D, umfpack
/// in 2D; umfpack = the 2 delta tangent factorized (GMRES on the kept factorization with
/// the exact product); conductance = GMRES on the exact product preconditioned by the
/// short-bond conductance matrix (Flow::conductance_matrix, pcg_bond_radius).
enum class FlowLinearChoice { automatic, umfpack, conductance };

/// solver.preconditioner: of the Krylov solvers (linear: cg / gmres) in distributed runs
/// (PETSc, docs/parallel.md): auto = GAMG (rigid-body near null space), gamg, hypre
/// (BoomerAMG), jacobi, none. The single-process path honours only auto (its cg/gmres use
/// ILUT); ppm-solve refuses another value there with exit 2.
enum class PreconditionerChoice { automatic, gamg, hypre, jacobi, none };

/// solver.factorization.reuse: when Newton refactorizes (solver/newton.hpp).
enum class FactorizationReuseChoice { krylov, exact, none };

/// solver.newton.predictor: the initial guess of each stage's Newton (solver/predictor.hpp).
enum class PredictorChoice { none, linear, quadratic };

struct SolverSpec {
  double rtol = 1e-6;  ///< Newton relative tolerance
  double atol = 0.0;   ///< absolute floor; 0 -> 1e-10 * reference residual scale
  int max_iterations = 25;
  bool line_search = true;
  PredictorChoice predictor = PredictorChoice::quadratic;
  /// solver.newton.secant_memory: pairs of earlier steps' corrections kept to move the
  /// mechanical Newton's start by a least-squares secant step (solver::SecantMemory).
  int secant_memory = 4;
  LinearSolverChoice linear = LinearSolverChoice::automatic;
  FlowLinearChoice flow_linear = FlowLinearChoice::automatic;
  double linear_rtol = 1e-10;
  PreconditionerChoice preconditioner = PreconditionerChoice::automatic;
  FactorizationReuseChoice reuse = FactorizationReuseChoice::krylov;
  int refactorize_after = 20;  ///< krylov reuse: GMRES iterations before refactorizing
  bool matrix_free = true;     ///< krylov reuse: the mechanical GMRES differences the residual
  /// linear: pcg_bond: the preconditioner's bond stiffness keeps the bonds no longer than
  /// this many lattice spacings (the whole family from delta / d on); also the bonds of
  /// flow_linear: conductance.
  double pcg_bond_radius = 1.75;
  int coupling_max_iterations = 50;  ///< fixed_stress split: passes per step
  double coupling_rtol = 1e-6;       ///< max |p_k+1 - p_k| / max(|p|, p_scale)
  /// A flow stage whose converged water balance is off by more than this (relative to the
  /// water mass) rejects the step (cut back): a converged Newton does not prove the water
  /// is conserved when the fracture set or the load changed inside the step.
  double max_water_balance_error = 1e-4;
  int threads = 0;  ///< 0 -> all cores
};

enum class FieldName {
  displacement,
  velocity,
  pressure,
  fracture_pressure,
  damage,
  saturation,
  dissipated_energy,
  aperture,
  broken,
  stress
};

struct OutputSpec {
  int every = 1;  ///< write a step every N time steps (the last one always)
  std::vector<FieldName> fields;
  int checkpoint_every = 0;  ///< steps; 0 -> only at the end
  double checkpoint_minutes = 10.0;
};

/// The whole scene.
struct Scene {
  int version = 1;
  int dimension = 2;
  GeometrySpec geometry;
  std::vector<MaterialSpec> materials;  ///< in file order; region index = position
  PhysicsSpec physics;
  InitialSpec initial;
  std::vector<BoundaryConditionSpec> boundary_conditions;
  TimeSpec time;
  SolverSpec solver;
  OutputSpec output;

  std::string file;  ///< path of the scene file ("" for an embedded scene)
  std::string text;  ///< the original text
  /// Non-fatal remarks (a value off by orders of magnitude for its quantity), as
  /// `file:line:col: key: message`.
  std::vector<std::string> warnings;

  const MaterialSpec* find_material(const std::string& name) const;
};

/// Parses and validates a scene. Throws ppm::InputError listing every problem found,
/// each as file:line:col: key: message (unknown keys with a did-you-mean hint, wrong
/// types, missing values, out-of-range values, dangling references).
Scene parse_scene_text(const std::string& text, const std::string& file_name);
Scene load_scene(const std::string& path);

/// The resolved scene, every default filled in, as YAML that parse_scene_text accepts
/// again (round trip) — printed by `ppm-solve --check` and stored in the results.
std::string resolved_scene_yaml(const Scene& scene);

std::string to_string(FieldName f);

}  // namespace ppm::io
