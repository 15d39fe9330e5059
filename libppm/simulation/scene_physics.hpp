// Physical constants a scene implies, shared by the serial runner (simulation.cpp) and the
// distributed one (parallel/parallel_simulation.cpp), so both read a scene the same way.
#pragma once

#include <string>

#include "io/scene.hpp"
#include "material/retention.hpp"

namespace ppm::simulation {

/// Critical bond energy density w_cr [J/m^(2 dim)] (design §6.2): (40) in 3D,
/// 3 G_c / (2 delta^3) in 2D, G_c from a toughness via (41); or calibrated on the lattice:
/// G_c equals w_cr times the discrete sum of V_i V_j over bonds crossing a unit lattice
/// plane, d^(dim+1) * sum over stencil offsets with o_y > 0 of o_y. `m` must have fracture.
double critical_energy(const io::MaterialSpec& m, int dim, double delta, double spacing,
                       double horizon_ratio);

/// The retention model of a material (saturated in a saturated scene or without fluid).
material::RetentionModel retention_of(const io::Scene& s, const io::MaterialSpec& m);

/// sigma'_0 [Pa] (isotropic, tension positive): the scene's value, or with
/// zero_total_stress the one that cancels the water force, S(p_0) p_0 (design §6.3).
double initial_effective_stress(const io::Scene& s, const io::MaterialSpec& m);

/// The water-balance guard of a converged flow stage (solver.max_water_balance_error): true
/// when the stage's relative balance error is acceptable, i.e. within the limit, or the
/// scene uses the paper's storage or volume rate (which do not conserve mass: the error is
/// recorded, not refused). Otherwise false, with the reason in *why (when given).
bool water_balance_acceptable(const io::Scene& s, double relative_error, double t1, double dt,
                              std::string* why);

/// solver.newton.predictor as a solver::Extrapolator order (none 0, linear 1, quadratic 2).
int predictor_order(io::PredictorChoice c);

}  // namespace ppm::simulation
