// van Genuchten-Mualem and Gardner retention (paper (16), (17); design §6.3). Formulas and
// the regularization of Mualem's k_r near saturation are documented in retention.hpp.
#include "material/retention.hpp"

#include <cmath>
#include <string>

#include "core/error.hpp"

namespace ppm::material {

namespace {

/// Mualem k_r (17) and dk_r/dS_e at S_e = (1+u)^(-m), from u = (s/s_a)^n > 0:
/// t = 1 - S_e^(1/m) = u/(1+u), B = 1 - t^m, k_r = S_e^(1/2) B^2,
/// dk_r/dS_e = B^2 / (2 S_e^(1/2)) + 2 S_e^(1/2) B t^(m-1) S_e^(1/m - 1).
void mualem(double u, double m, double se, double& kr, double& dkr_dse) {
  const double t = u / (1.0 + u);
  const double tm = std::pow(t, m);
  const double b = 1.0 - tm;
  const double rs = std::sqrt(se);
  kr = rs * b * b;
  // t^(m-1) = tm / t; S_e^(1/m - 1) = S_e^(1/m) / S_e = 1 / ((1 + u) S_e).
  dkr_dse = 0.5 * b * b / rs + 2.0 * rs * b * (tm / t) / ((1.0 + u) * se);
}

}  // namespace

RetentionState VanGenuchten::evaluate(double p, bool permeability) const {
  RetentionState r;
  const double range = saturated_saturation - residual_saturation;
  const double s = p < 0.0 ? -p : 0.0;
  if (s == 0.0) {
    r.saturation = saturated_saturation;
    return r;  // k_r = 1, dS/dp = 0 and dk_r/dp = 0 (n > 1)
  }
  const double m = 1.0 - 1.0 / n;
  const double x = s / air_entry;
  const double u = std::pow(x, n);
  const double deficit = -std::expm1(-m * std::log1p(u));  // 1 - S_e, accurate near 1
  const double se = 1.0 - deficit;
  // dS_e/dp = -dS_e/ds = m n x^(n-1) (1+u)^(-m-1) / s_a, with x^(n-1) = u / x and
  // (1+u)^(-m-1) = S_e / (1+u) (no further pow: this runs per point in every residual).
  const double g = u / x * se / (1.0 + u);  // x^(n-1) (1+u)^(-m-1)
  const double dse_dp = m * n * g / air_entry;
  r.saturation = residual_saturation + range * se;
  r.d_saturation = range * dse_dp;
  // d^2 S_e/dp^2 = -(m n / s_a^2) x^(n-2) (1+u)^(-m-2) [(n-1)(1+u) - (m+1) n u].
  r.d2_saturation = -range * m * n / (air_entry * air_entry) * (g / (x * (1.0 + u))) *
                    ((n - 1.0) * (1.0 + u) - (m + 1.0) * n * u);
  if (!permeability) {
    r.relative_permeability = r.d_relative_permeability = std::nan("");
    return r;
  }
  double kr = 0.0, dkr = 0.0;
  const double eps = regularization;
  if (deficit >= eps) {
    mualem(u, m, se, kr, dkr);
  } else {
    // Quadratic cap on S_e in [1 - eps, 1]: q = k0 + k0' sigma + a sigma^2, sigma = S_e -
    // (1 - eps) = eps - deficit, a = (1 - k0 - k0' eps) / eps^2, so q(1) = 1. The cap's
    // constants depend on (m, eps) only: kept per thread for the last material seen (near
    // saturation every point of a scene lands here, in every residual).
    thread_local double cap_m = -1.0, cap_eps = -1.0, k0 = 0.0, dk0 = 0.0, a = 0.0;
    if (m != cap_m || eps != cap_eps) {
      const double u0 = std::expm1(-std::log1p(-eps) / m);
      mualem(u0, m, 1.0 - eps, k0, dk0);
      a = (1.0 - k0 - dk0 * eps) / (eps * eps);
      cap_m = m;
      cap_eps = eps;
    }
    const double sigma = eps - deficit;
    kr = k0 + sigma * (dk0 + a * sigma);
    dkr = dk0 + 2.0 * a * sigma;
  }
  r.relative_permeability = kr;
  r.d_relative_permeability = dkr * dse_dp;
  return r;
}

RetentionState Gardner::evaluate(double p, bool) const {
  RetentionState r;
  const double range = saturated_saturation - residual_saturation;
  if (p >= 0.0) {
    r.saturation = saturated_saturation;
    return r;
  }
  const double e = std::exp(alpha * p);  // e^(-alpha s), s = -p
  r.saturation = residual_saturation + range * e;
  r.d_saturation = range * alpha * e;
  r.d2_saturation = range * alpha * alpha * e;
  r.relative_permeability = e;
  r.d_relative_permeability = alpha * e;
  return r;
}

void validate(const RetentionModel& model) {
  auto fail = [](const std::string& what) { throw InputError("", "retention: " + what); };
  auto check_range = [&](double sres, double ssat) {
    if (!(sres >= 0.0 && sres < ssat && ssat <= 1.0)) {
      fail("need 0 <= residual_saturation < saturated_saturation <= 1, got " +
           std::to_string(sres) + ", " + std::to_string(ssat));
    }
  };
  if (const auto* vg = std::get_if<VanGenuchten>(&model)) {
    if (!(vg->n > 1.0) || !std::isfinite(vg->n)) fail("van Genuchten n must be > 1");
    if (!(vg->air_entry > 0.0) || !std::isfinite(vg->air_entry)) {
      fail("van Genuchten air_entry must be positive");
    }
    if (!(vg->regularization > 0.0 && vg->regularization < 0.5)) {
      fail("van Genuchten regularization must lie in (0, 0.5)");
    }
    check_range(vg->residual_saturation, vg->saturated_saturation);
  } else if (const auto* g = std::get_if<Gardner>(&model)) {
    if (!(g->alpha > 0.0) || !std::isfinite(g->alpha)) fail("Gardner alpha must be positive");
    check_range(g->residual_saturation, g->saturated_saturation);
  }
}

}  // namespace ppm::material
