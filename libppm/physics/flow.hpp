// Bulk water flow of the mixed points: nonlocal Darcy flow (13)-(15) with the
// dimensionless stabilization of design §6.1, mass-conservative storage with water
// compressibility (design §6.3), the volume-coupling term (99) with the beta3 rate rule
// of design §6.4, and the undrained pressure predictor (69)-(73) of the mechanical stage.
//
// Sign convention (design §6): pressure p positive in compression, suction
// s = max(-p, 0); tension-positive volumetric strain eps_v; sources inflow positive.
//
// Flow stage of step n -> n+1, per point i (units: m^3 of water per point, per unit
// thickness in 2D; i.e. a volume balance multiplied by dt):
//   R_i = V_i { A_n,i [m_i(p_i) - m_i(p_n,i)] + m_i(p_i) dt vdot_i }
//       + dt V_i sum_j rho_ij (Qh_ij - Qh_ji) V_j - dt V_i s_i,
//   m(p) = S(p) (1 + p/K_w)            (water per pore volume, linearized density),
//   A_n  = phi_0 + eps_v,n = J_n phi_n  (pore volume per reference volume, (12) with
//                                        J = 1 + eps_v),
// with Qh = Q / rho_w the volume flow state:
//   Qh_ij = rho omega [ q_i . K_i^-1 xi_ij - c_i R^w_ij ],   q_i = -(k k_r,i / mu) grad Phi_i,
//   grad Phi_i = sum_j rho omega Phi_ij K_i^-1 xi_ij V_j (14),
//   Phi_ij = (p_j - p_i) - rho_w g . xi_ij,  R^w_ij = Phi_ij - grad Phi_i . xi_ij (15),
//   c_i = G_s (kh_b,i / delta) / omegabar0_i,  kh_b,i = k_b,i / rho_w
//       = 6 k k_r,i / (mu pi delta^(dim+1)),  omegabar0 = omega0 / V_H (design §6.1).
// The stabilization enters with a minus sign (the design's Q_stab written as a flux, i.e.
// along -grad Phi): with k_r frozen it is the gradient of the convex energy
// 1/2 sum_i V_i c_i sum_j rho omega (R^w_ij)^2 V_j, so its tangent is symmetric positive
// semidefinite (dissipative). For a linear flux field the divergence term equals div q
// at points whose neighbours all have full families; it is pairwise antisymmetric, so its
// volume-weighted global sum vanishes to round-off.
// This storage is the exact difference of the water mass of water_mass(): for beta3 = 1
// (dt vdot = eps_v,n+1 - eps_v,n) and any p,
//   sum_i rho_w R_i(p) = water_mass(p, eps_n+1) - water_mass(p_n, eps_n)
//                        - dt sum_i rho_w V_i s_i   (to round-off).
// (The brief's form phi_n (S - S_n) + phi_n S (p - p_n)/K_w + S dt vdot differs from it by
// O(p/K_w) and O(eps_v) factors and does not close the balance.)
//
// Points whose shape tensor is degenerate (fewer than dim unbroken bonds, or rcond(K) <
// shape_rcond_min) get no gradient (grad Phi = 0, q = 0) and a bond-based conductance on
// their unbroken bonds instead: Qh_ij = -rho omega kappa_i Phi_ij / |xi_ij|, kappa_i =
// kh_b,i V_H / (2 omega0_i) (half the bond-based conductivity on each side, the analogue of
// the mechanics' fallback springs). Broken bonds carry no bulk flow.
// Dirichlet pressure dofs are the caller's: zero their residual rows and eliminate them
// with linalg::apply_dirichlet (the tangent holds every diagonal).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include "discretization/family.hpp"
#include "discretization/points.hpp"
#include "linalg/csr_matrix.hpp"
#include "material/elastic.hpp"
#include "material/influence.hpp"
#include "material/retention.hpp"

namespace ppm::physics {

/// Water and pore-space data of one material block.
struct FlowMaterial {
  double density = 1000.0;      ///< rho_w [kg/m^3]; one value for every material
  double viscosity = 1.0e-3;    ///< mu_w [Pa s]
  double permeability = 0.0;    ///< intrinsic k [m^2] (>= 0)
  double bulk_modulus = 2.2e9;  ///< K_w [Pa] (> 0, finite)
  double porosity = 0.25;       ///< phi_0 in (0, 1)
  double stabilization = 1.0;   ///< G_s, dimensionless (design §6.1)
  material::Influence influence = material::Influence::constant;
  material::RetentionModel retention = material::SaturatedRetention{};
};

struct FlowOptions {
  double horizon = 0.0;                  ///< delta [m]
  discretization::FamilyOptions family;  ///< periodicity (for bond vectors)
  /// Gravity vector g [m/s^2], e.g. (0, -9.81, 0); zero switches gravity off. The flow
  /// potential is Phi = p - rho_w g . x.
  std::array<double, 3> gravity{0.0, 0.0, 0.0};
  int threads = 1;
  double shape_rcond_min = 1e-6;  ///< as MechanicsOptions::shape_rcond_min
  /// Storage of the flow stage (physics.storage). false (default): the mass-conservative
  /// difference A_n [m(p) - m(p_n)] + m(p) dv of the header. true (`paper`): the paper's
  /// (84), (97), A_n C(p) (p - p_n) + S(p) dv with C = dS/dp + S/K_w, the water's capacity
  /// at the new pressure times its change (Celia et al. 1990's "modified Picard" point: it
  /// does not conserve mass where C varies over the step; the balance error shows it).
  bool paper_storage = false;
  /// Scale of the flow state's stabilization (physics.stabilization): design §6.1's
  /// dimensionless G_s (default) or the paper's (13) as printed (material::StabilizationForm).
  material::StabilizationForm stabilization = material::StabilizationForm::dimensionless;
};

/// Data of one flow stage n -> n+1. Empty spans read as zero.
struct FlowStep {
  double dt = 0.0;                       ///< [s] > 0
  std::span<const double> pressure_n{};  ///< p_n [Pa], one per point (required)
  std::span<const double>
      volumetric_strain_n{};                  ///< eps_v,n (storage weight A_n = phi_0 + eps_v,n)
  std::span<const double> volumetric_rate{};  ///< vdot_n+1 [1/s] (beta3_rate of d eps_v)
  std::span<const double> source{};           ///< s_i [1/s] = water flux [kg/(m^3 s)] / rho_w
  /// Fixed-stress correction of the flow stage (design §6.4, docs/numerics.md): the
  /// skeleton is assumed to relax at fixed total stress, so the volume increment of the
  /// stage is dt vdot_i + c_i (p_i - p~_i) / beta3, c_i = S_n^2 / K_p,i [1/Pa] (K_p the
  /// constrained modulus), p~ the mechanical stage's pressure. Empty: no correction.
  std::span<const double> drained_compliance{};
  std::span<const double> pressure_reference{};  ///< p~_i [Pa] (with drained_compliance)
  double beta3 = 1.0;                            ///< converts the correction to a rate
};

/// Data of the undrained predictor of step n -> n+1 ((69)-(73), design §6.4). Empty spans
/// read as zero except pressure_n.
struct UndrainedStep {
  double dt = 0.0;                                ///< [s] > 0
  double beta3 = 1.0;                             ///< in [0.5, 1]
  std::span<const double> pressure_n{};           ///< p_n [Pa] (required)
  std::span<const double> pressure_rate_n{};      ///< pdot_n [Pa/s]
  std::span<const double> volumetric_strain_n{};  ///< eps_v,n (porosity phi_n by (12))
  std::span<const double> volumetric_rate_n{};    ///< vdot_n [1/s]
  std::span<const double> source_n{};             ///< s_i at t_n [1/s]
  /// The volume-coupling rate vdot_n+1 of (71): false (default) — the beta3 rule of design
  /// §6.4, beta3 dt vdot_n+1 = d eps_v - (1 - beta3) dt vdot_n, so an undrained step gives
  /// p~ - p_n = -S d eps_v / storage for every beta3; true (physics.volume_rate: paper) —
  /// the Newmark velocity (64) with beta1, beta2 and volumetric_acceleration_n (newmark_rate).
  bool newmark_volume_rate = false;
  double beta1 = 0.6, beta2 = 0.6;                      ///< Newmark (64), with newmark_volume_rate
  std::span<const double> volumetric_acceleration_n{};  ///< vddot_n [1/s^2] (newmark_volume_rate)
  /// true (default, used by ppm-solve): the paper's (71), with the flow and source terms
  /// of step n explicitly in the predictor. false: fluid mass fixed during the mechanical
  /// stage — with stiff water the skeleton then barely consolidates (Terzaghi 67 % off at
  /// dt = 0.0025 t_c), kept for studies of the split only.
  bool explicit_flow = true;
  /// With explicit_flow: limit the step-n flux volume beta3 dt D_n (per unit volume) so
  /// that the pressure it gives where the skeleton relaxes drained, p_n - beta3 dt D_n /
  /// (storage + S^2 / K_p), stays within pressure_bounds (the range of p_n and of the
  /// pressure conditions: the maximum principle of diffusion without sources;
  /// physics.flow_predictor: limited, the default). The explicit flux is a forward-Euler
  /// diffusion step: where dt c / l^2 >> 1 for the length l of the pressure's variation (a
  /// pressure condition applied to permeable soil) it moves that many times the water the
  /// step can, and the mechanical stage takes it as a volume change (strains of order 1).
  /// false: (71) as written (physics.flow_predictor: paper).
  bool limit_explicit_flow = true;
  /// 1/K_p per point [1/Pa] (K_p = K + 4G/3, the constrained modulus) for the limiter's
  /// drained storage; empty: the undrained storage alone (a bound on the base pressure).
  std::span<const double> skeleton_compliance{};
  /// [Pa] the limiter's bounds (the caller's min and max over every point's p_n and the
  /// pressure conditions at t_n+1, reduced over ranks).
  double pressure_bounds[2] = {-std::numeric_limits<double>::infinity(),
                               std::numeric_limits<double>::infinity()};
};

/// The beta3 rate rule (69), (82), design §6.4: xdot_n+1 = [dx/dt - (1 - beta3) xdot_n]/beta3.
inline double beta3_rate(double increment, double dt, double beta3, double rate_n) {
  return (increment / dt - (1.0 - beta3) * rate_n) / beta3;
}

/// The Newmark velocity (64) of a scalar, the volume-coupling rate of the paper's (71),
/// (84), (99) taken literally (physics.volume_rate: paper, design §6.4):
/// xdot_n+1 = 2 beta2 / (beta1 dt) dx - (2 beta2/beta1 - 1) xdot_n - dt (beta2/beta1 - 1)
/// xddot_n. From rest an undrained step then sees 2 beta2 beta3 / beta1 times the volume
/// change the beta3 rule gives it (2x for beta1 = beta2 = 0.6, beta3 = 1).
inline double newmark_rate(double increment, double dt, double beta1, double beta2, double rate_n,
                           double acceleration_n) {
  const double r = beta2 / beta1;
  return 2.0 * r / dt * increment - (2.0 * r - 1.0) * rate_n - dt * (r - 1.0) * acceleration_n;
}

/// The volume-coupling rates of a stage, per point: the beta3 rule (beta3_rate) when
/// acceleration_n is empty, else the Newmark rule (64), (65) (physics.volume_rate: paper),
/// which also writes the accelerations. Sizes: rate_n, rate as increment; the
/// accelerations too when used.
void volume_rates(std::span<const double> increment, double dt, double beta1, double beta2,
                  double beta3, std::span<const double> rate_n,
                  std::span<const double> acceleration_n, std::span<double> rate,
                  std::span<double> acceleration);

/// The Newmark acceleration (65) of a scalar: xddot_n+1 = 2/(beta1 dt^2) dx - 2/(beta1 dt)
/// xdot_n - (1/beta1 - 1) xddot_n.
inline double newmark_acceleration(double increment, double dt, double beta1, double rate_n,
                                   double acceleration_n) {
  return 2.0 / (beta1 * dt * dt) * increment - 2.0 / (beta1 * dt) * rate_n -
         (1.0 / beta1 - 1.0) * acceleration_n;
}

/// Porosity (12) with J = 1 + eps_v (small strain): phi = 1 - (1 - phi_0)/(1 + eps_v).
inline double porosity(double phi0, double eps_v) {
  return 1.0 - (1.0 - phi0) / (1.0 + eps_v);
}

/// One scratch set per object: concurrent calls on one object are not allowed.
class Flow {
 public:
  /// `material_of_point[i]` indexes `materials`. Keeps references to points and family
  /// (they must outlive it). Throws InputError on bad parameters (documented ranges,
  /// differing water densities).
  Flow(const discretization::Points& points, const discretization::Family& family,
       std::vector<FlowMaterial> materials, std::vector<std::int32_t> material_of_point,
       FlowOptions options);
  ~Flow();
  Flow(Flow&&) noexcept;
  Flow& operator=(Flow&&) noexcept;

  int dim() const;
  Index num_points() const;
  Index num_dofs() const;  ///< one pressure per point

  /// Sets the bond state (1 = broken, pre-cut included; the constructor starts from
  /// family.precut) and recomputes shape tensors. Returns the degenerate points.
  const std::vector<Index>& update_bonds(std::span<const std::uint8_t> broken);
  const std::vector<Index>& degenerate_points() const;

  /// R(p) of the flow stage (header comment) into r (length N).
  void residual(std::span<const double> p, const FlowStep& step, std::span<double> r) const;

  /// Fixed pattern of the tangent: the 2 delta stencil (block 1, every bond, broken
  /// included), values zero. Built once, on first use.
  const linalg::CsrMatrix& tangent_pattern() const;

  /// Exact dR/dp at p (k_r(p), S(p) and their derivatives included) into `a`, which must
  /// have tangent_pattern(). Not symmetric in general (use a general solver).
  void tangent(std::span<const double> p, const FlowStep& step, linalg::CsrMatrix& a) const;

  /// The tangent's product without assembling it (the tangent-linear of residual()):
  /// linearize() keeps the state at (p, step) -- a copy, so residual calls in between do
  /// not disturb it -- and tangent_product() then gives out = (dR/dp) v (length N each) in
  /// one delta pass and a gather, about one residual's cost instead of the 2 delta
  /// assembly. The same numbers as tangent()'s matrix times v, to round-off. The step's
  /// spans must stay valid until the last product.
  void linearize(std::span<const double> p, const FlowStep& step) const;
  void tangent_product(std::span<const double> v, std::span<double> out) const;

  /// The short-bond conductance matrix that preconditions the flow stage's GMRES where the
  /// 2 delta tangent is too dense to factorize (3D; docs/numerics.md, "Flow
  /// preconditioner"), at the linearize() state. `sub` is a sub-family of the bonds within
  /// a short radius (discretization::sub_family, `parent` its bonds' indices in the
  /// family; a sub bond carries flow when its parent is unbroken):
  ///   M_ii = storage diagonal_i + sum_k c_k,  M_ij = -c_k,
  ///   c_k = dt V_i V_j (kappa_i + kappa_j) / |xi_k|,  kappa_i = dim lambda_i /
  ///   sum_(k of i) |xi_k| V_j  (lambda = k k_r / mu),
  /// a bond-based Laplacian calibrated on the lattice to reproduce div(lambda grad p) for
  /// quadratic p at interior points, as the tangent does. Symmetric; positive definite with
  /// storage. conductance_pattern(sub): sub's one-hop pattern, diagonal included.
  linalg::CsrMatrix conductance_pattern(const discretization::Family& sub) const;
  void conductance_matrix(const discretization::Family& sub, std::span<const Index> parent,
                          linalg::CsrMatrix& a) const;

  /// Divergence term D_i = sum_j rho (Qh_ij - Qh_ji) V_j [1/s] at p (equals div q for a
  /// linear flux field at deep-interior points).
  void divergence(std::span<const double> p, std::span<double> out) const;

  /// Nonlocal potential gradient grad Phi_i [Pa/m] (N x dim, point-major); 0 at degenerate
  /// points.
  void potential_gradient(std::span<const double> p, std::span<double> out) const;

  /// Darcy flux q_i = -(k k_r / mu) grad Phi_i [m/s] (N x dim); 0 at degenerate points.
  void flux(std::span<const double> p, std::span<double> out) const;

  /// Water mass sum_i rho_w (phi_0 + eps_v,i) S(p_i) (1 + p_i/K_w) V_i [kg] (per unit
  /// thickness in 2D), i.e. rho_w J phi S (1 + p/K_w) V_0 with (12) and J = 1 + eps_v;
  /// empty eps_v reads as zero. Serial sum in point order (deterministic).
  double water_mass(std::span<const double> p, std::span<const double> eps_v) const;

  /// S_r(p_i) per point.
  void saturation(std::span<const double> p, std::span<double> out) const;

  /// Porosity (12) per point from eps_v (empty: phi_0).
  void porosity(std::span<const double> eps_v, std::span<double> out) const;

  /// Undrained predictor as an affine function of the volumetric-strain increment:
  /// p~_i = base_i + slope_i d eps_v,i, from
  ///   phi_n (C_n + S_n/K_w) (p~ - p_n)
  ///     = -S_n [d eps_v - (1 - beta3) dt vdot_n] - beta3 dt (D_n - s_n)
  ///       + (1 - beta3) dt phi_n (C_n + S_n/K_w) pdot_n,
  /// ((71), (73) with the design's storage and the rate rule of §6.4), C = dS/dp, D_n the
  /// divergence term at p_n with the current bonds. For an affine compression with no flow
  /// from rest (or with consistent undrained rates) p~ - p_n = -S_n d eps_v /
  /// [phi_n (C_n + S_n/K_w)] for every beta3. slope_i = d p~_i / d eps_v,i =
  /// -S_n / [phi_n (C_n + S_n/K_w)]. Throws NumericalError when a storage coefficient is
  /// not positive. Dirichlet points: the caller overrides p~ there.
  void undrained_coefficients(const UndrainedStep& step, std::span<double> base,
                              std::span<double> slope) const;

  /// p~ and d p~/d eps_v for a given increment d eps_v (undrained_coefficients, evaluated).
  void predictor(const UndrainedStep& step, std::span<const double> deps_v,
                 std::span<double> p_tilde, std::span<double> dp_deps) const;

  /// The water load of the mechanics (physics::WaterLoad) at the predicted pressure:
  /// sp_i = S(p~_i) p~_i [Pa] and dsp_i = d(S p~)/d eps_v = (S + p~ C) dp~/d eps_v [Pa].
  void saturation_pressure(std::span<const double> p_tilde, std::span<const double> dp_deps,
                           std::span<double> sp, std::span<double> dsp) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ppm::physics
