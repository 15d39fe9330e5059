#include "simulation/scene_physics.hpp"

#include <cmath>
#include <numbers>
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

}  // namespace ppm::simulation
