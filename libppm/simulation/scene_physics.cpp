#include "simulation/scene_physics.hpp"

#include <cmath>
#include <numbers>
#include <sstream>
#include <variant>

#include "discretization/family.hpp"

namespace ppm::simulation {

double critical_energy(const io::MaterialSpec& m, int dim, double delta, double spacing,
                       double horizon_ratio) {
  const auto& f = *m.fracture;
  const auto& moduli = std::visit([](const auto& mm) { return mm.moduli; }, m.model);
  double gc = f.energy_release_rate;
  if (gc <= 0.0 && f.toughness > 0.0) {
    const double nu = moduli.poisson();
    gc = f.toughness * f.toughness * (1.0 - nu * nu) / moduli.young();
  }
  if (f.calibrate_on_lattice) {
    const auto stencil = discretization::family_stencil(dim, horizon_ratio);
    double sum = 0.0;
    for (const auto& o : stencil)
      if (o[1] > 0) sum += static_cast<double>(o[1]);
    return gc / (std::pow(spacing, dim + 1) * sum);
  }
  if (dim == 3) return 4.0 * gc / (std::numbers::pi * std::pow(delta, 4));
  return 3.0 * gc / (2.0 * std::pow(delta, 3));
}

material::RetentionModel retention_of(const io::Scene& s, const io::MaterialSpec& m) {
  if (s.physics.fluid == io::FluidPhysics::saturated || !m.fluid)
    return material::SaturatedRetention{};
  const auto& r = m.fluid->retention;
  if (r.model == io::RetentionModel::gardner)
    return material::Gardner{r.gardner_alpha, r.residual_saturation, r.saturated_saturation};
  material::VanGenuchten vg;
  vg.n = r.n;
  vg.air_entry = r.air_entry;
  vg.residual_saturation = r.residual_saturation;
  vg.saturated_saturation = r.saturated_saturation;
  return vg;
}

double initial_effective_stress(const io::Scene& s, const io::MaterialSpec& m) {
  if (!s.initial.zero_total_stress || s.physics.fluid == io::FluidPhysics::none)
    return s.initial.effective_stress;
  const double p0 = s.initial.pore_pressure;
  const double sat = material::evaluate(retention_of(s, m), p0).saturation;
  return sat * p0;
}

bool water_balance_acceptable(const io::Scene& s, double relative_error, double t1, double dt,
                              std::string* why) {
  // The paper's storage and volume-rate forms do not conserve water: recorded, not refused.
  if (s.physics.storage == io::StorageForm::paper) return true;
  if (s.physics.volume_rate == io::VolumeRateRule::paper) return true;
  const double limit = s.solver.max_water_balance_error;
  if (std::abs(relative_error) <= limit) return true;
  // A converged flow stage whose water does not balance: the step is rejected (cut back),
  // never accepted silently.
  if (why) {
    std::ostringstream os;
    os << "flow stage at t = " << t1 << " (dt = " << dt
       << "): the water does not balance (relative error " << relative_error << ", limit " << limit
       << ": solver.max_water_balance_error)";
    *why = os.str();
  }
  return false;
}

int predictor_order(io::PredictorChoice c) {
  switch (c) {
    case io::PredictorChoice::none:
      return 0;
    case io::PredictorChoice::linear:
      return 1;
    case io::PredictorChoice::quadratic:
      break;
  }
  return 2;
}

}  // namespace ppm::simulation
