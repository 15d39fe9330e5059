// Bond micromodulus (oracles.md) and the elastic-constant helpers.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/error.hpp"
#include "material/elastic.hpp"
#include "material/influence.hpp"

namespace {

using ppm::material::ElasticModuli;
using ppm::material::micromodulus;

TEST(Micromodulus, ClosedForms) {
  const ElasticModuli m{.bulk = 3.0e6, .shear = 1.2e6};
  const double delta = 0.03;
  EXPECT_NEAR(micromodulus(m, 3, delta) / (18.0 * m.bulk / (std::numbers::pi * std::pow(delta, 4))),
              1.0, 1e-14);
  const double kappa = m.bulk + m.shear / 3.0;
  EXPECT_NEAR(micromodulus(m, 2, delta) / (12.0 * kappa / (std::numbers::pi * std::pow(delta, 3))),
              1.0, 1e-14);
}

// A bond-based (PMB) body with pair force c s per bond (T = c s / 2 per side) under an
// isotropic stretch s stores W = 1/4 int_H c s^2 |xi| dV; c is calibrated so that this is
// the continuum K_dim (dim s)^2 / 2. Checked by radial quadrature (midpoint, 20000 cells).
TEST(Micromodulus, BondBasedEnergyMatchesBulkModulus) {
  const ElasticModuli m{.bulk = 2.0e7, .shear = 0.7e7};
  const double delta = 0.5;
  const double s = 1e-3;
  for (int dim : {2, 3}) {
    const double c = micromodulus(m, dim, delta);
    const int cells = 20000;
    double w = 0.0;
    for (int k = 0; k < cells; ++k) {
      const double r = (k + 0.5) * delta / cells;
      const double shell = dim == 2 ? 2.0 * std::numbers::pi * r : 4.0 * std::numbers::pi * r * r;
      w += 0.25 * c * s * s * r * shell * delta / cells;
    }
    const double k_dim = dim == 3 ? m.bulk : m.plane_strain_bulk();
    EXPECT_NEAR(w / (0.5 * k_dim * dim * dim * s * s), 1.0, 1e-8) << "dim " << dim;
  }
}

TEST(Micromodulus, RejectsBadInput) {
  const ElasticModuli m{.bulk = 1.0, .shear = 1.0};
  EXPECT_THROW(micromodulus(m, 1, 1.0), ppm::InputError);
  EXPECT_THROW(micromodulus(m, 3, 0.0), ppm::InputError);
  EXPECT_THROW(micromodulus(m, 2, -1.0), ppm::InputError);
}

TEST(ElasticModuli, DerivedConstants) {
  // E = 10 MPa, nu = 0.25: K = E / (3 (1 - 2 nu)), G = E / (2 (1 + nu)).
  const double e = 1.0e7, nu = 0.25;
  const ElasticModuli m{.bulk = e / (3.0 * (1.0 - 2.0 * nu)), .shear = e / (2.0 * (1.0 + nu))};
  EXPECT_NEAR(m.poisson(), nu, 1e-14);
  EXPECT_NEAR(m.young() / e, 1.0, 1e-14);
  EXPECT_NEAR(m.lame_lambda() / (e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))), 1.0, 1e-14);
  EXPECT_NEAR(m.plane_strain_bulk(), m.lame_lambda() + m.shear, 1e-6);
}

TEST(Influence, Values) {
  using ppm::material::Influence;
  using ppm::material::influence;
  EXPECT_EQ(influence(Influence::constant, 0.3, 1.0), 1.0);
  EXPECT_NEAR(influence(Influence::linear, 0.25, 1.0), 0.75, 1e-15);
  EXPECT_NEAR(influence(Influence::gaussian, 0.5, 1.0), std::exp(-1.0), 1e-15);
}

}  // namespace
