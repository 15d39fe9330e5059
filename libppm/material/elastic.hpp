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

/// Bond micromodulus c = 6 dim K_dim / (pi delta^(dim+1)) (oracles.md): 3D 18K/(pi d^4),
/// 2D plane strain 12 kappa/(pi delta^3).
double micromodulus(const ElasticModuli& m, int dim, double delta);

}  // namespace ppm::material
