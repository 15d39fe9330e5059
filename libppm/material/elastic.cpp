// Bond micromodulus of the dimension (oracles.md), used by the stabilization of the
// correspondence model (design §6.1) and by the bond-based fallback springs.
#include "material/elastic.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "core/error.hpp"

namespace ppm::material {

double micromodulus(const ElasticModuli& m, int dim, double delta) {
  if (dim != 2 && dim != 3) {
    throw InputError("", "micromodulus: dimension must be 2 or 3, got " + std::to_string(dim));
  }
  if (!(delta > 0.0)) throw InputError("", "micromodulus: horizon must be positive");
  // c = 6 dim K_dim / (pi delta^(dim+1)): 3D 18 K / (pi delta^4); 2D plane strain
  // 12 kappa / (pi delta^3) with kappa = K + G/3.
  const double k_dim = dim == 3 ? m.bulk : m.plane_strain_bulk();
  return 6.0 * dim * k_dim / (std::numbers::pi * std::pow(delta, dim + 1));
}

}  // namespace ppm::material
