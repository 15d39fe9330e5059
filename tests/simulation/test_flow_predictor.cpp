// The step-n flux in the undrained split's predictor (71) (physics.flow_predictor, issue 4):
// a forward-Euler diffusion step inside the mechanical stage. On a permeable saturated plate
// (k = 1e-14 m^2, dt c / d^2 ~ 1e4) whose top is brought to p = 100 kPa, (71) as written moves
// ~1e4 times the water a step can and the mechanical stage takes it as a volume change: the
// top spreads by 1.7 mm after one step (strain 8 %; 0.64 mm left after four) and the stored
// energy is 2.5e3 J/m, a million times the drained estimate. The default limiter keeps the flux's
// drained pressure within the range of the pressures and the conditions (the maximum principle):
// microns, and the energy of the drained plate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>

#include "io/scene.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

struct PlateRun {
  double u_max = 0.0;   ///< [m] max |u| after 4 s
  double energy = 0.0;  ///< [J/m] stored energy after 4 s
  double p_max = 0.0;
};

std::string plate_text(const std::string& predictor, const std::string& solver_extra = "") {
  return R"(ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.02, 0.02]}}
  spacing: 0.001
  horizon_ratio: 3
  sets:
    bottom: {box: {min: [-1, -1], max: [2, 0.00101]}}
    top: {box: {min: [-1, 0.01899], max: [2, 2]}}
materials:
  rock:
    model: correspondence_elastic
    bulk_modulus: 1.0e9
    shear_modulus: 0.6e9
    solid_density: 2000
    porosity: 0.3
    fluid: {permeability: 1.0e-14}
physics: {fluid: saturated, flow_predictor: )" +
         predictor + R"(}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}, pressure: 0}
  - {set: top, pressure: 1.0e5}
time: {end: 4, step: 1}
solver: {newton: {rtol: 1.0e-10, max_iterations: 20})" +
         solver_extra + R"(}
output: {every: 100, fields: [displacement], checkpoint_minutes: 0}
)";
}

PlateRun run_plate(const std::string& predictor) {
  const auto scene = io::parse_scene_text(plate_text(predictor), "plate_" + predictor + ".yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  for (int k = 1; k <= 4; ++k) {
    std::string why;
    EXPECT_TRUE(sim.advance(1.0, &why)) << predictor << ", step " << k << ": " << why;
  }
  PlateRun r;
  const auto u = sim.displacement();
  for (std::size_t i = 0; i + 1 < u.size(); i += 2)
    r.u_max = std::max(r.u_max, std::hypot(u[i], u[i + 1]));
  r.energy = sim.stored_energy();
  const auto p = sim.pressure();
  r.p_max = *std::max_element(p.begin(), p.end());
  std::cout << predictor << ": max |u| = " << r.u_max << " m, stored energy " << r.energy
            << " J/m, max p " << r.p_max << " Pa\n";
  return r;
}

TEST(FlowPredictor, TheLimiterKeepsAPermeablePlateUnderAPressureConditionPhysical) {
  const PlateRun lim = run_plate("limited");
  const PlateRun paper = run_plate("paper");
  // Drained bound: p <= 100 kPa over the 20 mm plate, K_p = 1.8 GPa: strains <= 6e-5,
  // |u| <= 1.2e-6 m, energy <= 0.5 p^2 / K_p * area = 1.1e-3 J/m.
  EXPECT_LT(lim.u_max, 2e-6);
  EXPECT_GT(lim.u_max, 1e-8) << "the water does push the skeleton";
  EXPECT_LT(lim.energy, 1.1e-3);
  EXPECT_LE(lim.p_max, 1.0e5 * (1 + 1e-9));
  // (71) as written: measured 0.64 mm and 1.3e3 J/m after 4 s (limited: 0.53 um, 6.0e-4 J/m).
  EXPECT_GT(paper.u_max, 1e-4);
  EXPECT_GT(paper.energy, 1e2);
}

// solver.max_water_balance_error: a converged flow stage whose water does not balance to the
// limit rejects the step (here a limit below round-off, 1e-300, so every step is rejected;
// the default 1e-4 accepts the same step, whose balance is ~1e-14).
TEST(FlowPredictor, AWaterBalanceOffByMoreThanTheLimitRejectsTheStep) {
  for (const bool strict : {false, true}) {
    const auto scene = io::parse_scene_text(
        plate_text("limited", strict ? ", max_water_balance_error: 1.0e-300" : ""), "b.yaml");
    const auto model = build_model(scene);
    Simulation sim(scene, model);
    std::string why;
    const bool ok = sim.advance(1.0, &why);
    EXPECT_EQ(ok, !strict) << why;
    if (strict) {
      EXPECT_NE(why.find("the water does not balance"), std::string::npos) << why;
      EXPECT_NE(why.find("solver.max_water_balance_error"), std::string::npos) << why;
      EXPECT_EQ(sim.time(), 0.0) << "the state is unchanged";
    } else {
      EXPECT_LT(std::abs(sim.water_balance_error()), 1e-10);
    }
  }
}

}  // namespace
}  // namespace ppm::simulation
