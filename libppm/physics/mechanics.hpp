// Internal force and tangent of the peridynamic skeleton: the correspondence model
// (10), (11), (45) with the stabilization of design §6.1 and the ordinary model
// (18)-(23), plus the water force of design §6.1 in the same kernel.
//
// Sign convention: internal_force() returns f_int = -sum_j (T_ij - T_ji) V_i V_j, the
// force the skeleton exerts *against* deformation, so the static residual is
// R = f_int - f_ext and the tangent K = d f_int / d u is symmetric positive
// (semi)definite for the elastic models. Tension positive; pressure positive in
// compression (design §6).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "discretization/family.hpp"
#include "discretization/points.hpp"
#include "linalg/csr_matrix.hpp"
#include "material/elastic.hpp"

namespace ppm::physics {

/// Per-material data for the mechanics operator.
struct MechanicsMaterial {
  material::MechanicalModel model;
  /// Initial effective stress sigma'_0 (Voigt-free, full dim x dim row-major) [Pa],
  /// added to P: P = sigma'_0 + C : eps (small strain).
  std::array<double, 9> initial_stress{};
};

struct MechanicsOptions {
  double horizon = 0.0;                  ///< delta [m]
  discretization::FamilyOptions family;  ///< periodicity (for bond vectors)
  int threads = 1;
  /// Reciprocal condition number of the shape tensor below which a point counts as
  /// degenerate: its correspondence part is replaced by bond-based springs (reported).
  double shape_rcond_min = 1e-6;
  /// Scale of the correspondence stabilization (physics.stabilization): design §6.1's
  /// dimensionless form (default) or the paper's (7) as printed (material::StabilizationForm).
  material::StabilizationForm stabilization = material::StabilizationForm::dimensionless;
  /// The paper's water-force signs and kernels (physics.water_force: paper; design §6.1):
  /// (46) T_w = -omega P_w K^-1 xi entering (1) as T - S T_w, i.e. every water force of the
  /// consistent reading with the opposite sign, and on broken bonds the ordinary kernel of
  /// (49), (52), T_w = -(dim omega |xi| / m_v) p xi/|xi| (the correspondence kernel with the
  /// isotropic shape tensor K = (m0/dim) 1; the paper's 3 read as dim, its unit vector
  /// Y/|Y| as xi/|xi| for the small-strain model, and its missing |xi| of (22) restored).
  /// The zero-total-stress state then doubles instead of cancelling, and a fracture
  /// pressure pulls the crack faces together. Small strain only (the constructor refuses
  /// neo-Hookean points).
  bool paper_water_force = false;
  /// The residual folds each pair's two force states into per-point matrices (mechanics.cpp
  /// force_fused, force_fused_ordinary) where every point is a correspondence point or every
  /// point an ordinary one; false: the per-bond force states everywhere (the reference path
  /// the tests compare it with; the same numbers to round-off, 5-10x slower).
  bool fused_residual = true;
};

/// Water load on the skeleton (design §6.1): per point, S_r * p_w (the product the
/// water force needs) [Pa]. Empty spans mean a dry scene.
struct WaterLoad {
  std::span<const double> saturation_pressure;  ///< [Pa] S_r p_w per point
  /// Undrained coupling (design §6.4): per point d(S_r p~)/d eps_v [Pa], the slope of the
  /// water load with respect to the point's volumetric strain eps_v,i = tr(F_i) - dim
  /// (F of deformation_gradient(): the identity, hence eps_v = 0, at degenerate points).
  /// When given, tangent() adds the derivative of the water force through eps_v(u)
  /// (a rank-1 term per point); internal_force() does not read it. Empty: no coupling.
  std::span<const double> d_saturation_pressure_d_volumetric_strain{};
  /// Fracture water force (design §6.1, §6.2; (50)-(52), (94)): one flag per bond, 1 on
  /// Gamma_force bonds (both ends fracture points, the bond broken). On a flagged bond
  /// b = (i -> j) the kernel takes fracture_saturation_pressure[i] = S_f p_f (one value per
  /// point) instead of S_r p_w, same kernel and sign: T_f = omega (S_f p_f) W K^-1 xi. The
  /// bulk undrained slope does not act on flagged bonds (their load has its own slope,
  /// below). Empty: no fracture water (the previous behaviour,
  /// bitwise). At neo-Hookean points the tangent of the water factor W = J F^-T is summed
  /// per bond with each bond's load (S p or S_f p_f).
  /// A flag of 2 on b = (i -> j) makes the kernel take fracture_saturation_pressure[j]
  /// instead (FractureFlow::crossing_load_bonds: a bond from behind the fracture points).
  std::span<const std::uint8_t> fracture_bond{};
  std::span<const double> fracture_saturation_pressure{};
  /// Undrained fracture predictor (physics.fracture_predictor: undrained; issue 4): the
  /// fracture load q_i = S_f p~_f of point i moves with its aperture a_i(u), which is
  /// linear in u for a fixed bond state: a_i = sum over bonds b = (i -> j) of
  /// c_b . (u_j - u_i) (+ const). Per point dq_i/da_i [Pa/m] (0: fixed load) and per bond
  /// c_b (nb x dim, FractureFlow::aperture_gradient). When given, tangent() adds the
  /// derivative of the fracture water force through q(a(u)) (a rank-1 term per fracture
  /// point over its family); internal_force() does not read them. Empty: fixed load.
  std::span<const double> d_fracture_saturation_pressure_d_aperture{};
  std::span<const double> fracture_aperture_gradient{};
  /// F(u) of this very u, as deformation_gradient(u) returns it (n dim^2 values), when the
  /// caller computed it to build the load (the undrained predictor's tr F): internal_force()
  /// and tangent() then copy it instead of summing it over the bonds a second time (the
  /// same numbers, bitwise). Empty: computed. The caller vouches that it belongs to u.
  std::span<const double> deformation_gradient{};
};

/// Points whose shape tensor was degenerate at the last update_bonds().
struct DegeneratePoints {
  std::vector<Index> points;
};

/// The operator caches per-point kinematics between its two passes in scratch arrays
/// allocated once, so concurrent calls on one object are not allowed (distinct objects
/// are independent). Constitutive choices, the water kernel, the degenerate-point
/// springs and the plane-strain constants are documented at the top of mechanics.cpp.
class Mechanics {
 public:
  /// `material_of_point[i]` indexes `materials`. The operator keeps references to
  /// points and family (they must outlive it).
  Mechanics(const discretization::Points& points, const discretization::Family& family,
            std::vector<MechanicsMaterial> materials, std::vector<std::int32_t> material_of_point,
            MechanicsOptions options);
  ~Mechanics();
  Mechanics(Mechanics&&) noexcept;
  Mechanics& operator=(Mechanics&&) noexcept;

  int dim() const;
  Index num_points() const;
  Index num_dofs() const;  ///< N * dim

  /// Sets the bond state (1 = broken, pre-cut included) and recomputes the per-point
  /// shape tensors, m_v and omega_0 with the broken bonds removed. Returns the points
  /// whose shape tensor became degenerate (handled, never NaN).
  /// The constructor starts from broken = family.precut.
  const DegeneratePoints& update_bonds(std::span<const std::uint8_t> broken);

  /// Points of a fragment cut off from every support (discretization::detached_points):
  /// like a hanging point (mechanics.cpp header comment) each carries no water force on
  /// any bond of its pairs, bulk or fracture load, whatever its bonds; the tangents
  /// follow. One flag per point, or empty for none; kept across update_bonds(). Cheap when
  /// the flags do not change (the per-point data are recomputed only when they do).
  void set_detached_points(std::span<const std::uint8_t> detached);

  /// Degenerate points of the current bond state.
  const DegeneratePoints& degenerate_points() const;

  /// f_int (length N*dim) at displacement u (length N*dim).
  void internal_force(std::span<const double> u, const WaterLoad& water,
                      std::span<double> f_int) const;

  /// Fixed sparsity pattern of the tangent (2 delta stencil: point i couples to the
  /// closed families of its neighbours, all bonds, broken included), values zero. Built
  /// once, on first use.
  const linalg::CsrMatrix& tangent_pattern() const;

  /// K = d f_int / d u at u, written into `k` (which must have tangent_pattern()).
  /// Where K depends on the bond state alone (every point small-strain correspondence or
  /// springs, no undrained or fracture slope in `water`) only the rows of points whose
  /// state or a neighbour's changed since the last call are re-assembled and the others
  /// copied from a cache of K (nnz doubles); the values equal a full assembly bitwise.
  void tangent(std::span<const double> u, const WaterLoad& water, linalg::CsrMatrix& k) const;

  /// Points whose rows the last tangent() assembled (num_points() when in full).
  Index tangent_points_assembled() const;

  /// Per bond b = (i -> j), the effective pair force (Tbar_ij - Tbar_ji) [N/m^6 * ...:
  /// force density per unit volume squared] into out[b*dim + c]. This is the force
  /// whose work on eta = u_j - u_i gives the bond energy density (36).
  /// With stored_energy: also stored_energy(u) (the same bits), from the same pass over
  /// the points (the bond checks of a step are at the displacement it accepts).
  void bond_pair_forces(std::span<const double> u, std::span<double> out,
                        double* stored_energy = nullptr) const;

  /// Same, for the total pair force (Tbar - S T_w) - (Tbar' - S' T_w') used by the
  /// tensile-breakage rule (design §6.2).
  void bond_total_pair_forces(std::span<const double> u, const WaterLoad& water,
                              std::span<double> out) const;

  /// Stored elastic energy E(u) [J] (per unit thickness in 2D), stabilization
  /// included; its gradient is f_int for the hyperelastic models with no water load.
  /// The initial stress enters as sigma0 : eps (small strain), sigma0 : E (Green-Lagrange,
  /// neo-Hookean) and p0 theta (ordinary), so E(0) = 0.
  double stored_energy(std::span<const double> u) const;

  /// Nonlocal deformation gradient F (row-major dim x dim per point) at u. Points whose
  /// shape tensor is degenerate get the identity.
  void deformation_gradient(std::span<const double> u, std::span<double> f) const;

  /// Effective first Piola-Kirchhoff stress P (row-major dim x dim per point) [Pa] of the
  /// correspondence points at u (initial stress included, water excluded). Ordinary
  /// points get the stress of the same moduli at their nonlocal F (small strain);
  /// degenerate points get zero.
  void stress(std::span<const double> u, std::span<double> p) const;

  /// Dilatation per point at u: the ordinary model's theta (21) (plane-strain form in
  /// 2D); tr(F - 1) at correspondence points (0 at degenerate ones).
  void dilatation(std::span<const double> u, std::span<double> theta) const;

  /// Stored energy density per point [J/m^dim] at u: W(F_i) plus the point's share of
  /// the stabilization (1/2 sum_j s_i rho omega |R_ij|^2 V_j) for the correspondence
  /// model, the LPS energy for the ordinary model, the spring energy at degenerate
  /// points. stored_energy() = sum_i V_i w_i.
  void energy_density(std::span<const double> u, std::span<double> w) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ppm::physics
