// The time loop on small scenes: energy balance of a linear elastic run, zero Newton
// iterations without load change, factorization reuse, cut-back of a too-large step,
// unknown counts of a dry scene.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.hpp"
#include "scene_util.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

using test::elastic_material;
using test::plate_scene;

std::string loading(const std::string& top_y, double end, double step,
                    const std::string& solver = "") {
  return "physics: {fluid: none, inertia: false}\nboundary_conditions:\n"
         "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
         "  - {set: top, displacement: {x: 0, y: \"" +
         top_y + "\"}}\ntime: {end: " + std::to_string(end) + ", step: " + std::to_string(step) +
         "}\n" + solver;
}

TEST(Simulation, ExternalWorkEqualsStoredEnergyWithoutBreakage) {
  const auto scene = io::parse_scene_text(
      plate_scene(0.06, 0.04, 0.002, "", elastic_material(), loading("1.0e-6*t", 5, 1)),
      "energy.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  const auto summary = sim.run({});
  EXPECT_EQ(summary.steps, 5);
  ASSERT_GT(sim.external_work(), 0.0);
  // Linear elastic, displacement control: trapezoidal work is exact.
  EXPECT_NEAR(sim.external_work() / sim.stored_energy(), 1.0, 1e-6);
  // Top and bottom reactions balance (no body force).
  const auto rt = sim.reaction("top"), rb = sim.reaction("bottom");
  EXPECT_GT(rt[1], 0.0);
  EXPECT_NEAR(rt[1] + rb[1], 0.0, 1e-8 * rt[1]);
  // Linear scene: one factorization for the whole run, one Newton iteration per step.
  EXPECT_EQ(summary.factorizations, 1);
  EXPECT_EQ(summary.newton_iterations, 5);
}

TEST(Simulation, NoLoadChangeConvergesInZeroIterations) {
  const auto scene = io::parse_scene_text(
      plate_scene(0.04, 0.04, 0.004, "", elastic_material(), loading("0", 3, 1)), "zero.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(sim.advance(1.0));
    EXPECT_EQ(sim.last_step().newton_iterations, 0);
  }
}

TEST(Simulation, DryScenHasOnlyDisplacementUnknowns) {
  const auto scene = io::parse_scene_text(
      plate_scene(0.04, 0.02, 0.002, "", elastic_material(), loading("0", 1, 1)), "dry.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  EXPECT_EQ(sim.layout().points, 20 * 10);
  EXPECT_EQ(sim.layout().displacement_unknowns, 2 * 20 * 10);
  EXPECT_EQ(sim.layout().pressure_unknowns, 0);
  EXPECT_EQ(sim.layout().fracture_pressure_unknowns, 0);
}

TEST(Simulation, TooLargeStepIsCutBackAndCompletes) {
  // Ordinary model (geometrically nonlinear), Newton allowed two iterations: the full
  // step of 2 % strain fails, halved steps succeed.
  const auto scene = io::parse_scene_text(
      plate_scene(
          0.04, 0.04, 0.004, "", elastic_material("ordinary_elastic"),
          loading("8.0e-4*t", 1, 1, "solver: {newton: {rtol: 1.0e-9, max_iterations: 2}}\n")),
      "cutback.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  std::string why;
  {
    Simulation probe(scene, model);
    EXPECT_FALSE(probe.advance(1.0, &why));
    EXPECT_NE(why.find("no convergence"), std::string::npos) << why;
  }
  const auto summary = sim.run({});
  EXPECT_GT(summary.cutbacks, 0);
  EXPECT_NEAR(sim.time(), 1.0, 1e-12);
  // The final state satisfies the prescribed displacement.
  const auto u = sim.displacement();
  for (Index p : model.sets.at("top")) EXPECT_NEAR(u[p * 2 + 1], 8.0e-4, 1e-15);
}

}  // namespace
}  // namespace ppm::simulation
