// Fracture flow of the mixed points (paper (50)-(62), (68), (72), (74), (85)-(90),
// (94)-(102), Algorithms 3 and 4; design §6.2, §6.3), solved together with the bulk flow
// of physics::Flow as one system (87): unknowns x = [p (N bulk pressures); p_f (P_f
// fracture pressures)], the fracture pressures numbered compactly over the fracture points
// in the order they became fracture points (ascending point index within one update).
//
// Sign convention as flow.hpp: pressure positive in compression, sources inflow positive.
//
// Fracture points (Algorithm 3, design §6.2): damage phi_i = 1 - sum_j rho omega V_j /
// omega0_i (38) (omega0 over all bonds); a point becomes a fracture point, irreversibly,
// when phi_i >= phi_cr. Default phi_cr(m): the midpoint of the first- and second-row damage
// of a straight lattice crack (straight_crack_row_damage), computed at set-up for the
// scene's lattice and influence function; 0.5 is the paper's value (pass it explicitly).
// Gamma_flow(b) = both ends fracture points; Gamma_force(b) = Gamma_flow(b) and b broken.
//
// Aperture (design §6.2): at a fracture point, the normal opening — the mean of
// (eta . n) sign(xi . n) over its broken bonds, eta = u_j - u_i, n the crack normal
// estimated from those bonds (their mean direction when they lie on one side, else the
// principal axis of sum xi^ (x) xi^). ApertureRule::paper: the mean of (43),
// c = |Y| cos psi - |xi|. The flow uses a_f = flow_aperture(aperture) >= aperture_floor d
// (a C1 blend of the floor and the raw aperture).
//
// Flow stage residual of fracture unknown f at point i (m^3 of water, the bulk's units):
//   R_f = V_i [m_f(p_f, a_f) - m_f,n] + dt V_i sum_j Gamma (Qh_f,ij - Qh_f,ji) V_j
//         - dt L_i - dt V_i s_f,
//   m_f(p, a) = c(a) S_f(p, a) (1 + p/K_w)   fracture water per point volume (S_f of the
//   FractureRetention rule: the capillary default depends on a_f, the paper rule does not),
//   c(a) = a/h_b (FractureScale::band, default) or 1 (FractureScale::paper: phi = 1),
// m_f,n = m_f(p_f,n, a_f,n): the storage term is the exact difference of fracture water,
// so it holds the storage c (dS_f/dp_f (1 + p/K_w) + S_f/K_w) dp_f and the opening-rate
// term S_f da_f/h_b (design §6.3). A point that became a fracture point in this step
// (FractureStep::created) takes its fracture water V_i m_f,n from its own bulk: its bulk
// row gains + V_i m_f,n (p_f,n = p_w,n is the caller's start value, design §6.3).
// Fracture flow states (57), (58), (61), (62) with the pseudo-inverse of the fracture shape
// tensor Kf_i = sum_Gamma omega xi (x) xi V_j (the along-crack gradient of a band only one
// or two rows wide): wf_b = omega Kf_i^+ xi, grad Phi_f,i = sum_Gamma Phi_f,b wf_b V_j,
// Phi_f,b = p_f,j - p_f,i - rho_w g . xi,
//   Qh_f,b = -T_i grad Phi_f,i . wf_b - omega cf_i (Phi_f,b - grad Phi_f,i . xi),
//   T_i = c(a_f,i) k_rf(p_f,i) a_f,i^2 / (12 mu)   (cubic law (60), relative permeability
//                                                   (59) of the fracture retention),
//   cf_i = G_s 6 T_i / (pi delta^(dim+2)) V_H / omega0_i  (the bulk's stabilization with the
//                                                   fracture mobility, design §6.1).
// With the band scale, a straight band of h_b/d rows then carries a_f^3/(12 mu) grad p per
// unit crack width once (design §6.3).
// Leak-off (55), (100), volume rate from the bulk into the fracture of point i:
//   L_i = A (k k_r,up / mu) (p_w,i - p_f,i) / l_x,  A = d^(dim-1), l_x = d/2,
// k_r,up the bulk material's relative permeability at the upstream pressure max(p_w, p_f).
// The bulk row i gains + dt L_i (the bulk loses it), the fracture row - dt L_i.
// Water mass: bulk (Flow::water_mass) + sum_f rho_w V_i m_f(p_f, a_f).
// Fracture water force (50)-(52), (94), design §6.1: on Gamma_force bonds the mechanics'
// water kernel takes S_f p_f of the bond's own end instead of S_r p_w
// (physics::WaterLoad::fracture_bond / fracture_saturation_pressure), same kernel and sign.
// Predictor (72), (74): p~_f = p_f,n + dt pdot_f,n.
// Dirichlet fracture pressures are the caller's: zero their residual rows and eliminate
// them with linalg::apply_dirichlet (every diagonal is in the pattern).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "discretization/family.hpp"
#include "discretization/points.hpp"
#include "linalg/csr_matrix.hpp"
#include "material/influence.hpp"
#include "material/retention.hpp"
#include "physics/flow.hpp"

namespace ppm::physics {

/// Fracture transmissivity and storage scale (design §6.3).
enum class FractureScale {
  band,   ///< a_f / h_b (default): a band of fracture points carries the cubic law once
  paper,  ///< 1: the paper's (56), (60) taken literally
};

/// Retention of the fracture space (design §6.3; issue 4).
enum class FractureRetention {
  /// Default: air enters an open fracture at the capillary entry suction of its aperture
  /// (Young-Laplace for a slot, s_e = 2 gamma / a_f): the retention curve with its suction
  /// scale s_ref (van Genuchten s_a, Gardner 1/alpha) replaced by s_e, i.e.
  /// S_f(p, a_f) = S(lambda p), lambda = a_f s_ref / (2 gamma).
  capillary,
  paper,  ///< the retention curve of the material as is ((59) with (16))
};

/// Aperture per fracture point (design §6.2).
enum class ApertureRule {
  normal_opening,  ///< mean displacement jump of broken bonds on the estimated normal
  paper,           ///< mean of (43) over broken bonds (44)
};

/// Damage of the first and second row of points next to a straight crack between two
/// lattice rows (normal along the last axis, full families, omega-weighted as (38)).
struct StraightCrackDamage {
  double first_row = 0.0;
  double second_row = 0.0;
  /// Damage per row r = 0, 1, ... (row r sits (r + 1/2) d from the crack) until it is 0.
  std::vector<double> rows;
};
StraightCrackDamage straight_crack_row_damage(
    int dim, double horizon_ratio, material::Influence influence = material::Influence::constant);

/// Default phi_cr(m) (design §6.2): (first_row + second_row) / 2.
double default_damage_threshold(int dim, double horizon_ratio,
                                material::Influence influence = material::Influence::constant);

/// h_b: the thickness of the band of fracture points of a straight lattice crack, i.e.
/// 2 x (rows r with damage >= phi_cr) x spacing, at least the spacing (2d at m = 3 with
/// the default phi_cr).
double straight_crack_band_thickness(int dim, double horizon_ratio, material::Influence influence,
                                     double damage_threshold, double spacing);

struct FractureFlowOptions {
  double horizon = 0.0;                          ///< delta [m]
  discretization::FamilyOptions family;          ///< periodicity (for bond vectors)
  std::array<double, 3> gravity{0.0, 0.0, 0.0};  ///< as FlowOptions::gravity
  int threads = 1;
  /// phi_cr; negative: default_damage_threshold of the lattice and material 0's influence.
  double damage_threshold = -1.0;
  /// h_b [m]; non-positive: straight_crack_band_thickness at set-up.
  double band_thickness = 0.0;
  FractureScale scale = FractureScale::band;
  ApertureRule aperture_rule = ApertureRule::normal_opening;
  /// a_f >= aperture_floor * d in the flow (keeps storage and transmissivity positive; the
  /// scene's physics.aperture_floor, docs/numerics.md "Aperture floor").
  double aperture_floor = 1e-4;
  /// Eigenvalues of Kf below pinv_rcond * lambda_max are dropped by the pseudo-inverse.
  double pinv_rcond = 1e-8;
  /// Retention curve of the fracture space; empty: the point's material retention ((59), (16)).
  std::optional<material::RetentionModel> retention;
  /// How the curve applies to the fracture space (FractureRetention).
  FractureRetention retention_rule = FractureRetention::capillary;
  /// gamma [N/m] of the capillary rule (water-air, 20 C, zero contact angle).
  double surface_tension = 0.0728;
};

/// Fracture data of one flow stage n -> n+1 (one value per fracture unknown). Empty spans
/// read as zero (created: none).
struct FractureStep {
  std::span<const double> pressure_n{};     ///< p_f,n [Pa] (required when P_f > 0)
  std::span<const double> aperture_n{};     ///< a_f,n [m] as used by the flow (floored)
  std::span<const std::uint8_t> created{};  ///< 1: became a fracture point this step
  std::span<const double> source{};         ///< s_f [1/s], injection per point volume
};

/// One scratch set per object: concurrent calls on one object are not allowed.
class FractureFlow {
 public:
  /// Same materials and material_of_point as the bulk Flow (water density, viscosity, K_w,
  /// permeability for the leak-off, stabilization, influence, retention). Keeps
  /// references to points and family. Throws InputError on bad options.
  FractureFlow(const discretization::Points& points, const discretization::Family& family,
               std::vector<FlowMaterial> materials, std::vector<std::int32_t> material_of_point,
               FractureFlowOptions options);
  ~FractureFlow();
  FractureFlow(FractureFlow&&) noexcept;
  FractureFlow& operator=(FractureFlow&&) noexcept;

  double damage_threshold() const;    ///< phi_cr in use
  double band_thickness() const;      ///< h_b in use [m]
  Index num_points() const;           ///< N
  Index num_fracture_points() const;  ///< P_f
  Index num_unknowns() const;         ///< N + P_f

  /// Sets the bond state (1 = broken, pre-cut included; the constructor starts from
  /// family.precut and detects fracture points there), updates the damage (38) and adds
  /// the points with phi >= phi_cr to the fracture set (irreversible). Returns the
  /// fracture unknowns created by this call (their indices, ascending). New unknowns get
  /// the floor aperture until set_aperture(); the caller starts them at p_f = p_w and
  /// flags them in FractureStep::created for the step.
  const std::vector<Index>& update_bonds(std::span<const std::uint8_t> broken);

  /// Replaces the fracture set (restart): `points` in unknown order. Throws InputError on an
  /// out-of-range or repeated point.
  void set_fracture_points(std::span<const Index> points);

  const std::vector<Index>& fracture_points() const;     ///< point of each unknown [P_f]
  const std::vector<Index>& fracture_index() const;      ///< unknown of each point or -1 [N]
  const std::vector<double>& damage() const;             ///< phi per point [N]
  const std::vector<std::uint8_t>& gamma_flow() const;   ///< per bond
  const std::vector<std::uint8_t>& gamma_force() const;  ///< per bond
  /// Per bond b = (i -> j), the fracture water load of the crossing rule (scene
  /// physics.fracture_force: crossing, an option): 0 none, 1 the bond is broken and i a fracture
  /// point (i's S_f p_f), 2 broken, i not a fracture point and j one (j's S_f p_f). Every bond
  /// crossing the crack from the fracture points' rows and the rows behind them carries the
  /// fracture pressure, so a pressurized crack gets its traction (Gamma_force alone, both
  /// ends fracture points, carries 5/34 of it at m = 3; docs/numerics.md).
  const std::vector<std::uint8_t>& crossing_load_bonds() const;

  /// Raw aperture per fracture unknown from displacement u (N x dim) with the current
  /// bonds and the chosen rule (0 where a point has no usable broken bond).
  void aperture(std::span<const double> u, std::span<double> out) const;
  /// The aperture the flow uses, a_f >= a = aperture_floor d: a for a closed crack (raw <= 0),
  /// raw from 2a, and a + raw^2 / (4a) between (a C1 blend: the implicit fracture load's slope
  /// is continuous where a crack leaves its floor).
  double flow_aperture(double raw) const;
  /// d flow_aperture / d raw (0 on the floor, 1 from 2a).
  double flow_aperture_slope(double raw) const;
  /// d raw aperture / d u per bond (P x dim, every bond; zero except on the broken bonds
  /// a fracture point's aperture uses): both rules are linear in u for a fixed bond state,
  /// raw a_f,i = sum over bonds b = (i -> j) of c_b . (u_j - u_i) (+ a constant for the
  /// paper rule), so this is exact and constant until update_bonds().
  void aperture_gradient(std::span<double> per_bond) const;

  /// Fracture water per point volume m_f(p, a) of unknown f (header comment) [-].
  double fracture_mass_density(Index f, double p, double a) const;

  /// The local fracture water balance of one step for the mechanical stage (scene key
  /// physics.fracture_predictor: implicit): the fracture row of (86) without the
  /// along-crack flow's dependence on p_f,
  ///   R(p) = V_i [m_f(p, a) - mass_n] + dt [inflow_n - L_i(bulk_pressure, p)] = 0,
  /// storage at the trial aperture a and leak-off (55) implicit, the along-crack term of
  /// t_n explicit (fracture_divergence at p_f,n). dt = 0: the fracture water is fixed.
  struct FractureBalance {
    double mass_n = 0.0;         ///< m_f(p_f,n, a_f,n) [-]
    double dt = 0.0;             ///< [s]
    double bulk_pressure = 0.0;  ///< p_w of the point for the leak-off [Pa]
    double inflow_n = 0.0;       ///< fracture_divergence at p_f,n [m^3/s]
  };
  /// p~ solving the balance at flow aperture a, the load S_f(p~, a) p~ and its
  /// derivative along a (the balance held). `fixed_pressure` (a fracture-pressure
  /// condition): p~ is given and only S_f moves with a. p~ is bounded below by -K_w / 2
  /// (no solution above: the fracture cannot hold so little water): there the slope is
  /// zero and `bounded` is set. Safeguarded Newton from `start`.
  struct UndrainedFracture {
    double pressure = 0.0;           ///< p~_f [Pa]
    double load = 0.0;               ///< S_f p~_f [Pa]
    double d_load_d_aperture = 0.0;  ///< d(S_f p~_f)/d a with R held at 0 [Pa/m]
    bool bounded = false;
  };
  UndrainedFracture undrained_fracture(Index f, const FractureBalance& balance, double a,
                                       double start, const double* fixed_pressure = nullptr) const;

  /// Sets a_f (flow apertures, one per unknown) for the next residual/tangent calls.
  void set_aperture(std::span<const double> a_f);

  /// Coupled residual of (86) at x = [p; p_f] into r (length N + P_f): bulk rows are
  /// bulk.residual + dt L + creation transfer, fracture rows R_f (header comment).
  void residual(const Flow& bulk, std::span<const double> x, const FlowStep& step,
                const FractureStep& fstep, std::span<double> r) const;

  /// Pattern of the coupled tangent (87): the bulk pattern with the leak-off columns
  /// appended, fracture rows over the 2 delta Gamma_flow stencil and the leak-off column.
  /// Rebuilt when the fracture set or the bonds changed (pattern_version() counts builds).
  const linalg::CsrMatrix& tangent_pattern(const Flow& bulk) const;
  Index pattern_version() const;

  /// Exact d residual / d x at x into `a` (which must have tangent_pattern(bulk)).
  void tangent(const Flow& bulk, std::span<const double> x, const FlowStep& step,
               const FractureStep& fstep, linalg::CsrMatrix& a) const;

  /// The tangent's product without assembling the bulk rows (Flow::linearize and
  /// Flow::tangent_product; the fracture rows, P_f of them, are assembled): linearize()
  /// keeps the state at x, tangent_product() gives out = (d residual / d x) v (length
  /// N + P_f each), the numbers of tangent()'s matrix times v to round-off. The step's
  /// spans must stay valid until the last product; a tangent() call ends the
  /// linearization (linearize again).
  void linearize(const Flow& bulk, std::span<const double> x, const FlowStep& step,
                 const FractureStep& fstep) const;
  void tangent_product(const Flow& bulk, std::span<const double> v, std::span<double> out) const;

  /// The coupled matrix over another bulk block (the flow preconditioner's conductance
  /// matrix, Flow::conductance_matrix): coupled_pattern() is tangent_pattern() with the
  /// bulk rows of `bulk_block`'s pattern (N x N, diagonal included); couple() fills `a`
  /// (which has that pattern) with bulk_block's values plus the leak-off terms in the bulk
  /// rows and the exact fracture rows, all at the last linearize() state.
  const linalg::CsrMatrix& coupled_pattern(const Flow& bulk,
                                           const linalg::CsrMatrix& bulk_block) const;
  void couple(const linalg::CsrMatrix& bulk_block, linalg::CsrMatrix& a) const;

  /// Parts of the fracture rows at p_f (length P_f each, m^3/s per point, i.e. without
  /// dt): V_i sum_j Gamma (Qh_f,ij - Qh_f,ji) V_j, and the leak-off L_i at [p; p_f].
  void fracture_divergence(std::span<const double> p_f, std::span<double> out) const;
  void leak_off(std::span<const double> x, std::span<double> out) const;

  /// Fracture pressure gradient and flux q_f = -(T_i / c(a_f,i)) grad Phi_f (the Darcy
  /// flux inside the fracture) per unknown (P_f x dim).
  void fracture_gradient(std::span<const double> p_f, std::span<double> out) const;

  /// Fracture water sum_f rho_w V_i m_f(p_f, a_f) [kg] with the current apertures.
  double fracture_water_mass(std::span<const double> p_f) const;
  /// Bulk + fracture water [kg]: bulk.water_mass(p, eps_v) + fracture_water_mass(p_f).
  double water_mass(const Flow& bulk, std::span<const double> x,
                    std::span<const double> eps_v) const;

  /// S_f(p_f) per unknown.
  void fracture_saturation(std::span<const double> p_f, std::span<double> out) const;

  /// Fracture water load on the mechanics: per point S_f p~_f at fracture points (0
  /// elsewhere), to go with gamma_force() in WaterLoad.
  void fracture_saturation_pressure(std::span<const double> p_f_tilde,
                                    std::span<double> per_point) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Fracture-pressure predictor (72), (74): p~_f = p_f,n + dt pdot_f,n.
inline double fracture_predictor(double p_fn, double pdot_fn, double dt) {
  return p_fn + dt * pdot_fn;
}

}  // namespace ppm::physics
