// Retention models (paper (16), (17); design §6.3): values against closed forms, pressure
// derivatives against central differences (away from, near and at saturation), the C^1
// cap of Mualem's k_r, monotonicity, Gardner against its exponentials. Sign convention:
// pressure positive in compression, suction s = max(-p, 0).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "core/error.hpp"
#include "material/retention.hpp"

namespace {

using ppm::material::Gardner;
using ppm::material::RetentionModel;
using ppm::material::RetentionState;
using ppm::material::SaturatedRetention;
using ppm::material::VanGenuchten;

bool finite(const RetentionState& r) {
  return std::isfinite(r.saturation) && std::isfinite(r.d_saturation) &&
         std::isfinite(r.relative_permeability) && std::isfinite(r.d_relative_permeability);
}

/// Suction at which van Genuchten's S_e = 1 - deficit (exact inversion of (16)).
double suction_at_deficit(const VanGenuchten& vg, double deficit) {
  const double m = 1.0 - 1.0 / vg.n;
  const double u = std::expm1(-std::log1p(-deficit) / m);
  return vg.air_entry * std::pow(u, 1.0 / vg.n);
}

TEST(Retention, VanGenuchtenClosedForm) {
  // n = 2 (m = 1/2) at s = s_a: S_e = 2^(-1/2), k_r = 2^(-1/4) (1 - 2^(-1/2))^2.
  const VanGenuchten vg{
      .n = 2.0, .air_entry = 1.0e4, .residual_saturation = 0.1, .saturated_saturation = 1.0};
  const RetentionState r = vg.evaluate(-1.0e4);
  const double se = 1.0 / std::sqrt(2.0);
  EXPECT_NEAR(r.saturation, 0.1 + 0.9 * se, 1e-14);
  EXPECT_NEAR(r.relative_permeability, std::pow(2.0, -0.25) * std::pow(1.0 - se, 2), 1e-14);
  // dS/dp = (S_sat - S_res) m n x^(n-1) (1 + x^n)^(-m-1) / s_a at x = 1.
  EXPECT_NEAR(r.d_saturation, 0.9 * 0.5 * 2.0 * std::pow(2.0, -1.5) / 1.0e4, 1e-18);
  // The paper's soil (n = 1.7844, s_a = 18.6 kPa) at s = 50 kPa: hand-computed values.
  const VanGenuchten soil{.n = 1.7844, .air_entry = 18.6e3};
  const RetentionState q = soil.evaluate(-5.0e4);
  EXPECT_NEAR(q.saturation, 0.429490339357309, 1e-13);
  EXPECT_NEAR(q.relative_permeability, 0.00295362069346596, 1e-15);
  const VanGenuchten other{
      .n = 1.5, .air_entry = 1.0e4, .residual_saturation = 0.05, .saturated_saturation = 0.95};
  const RetentionState o = other.evaluate(-3.0e3);
  EXPECT_NEAR(o.saturation, 0.905497593446353, 1e-13);
  EXPECT_NEAR(o.relative_permeability, 0.224033556870996, 1e-13);
}

// The saturation-only evaluation (the mechanical water load's): the same S, dS/dp and
// d^2S/dp^2 bits as the full one, no k_r at suction.
TEST(Retention, SaturationOnlyMatchesTheFullEvaluation) {
  const VanGenuchten vg{
      .n = 1.7844, .air_entry = 18.6e6, .residual_saturation = 0.05, .saturated_saturation = 0.98};
  for (const double p : {-3.0e8, -1.0e7, -18.6e6, -2.0e3, -1e-3, 0.0, 5.0e4}) {
    const RetentionState full = vg.evaluate(p);
    const RetentionState s = vg.evaluate(p, false);
    EXPECT_EQ(s.saturation, full.saturation) << p;
    EXPECT_EQ(s.d_saturation, full.d_saturation) << p;
    EXPECT_EQ(s.d2_saturation, full.d2_saturation) << p;
    if (p < 0.0) {
      EXPECT_TRUE(std::isnan(s.relative_permeability)) << p;
    }
  }
}

TEST(Retention, SaturatedAtNonNegativePressure) {
  const VanGenuchten vg{
      .n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05, .saturated_saturation = 0.98};
  for (const double p : {0.0, 1.0, 3.0e5}) {
    const RetentionState r = vg.evaluate(p);
    EXPECT_EQ(r.saturation, 0.98);
    EXPECT_EQ(r.relative_permeability, 1.0);
    EXPECT_EQ(r.d_saturation, 0.0);
    EXPECT_EQ(r.d_relative_permeability, 0.0);
  }
  const RetentionState s = SaturatedRetention{}.evaluate(-1.0e6);
  EXPECT_EQ(s.saturation, 1.0);
  EXPECT_EQ(s.relative_permeability, 1.0);
  EXPECT_EQ(s.d_saturation, 0.0);
  EXPECT_EQ(s.d_relative_permeability, 0.0);
}

/// Central differences of S and k_r at p with step hp, against the analytic slopes,
/// relative to the slope scale `scale` (the analytic slope, or 1/s_a at saturation).
void expect_slopes(const RetentionModel& model, double p, double hp, double tol) {
  const RetentionState r = ppm::material::evaluate(model, p);
  ASSERT_TRUE(finite(r)) << "p = " << p;
  const RetentionState rp = ppm::material::evaluate(model, p + hp);
  const RetentionState rm = ppm::material::evaluate(model, p - hp);
  const double ds = (rp.saturation - rm.saturation) / (2.0 * hp);
  const double dk = (rp.relative_permeability - rm.relative_permeability) / (2.0 * hp);
  EXPECT_LE(std::abs(ds - r.d_saturation), tol * std::abs(r.d_saturation)) << "p = " << p;
  EXPECT_LE(std::abs(dk - r.d_relative_permeability), tol * std::abs(r.d_relative_permeability))
      << "p = " << p;
}

TEST(Retention, VanGenuchtenSlopesMatchCentralDifferences) {
  for (const double n : {1.7844, 1.3, 2.5}) {
    const VanGenuchten vg{
        .n = n, .air_entry = 18.6e3, .residual_saturation = 0.02, .saturated_saturation = 0.99};
    // Far from, near, inside the k_r cap (deficit < 1e-4) and just below saturation.
    for (const double deficit : {0.6, 0.2, 1e-2, 1e-3, 3e-4, 5e-5, 1e-6, 1e-8}) {
      const double s = suction_at_deficit(vg, deficit);
      // The relative step balances truncation ((h/s)^2) against the round-off of values
      // near 1 (S and k_r differ from 1 by ~deficit).
      const double rel = deficit < 1e-5 ? 3e-3 : 1e-5;
      const double tol = deficit < 1e-5 ? 1e-4 : 1e-6;
      expect_slopes(vg, -s, rel * s, tol);
    }
  }
}

TEST(Retention, VanGenuchtenFiniteSlopesAtSaturation) {
  const VanGenuchten vg{.n = 1.3, .air_entry = 1.0e4};
  // At S = 1 - 1e-8 Mualem's dk_r/dS_e ~ 2 (u/m)^(m-1) ~ 1e6 here; on the cap
  // dk_r/dS_e <= q'(1) = 2 (1 - k0)/eps - k0' < 2/eps, so dk_r/dp < (2/eps) dS_e/dp.
  const double s8 = suction_at_deficit(vg, 1e-8);
  const RetentionState r = vg.evaluate(-s8);
  EXPECT_TRUE(finite(r));
  EXPECT_NEAR(r.saturation, 1.0 - 1e-8, 1e-15);
  EXPECT_GT(r.d_relative_permeability, 0.0);
  EXPECT_LT(r.d_relative_permeability, 2.0 / vg.regularization * r.d_saturation);
  // Exactly at saturation: zero slopes; the one-sided difference quotients tend to 0.
  for (const double h : {1e-2, 1e-4}) {
    const double hp = h * vg.air_entry;
    const RetentionState rm = vg.evaluate(-hp);
    const RetentionState r0 = vg.evaluate(0.0);
    EXPECT_TRUE(finite(rm));
    EXPECT_EQ(r0.d_saturation, 0.0);
    EXPECT_EQ(r0.d_relative_permeability, 0.0);
    // Central quotient at p = 0: (S(h) - S(-h)) / 2h ~ h^(n-1) / s_a.
    const double ds = (r0.saturation - rm.saturation) / (2.0 * hp) * vg.air_entry;
    EXPECT_LT(ds, 2.0 * std::pow(h, vg.n - 1.0));
    EXPECT_GE(ds, 0.0);
  }
}

TEST(Retention, MualemCapIsContinuouslyDifferentiable) {
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .regularization = 1e-4};
  const double s0 = suction_at_deficit(vg, 1e-4);
  const RetentionState lo = vg.evaluate(-s0 * (1.0 + 1e-9));  // Mualem side
  const RetentionState hi = vg.evaluate(-s0 * (1.0 - 1e-9));  // cap side
  EXPECT_NEAR(lo.relative_permeability, hi.relative_permeability, 1e-9);
  EXPECT_NEAR(lo.d_relative_permeability, hi.d_relative_permeability,
              1e-6 * std::abs(lo.d_relative_permeability));
  EXPECT_EQ(vg.evaluate(0.0).relative_permeability, 1.0);
}

TEST(Retention, Monotone) {
  const std::vector<RetentionModel> models = {
      VanGenuchten{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.1},
      VanGenuchten{.n = 1.2, .air_entry = 1.0e3},
      VanGenuchten{.n = 3.0, .air_entry = 5.0e4, .regularization = 1e-2},
      Gardner{.alpha = 1e-4, .residual_saturation = 0.2, .saturated_saturation = 0.9}};
  for (const RetentionModel& m : models) {
    RetentionState prev = ppm::material::evaluate(m, -1.0e7);
    // Logarithmic sweep of suction from 1e7 Pa down to 1e-6 Pa, then p >= 0.
    for (double s = 1.0e7; s > 1e-6; s *= 0.97) {
      const RetentionState r = ppm::material::evaluate(m, -s);
      ASSERT_TRUE(finite(r));
      EXPECT_GE(r.saturation, prev.saturation);
      EXPECT_GE(r.relative_permeability, prev.relative_permeability);
      EXPECT_GE(r.d_saturation, 0.0);
      EXPECT_GE(r.d_relative_permeability, 0.0);
      EXPECT_LE(r.relative_permeability, 1.0);
      prev = r;
    }
    EXPECT_GE(ppm::material::evaluate(m, 0.0).saturation, prev.saturation);
  }
}

// d^2 S/dp^2 (the paper's storage form's tangent) against central differences of dS/dp.
TEST(Retention, SecondSaturationDerivativeMatchesCentralDifferences) {
  auto check = [](const auto& model, double p, double h, double tol) {
    const double fd =
        (model.evaluate(p + h).d_saturation - model.evaluate(p - h).d_saturation) / (2.0 * h);
    const double d2 = model.evaluate(p).d2_saturation;
    EXPECT_TRUE(std::isfinite(d2));
    EXPECT_NEAR(d2, fd, tol * std::abs(fd)) << "p = " << p;
  };
  for (const double n : {1.25, 1.7844, 2.5}) {
    const VanGenuchten vg{
        .n = n, .air_entry = 18.6e3, .residual_saturation = 0.02, .saturated_saturation = 0.99};
    // Across the inflection of dS/dp (its sign changes) and near saturation.
    for (const double deficit : {0.6, 0.3, 0.1, 1e-2, 1e-4, 1e-6}) {
      const double s = suction_at_deficit(vg, deficit);
      check(vg, -s, 1e-5 * s, 1e-5);
    }
  }
  const Gardner g{.alpha = 2.0e-4, .residual_saturation = 0.1, .saturated_saturation = 0.95};
  for (const double s : {1.0e2, 7.5e3, 4.0e4}) check(g, -s, 1e-4 * s, 1e-6);
  EXPECT_EQ(g.evaluate(1.0e3).d2_saturation, 0.0);
  EXPECT_EQ(VanGenuchten{}.evaluate(0.0).d2_saturation, 0.0);
}

TEST(Retention, GardnerMatchesExponentials) {
  const Gardner g{.alpha = 2.0e-4, .residual_saturation = 0.1, .saturated_saturation = 0.95};
  for (const double s : {1.0, 1.0e3, 7.5e3, 4.0e4}) {
    const RetentionState r = g.evaluate(-s);
    const double e = std::exp(-2.0e-4 * s);
    EXPECT_NEAR(r.saturation, 0.1 + 0.85 * e, 1e-15);
    EXPECT_NEAR(r.relative_permeability, e, 1e-15);
    EXPECT_NEAR(r.d_saturation, 0.85 * 2.0e-4 * e, 1e-19);
    EXPECT_NEAR(r.d_relative_permeability, 2.0e-4 * e, 1e-19);
    expect_slopes(g, -s, 1e-3 * std::min(s, 1.0e3), 1e-6);
  }
  const RetentionState w = g.evaluate(2.0e3);
  EXPECT_EQ(w.saturation, 0.95);
  EXPECT_EQ(w.relative_permeability, 1.0);
  EXPECT_EQ(w.d_saturation, 0.0);
}

TEST(Retention, ValidateRejectsBadParameters) {
  using ppm::material::validate;
  EXPECT_THROW(validate(VanGenuchten{.n = 1.0, .air_entry = 1.0}), ppm::InputError);
  EXPECT_THROW(validate(VanGenuchten{.n = 2.0, .air_entry = 0.0}), ppm::InputError);
  EXPECT_THROW(
      validate(VanGenuchten{
          .n = 2.0, .air_entry = 1.0, .residual_saturation = 0.5, .saturated_saturation = 0.4}),
      ppm::InputError);
  EXPECT_THROW(validate(VanGenuchten{.n = 2.0, .air_entry = 1.0, .regularization = 0.0}),
               ppm::InputError);
  EXPECT_THROW(validate(Gardner{.alpha = -1.0}), ppm::InputError);
  EXPECT_NO_THROW(validate(SaturatedRetention{}));
  EXPECT_NO_THROW(validate(VanGenuchten{.n = 1.7844, .air_entry = 18.6e3}));
}

}  // namespace
