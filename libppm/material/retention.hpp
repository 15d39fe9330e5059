// Soil-water retention and relative permeability (the paper's (16), (17); design §6.3):
// value types picked once per material (std::variant), evaluated per point.
//
// Sign convention (design §6): water pressure p positive in compression, suction
// s = max(-p, 0) [Pa]. Every model returns S, dS/dp, k_r and dk_r/dp at p; dS/dp >= 0 and
// dk_r/dp >= 0 (both grow with p), finite everywhere, never NaN.
#pragma once

#include <variant>

namespace ppm::material {

/// Saturation and relative permeability with their pressure derivatives at one pressure.
struct RetentionState {
  double saturation = 1.0;               ///< S_r [-]
  double d_saturation = 0.0;             ///< dS_r/dp [1/Pa]
  double relative_permeability = 1.0;    ///< k_r [-]
  double d_relative_permeability = 0.0;  ///< dk_r/dp [1/Pa]
  /// d^2 S_r/dp^2 [1/Pa^2] (the paper's storage form, physics.storage: paper, needs it in
  /// its tangent). 0 at p >= 0; for van Genuchten with n < 2 it grows like s^(n-2) as the
  /// suction s -> 0 (finite at every s > 0).
  double d2_saturation = 0.0;
};

/// Saturated pore space (`physics.fluid: saturated`): S = 1, k_r = 1, zero derivatives.
struct SaturatedRetention {
  RetentionState evaluate(double, bool = true) const { return {}; }
};

/// van Genuchten retention (16) with Mualem relative permeability (17):
///   S = S_res + (S_sat - S_res) S_e,  S_e = [1 + (s/s_a)^n]^(-m),  m = 1 - 1/n,
///   k_r = S_e^(1/2) [1 - (1 - S_e^(1/m))^m]^2.
/// Mualem's dk_r/dS_e grows like (1 - S_e)^(m-1), infinite at saturation (and dk_r/dp like
/// s^(n-2), infinite for n < 2). Regularization (C^1, documented): on S_e in [1 - eps, 1]
/// k_r is replaced by the quadratic in S_e that matches Mualem's value and slope at
/// S_e = 1 - eps and takes k_r = 1 at S_e = 1; Mualem is convex there, so the quadratic is
/// increasing and stays in [k_r(1 - eps), 1]. dk_r/dp = dk_r/dS_e dS_e/dp is then finite
/// for every p (0 at p >= 0 since n > 1). Evaluated through u = (s/s_a)^n with
/// 1 - S_e = -expm1(-m log1p(u)) and 1 - S_e^(1/m) = u/(1+u), free of cancellation near
/// saturation.
struct VanGenuchten {
  double n = 2.0;                     ///< n > 1
  double air_entry = 1.0;             ///< s_a [Pa] > 0
  double residual_saturation = 0.0;   ///< S_res in [0, S_sat)
  double saturated_saturation = 1.0;  ///< S_sat in (S_res, 1]
  double regularization = 1e-4;       ///< eps in (0, 0.5): width in S_e of the k_r cap
  /// permeability false: S and its derivatives only (the water load of the mechanical
  /// stage); k_r and dk_r/dp are then NaN at suction.
  RetentionState evaluate(double p, bool permeability = true) const;
};

/// Gardner's exponential model (verification, Srivastava & Yeh 1991, oracles.md):
///   S = S_res + (S_sat - S_res) e^(-alpha s),  k_r = e^(-alpha s),
/// with alpha [1/Pa] (alpha_p = alpha_head / (rho_w g)). At p >= 0: S = S_sat, k_r = 1 and
/// zero derivatives (the model's slopes jump at p = 0; the value returned at p = 0 is
/// the saturated one).
struct Gardner {
  double alpha = 1.0;                                                 ///< [1/Pa] > 0
  double residual_saturation = 0.0;                                   ///< S_res
  double saturated_saturation = 1.0;                                  ///< S_sat
  RetentionState evaluate(double p, bool permeability = true) const;  ///< k_r always
};

using RetentionModel = std::variant<SaturatedRetention, VanGenuchten, Gardner>;

/// Evaluates `model` at pressure p [Pa]; permeability false: S, dS/dp and d^2S/dp^2 are
/// what the caller reads (k_r and dk_r/dp may be left NaN).
inline RetentionState evaluate(const RetentionModel& model, double p, bool permeability = true) {
  return std::visit([p, permeability](const auto& m) { return m.evaluate(p, permeability); },
                    model);
}

/// True for SaturatedRetention (a saturated scene never evaluates the retention curve).
inline bool is_saturated(const RetentionModel& model) {
  return std::holds_alternative<SaturatedRetention>(model);
}

/// Checks the parameter ranges documented above; throws ppm::InputError naming the
/// offending parameter.
void validate(const RetentionModel& model);

}  // namespace ppm::material
