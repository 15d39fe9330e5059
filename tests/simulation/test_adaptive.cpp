// Adaptive time steps (time.adaptive, design §6.4; docs/numerics.md, "Adaptive time
// steps"): bonds break only in base steps, so a cracking run takes the fixed run's crack;
// steps land on every output step; a restarted adaptive run continues bitwise. The
// pressure's error control is verified on Terzaghi (tests/verification/test_terzaghi.cpp).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "io/results_file.hpp"
#include "scene_util.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

/// A pre-cracked plate pulled apart at a constant rate (dry, quasi-static): bonds start to
/// break at t ~ 3 s and the crack runs from there. Base step 0.25 s to t = 8 s.
std::string cracking_scene(const std::string& adaptive, const std::string& output) {
  return test::precracked_plate("time: {end: 8, step: 0.25" + adaptive +
                                "}\nsolver: {newton: {rtol: 1.0e-10}}\n" + output);
}

struct Recorder final : public Observer {
  std::vector<StepReport> steps;
  std::vector<std::string> rejections;
  void on_step(const StepReport& r, double) override { steps.push_back(r); }
  void on_rejected(double, double, const std::string& why) override { rejections.push_back(why); }
};

struct RunResult {
  RunSummary summary;
  Recorder log;
  std::vector<std::uint8_t> broken;
  double dissipated = 0.0;
};

RunResult run_scene(const std::string& yaml, const std::string& output_path = "") {
  const auto scene = io::parse_scene_text(yaml, "adaptive.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  RunResult r;
  RunOptions ro;
  ro.observer = &r.log;
  ro.output_path = output_path;
  r.summary = sim.run(ro);
  r.broken.assign(sim.broken().begin(), sim.broken().end());
  r.dissipated = sim.dissipated_energy_total();
  return r;
}

TEST(AdaptiveSteps, BondsBreakOnlyInBaseStepsAndTheCrackIsTheFixedRuns) {
  const std::string out = "output: {every: 32}\n";
  const RunResult fixed = run_scene(cracking_scene("", out));
  const RunResult adapt = run_scene(cracking_scene(", adaptive: {max_step: 2}", out));
  ASSERT_GT(fixed.summary.broken_bonds, 50) << "the scene must crack to test much";
  EXPECT_EQ(fixed.summary.steps, 32);
  // The same bonds broken (quasi-static linear elasticity: the state between breakage
  // events does not depend on the steps) and the same dissipation to the Newton tolerance.
  EXPECT_EQ(adapt.broken, fixed.broken);
  EXPECT_NEAR(adapt.dissipated, fixed.dissipated, 1e-9 * fixed.dissipated);
  // Every step that broke bonds was a base step, and broke them at the fixed run's time.
  std::vector<double> t_fixed, t_adapt;
  for (const auto& s : fixed.log.steps)
    if (s.new_broken_bonds > 0) t_fixed.push_back(s.time);
  for (const auto& s : adapt.log.steps) {
    if (s.new_broken_bonds > 0) {
      EXPECT_NEAR(s.dt, 0.25, 1e-12) << "t = " << s.time;
      t_adapt.push_back(s.time);
    }
    EXPECT_LE(s.dt, 2.0 + 1e-12);
  }
  EXPECT_EQ(t_adapt, t_fixed);
  // Before the first breakage the steps grew (0.25, 0.5, 1 s); each longer step that
  // broke bonds was rejected and redone at the base step.
  EXPECT_LT(adapt.summary.steps, fixed.summary.steps);
  EXPECT_GT(adapt.summary.rejected_steps, 0);
  EXPECT_EQ(adapt.summary.cutbacks, 0);
  for (const auto& why : adapt.log.rejections)
    EXPECT_NE(why.find("bonds broke in a step of"), std::string::npos) << why;
  double longest = 0.0;
  for (const auto& s : adapt.log.steps) longest = std::max(longest, s.dt);
  EXPECT_NEAR(longest, 1.0, 1e-12);  // the 2-s step from t = 1.75 s broke bonds
  std::cout << "fixed: " << fixed.summary.steps << " steps; adaptive: " << adapt.summary.steps
            << " steps (" << adapt.summary.rejected_steps << " rejected), "
            << fixed.summary.broken_bonds << " bonds broken in both" << std::endl;
}

TEST(AdaptiveSteps, StepsLandOnEveryOutputStep) {
  const std::string dir = std::string(PPM_BINARY_DIR) + "/tests/simulation";
  const std::string out = "output: {every: 6, fields: [displacement, damage]}\n";
  run_scene(cracking_scene("", out), dir + "/adaptive_fixed.h5");
  const RunResult adapt =
      run_scene(cracking_scene(", adaptive: {max_step: 1.0}", out), dir + "/adaptive_adapt.h5");
  io::ResultsReader a(dir + "/adaptive_fixed.h5"), b(dir + "/adaptive_adapt.h5");
  // Output steps 0, 6, 12, ... 30 and the last (32), at the same times with the same cracks.
  ASSERT_EQ(a.steps(), b.steps());
  EXPECT_EQ(a.steps().size(), 7u);
  for (Index k : a.steps()) {
    const auto sa = a.read_step(k), sb = b.read_step(k);
    EXPECT_EQ(sa.time, sb.time) << "step " << k;
    EXPECT_EQ(sa.broken, sb.broken) << "step " << k;
  }
  // The history has one row per step taken, with its dt.
  const auto h = b.history();
  EXPECT_EQ(static_cast<Index>(h.rows()), adapt.summary.steps);
  double sum = 0.0;
  for (double dt : h.scalars.at("dt")) sum += dt;
  EXPECT_NEAR(sum, 8.0, 1e-12);
}

TEST(AdaptiveSteps, RestartedRunEqualsUninterruptedBitwise) {
  // Interrupted after t = 2.5 s, while the steps are long (the controller's k is part of
  // the checkpoint): the restarted run takes the same steps and gives the same bits.
  const std::string dir = std::string(PPM_BINARY_DIR) + "/tests/simulation";
  const std::string full = dir + "/adaptive_full.h5", part = dir + "/adaptive_part.h5";
  const std::string yaml = cracking_scene(", adaptive: {max_step: 2}",
                                          "output: {every: 4, fields: [displacement, damage]}\n");
  const auto scene = io::parse_scene_text(yaml, "adaptive.yaml");
  const auto model = build_model(scene);
  Recorder whole;
  {
    Simulation sim(scene, model);
    RunOptions ro;
    ro.output_path = full;
    ro.observer = &whole;
    sim.run(ro);
  }
  {
    Simulation sim(scene, model);
    std::atomic<bool> stop{false};
    test::StopAfter observer(2.5, stop);
    RunOptions ro;
    ro.output_path = part;
    ro.stop = &stop;
    ro.observer = &observer;
    EXPECT_THROW(sim.run(ro), Interrupted);
  }
  Recorder rest;
  {
    Simulation sim(scene, model);
    RunOptions ro;
    ro.output_path = part;
    ro.restart = true;
    ro.observer = &rest;
    sim.run(ro);
  }
  ASSERT_FALSE(rest.steps.empty());
  std::vector<double> dt_whole, dt_rest;
  for (const auto& s : whole.steps)
    if (s.time > rest.steps.front().time - 1e-12) dt_whole.push_back(s.dt);
  for (const auto& s : rest.steps) dt_rest.push_back(s.dt);
  EXPECT_EQ(dt_rest, dt_whole);
  test::expect_same_output(full, part);
  EXPECT_EQ(io::ResultsReader(full).history().scalars.at("dt"),
            io::ResultsReader(part).history().scalars.at("dt"));
}

/// example 4 in 2D: a 30 x 30 mm soil column dried through its top layer (d = 1 mm, the
/// boundary layer 3 mm), 1 s base steps. The undrained split's mechanical stage carries the
/// explicit step-n flux (71): after a long step the drying layer's pressures start the next
/// step off their equilibrium by a few hundred Pa, and a shorter retry does not shrink that.
std::string drying_scene(const std::string& time) {
  return R"(ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.03, 0.03]}}
  spacing: 0.001
  horizon_ratio: 3
  sets:
    base: {box: {min: [-1, -1], max: [2, 0.00101]}}
  layers: [{side: top, thickness: horizon, set: top_layer}]
materials:
  soil:
    model: correspondence_elastic
    bulk_modulus: 5.0e6
    shear_modulus: 2.1e6
    solid_density: 2000
    porosity: 0.1
    fluid:
      permeability: 1.0e-14
      retention: {model: van_genuchten, n: 1.25, air_entry: 1.0e5}
physics: {fluid: unsaturated}
initial: {suction: 5.0e4, zero_total_stress: true}
boundary_conditions:
  - {set: base, displacement: {x: 0, y: 0}}
  - {set: top_layer, water_flux: -0.015}
solver: {newton: {rtol: 1.0e-6}}
output: {every: 300}
)" + time +
         "\n";
}

// A step whose shorter retry does not lower the error estimate is accepted and held
// (docs/numerics.md, "Adaptive time steps"): the drying scene then takes far fewer steps
// than the fixed run and stays within a few tolerances of it.
TEST(AdaptiveSteps, AnEstimateAShorterRetryDoesNotLowerHoldsTheStep) {
  struct Run {
    RunSummary summary;
    Recorder log;
    std::vector<double> p;
  };
  auto run = [](const std::string& time) {
    const auto scene = io::parse_scene_text(drying_scene(time), "drying.yaml");
    const auto model = build_model(scene);
    Simulation sim(scene, model);
    Run r;
    RunOptions ro;
    ro.observer = &r.log;
    r.summary = sim.run(ro);
    r.p.assign(sim.pressure().begin(), sim.pressure().end());
    return r;
  };
  const double tol = 100.0;
  const Run fixed = run("time: {end: 1200, step: 1.0}");
  const Run adapt =
      run("time: {end: 1200, step: 1.0, adaptive: {max_step: 300, "
          "pressure_tolerance: 100}}");
  double diff = 0.0, drop = 0.0;
  for (std::size_t i = 0; i < fixed.p.size(); ++i) {
    diff = std::max(diff, std::abs(adapt.p[i] - fixed.p[i]));
    drop = std::max(drop, std::abs(fixed.p[i] + 5.0e4));
  }
  int held = 0;
  for (const auto& s : adapt.log.steps)
    if (s.error_held) {
      ++held;
      EXPECT_GT(s.error_ratio, 1.0) << "t = " << s.time;
    }
  std::cout << "fixed: " << fixed.summary.steps << " steps; adaptive: " << adapt.summary.steps
            << " (" << adapt.summary.rejected_steps << " rejected, " << adapt.summary.held_steps
            << " held); max |p - p_fixed| = " << diff << " Pa at t = 1200 s, suction rise " << drop
            << " Pa" << std::endl;
  EXPECT_EQ(held, adapt.summary.held_steps);
  // Measured: 48 steps (14 rejected, 4 held), 234 Pa; without the rule 82 steps (31
  // rejected), 59 Pa. The held steps trade a little accuracy for not shrinking the step
  // against an estimate it cannot lower; the difference stays a few tolerances.
  EXPECT_GT(adapt.summary.held_steps, 0);
  EXPECT_LT(adapt.summary.steps, 65);
  EXPECT_LT(diff, 4.0 * tol);
  EXPECT_GT(drop, 5.0e3);  // the scene dries: the comparison means something
}

}  // namespace
}  // namespace ppm::simulation
