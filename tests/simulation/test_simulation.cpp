// The time loop on small scenes: energy balance of a linear elastic run, zero Newton
// iterations without load change, factorization reuse, cut-back of a too-large step,
// unknown counts of a dry scene.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <limits>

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
  // Linear scene: one factorization for the whole run and, with the (default) predictor,
  // one Newton iteration: from step 2 on the extrapolated displacement of a linear ramp is
  // the solution (its residual is round-off, below the absolute floor).
  EXPECT_EQ(summary.factorizations, 1);
  EXPECT_EQ(summary.newton_iterations, 1);
}

// solver.newton.predictor: the same run without the predictor needs one iteration per step
// and ends in the same state (to the Newton tolerance); a quadratic ramp, which the
// linear predictor misses and the quadratic one extrapolates exactly from step 3 on.
TEST(Simulation, PredictorSavesNewtonIterationsAndChangesNothingElse) {
  auto run = [](const std::string& top, const std::string& predictor, RunSummary* summary,
                int memory = 0) {
    const auto scene = io::parse_scene_text(
        plate_scene(0.06, 0.04, 0.002, "", elastic_material(),
                    loading(top, 6, 1,
                            "solver: {newton: {predictor: " + predictor +
                                ", secant_memory: " + std::to_string(memory) + "}}\n")),
        "predictor.yaml");
    const auto model = build_model(scene);
    Simulation sim(scene, model);
    *summary = sim.run({});
    const auto u = sim.displacement();
    return std::make_pair(std::vector<double>(u.begin(), u.end()), sim.external_work());
  };
  RunSummary none, linear, quadratic;
  const auto [u0, w0] = run("1.0e-6*t", "none", &none);
  const auto [u1, w1] = run("1.0e-6*t", "linear", &linear);
  EXPECT_EQ(none.newton_iterations, 6);
  EXPECT_EQ(linear.newton_iterations, 1);
  double scale = 0.0, diff = 0.0;
  for (std::size_t i = 0; i < u0.size(); ++i) {
    scale = std::max(scale, std::abs(u0[i]));
    diff = std::max(diff, std::abs(u0[i] - u1[i]));
  }
  ASSERT_GT(scale, 5e-6);
  EXPECT_LE(diff, 1e-9 * scale);
  EXPECT_NEAR(w1, w0, 1e-9 * w0);
  // u_top = 1e-7 t^2: linear extrapolation misses every step; quadratic is exact from
  // step 3 (three states: t = 0, 1, 2).
  run("1.0e-7*t*t", "linear", &linear);
  run("1.0e-7*t*t", "quadratic", &quadratic);
  EXPECT_EQ(linear.newton_iterations, 6);
  EXPECT_EQ(quadratic.newton_iterations, 2);
  // solver.newton.secant_memory without a predictor: on the linear ramp every step's
  // correction is the first one's, which the memory holds from step 2 on (exact secants of
  // a linear model): one Newton iteration in all, the same state.
  RunSummary secant;
  const auto [u2, w2] = run("1.0e-6*t", "none", &secant, 4);
  EXPECT_EQ(secant.newton_iterations, 1);
  double d2 = 0.0;
  for (std::size_t i = 0; i < u0.size(); ++i) d2 = std::max(d2, std::abs(u0[i] - u2[i]));
  EXPECT_LE(d2, 1e-9 * scale);
  EXPECT_NEAR(w2, w0, 1e-9 * w0);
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

namespace ppm::simulation {
namespace {

/// A pre-cracked plate pulled apart fast enough to break bonds within a few steps.
std::string cracking_scene(int checkpoint_every) {
  return test::precracked_plate(
      "time: {end: 12, step: 1}\n"
      "output: {every: 3, fields: [displacement, damage, dissipated_energy], checkpoint_every: " +
      std::to_string(checkpoint_every) + ", checkpoint_minutes: 0}\n");
}

TEST(Restart, InterruptedAndRestartedRunEqualsUninterruptedBitwise) {
  const std::string dir = std::string(PPM_BINARY_DIR) + "/tests/simulation";
  const std::string full = dir + "/restart_full.h5", part = dir + "/restart_part.h5";
  const auto scene = io::parse_scene_text(cracking_scene(4), "restart.yaml");
  const auto model = build_model(scene);
  {
    Simulation sim(scene, model);
    RunOptions ro;
    ro.output_path = full;
    const auto summary = sim.run(ro);
    ASSERT_GT(summary.broken_bonds, 0) << "the scene must break bonds to test much";
  }
  {
    Simulation sim(scene, model);
    std::atomic<bool> stop{false};
    test::StopAfter observer(7.0, stop);  // 1-s steps: after step 7
    RunOptions ro;
    ro.output_path = part;
    ro.stop = &stop;
    ro.observer = &observer;
    EXPECT_THROW(sim.run(ro), Interrupted);
  }
  {
    io::ResultsReader r(part);
    ASSERT_TRUE(r.has_checkpoint());
    EXPECT_EQ(r.checkpoint().note, "interrupted");
    EXPECT_EQ(r.history().rows(), 7);
  }
  {
    Simulation sim(scene, model);
    RunOptions ro;
    ro.output_path = part;
    ro.restart = true;
    sim.run(ro);
  }
  test::expect_same_output(full, part);
  io::ResultsReader a(full), b(part);
  EXPECT_FALSE(b.has_checkpoint());
  const auto ha = a.history(), hb = b.history();
  EXPECT_EQ(ha.scalars.at("stored_energy"), hb.scalars.at("stored_energy"));
  EXPECT_EQ(ha.scalars.at("broken_bonds"), hb.scalars.at("broken_bonds"));
  EXPECT_EQ(ha.reactions.at("top"), hb.reactions.at("top"));
}

TEST(Failure, ForcedNaNCutsBackThenWritesARestartableLastGoodState) {
  const std::string path = std::string(PPM_BINARY_DIR) + "/tests/simulation/nan.h5";
  const auto scene = io::parse_scene_text(cracking_scene(0), "nan.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  int calls = 0;
  sim.set_residual_hook([&](Index step, std::span<double> r) {
    if (step == 5) {
      r[931] = std::numeric_limits<double>::quiet_NaN();  // point 465, y (interior)
      ++calls;
    }
  });
  RunOptions ro;
  ro.output_path = path;
  try {
    sim.run(ro);
    FAIL() << "a NaN on every try must fail the run";
  } catch (const NumericalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("not finite"), std::string::npos) << what;
    EXPECT_NE(what.find("point 465"), std::string::npos) << what;
    EXPECT_NE(what.find("cut-backs"), std::string::npos) << what;
  }
  EXPECT_EQ(calls, scene.time.max_cutbacks + 1);  // every try failed at its first residual
  io::ResultsReader r(path);
  ASSERT_TRUE(r.has_checkpoint());
  const auto cp = r.checkpoint();
  EXPECT_NE(cp.note.find("failure"), std::string::npos);
  EXPECT_DOUBLE_EQ(cp.scalars.at("time"), 4.0);  // last good state: step 4
  // Restart without the fault completes.
  Simulation again(scene, model);
  RunOptions rr;
  rr.output_path = path;
  rr.restart = true;
  again.run(rr);
  EXPECT_NEAR(again.time(), 12.0, 1e-12);
}

}  // namespace
}  // namespace ppm::simulation
