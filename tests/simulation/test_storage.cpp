// physics.storage (design §6.3): the flow stage's mass-conservative storage closes the
// water balance to the Newton tolerance in every step; the paper's capacity form (84),
// (97), C(p_n+1) (p_n+1 - p_n), does not where the capacity changes over a step (a wetting
// front in a van Genuchten soil: Celia et al. 1990), and its error is recorded instead of
// rejecting the step.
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

struct Infiltration {
  double max_error = 0.0;   ///< largest |relative balance error| of a step
  double water_gain = 0.0;  ///< pore water taken in over the run, sum (S - S_0) V [m^2]
  int steps = 0;
};

// A 40 mm x 200 mm column (d = 5 mm) of a van Genuchten soil (n = 1.25, air entry 10 kPa)
// at 60 kPa suction on a rigid skeleton, its top held at p = 0: a wetting front moves down.
Infiltration infiltrate(const std::string& storage, double limit) {
  const std::string yaml = R"(ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.04, 0.2]}}
  spacing: 0.005
  horizon_ratio: 3
  sets:
    top: {box: {min: [-1, 0.19], max: [1, 1]}}
materials:
  soil:
    bulk_modulus: 5.0e7
    shear_modulus: 3.0e7
    porosity: 0.4
    fluid:
      permeability: 1.0e-12
      retention: {model: van_genuchten, n: 1.25, air_entry: 1.0e4, residual_saturation: 0.05}
physics: {fluid: unsaturated, rigid_skeleton: true, storage: )" +
                           storage + R"(}
initial: {suction: 6.0e4}
boundary_conditions:
  - {set: top, pressure: 0}
time: {end: 2000, step: 200}
solver: {newton: {rtol: 1.0e-10}, max_water_balance_error: )" +
                           std::to_string(limit) + "}\n";
  const auto scene = io::parse_scene_text(yaml, "column.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  Infiltration run;
  auto water = [&] {
    double w = 0.0;
    const auto s = sim.saturation();
    for (Index i = 0; i < model.points.size(); ++i) w += s[i] * model.points.volume[i];
    return w;
  };
  const double w0 = water();
  for (int k = 0; k < 10; ++k) {
    std::string why;
    EXPECT_TRUE(sim.advance(200.0, &why)) << storage << ": " << why;
    run.max_error = std::max(run.max_error, std::abs(sim.water_balance_error()));
    ++run.steps;
  }
  run.water_gain = water() - w0;
  return run;
}

TEST(Storage, ConservativeBalancesAndThePaperFormDoesNot) {
  const Infiltration conservative = infiltrate("conservative", 1e-4);
  const Infiltration paper = infiltrate("paper", 1e-4);  // the limit does not apply to it
  std::cout << "max |balance error| per step: conservative " << conservative.max_error << ", paper "
            << paper.max_error << "; water taken in " << conservative.water_gain << " / "
            << paper.water_gain << " m^2 of pore space\n";
  EXPECT_EQ(conservative.steps, 10);
  EXPECT_EQ(paper.steps, 10);
  // Measured: 5.7e-14 and 0.10 (the first step of the front); the paper form takes in
  // 0.00210 m^2 of pore water against 0.00231 (9 % less, lost to its balance error).
  EXPECT_LT(conservative.max_error, 1e-9);
  EXPECT_GT(paper.max_error, 1e-2);
  EXPECT_GT(conservative.water_gain, 0.0);
  EXPECT_LT(paper.water_gain, 0.97 * conservative.water_gain);
  EXPECT_GT(paper.water_gain, 0.5 * conservative.water_gain);
}

}  // namespace
}  // namespace ppm::simulation
