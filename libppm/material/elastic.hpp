// Elastic constants and the two mechanical models of the method paper, as value types
// picked once per material block (std::variant, no virtual call per bond).
#pragma once

#include <array>
#include <variant>

#include "material/influence.hpp"

namespace ppm::material {

/// Isotropic elastic skeleton (drained) moduli [Pa].
struct ElasticModuli {
  double bulk = 0.0;   ///< K
  double shear = 0.0;  ///< G (the paper's mu_s)
  /// Poisson ratio implied by K, G in 3D: (3K - 2G) / (2(3K + G)).
  double poisson() const { return (3.0 * bulk - 2.0 * shear) / (2.0 * (3.0 * bulk + shear)); }
  double young() const { return 9.0 * bulk * shear / (3.0 * bulk + shear); }
  /// Plane-strain in-plane bulk modulus kappa = K + G/3 (design §6.1).
  double plane_strain_bulk() const { return bulk + shear / 3.0; }
  double lame_lambda() const { return bulk - 2.0 * shear / 3.0; }
};

enum class StrainMeasure {
  small,        ///< linear elasticity: P = sigma0 + lambda tr(eps) 1 + 2G eps
  neo_hookean,  ///< compressible neo-Hookean, finite strain ((9), (47))
};

/// Stabilized correspondence elastic model (10), (11), (45) with the dimensionally
/// consistent stabilization of design §6.1: T_stab = G_s (c/delta) omega R / omegabar0.
struct CorrespondenceElastic {
  ElasticModuli moduli;
  double stabilization = 1.0;  ///< G_s, dimensionless (not the paper's G)
  StrainMeasure strain = StrainMeasure::small;
  Influence influence = Influence::constant;
};

/// Ordinary state-based (LPS) elastic model (18)-(23); plane strain 2D uses
/// 2 kappa / m_v and 8 G / m_v (design §6.1).
struct OrdinaryElastic {
  ElasticModuli moduli;
  Influence influence = Influence::constant;
};

using MechanicalModel = std::variant<CorrespondenceElastic, OrdinaryElastic>;

/// Scale of the correspondence stabilization, mechanics and flow (physics.stabilization,
/// design §6.1). Both forms are omega R times one factor per point (so the tangent stays
/// symmetric); they differ in the factor:
/// dimensionless (default) — G_s (c/delta) / omegabar0, omegabar0 = omega0 / V_H, c the bond
///   micromodulus; flow G_s (k_b/delta) / omegabar0 with k_b = 6 rho_w k k_r / (mu pi
///   delta^(dim+1)). G_s is dimensionless: lengths x lambda leave the results unchanged.
/// paper — the paper's (7), (13) as printed: G C / omega0 with C = 18 K / (pi delta^4) (K the
///   3D bulk modulus, in 2D too), flow G K_p / omega0 with K_p = 6 rho_w (k/mu) / (pi
///   delta^4) (no k_r). G then carries units (length^2): it acts as the dimensionless
///   G_s = G 3/(4 pi delta^2) in 3D and G 3K/(2 pi kappa delta^2) in 2D (kappa = K + G/3),
///   flow G_s = G 3/(4 pi delta^2 k_r) in 3D and G/(pi delta^2 k_r) in 2D, so one G means
///   different things in mm and in m (the similarity test shows it).
enum class StabilizationForm { dimensionless, paper };

/// Bond micromodulus c = 6 dim K_dim / (pi delta^(dim+1)) (oracles.md): 3D 18K/(pi d^4),
/// 2D plane strain 12 kappa/(pi delta^3).
double micromodulus(const ElasticModuli& m, int dim, double delta);

}  // namespace ppm::material
