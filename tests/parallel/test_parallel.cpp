// The distributed path against the serial Simulation on the same scenes (issue 10): run
// with `mpirun -np 1` and `-np 2`; every rank also runs the serial reference. Fields must
// agree to 1e-9 relative (max |a - b| / max |a|): elastic mechanics, a geometrically
// nonlinear dynamic run, flow on a rigid skeleton (unsaturated, periodic), an edge crack
// that grows across the partition boundary (the same broken-bond set), coupled flow with
// and without fracture flow (the same fracture points, p_f and apertures). The results
// file of a distributed run has the serial schema. Also: `test_parallel --compare A B`
// compares two results files (used by run_ppm_solve.cmake).
#include <gtest/gtest.h>
#include <petscsys.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <utility>

#include "core/error.hpp"
#include "io/results_file.hpp"
#include "parallel/distributed.hpp"
#include "parallel/environment.hpp"
#include "parallel/parallel_simulation.hpp"
#include "parallel/partition.hpp"
#include "scene_util.hpp"
#include "simulation/simulation.hpp"

namespace ppm::parallel {
namespace {

constexpr double kTol = 1e-9;

int rank() {
  return world_rank();
}
int size() {
  return world_size();
}

template <class A, class B>
double rel_diff(const A& a, const B& b) {
  if (a.size() != b.size()) return std::numeric_limits<double>::infinity();
  double diff = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double x = a[i], y = b[i];
    if (std::isnan(x) && std::isnan(y)) continue;
    diff = std::max(diff, std::abs(x - y));
    scale = std::max(scale, std::abs(x));
  }
  return scale > 0 ? diff / scale : diff;
}

/// Prints a measured serial-vs-distributed difference on rank 0 and returns it.
double measured(const std::string& what, double value) {
  if (rank() == 0) std::cout << "  max rel diff " << what << " = " << value << "\n";
  return value;
}

std::string newton_tight() {
  return "solver: {newton: {rtol: 1.0e-12, max_iterations: 30}}\n";
}

std::string elastic_scene() {
  return test::plate_scene(0.04, 0.02, 0.001, "", test::elastic_material(),
                           "physics: {fluid: none, inertia: false}\nboundary_conditions:\n"
                           "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
                           "  - {set: top, displacement: {x: \"3.0e-7*t\", y: \"1.0e-6*t\"}}\n"
                           "time: {end: 4, step: 1}\n" +
                               newton_tight());
}

std::string crack_scene() {
  return test::precracked_plate(
      "time: {end: 12, step: 1}\n"
      "output: {every: 1, fields: [displacement, damage, dissipated_energy, broken], "
      "checkpoint_minutes: 0}\n" +
      newton_tight());
}

TEST(Parallel, ElasticPlateMatchesSerial) {
  const auto scene = io::parse_scene_text(elastic_scene(), "elastic.yaml");
  const auto model = simulation::build_model(scene);
  simulation::Simulation serial(scene, model);
  ParallelSimulation par(scene, model);
  for (int k = 0; k < 4; ++k) {
    std::string why_s, why_p;
    ASSERT_TRUE(serial.advance(1.0, &why_s)) << why_s;
    ASSERT_TRUE(par.advance(1.0, &why_p)) << why_p;
  }
  const auto u = par.displacement();
  const auto us = serial.displacement();
  EXPECT_LT(measured("us, u", rel_diff(us, u)), kTol);
  double umax = 0.0;
  for (double x : us) umax = std::max(umax, std::abs(x));
  EXPECT_GT(umax, 3.9e-6);  // the top moved 4 um
  EXPECT_LT(measured("serial.reaction(top), par.reaction(top)",
                     rel_diff(serial.reaction("top"), par.reaction("top"))),
            kTol);
  EXPECT_NEAR(par.external_work() / serial.external_work(), 1.0, kTol);
  EXPECT_NEAR(par.stored_energy() / serial.stored_energy(), 1.0, kTol);
  EXPECT_EQ(par.last_step().newton_iterations, serial.last_step().newton_iterations);
  const auto cs = par.comm_stats();
  if (size() > 1) {
    EXPECT_GT(cs.ghost_points, 0);
    // 40 x 20 plate cut across x: 2 hops of m = 3 -> 6 columns of 20 ghost points.
    EXPECT_EQ(cs.ghost_points, 6 * 20);
    EXPECT_DOUBLE_EQ(cs.bytes_per_update, 8.0 * 2 * 6 * 20);
  } else {
    EXPECT_EQ(cs.ghost_points, 0);
  }
}

TEST(Parallel, NonlinearDynamicPlateMatchesSerial) {
  // Ordinary model (Newton iterates), implicit Newmark, a body force and a force density.
  const auto scene = io::parse_scene_text(
      test::plate_scene(0.02, 0.012, 0.001, "", test::elastic_material("ordinary_elastic"),
                        "physics: {fluid: none, inertia: true, gravity: [0, -9.81]}\n"
                        "boundary_conditions:\n"
                        "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
                        "  - {set: top, force_density: {x: \"2.0e9*t\"}}\n"
                        "time: {end: 4.0e-6, step: 1.0e-6}\n" +
                            newton_tight()),
      "dynamic.yaml");
  const auto model = simulation::build_model(scene);
  simulation::Simulation serial(scene, model);
  ParallelSimulation par(scene, model);
  int iterations = 0;
  for (int k = 0; k < 4; ++k) {
    std::string why;
    ASSERT_TRUE(serial.advance(1.0e-6, &why)) << why;
    ASSERT_TRUE(par.advance(1.0e-6, &why)) << why;
    iterations += par.last_step().newton_iterations;
  }
  EXPECT_GT(iterations, 4) << "the ordinary model needs Newton iterations";
  EXPECT_LT(measured("serial.displacement(), par.displacement()",
                     rel_diff(serial.displacement(), par.displacement())),
            kTol);
  EXPECT_LT(
      measured("serial.velocity(), par.velocity()", rel_diff(serial.velocity(), par.velocity())),
      kTol);
  EXPECT_LT(measured("serial.reaction(bottom), par.reaction(bottom)",
                     rel_diff(serial.reaction("bottom"), par.reaction("bottom"))),
            kTol);
}

TEST(Parallel, RigidSkeletonInfiltrationMatchesSerial) {
  // Unsaturated Gardner column, periodic in x, gravity, a water table and an inflow.
  const std::string text =
      "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, -0.03], max: [0.07, 0.3]}}\n"
      "  spacing: 0.01\n  horizon_ratio: 3\n  periodic: [x]\n  sets:\n"
      "    table: {box: {min: [-1, -1], max: [1, 0]}}\n"
      "    top: {box: {min: [-1, 0.27], max: [1, 1]}}\n"
      "materials:\n  soil:\n    model: correspondence_elastic\n    bulk_modulus: 1.0e7\n"
      "    shear_modulus: 0.6e7\n    porosity: 0.4\n"
      "    fluid: {permeability: 1.0e-12, retention: {model: gardner, alpha: 1.0e-3}}\n"
      "physics: {fluid: unsaturated, rigid_skeleton: true, gravity: [0, -9.81]}\n"
      "initial: {pore_pressure: -2000}\n"
      "boundary_conditions:\n"
      "  - {set: table, pressure: 0}\n"
      "  - {set: top, water_flux: 0.5}\n"
      "time: {end: 400, step: 100}\n" +
      newton_tight();
  const auto scene = io::parse_scene_text(text, "flow.yaml");
  const auto model = simulation::build_model(scene);
  simulation::Simulation serial(scene, model);
  ParallelSimulation par(scene, model);
  int iterations = 0;
  for (int k = 0; k < 4; ++k) {
    std::string why;
    ASSERT_TRUE(serial.advance(100.0, &why)) << why;
    ASSERT_TRUE(par.advance(100.0, &why)) << why;
    iterations += par.last_step().newton_iterations_flow;
  }
  EXPECT_GT(iterations, 4) << "unsaturated flow is nonlinear";
  const auto p = par.pressure();
  const auto ps = serial.pressure();
  EXPECT_LT(measured("ps, p", rel_diff(ps, p)), kTol);
  EXPECT_LT(measured("serial.saturation(), par.saturation()",
                     rel_diff(serial.saturation(), par.saturation())),
            kTol);
  // The pressure moved: the column is wetting from the top.
  double change = 0.0;
  for (double v : ps) change = std::max(change, std::abs(v + 2000.0));
  EXPECT_GT(change, 100.0);
  EXPECT_LT(std::abs(par.water_balance_error()), 1e-8);
  EXPECT_NEAR(par.water_balance_error(), serial.water_balance_error(), 1e-10);
}

TEST(Parallel, CrackAcrossThePartitionBoundaryMatchesSerial) {
  const auto scene = io::parse_scene_text(crack_scene(), "crack.yaml");
  const auto model = simulation::build_model(scene);
  simulation::Simulation serial(scene, model);
  ParallelSimulation par(scene, model);
  for (int k = 0; k < 12; ++k) {
    std::string why;
    ASSERT_TRUE(serial.advance(1.0, &why)) << why;
    ASSERT_TRUE(par.advance(1.0, &why)) << why;
    ASSERT_EQ(par.broken_bond_count(), serial.broken_bond_count()) << "step " << k + 1;
  }
  ASSERT_GT(serial.broken_bond_count(), 20) << "the crack must grow";
  const auto b = par.broken();
  const auto bs = serial.broken();
  ASSERT_EQ(b.size(), bs.size());
  Index differ = 0, crossing = 0, beyond = 0;
  const auto part = partition_rcb(model.points, 2);
  const auto& fam = model.family;
  for (Index i = 0; i < model.points.size(); ++i)
    for (Index q = fam.begin(i); q < fam.end(i); ++q) {
      differ += b[q] != bs[q];
      if (!bs[q] || fam.precut[q]) continue;
      const Index j = fam.neighbors[q];
      crossing += part.owner[i] != part.owner[j];
      beyond += part.owner[i] == 1 && part.owner[j] == 1;
    }
  EXPECT_EQ(differ, 0) << "same broken-bond set";
  // With 2 parts the cut is at x = 15 mm; the crack tip starts at x = 10 mm on rank 0.
  EXPECT_GT(crossing, 0) << "broken bonds across the partition boundary";
  EXPECT_GT(beyond, 0) << "the crack grew into the second part";
  EXPECT_LT(measured("serial.displacement(), par.displacement()",
                     rel_diff(serial.displacement(), par.displacement())),
            kTol);
  EXPECT_LT(measured("serial.damage(), par.damage()", rel_diff(serial.damage(), par.damage())),
            kTol);
  EXPECT_LT(measured("serial.dissipated_energy(), par.dissipated_energy()",
                     rel_diff(serial.dissipated_energy(), par.dissipated_energy())),
            kTol);
  EXPECT_NEAR(par.dissipated_energy_total() / serial.dissipated_energy_total(), 1.0, kTol);
  EXPECT_LT(measured("serial.reaction(top), par.reaction(top)",
                     rel_diff(serial.reaction("top"), par.reaction("top"))),
            kTol);
  if (rank() == 0) {
    std::cout << "crack: " << serial.broken_bond_count() << " broken pairs, " << crossing / 2
              << " across the partition, " << beyond / 2 << " inside part 1\n";
  }
}

TEST(Parallel, KrylovPreconditionersCarryTheCrackingPlate) {
  // CG on the cracking plate (solver.linear: cg): GAMG with its default Chebyshev
  // smoother failed at step 12 (DIVERGED_INDEFINITE_PC, the nearly split plate's tangent
  // is nearly singular); BoomerAMG (auto, when PETSc has hypre) and GAMG with the SOR
  // smoother (gamg) carry all 12 steps to the direct solver's crack (measured with 2
  // ranks: 247 CG iterations in 12 steps with BoomerAMG, 542 with GAMG + SOR).
  const auto reference = io::parse_scene_text(crack_scene(), "crack.yaml");
  const auto model = simulation::build_model(reference);
  simulation::Simulation serial(reference, model);
  for (int k = 0; k < 12; ++k) {
    std::string why;
    ASSERT_TRUE(serial.advance(1.0, &why)) << why;
  }
  // One preconditioner per run, to keep the test short: gamg on 1 rank, auto on 2.
  const std::vector<std::string> pcs = {size() > 1 && hypre_available() ? "auto" : "gamg"};
  for (const auto& pc : pcs) {
    SCOPED_TRACE(pc);
    std::string text = crack_scene();
    text.replace(text.find("solver: {"), 9, "solver: {linear: cg, preconditioner: " + pc + ", ");
    const auto scene = io::parse_scene_text(text, "crack_cg.yaml");
    ParallelSimulation par(scene, model);
    int krylov = 0;
    for (int k = 0; k < 12; ++k) {
      std::string why;
      ASSERT_TRUE(par.advance(1.0, &why)) << "step " << k + 1 << ": " << why;
      krylov += par.last_step().linear_iterations;
    }
    EXPECT_EQ(par.broken_bond_count(), serial.broken_bond_count());
    const auto b = par.broken();
    const auto bs = serial.broken();
    EXPECT_TRUE(std::equal(b.begin(), b.end(), bs.begin(), bs.end())) << "same broken-bond set";
    EXPECT_LT(measured("cg+" + pc + " vs direct: displacement",
                       rel_diff(serial.displacement(), par.displacement())),
              1e-8);
    EXPECT_GT(krylov, 12);
    if (rank() == 0)
      std::cout << "  cg+" << pc << ": " << krylov << " Krylov iterations in 12 steps\n";
  }
}

/// Broken bonds (not pre-cut) whose ends lie in different parts / both in part 1 (of 2).
std::pair<Index, Index> crack_spread(const io::Model& model, std::span<const std::uint8_t> broken) {
  const auto part = partition_rcb(model.points, 2);
  const auto& fam = model.family;
  Index crossing = 0, beyond = 0;
  for (Index i = 0; i < model.points.size(); ++i)
    for (Index q = fam.begin(i); q < fam.end(i); ++q) {
      if (!broken[q] || fam.precut[q]) continue;
      const Index j = fam.neighbors[q];
      crossing += part.owner[i] != part.owner[j];
      beyond += part.owner[i] == 1 && part.owner[j] == 1;
    }
  return {crossing / 2, beyond / 2};
}

/// Serial and distributed runs of a coupled scene side by side, step by step: the same
/// Newton iteration counts (both stages) and broken-bond counts at every step.
void run_both(simulation::Simulation& serial, ParallelSimulation& par, int steps, double dt) {
  for (int k = 0; k < steps; ++k) {
    std::string why_s, why_p;
    ASSERT_TRUE(serial.advance(dt, &why_s)) << why_s;
    ASSERT_TRUE(par.advance(dt, &why_p)) << why_p;
    const auto &a = serial.last_step(), &b = par.last_step();
    ASSERT_EQ(b.newton_iterations, a.newton_iterations) << "step " << k + 1;
    ASSERT_EQ(b.newton_iterations_flow, a.newton_iterations_flow) << "step " << k + 1;
    ASSERT_EQ(par.broken_bond_count(), serial.broken_bond_count()) << "step " << k + 1;
  }
}

TEST(Parallel, SaturatedCoupledCrackAcrossThePartitionMatchesSerial) {
  // Undrained split (Algorithm 1): the cracking plate made saturated, drained at top and
  // bottom, the pre-crack reaching x = 13 mm so the crack grows across the cut at 15 mm.
  std::string material = test::elastic_material();
  material.replace(material.find("porosity: 0.0"), 13, "porosity: 0.3");
  material += "    fluid: {permeability: 1.0e-14}\n    fracture: {energy_release_rate: 2.0}\n";
  const auto scene = io::parse_scene_text(
      test::plate_scene(
          0.03, 0.03, 0.001,
          "  cracks:\n    - {name: c, polyline: [[-0.001, 0.015], [0.0145, 0.015]]}\n", material,
          "physics: {fluid: saturated}\nboundary_conditions:\n"
          "  - {set: bottom, displacement: {x: 0, y: 0}, pressure: 0}\n"
          "  - {set: top, displacement: {x: 0, y: \"2.0e-6*t\"}, pressure: 0}\n"
          "time: {end: 6, step: 1}\n"
          "solver: {newton: {rtol: 1.0e-11, max_iterations: 30}}\n"),
      "saturated.yaml");
  const auto model = simulation::build_model(scene);
  simulation::Simulation serial(scene, model);
  ParallelSimulation par(scene, model);
  run_both(serial, par, 6, 1.0);
  ASSERT_GT(serial.broken_bond_count(), 5) << "the crack must grow";
  const auto b = par.broken();
  const auto bs = serial.broken();
  EXPECT_TRUE(std::equal(b.begin(), b.end(), bs.begin(), bs.end())) << "same broken-bond set";
  const auto [crossing, beyond] = crack_spread(model, bs);
  EXPECT_GT(crossing, 0) << "broken bonds across the partition boundary";
  EXPECT_LT(measured("saturated coupled: displacement",
                     rel_diff(serial.displacement(), par.displacement())),
            kTol);
  EXPECT_LT(measured("saturated coupled: pressure", rel_diff(serial.pressure(), par.pressure())),
            kTol);
  EXPECT_LT(measured("saturated coupled: damage", rel_diff(serial.damage(), par.damage())), kTol);
  EXPECT_LT(measured("saturated coupled: reaction(top)",
                     rel_diff(serial.reaction("top"), par.reaction("top"))),
            kTol);
  EXPECT_NEAR(par.dissipated_energy_total() / serial.dissipated_energy_total(), 1.0, kTol);
  EXPECT_NEAR(par.water_balance_error(), serial.water_balance_error(), 1e-10);
  double pmax = 0.0;
  for (double v : serial.pressure()) pmax = std::max(pmax, std::abs(v));
  EXPECT_GT(pmax, 300.0) << "the load must move the pore pressure (Pa)";
  if (rank() == 0)
    std::cout << "saturated coupled crack: " << serial.broken_bond_count() << " broken pairs, "
              << crossing << " across the partition, " << beyond << " inside part 1\n";
}

/// The saturated coupled crack of tests/parallel/fracture_plate.yaml (fracture flow on):
/// `force` is physics.fracture_force, `steps` the number of 1 s steps. The unlimited flow
/// predictor (physics.flow_predictor: paper) makes the crack grow across the cut within
/// 3 s (its explicit flux pumps the drained edges); with the default limiter no bond breaks
/// by then.
std::string fracture_scene(const std::string& force, int steps) {
  std::string material = test::elastic_material();
  material.replace(material.find("porosity: 0.0"), 13, "porosity: 0.3");
  material += "    fluid: {permeability: 1.0e-14}\n    fracture: {energy_release_rate: 2.0}\n";
  return test::plate_scene(
      0.03, 0.03, 0.001,
      "  cracks:\n    - {name: c, polyline: [[-0.001, 0.015], [0.0145, 0.015]]}\n", material,
      // aperture_floor: the old default 1e-6 d at which this comparison was recorded (at
      // 1e-4 d one bond of the t = 5 s crack sits on the breakage threshold and round-off
      // decides it: 440 against 441 broken).
      "physics: {fluid: saturated, fracture_flow: true, aperture_floor: 1.0e-6, flow_predictor: "
      "paper, fracture_force: " +
          force +
          "}\nboundary_conditions:\n"
          "  - {set: bottom, displacement: {x: 0, y: 0}, pressure: 0}\n"
          "  - {set: top, displacement: {x: 0, y: \"2.0e-6*t\"}, pressure: 0}\n"
          "time: {end: " +
          std::to_string(steps) +
          ", step: 1}\n"
          "solver: {newton: {rtol: 1.0e-11, max_iterations: 30}, factorization: {reuse: exact}}\n");
}

/// Entries that are NaN in one field and not in the other (for p_f: fracture points that
/// differ; NaN marks a point without one).
Index fracture_set_difference(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return std::numeric_limits<Index>::max();
  Index d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d += std::isnan(a[i]) != std::isnan(b[i]);
  return d;
}

TEST(Parallel, FractureFlowAcrossThePartitionMatchesSerial) {
  // Fracture flow (physics.fracture_flow, the implicit fracture predictor) on the saturated
  // coupled crack: the pre-crack's fracture points from the start, new ones as the crack
  // grows across the cut at x = 15 mm, for both fracture-force rules (set explicitly, so
  // the test does not depend on the default). factorization.reuse: exact makes the serial
  // flow Newton solve directly, as the distributed one does: with the default Krylov reuse
  // its GMRES forcing term (a tenth of the Newton target) leaves p and p_f 4e-9 apart on
  // this ill-conditioned fracture system (measured with the crossing rule, on 1 rank too).
  // A step that fails must fail on both; both then cut it back the same way. Steps: paper
  // 3 (at t = 4 s ~1,180 bonds break at once as the crack nearly splits the plate and one
  // borderline pair, 400-431, breaks serially only), crossing 5 (past t = 4 s, where the
  // mouth's corner points hang on one bond: no water force on them, mechanics.cpp; at 6
  // steps the difference reaches 1.6e-9).
  for (const std::string force : {"paper", "crossing"}) {
    SCOPED_TRACE(force);
    const bool paper = force == "paper";
    const int steps = paper ? 3 : 5;
    const auto scene = io::parse_scene_text(fracture_scene(force, steps), "fracture.yaml");
    const auto model = simulation::build_model(scene);
    simulation::Simulation serial(scene, model);
    ParallelSimulation par(scene, model);
    ASSERT_EQ(par.fracture_pressure_unknowns(), serial.fracture_pressure_unknowns());
    const auto initial = serial.fracture_pressure();
    ASSERT_GT(serial.fracture_pressure_unknowns(), 10) << "the pre-crack's fracture points";
    double t = 0.0, dt = 1.0;
    int cutbacks = 0;
    while (t < steps - 1e-9 && cutbacks <= 1) {
      std::string why_s, why_p;
      const bool ok_s = serial.advance(dt, &why_s);
      const bool ok_p = par.advance(dt, &why_p);
      ASSERT_EQ(ok_p, ok_s) << "t = " << t << ", dt = " << dt << ": " << why_s << " | " << why_p;
      if (!ok_s) {
        dt *= 0.5;
        ++cutbacks;
        continue;
      }
      t += dt;
      const auto &a = serial.last_step(), &b = par.last_step();
      ASSERT_EQ(b.explicit_fracture_load, a.explicit_fracture_load) << "t = " << t;
      ASSERT_EQ(b.detached_points, a.detached_points) << "t = " << t << ": fragments";
      ASSERT_EQ(b.newton_iterations, a.newton_iterations) << "t = " << t;
      ASSERT_EQ(b.newton_iterations_flow, a.newton_iterations_flow) << "t = " << t;
      ASSERT_EQ(par.broken_bond_count(), serial.broken_bond_count()) << "t = " << t;
      ASSERT_EQ(par.fracture_pressure_unknowns(), serial.fracture_pressure_unknowns())
          << "t = " << t;
      EXPECT_NEAR(par.water_balance_error(), serial.water_balance_error(), 1e-10) << "t = " << t;
      // Gathers are collective: every rank evaluates, rank 0 prints.
      const double du = rel_diff(serial.displacement(), par.displacement());
      const double dpf = rel_diff(serial.fracture_pressure(), par.fracture_pressure());
      if (rank() == 0)
        std::cout << "  " << force << " t = " << t << ": P_f "
                  << serial.fracture_pressure_unknowns() << ", broken pairs "
                  << serial.broken_bond_count() << ", detached " << a.detached_points
                  << ", displacement " << du << ", fracture pressure " << dpf << "\n";
    }
    ASSERT_GE(t, 2.0 - 1e-9) << "the run must reach the crack's growth";
    const auto fs = serial.fracture_pressure(), fp = par.fracture_pressure();
    EXPECT_EQ(fracture_set_difference(fs, fp), 0) << "same fracture points";
    // New fracture points on both sides of the cut (x = 15 mm with 2 parts).
    const auto part = partition_rcb(model.points, 2);
    Index created[2] = {0, 0};
    for (std::size_t i = 0; i < fs.size(); ++i)
      if (!std::isnan(fs[i]) && std::isnan(initial[i])) ++created[part.owner[i]];
    EXPECT_GT(created[0], 0) << "the crack grew in part 0";
    // Measured (2 ranks): paper 181 + 5 new fracture points by t = 3 s, crossing 36 + 0 by 5 s.
    if (paper) {
      EXPECT_GT(created[1], 0) << "the crack grew into part 1";
    }
    const auto b = par.broken();
    const auto bs = serial.broken();
    EXPECT_TRUE(std::equal(b.begin(), b.end(), bs.begin(), bs.end())) << "same broken-bond set";
    EXPECT_LT(measured(force + " fracture flow: displacement",
                       rel_diff(serial.displacement(), par.displacement())),
              kTol);
    EXPECT_LT(
        measured(force + " fracture flow: pressure", rel_diff(serial.pressure(), par.pressure())),
        kTol);
    EXPECT_LT(measured(force + " fracture flow: fracture pressure", rel_diff(fs, fp)), kTol);
    EXPECT_LT(
        measured(force + " fracture flow: aperture", rel_diff(serial.aperture(), par.aperture())),
        kTol);
    EXPECT_LT(measured(force + " fracture flow: damage", rel_diff(serial.damage(), par.damage())),
              kTol);
    EXPECT_LT(measured(force + " fracture flow: reaction(top)",
                       rel_diff(serial.reaction("top"), par.reaction("top"))),
              kTol);
    double pfmax = 0.0;
    for (double v : fs)
      if (!std::isnan(v)) pfmax = std::max(pfmax, std::abs(v));
    EXPECT_GT(pfmax, 300.0) << "the fracture pressure must move (Pa)";
    const auto cs = par.comm_stats();
    if (rank() == 0)
      std::cout << force << " fracture flow: t = " << t << ", " << cutbacks << " cut-backs, P_f "
                << serial.fracture_pressure_unknowns() << " (" << created[0] << " + " << created[1]
                << " new in parts 0 + 1), " << serial.broken_bond_count()
                << " broken pairs; rank 0: " << cs.fracture_unknowns << " local fracture unknowns, "
                << cs.fracture_exchange_bytes << " bytes of fracture-point lists received\n";
  }
}

std::string unsaturated_scene(const std::string& split) {
  std::string material = test::elastic_material();
  material.replace(material.find("porosity: 0.0"), 13, "porosity: 0.35");
  material.replace(material.find("1.0e9"), 5, "1.0e7");
  material.replace(material.find("0.6e9"), 5, "0.6e7");
  material +=
      "    fluid: {permeability: 1.0e-12, retention: {model: van_genuchten, n: 1.8, "
      "air_entry: 5.0e3}}\n";
  return test::plate_scene(0.024, 0.014, 0.001, "", material,
                           "physics: {fluid: unsaturated, split: " + split +
                               ", gravity: [0, -9.81]}\n"
                               "initial: {suction: 8.0e3}\nboundary_conditions:\n"
                               "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
                               "  - {set: top, displacement: {y: \"-2.0e-5*t\"}, water_flux: "
                               "2.0}\n"
                               "time: {end: 4, step: 1}\n"
                               "solver: {newton: {rtol: 1.0e-12, max_iterations: 30, "
                               // the nonlinear stage iterates from its plain start
                               "predictor: none, secant_memory: 0}}\n");
}

TEST(Parallel, UnsaturatedCoupledMatchesSerial) {
  // Van Genuchten soil under suction, compressed and wetted from the top: S(p~) p~ makes
  // the mechanical stage nonlinear (the undrained slope's tangent term through
  // WaterLoad::d_saturation_pressure_d_volumetric_strain); then the drained split.
  for (const std::string split : {"undrained", "drained"}) {
    SCOPED_TRACE(split);
    const auto scene = io::parse_scene_text(unsaturated_scene(split), "unsaturated.yaml");
    const auto model = simulation::build_model(scene);
    simulation::Simulation serial(scene, model);
    ParallelSimulation par(scene, model);
    run_both(serial, par, 4, 1.0);
    if (split == "undrained") {
      EXPECT_GT(serial.last_step().newton_iterations, 1) << "S(p~) p~ is nonlinear in u";
    }
    EXPECT_LT(measured("unsaturated " + split + ": displacement",
                       rel_diff(serial.displacement(), par.displacement())),
              kTol);
    EXPECT_LT(measured("unsaturated " + split + ": pressure",
                       rel_diff(serial.pressure(), par.pressure())),
              kTol);
    EXPECT_LT(measured("unsaturated " + split + ": saturation",
                       rel_diff(serial.saturation(), par.saturation())),
              kTol);
    EXPECT_NEAR(par.water_balance_error(), serial.water_balance_error(), 1e-10);
    double change = 0.0;
    for (double v : serial.pressure()) change = std::max(change, std::abs(v + 8.0e3));
    EXPECT_GT(change, 50.0) << "the suction must change (Pa)";
  }
}

}  // namespace

/// Compares two results files (schema and values); returns the problems found.
/// tol: relative (max |a - b| / max |a|) on fields, history columns and reactions;
/// worst (optional): the largest relative difference met.
std::vector<std::string> compare_results(const std::string& a, const std::string& b,
                                         double tol = kTol, double* worst = nullptr) {
  std::vector<std::string> bad;
  double worst_seen = 0.0;
  auto differs = [&](double d) {
    worst_seen = std::max(worst_seen, d);
    return d > tol;
  };
  io::ResultsReader ra(a), rb(b);
  if (ra.steps() != rb.steps()) bad.push_back("different output steps");
  if (ra.model().points.size() != rb.model().points.size()) bad.push_back("different models");
  if (ra.resolved_scene() != rb.resolved_scene()) bad.push_back("different resolved scenes");
  for (Index s : ra.steps()) {
    const auto sa = ra.read_step(s), sb = rb.read_step(s);
    if (sa.time != sb.time) bad.push_back("step " + std::to_string(s) + ": time");
    if (sa.broken != sb.broken) bad.push_back("step " + std::to_string(s) + ": broken bonds");
    if (sa.fields.size() != sb.fields.size())
      bad.push_back("step " + std::to_string(s) + ": field list");
    for (const auto& [name, f] : sa.fields) {
      const auto it = sb.fields.find(name);
      if (it == sb.fields.end() || it->second.columns != f.columns ||
          differs(rel_diff(f.values, it->second.values)) ||
          fracture_set_difference(f.values, it->second.values) != 0)  // NaN where p_f is none
        bad.push_back("step " + std::to_string(s) + ": field " + name);
    }
  }
  const auto ha = ra.history(), hb = rb.history();
  if (ha.scalar_names != hb.scalar_names) bad.push_back("history columns");
  for (const char* col : {"time", "dt", "broken_bonds", "external_work", "stored_energy",
                          "dissipated_energy_total", "newton_iterations_mech"}) {
    if (!ha.scalars.count(col) || !hb.scalars.count(col)) continue;
    if (differs(rel_diff(ha.scalars.at(col), hb.scalars.at(col))))
      bad.push_back(std::string("history ") + col);
  }
  for (const auto& [set, col] : ha.reactions)
    if (!hb.reactions.count(set) || differs(rel_diff(col, hb.reactions.at(set))))
      bad.push_back("history reaction " + set);
  if (worst) *worst = worst_seen;
  return bad;
}

namespace {

TEST(Parallel, ResultsFileHasTheSerialSchema) {
  const auto scene = io::parse_scene_text(crack_scene(), "crack.yaml");
  const auto model = simulation::build_model(scene);
  const std::string dir = std::string(PPM_BINARY_DIR) + "/tests/parallel/";
  const std::string serial_path = dir + "serial_rank" + std::to_string(rank()) + ".h5";
  const std::string par_path = dir + "parallel_np" + std::to_string(size()) + ".h5";
  {
    simulation::Simulation serial(scene, model);
    simulation::RunOptions ro;
    ro.output_path = serial_path;
    serial.run(ro);
  }
  {
    ParallelSimulation par(scene, model);
    simulation::RunOptions ro;
    ro.output_path = par_path;
    const auto summary = par.run(ro);
    EXPECT_EQ(summary.steps, 12);
    EXPECT_GT(summary.broken_bonds, 20);
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  if (rank() == 0) {
    const auto bad = compare_results(serial_path, par_path);
    for (const auto& b : bad) ADD_FAILURE() << b;
    EXPECT_EQ(io::ResultsReader(par_path).steps().size(), 13u);  // step 0 and 12 steps
  }
  MPI_Barrier(PETSC_COMM_WORLD);
}

/// Asks the run to stop once step `at` is done (rank 0's observer; the distributed run
/// reduces the request over the ranks, so every rank stops at the same step).
class StopAfter final : public simulation::Observer {
 public:
  StopAfter(std::atomic<bool>& flag, Index at) : flag_(flag), at_(at) {}
  void on_step(const simulation::StepReport& r, double) override {
    if (r.step >= at_) flag_ = true;
  }

 private:
  std::atomic<bool>& flag_;
  Index at_;
};

std::string scene_file(const std::string& name) {
  return std::string(PPM_SOURCE_DIR) + "/tests/parallel/" + name;
}

/// A run of `scene` on all ranks (distributed) or on rank 0 only (serial), stopped after
/// step `stop_at` (0: to the end) or continued from the checkpoint in `path` (restart).
/// Returns whether it was interrupted.
bool run_case(const io::Scene& scene, const io::Model& model, const std::string& path,
              bool distributed, Index stop_at, bool restart) {
  std::atomic<bool> stop{false};
  StopAfter obs(stop, stop_at);
  simulation::RunOptions ro;
  ro.output_path = path;
  ro.restart = restart;
  if (stop_at > 0) {
    ro.stop = &stop;
    ro.observer = &obs;
  }
  bool interrupted = false;
  try {
    if (distributed) {
      ParallelSimulation par(scene, model);
      try {
        par.run(ro);
      } catch (const simulation::Interrupted&) {
        interrupted = true;
      }
    } else if (rank() == 0) {
      simulation::Simulation serial(scene, model);
      try {
        serial.run(ro);
      } catch (const simulation::Interrupted&) {
        interrupted = true;
      }
    }
  } catch (const std::exception& e) {
    // Reported on every rank (only rank 0 prints gtest's failures).
    std::cerr << "rank " << rank() << ": " << path << ": " << e.what() << "\n";
    ADD_FAILURE() << e.what();
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  return interrupted;
}

TEST(ParallelRestart, InterruptedAndRestartedRunEqualsTheUninterruptedOne) {
  // Issue 10 / issue 9 under MPI: a distributed run stopped after step k (the SIGINT /
  // SIGTERM path: checkpoint "interrupted", gathered to rank 0 in the serial schema) and
  // continued with restart equals the uninterrupted distributed run on the same ranks:
  // fields, broken bonds, history columns and reactions, to `tol`. The Newton's kept
  // factorizations are not stored (the serial schema's newton_*_matrix): the restarted
  // run refactorizes at its first step. Where the kept matrix is the current one (the dry
  // cracking plate: the version changes with every bond update) that is the same MUMPS
  // solve, measured bitwise (0; tolerance 5e-12: the serial <-> distributed restarts differ
  // by 3.5e-13 in u and 1.7e-12 in the stress field, a derivative of u). With water the
  // uninterrupted flow Newton keeps a factorization from an earlier step (the saturated flow
  // tangent's version moves only with dt), the restarted one factorizes the current tangent: both
  // converge to the Newton tolerance (rtol 1e-11), measured 1.71e-8 in p on the coupled plate, the
  // same on every restart path (1.08e-9 before the flow predictor's limiter, whose clamped points
  // weigh the bound by 1 + M/K_p ~ 5 in the predictor's base; tolerance 5e-8). The crack with
  // fracture flow (fracture set, p_f, pdot_f, apertures in the global order) runs 3 steps: at t = 4
  // s that crack nearly splits the plate and perturbations of 1e-13 (MUMPS on 2 ranks is not
  // bitwise reproducible there) change which bonds break. The checkpoint equals the serial run's at
  // the same step (1e-9, key by key), restarts serially (rank 0) and a serial checkpoint restarts
  // distributed, both agreeing with the distributed run to the same tolerances.
  struct Case {
    const char* file;
    Index stop_at;
    double tol;
  };
  const std::string dir =
      std::string(PPM_BINARY_DIR) + "/tests/parallel/restart_np" + std::to_string(size()) + "_";
  for (const Case c : {Case{"crack_plate.yaml", 5, 5e-12}, Case{"coupled_plate.yaml", 3, 5e-8},
                       Case{"fracture_plate.yaml", 1, 1e-8}}) {
    SCOPED_TRACE(c.file);
    auto scene = io::load_scene(scene_file(c.file));
    if (std::string(c.file) == "fracture_plate.yaml") {
      scene.time.end = 3.0;
      scene.output.every = 1;
    }
    const auto model = simulation::build_model(scene);
    const std::string base = dir + std::string(c.file).substr(0, std::string(c.file).find('.'));
    const std::string full = base + "_full.h5", run = base + "_run.h5",
                      copy = base + "_serial_restart.h5", ser = base + "_serial_ckpt.h5";
    for (const auto& f : {full, run, copy, ser}) std::remove(f.c_str());
    MPI_Barrier(PETSC_COMM_WORLD);
    EXPECT_FALSE(run_case(scene, model, full, true, 0, false));
    ASSERT_TRUE(run_case(scene, model, run, true, c.stop_at, false)) << "not interrupted";
    if (rank() == 0) {
      io::ResultsReader r(run);
      EXPECT_TRUE(r.has_checkpoint());
      if (r.has_checkpoint()) {
        const auto ck = r.checkpoint();
        EXPECT_EQ(ck.note, "interrupted");
        EXPECT_EQ(ck.scalars.at("step"), static_cast<double>(c.stop_at));
        EXPECT_EQ(ck.reals.count("newton_mech_matrix"), 0u);
      }
      std::filesystem::copy_file(run, copy, std::filesystem::copy_options::overwrite_existing);
    }
    MPI_Barrier(PETSC_COMM_WORLD);
    // The serial run's checkpoint at the same step: the same content (the distributed one
    // lacks only the serial Newton's kept matrices).
    const bool serial_interrupted = run_case(scene, model, ser, false, c.stop_at, false);
    if (rank() == 0) {
      EXPECT_TRUE(serial_interrupted);
      const auto cp = io::ResultsReader(run).checkpoint();
      const auto cs = io::ResultsReader(ser).checkpoint();
      for (const auto& [name, v] : cp.reals) {
        const auto it = cs.reals.find(name);
        if (it == cs.reals.end()) {
          ADD_FAILURE() << "/checkpoint/" << name << " not in the serial checkpoint";
          continue;
        }
        EXPECT_LE(rel_diff(it->second, v), kTol) << "/checkpoint/" << name;
      }
      for (const auto& [name, v] : cs.reals) {
        if (name.rfind("newton_", 0) != 0) {
          EXPECT_EQ(cp.reals.count(name), 1u) << name;
        }
      }
      EXPECT_EQ(cp.flags.at("broken"), cs.flags.at("broken"));
      for (const auto& [name, v] : cs.scalars) {
        if (name.rfind("newton_", 0) != 0) {
          EXPECT_NEAR(cp.scalars.at(name), v, kTol * std::max(1.0, std::abs(v))) << name;
        }
      }
    }
    MPI_Barrier(PETSC_COMM_WORLD);
    EXPECT_FALSE(run_case(scene, model, run, true, 0, true));
    if (rank() == 0) {
      double worst = -1.0;
      const auto bad = compare_results(full, run, c.tol, &worst);
      for (const auto& b : bad) ADD_FAILURE() << "restarted distributed run: " << b;
      std::cout << "  " << c.file << ": restarted (np " << size()
                << ") vs uninterrupted, max rel diff = " << worst << "\n";
      EXPECT_EQ(io::ResultsReader(run).has_checkpoint(), false);
      EXPECT_EQ(io::ResultsReader(run).history().rows(), io::ResultsReader(full).history().rows());
    }
    // The distributed checkpoint restarted serially.
    EXPECT_FALSE(run_case(scene, model, copy, false, 0, true));
    if (rank() == 0) {
      double worst = -1.0;
      const auto bad = compare_results(full, copy, c.tol, &worst);
      for (const auto& b : bad)
        ADD_FAILURE() << "serial restart of the distributed checkpoint: " << b;
      std::cout << "  " << c.file << ": serial restart of the np " << size()
                << " checkpoint vs distributed run, max rel diff = " << worst << "\n";
    }
    // A serial checkpoint restarted distributed.
    EXPECT_FALSE(run_case(scene, model, ser, true, 0, true));
    if (rank() == 0) {
      double worst = -1.0;
      const auto bad = compare_results(full, ser, c.tol, &worst);
      for (const auto& b : bad)
        ADD_FAILURE() << "distributed restart of a serial checkpoint: " << b;
      std::cout << "  " << c.file << ": np " << size()
                << " restart of a serial checkpoint vs distributed run, max rel diff = " << worst
                << "\n";
    }
    MPI_Barrier(PETSC_COMM_WORLD);
  }
}

TEST(ParallelRestart, PeriodicCheckpointsAndTheTimeTrigger) {
  // output.checkpoint_every: 3 writes the checkpoint at steps 3, 6, 9 (read back by rank 0
  // while the run goes on: the file at the path is complete after each checkpoint);
  // checkpoint_minutes: 1e-9 (every step, rank 0's clock broadcast) as well.
  for (const std::string trigger : {"checkpoint_every: 3", "checkpoint_minutes: 1.0e-9"}) {
    SCOPED_TRACE(trigger);
    std::string text = crack_scene();
    text.replace(text.find("checkpoint_minutes: 0"), 21, trigger);
    const auto scene = io::parse_scene_text(text, "periodic.yaml");
    const auto model = simulation::build_model(scene);
    const std::string path = std::string(PPM_BINARY_DIR) + "/tests/parallel/periodic_np" +
                             std::to_string(size()) + ".h5";
    std::remove(path.c_str());
    MPI_Barrier(PETSC_COMM_WORLD);
    const bool every = trigger.find("every") != std::string::npos;
    class Probe final : public simulation::Observer {
     public:
      Probe(std::string p, bool e) : path(std::move(p)), every(e) {}
      // Never throws (rank 0 only: an exception here would leave the other ranks waiting).
      void on_step(const simulation::StepReport& r, double) override {
        const Index expected = every ? (r.step - 1) / 3 * 3 : r.step - 1;
        if (expected <= 0) return;
        try {
          io::ResultsReader rd(path);
          EXPECT_TRUE(rd.has_checkpoint()) << "at step " << r.step;
          if (!rd.has_checkpoint()) return;
          const auto ck = rd.checkpoint();
          EXPECT_EQ(ck.scalars.at("step"), static_cast<double>(expected)) << "at step " << r.step;
          EXPECT_EQ(ck.note, "periodic");
          ++probes;
        } catch (const std::exception& e) {
          ADD_FAILURE() << "at step " << r.step << ": " << e.what();
        }
      }
      std::string path;
      bool every;
      int probes = 0;
    } probe(path, every);
    {
      ParallelSimulation par(scene, model);
      simulation::RunOptions ro;
      ro.output_path = path;
      ro.observer = &probe;
      par.run(ro);
    }
    if (rank() == 0) {
      EXPECT_GE(probe.probes, every ? 9 : 10);                 // steps 4..12 / 2..12 (12 steps)
      EXPECT_FALSE(io::ResultsReader(path).has_checkpoint());  // close() removes it
    }
    MPI_Barrier(PETSC_COMM_WORLD);
  }
}

/// Runs rank 0's checks `f`, an exception being a failure: an ASSERT or a throw leaves `f`,
/// not the test, so the other ranks are not left waiting at the next barrier.
template <class F>
void on_rank0(F&& f) {
  if (rank() != 0) return;
  try {
    f();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "rank 0: " << e.what();
  }
}

/// Rank 0's `text` is the same on every rank (collective).
bool same_on_every_rank(const std::string& text) {
  long long n = static_cast<long long>(text.size());
  MPI_Bcast(&n, 1, MPI_LONG_LONG, 0, PETSC_COMM_WORLD);
  std::string root(static_cast<std::size_t>(n), '\0');
  if (rank() == 0) root = text;
  MPI_Bcast(root.data(), static_cast<int>(n), MPI_CHAR, 0, PETSC_COMM_WORLD);
  int differs = root != text ? 1 : 0, any = 0;
  MPI_Allreduce(&differs, &any, 1, MPI_INT, MPI_MAX, PETSC_COMM_WORLD);
  return any == 0;
}

TEST(ParallelRestart, NumericalFailureWritesTheLastGoodStateAndRestarts) {
  // Issue 9 under MPI: a distributed run whose step cannot be solved (the serial
  // Failure.* tests' contract) throws the same NumericalError on every rank, naming the
  // step, the equation, the worst point and the residual history (the serial run names the
  // same step and point), writes the last good state as /checkpoint with the note
  // "failure: <report>" (the serial failure checkpoint's content, 1e-9), and continues from
  // it with restart under settings that succeed.
  // An ordinary-model plate (the Newton iterates: 2 iterations per step at rtol 1e-10),
  // pulled at the top; steps 1-4 good, the fault in step 5 (t in (4, 5]):
  //  - divergence: a jump of 2 mm in the top displacement past t = 4.01 needs 4 Newton
  //    iterations at any dt; max_iterations 3, max_cutbacks 0. Fixed: max_iterations 30.
  //  - nan: the top displacement is NaN for t > 4.5 (0*sqrt(4.5 - t)), max_cutbacks 0: the
  //    residual is not finite at its first evaluation (DistributedNewton::worst's NaN branch:
  //    the first non-finite dof in the serial numbering over all ranks). Fixed: no NaN term.
  //  - cutbacks: the divergence with max_cutbacks 2: the tries at dt = 1, 0.5, 0.25 (t = 4.25
  //    is still past the jump) fail together on every rank.
  // Without cut-backs the restarted run equals the uninterrupted run of the fixed settings
  // (dry: bitwise, tolerance 1e-12). A failure checkpoint keeps the cut-back state of the
  // failed step (simulation.cpp too: dt_current = the smallest dt tried, level =
  // max_cutbacks), so the restart after cut-backs continues at that dt: there the restarted
  // distributed run is compared with the serial restart of the same checkpoint (1e-9).
  struct Case {
    const char* name;
    std::string load_bad, load_fixed;
    int iterations_bad, cutbacks;
    const char* prefix;   // the report's start: step, cut-backs, equation, time
    const char* failure;  // the Newton's failure
  };
  const std::string jump = "1.0e-6*t + 2.0e-3*step(t - 4.01)";
  const Case cases[] = {
      {"divergence", jump, jump, 3, 0,
       "step 5 failed after 0 cut-backs (smallest dt = 1): mechanical Newton at t = 5 (dt = 1): ",
       "no convergence in 3 iterations"},
      {"nan", "1.0e-6*t + 0*sqrt(4.5 - t)", "1.0e-6*t", 30, 0,
       "step 5 failed after 0 cut-backs (smallest dt = 1): mechanical Newton at t = 5 (dt = 1): ",
       "residual is not finite"},
      {"cutbacks", jump, jump, 3, 2,
       "step 5 failed after 2 cut-backs (smallest dt = 0.25): mechanical Newton at t = 4.25 "
       "(dt = 0.25): ",
       "no convergence in 3 iterations"}};
  // After cut-backs the distributed restart is compared with the serial one, whose Newton
  // (Krylov reuse, inexact solves) leaves different sub-tolerance errors: from a step that
  // converged at its predicted state (residual just under the target) the next prediction
  // can land on either side of the target, so the iteration counts would differ. Those
  // runs do without the predictor (and the secant memory); the others compare distributed
  // runs with themselves.
  auto scene_text = [](const std::string& load, int iterations, int cutbacks) {
    return test::plate_scene(
        0.02, 0.02, 0.001, "", test::elastic_material("ordinary_elastic"),
        "physics: {fluid: none}\nboundary_conditions:\n"
        "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
        "  - {set: top, displacement: {x: \"1.0e-7*t\", y: \"" +
            load + "\"}}\ntime: {end: 6, step: 1, max_cutbacks: " + std::to_string(cutbacks) +
            "}\nsolver: {newton: {rtol: 1.0e-10, max_iterations: " + std::to_string(iterations) +
            (cutbacks > 0 ? ", predictor: none, secant_memory: 0" : "") +
            "}, threads: 1}\noutput: {every: 1, checkpoint_minutes: 0}\n");
  };
  const std::string dir =
      std::string(PPM_BINARY_DIR) + "/tests/parallel/failure_np" + std::to_string(size()) + "_";
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const bool cut = c.cutbacks > 0;
    const auto bad =
        io::parse_scene_text(scene_text(c.load_bad, c.iterations_bad, c.cutbacks), "bad.yaml");
    const auto fixed = io::parse_scene_text(scene_text(c.load_fixed, 30, c.cutbacks), "fixed.yaml");
    const auto model = simulation::build_model(fixed);
    const std::string run = dir + c.name + "_run.h5", full = dir + c.name + "_full.h5",
                      ser = dir + c.name + "_serial.h5";
    for (const auto& f : {run, full, ser}) std::remove(f.c_str());
    MPI_Barrier(PETSC_COMM_WORLD);

    // The failing distributed run, through the tool's entry (run with a results file).
    std::string what;
    int threw = 0;
    try {
      ParallelSimulation par(bad, model);
      simulation::RunOptions ro;
      ro.output_path = run;
      par.run(ro);
    } catch (const NumericalError& e) {
      threw = 1;
      what = e.what();
    } catch (const std::exception& e) {
      std::cerr << "rank " << rank() << ": " << e.what() << "\n";
      ADD_FAILURE() << "not a NumericalError: " << e.what();
    }
    int threw_all = 0;
    MPI_Allreduce(&threw, &threw_all, 1, MPI_INT, MPI_SUM, PETSC_COMM_WORLD);
    EXPECT_EQ(threw_all, size()) << "the NumericalError must reach every rank";
    EXPECT_TRUE(same_on_every_rank(what)) << "rank " << rank() << ": " << what;
    const std::string report = what.substr(0, what.find('\n'));
    EXPECT_EQ(report.rfind(c.prefix, 0), 0u) << what;
    EXPECT_NE(report.find(c.failure), std::string::npos) << what;
    EXPECT_NE(what.find("last good state (t = 4.000000 s) written to " + run), std::string::npos)
        << what;
    // "; worst residual at point N (x = .., y = ..), component c": the serial run's point.
    const auto at = report.find("; worst residual at point ");
    const auto at_end = report.find("; residual history:");
    EXPECT_NE(at, std::string::npos) << what;
    EXPECT_NE(at_end, std::string::npos) << what;
    const std::string worst =
        at < at_end && at_end != std::string::npos ? report.substr(at, at_end - at) : "?";

    // The serial run of the same scene (rank 0): the same step, failure and point.
    on_rank0([&] {
      simulation::Simulation serial(bad, model);
      simulation::RunOptions ro;
      ro.output_path = ser;
      try {
        serial.run(ro);
        ADD_FAILURE() << "the serial run must fail too";
      } catch (const NumericalError& e) {
        const std::string sw = e.what();
        EXPECT_EQ(sw.rfind(c.prefix, 0), 0u) << sw;
        EXPECT_NE(sw.find(c.failure), std::string::npos) << sw;
        EXPECT_NE(sw.find(worst), std::string::npos) << "distributed: " << worst << "\n" << sw;
      }
    });

    // The results file: steps 0-4 and the last good state (step 4) as /checkpoint, with the
    // serial failure checkpoint's content (the distributed one lacks the kept matrices).
    on_rank0([&] {
      io::ResultsReader r(run);
      EXPECT_EQ(r.steps(), (std::vector<Index>{0, 1, 2, 3, 4}));
      EXPECT_EQ(r.history().rows(), 4);
      ASSERT_TRUE(r.has_checkpoint());
      const auto ck = r.checkpoint();
      EXPECT_EQ(ck.note, "failure: " + report);
      EXPECT_EQ(ck.scalars.at("step"), 4.0);
      EXPECT_EQ(ck.scalars.at("time"), 4.0);
      EXPECT_EQ(ck.scalars.at("level"), c.cutbacks);
      EXPECT_EQ(ck.scalars.at("dt_current"), cut ? 0.25 : 1.0);
      const auto cs = io::ResultsReader(ser).checkpoint();
      EXPECT_EQ(cs.note.rfind(std::string("failure: ") + c.prefix, 0), 0u) << cs.note;
      for (const auto& [name, v] : ck.reals) {
        const auto it = cs.reals.find(name);
        if (it == cs.reals.end()) {
          ADD_FAILURE() << "/checkpoint/" << name << " not in the serial checkpoint";
        } else if (name.rfind("secant_u_", 0) == 0 && name != "secant_u_dt") {
          // The secant pairs are differences x_end - x_start of solves that stop within the
          // tolerance of the target: their relative agreement is the solves' tolerance over
          // the correction, not round-off. Same count and length (above); values to 10 %.
          EXPECT_EQ(it->second.size(), v.size()) << "/checkpoint/" << name;
          EXPECT_LE(rel_diff(it->second, v), 0.1) << "/checkpoint/" << name;
        } else {
          EXPECT_LE(rel_diff(it->second, v), kTol) << "/checkpoint/" << name;
        }
      }
      EXPECT_EQ(ck.flags.at("broken"), cs.flags.at("broken"));
      for (const auto& [name, v] : cs.scalars) {
        if (name.rfind("newton_", 0) != 0) {
          EXPECT_NEAR(ck.scalars.at(name), v, kTol * std::max(1.0, std::abs(v))) << name;
        }
      }
      // After cut-backs the reference is the serial restart of this checkpoint.
      if (cut)
        std::filesystem::copy_file(run, ser, std::filesystem::copy_options::overwrite_existing);
    });
    MPI_Barrier(PETSC_COMM_WORLD);

    // Restart with the fixed settings: completes; without cut-backs equal to the uninterrupted
    // fixed run, after cut-backs to the serial restart.
    EXPECT_FALSE(run_case(fixed, model, run, true, 0, true));
    EXPECT_FALSE(
        run_case(fixed, model, cut ? ser : full, /*distributed=*/!cut, 0, /*restart=*/cut));
    on_rank0([&] {
      const double tol = cut ? kTol : 1e-12;
      double worst_diff = -1.0;
      auto diffs = compare_results(cut ? ser : full, run, tol, &worst_diff);
      // The restarted file keeps the failed run's resolved scene (ResultsWriter::resume).
      std::erase(diffs, std::string("different resolved scenes"));
      for (const auto& d : diffs) ADD_FAILURE() << "restart after the failure: " << d;
      std::cout << "  " << c.name << ": restart after the failure (np " << size() << ") vs "
                << (cut ? "the serial restart" : "the uninterrupted run")
                << ", max rel diff = " << worst_diff << "\n";
      io::ResultsReader r(run);
      EXPECT_FALSE(r.has_checkpoint());
      EXPECT_EQ(r.steps().size(), 7u);
      const auto h = r.history();
      EXPECT_EQ(h.scalars.at("time").back(), 6.0);
      if (cut) {
        // The cut-back state carried: the first restarted step is t = 4.25 (dt = 0.25).
        ASSERT_GT(h.rows(), 6);
        EXPECT_EQ(h.scalars.at("dt")[4], 0.25);
        EXPECT_EQ(h.scalars.at("time")[4], 4.25);
      } else {
        EXPECT_EQ(h.rows(), 6);
      }
    });
    MPI_Barrier(PETSC_COMM_WORLD);
  }
}

TEST(Parallel, UnsupportedFeaturesAreRefusedNamingTheKey) {
  std::string material = test::elastic_material();
  material.replace(material.find("porosity: 0.0"), 13, "porosity: 0.3");
  material += "    fluid: {permeability: 1.0e-15}\n";
  const auto coupled = io::parse_scene_text(
      test::plate_scene(0.01, 0.01, 0.001, "", material,
                        "physics: {fluid: saturated, split: fixed_stress}\n"
                        "boundary_conditions:\n"
                        "  - {set: bottom, displacement: {x: 0, y: 0}}\ntime: {end: 1, step: 1}\n"),
      "coupled.yaml");
  const auto model = simulation::build_model(coupled);
  try {
    ParallelSimulation par(coupled, model);
    ADD_FAILURE() << "the fixed-stress split must be refused";
  } catch (const InputError& e) {
    ASSERT_EQ(e.diagnostics().size(), 1u);
    EXPECT_EQ(e.diagnostics()[0].key, "physics.split");
    EXPECT_EQ(e.exit_code(), ExitCode::bad_input);
  }
  const auto dry = io::parse_scene_text(elastic_scene(), "elastic.yaml");
  EXPECT_NO_THROW(check_supported(dry, true));  // --restart is supported (ParallelRestart)
  EXPECT_NO_THROW(check_supported(dry, false));
  // solver.preconditioner needs a Krylov solver (scene validation, exit 2).
  std::string direct = elastic_scene();
  direct.replace(direct.find("solver: {"), 9, "solver: {preconditioner: gamg, ");
  try {
    io::parse_scene_text(direct, "direct.yaml");
    ADD_FAILURE() << "a preconditioner with a direct solver must be refused";
  } catch (const InputError& e) {
    EXPECT_EQ(e.diagnostics()[0].key, "solver.preconditioner");
  }
  direct.replace(direct.find("solver: {"), 9, "solver: {linear: gmres, ");
  EXPECT_NO_THROW(io::parse_scene_text(direct, "gmres.yaml"));
}

}  // namespace
}  // namespace ppm::parallel

int main(int argc, char** argv) {
  if (argc == 4 && std::strcmp(argv[1], "--compare") == 0) {
    try {
      const auto bad = ppm::parallel::compare_results(argv[2], argv[3]);
      for (const auto& b : bad) std::cerr << "differs: " << b << "\n";
      if (bad.empty()) std::cout << argv[2] << " and " << argv[3] << " agree (1e-9)\n";
      return bad.empty() ? 0 : 1;
    } catch (const std::exception& e) {
      std::cerr << e.what() << "\n";
      return 1;
    }
  }
  ppm::parallel::Environment env;
  ::testing::InitGoogleTest(&argc, argv);
  if (env.rank() != 0) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  int rc = RUN_ALL_TESTS();
  int worst = 0;
  MPI_Allreduce(&rc, &worst, 1, MPI_INT, MPI_MAX, PETSC_COMM_WORLD);
  return worst;
}
