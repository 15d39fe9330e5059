// Fragments cut off from every support (issue 3): the points of a component of the
// unbroken-bond graph that holds no prescribed displacement carry no water force (a piece
// surrounded by water feels no net force) and, quasi-static, are held where they are.
// Without that a fragment loaded by the water force on its broken bonds has no
// equilibrium: the mechanical Newton stagnates at a constant residual through every
// cut-back.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "io/scene.hpp"
#include "scene_util.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

/// Saturated plate 20 x 20 mm (d = 1 mm) held at the bottom, water pushed in from the top
/// (p = 100 kPa, drained bottom); optionally a closed pre-cut square ring (7..13 mm) that
/// cuts out a 6 x 6 block.
std::string ring_scene(bool ring, const std::string& time) {
  std::string s = R"(ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.02, 0.02]}}
  spacing: 0.001
  horizon_ratio: 3
)";
  if (ring)
    s += "  cracks:\n    - {name: ring, polyline: [[0.007, 0.007], [0.013, 0.007], [0.013, "
         "0.013], [0.007, 0.013], [0.007, 0.007]]}\n";
  s += R"(  sets:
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
physics: {fluid: saturated}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}, pressure: 0}
  - {set: top, pressure: 1.0e5}
)";
  return s + time +
         "solver: {newton: {rtol: 1.0e-10, max_iterations: 20}}\noutput: {every: 100, fields: "
         "[displacement], checkpoint_minutes: 0}\n";
}

bool in_block(const double* x) {
  return x[0] > 0.007 && x[0] < 0.013 && x[1] > 0.007 && x[1] < 0.013;
}

// The cut-out block is detached from the start, carries no water force and stays where it
// is; the frame around it deforms as the water comes in, and the run needs no cut-back.
TEST(Fragments, APreCutBlockCarriesNoWaterForceAndIsHeld) {
  const std::string time = "time: {end: 4, step: 1}\n";
  const auto scene = io::parse_scene_text(ring_scene(true, time), "ring.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  const auto det = sim.detached();
  ASSERT_EQ(det.size(), static_cast<std::size_t>(model.points.size()));
  Index inside = 0;
  for (Index i = 0; i < model.points.size(); ++i) {
    const bool in = in_block(model.points.coords(i));
    inside += in;
    EXPECT_EQ(det[i], in ? 1 : 0) << "point " << i;
  }
  EXPECT_EQ(inside, 36);
  for (int k = 1; k <= 4; ++k) {
    std::string why;
    ASSERT_TRUE(sim.advance(1.0, &why)) << "step " << k << ": " << why;
    EXPECT_EQ(sim.last_step().detached_points, 36);
    EXPECT_LE(sim.last_step().newton_iterations, 3) << "step " << k;
  }
  const auto u = sim.displacement();
  double frame = 0.0, block = 0.0;
  for (Index i = 0; i < model.points.size(); ++i) {
    double& worst = in_block(model.points.coords(i)) ? block : frame;
    worst = std::max(worst, std::hypot(u[2 * i], u[2 * i + 1]));
  }
  std::cout << "max |u|: frame " << frame << " m, block " << block << " m\n";

  EXPECT_GT(frame, 1e-8) << "the water deforms the frame";
  EXPECT_EQ(block, 0.0) << "the block is held where it was";
  // The pressure field is that of the plate: the block still takes part in the flow.
  const auto p = sim.pressure();
  EXPECT_GT(*std::max_element(p.begin(), p.end()), 0.5e5);
}

// An intact plate has no fragment (the union-find itself: DetachedPoints.*).
TEST(Fragments, AnIntactPlateHasNone) {
  const auto scene = io::parse_scene_text(ring_scene(false, "time: {end: 1, step: 1}\n"), "p.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  const auto det = sim.detached();
  EXPECT_EQ(std::count(det.begin(), det.end(), 1), 0);
  std::string why;
  ASSERT_TRUE(sim.advance(1.0, &why)) << why;
  EXPECT_EQ(sim.last_step().detached_points, 0);
}

// tests/parallel/fracture_plate.yaml with the paper's fracture force (Gamma_force) and the
// unlimited flow predictor (71) (physics.flow_predictor: paper, whose explicit flux pumps the
// plate's drained edges so that it shatters: 1,615 broken pairs at t = 3 s against none with
// the default limiter, which needs a 5x faster load to cut out fragments): from t = 3 s
// breakage cuts out fragments, among them the three points {399, 429, 430} (x = 9.5..10.5 mm,
// y = 13.5..14.5 mm), which the water force on their broken bonds pushed with nothing to hold
// them: step 5 stagnated at |R| = 26 N through six cut-backs. Now they are detached, and
// step 5 converges.
TEST(Fragments, BreakageCutsOutFragmentsInTheSaturatedFracturePlate) {
  const std::string text = test::shattering_fracture_plate("paper", 5);
  const auto scene = io::parse_scene_text(text, "fracture_plate_paper.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model, 2);
  for (int k = 1; k <= 5; ++k) {
    std::string why;
    ASSERT_TRUE(sim.advance(1.0, &why)) << "step " << k << ": " << why;
    std::cout << "step " << k << ": Newton " << sim.last_step().newton_iterations << ", broken "
              << sim.last_step().broken_bonds << ", detached " << sim.last_step().detached_points
              << "\n";
    if (k < 3) {
      EXPECT_EQ(sim.last_step().detached_points, 0) << "step " << k;
    }
  }
  const auto det = sim.detached();
  for (const Index i : {399, 429, 430}) {
    EXPECT_EQ(det[i], 1) << "point " << i;
  }
  EXPECT_GE(sim.last_step().detached_points, 3);
}

}  // namespace
}  // namespace ppm::simulation
