// Solver paths of the mechanical stage (issue 8): the bond-preconditioned CG (pcg_bond)
// gives the direct solver's answer on a small cracked 3D correspondence block, with bonds
// breaking (the preconditioner is rebuilt on the new bonds), both on the assembled tangent
// and matrix-free (solver.factorization.matrix_free, the default: CG multiplies by
// directional differences of the residual and no tangent is ever assembled); and the flow
// stage's conductance preconditioner gives the factorized flow tangent's answer.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "simulation/model_builder.hpp"
#include "simulation/resources.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

std::string block_scene(const std::string& linear, bool matrix_free, double radius = 1.75) {
  std::ostringstream os;
  os << "ppm: 1\ndimension: 3\ngeometry:\n"
     << "  domain: {box: {min: [0, 0, 0], max: [0.008, 0.008, 0.008]}}\n"
     << "  spacing: 0.001\n  horizon_ratio: 3\n"
     << "  cracks:\n    - {polygon: [[-1, 0.004, -1], [0.004, 0.004, -1], [0.004, 0.004, 1], "
        "[-1, 0.004, 1]]}\n"
     << "  sets:\n    bottom: {box: {min: [-1, -1, -1], max: [1, 0.0011, 1]}}\n"
     << "    top: {box: {min: [-1, 0.0069, -1], max: [1, 1, 1]}}\n"
     << "materials:\n  rock:\n    model: correspondence_elastic\n    bulk_modulus: 1.0e9\n"
     << "    shear_modulus: 0.6e9\n    fracture: {energy_release_rate: 2.0}\n"
     << "boundary_conditions:\n"
     << "  - {set: bottom, displacement: {x: 0, y: 0, z: 0}}\n"
     << "  - {set: top, displacement: {x: 0, y: '4.0e-6*t', z: 0}}\n"
     << "time: {end: 3, step: 1}\n"
     << "solver: {newton: {rtol: 1.0e-10}, linear: " << linear
     << ", linear_rtol: 1.0e-12, pcg_bond_radius: " << radius
     << ", factorization: {matrix_free: " << (matrix_free ? "true" : "false") << "}}\n";
  return os.str();
}

TEST(SolverPaths, BondPreconditionedCgMatchesCholmodWithBreakage) {
  struct Run {
    std::vector<double> u;
    Index broken = 0;
    long tangents = 0;
  };
  auto run = [](const char* linear, bool matrix_free, double radius = 1.75) {
    const auto scene = io::parse_scene_text(block_scene(linear, matrix_free, radius), "block.yaml");
    const auto model = build_model(scene);
    Simulation sim(scene, model);
    const auto summary = sim.run({});
    EXPECT_EQ(summary.steps, 3);
    const auto u = sim.displacement();
    return Run{std::vector<double>(u.begin(), u.end()), sim.broken_bond_count(),
               summary.mechanics_times.jacobians};
  };
  // The default preconditioner (the 26-neighbour stencil, pcg_bond_radius 1.75) and the
  // whole delta stencil (3).
  const Run direct = run("cholmod", true), pcg = run("pcg_bond", false),
            free = run("pcg_bond", true), full = run("pcg_bond", true, 3.0);
  EXPECT_GT(direct.broken, 0);
  EXPECT_GT(pcg.tangents, 0);
  EXPECT_EQ(free.tangents, 0) << "matrix-free pcg_bond assembles no tangent";
  for (const Run* r : {&pcg, &free, &full}) {
    ASSERT_EQ(direct.u.size(), r->u.size());
    double diff = 0.0, scale = 0.0;
    for (std::size_t i = 0; i < direct.u.size(); ++i) {
      diff = std::max(diff, std::abs(direct.u[i] - r->u[i]));
      scale = std::max(scale, std::abs(direct.u[i]));
    }
    const char* what = r == &pcg    ? "pcg_bond"
                       : r == &free ? "pcg_bond matrix-free"
                                    : "pcg_bond matrix-free, delta stencil";
    std::cout << "broken bonds: " << direct.broken << " (cholmod), " << r->broken << " (" << what
              << "); max |u - u_direct| / max |u| = " << diff / scale << "\n";
    EXPECT_EQ(direct.broken, r->broken) << what;
    EXPECT_LT(diff, 1e-8 * scale) << what;
  }
}

// The flow stage's 3D preconditioner (solver.flow_linear: conductance, the 3D default):
// GMRES on the exact tangent product preconditioned by the short-bond conductance matrix
// gives what the factorized 2 delta tangent (umfpack) gives, on an unsaturated cracked
// block with fracture flow (the pre-cut crack's points are fracture unknowns from the
// start, so the coupled rows are exercised), a drained top and bonds breaking; water
// balanced in every step. Also 2D with conductance chosen explicitly.
std::string wet_scene(int dim, const std::string& flow_linear) {
  std::ostringstream os;
  os << "ppm: 1\ndimension: " << dim << "\ngeometry:\n";
  if (dim == 3) {
    os << "  domain: {box: {min: [0, 0, 0], max: [0.008, 0.008, 0.006]}}\n"
       << "  spacing: 0.001\n  horizon_ratio: 3\n"
       << "  cracks:\n    - {polygon: [[-1, 0.004, -1], [0.004, 0.004, -1], [0.004, 0.004, 1], "
          "[-1, 0.004, 1]]}\n"
       << "  sets:\n    bottom: {box: {min: [-1, -1, -1], max: [1, 0.0011, 1]}}\n"
       << "    top: {box: {min: [-1, 0.0069, -1], max: [1, 1, 1]}}\n";
  } else {
    os << "  domain: {box: {min: [0, 0], max: [0.016, 0.016]}}\n"
       << "  spacing: 0.001\n  horizon_ratio: 3\n"
       << "  cracks:\n    - {polyline: [[-0.001, 0.008], [0.006, 0.008]]}\n"
       << "  sets:\n    bottom: {box: {min: [-1, -1], max: [1, 0.0011]}}\n"
       << "    top: {box: {min: [-1, 0.0149], max: [1, 1]}}\n";
  }
  const std::string zero = dim == 3 ? "x: 0, y: 0, z: 0" : "x: 0, y: 0";
  const std::string pull = dim == 3 ? "x: 0, y: '1.5e-6*t', z: 0" : "x: 0, y: '1.5e-6*t'";
  os << "materials:\n  soil:\n    model: correspondence_elastic\n    bulk_modulus: 1.0e9\n"
     << "    shear_modulus: 0.6e9\n    solid_density: 2000\n    porosity: 0.25\n"
     << "    fracture: {energy_release_rate: 2.0}\n"
     << "    fluid: {density: 1000, viscosity: 1.0e-3, permeability: 1.0e-14, bulk_modulus: "
        "2.2e9, retention: {model: van_genuchten, n: 1.8, air_entry: 5.0e4}}\n"
     << "physics: {fluid: unsaturated, fracture_flow: true}\n"
     << "initial: {suction: 2.0e4, zero_total_stress: true}\n"
     << "boundary_conditions:\n"
     << "  - {set: bottom, displacement: {" << zero << "}}\n"
     << "  - {set: top, displacement: {" << pull << "}}\n"
     << "  - {set: top, pressure: 0}\n"
     << "time: {end: 4, step: 1}\n"
     << "solver: {newton: {rtol: 1.0e-10}, flow_linear: " << flow_linear << "}\n";
  return os.str();
}

TEST(SolverPaths, FlowConductancePreconditionerMatchesTheFactorizedTangent) {
  struct Run {
    std::vector<double> p;
    Index broken = 0, fracture = 0;
    long flow_tangents = 0;
    double balance = 0.0;
  };
  auto run = [](int dim, const char* flow_linear) {
    const auto scene = io::parse_scene_text(wet_scene(dim, flow_linear), "wet.yaml");
    const auto model = build_model(scene);
    Simulation sim(scene, model);
    Run r;
    r.fracture = sim.fracture_pressure_unknowns();
    for (int k = 1; k <= 4; ++k) {
      std::string why;
      EXPECT_TRUE(sim.advance(1.0, &why)) << why;
      r.balance = std::max(r.balance, std::abs(sim.water_balance_error()));
    }
    const auto p = sim.pressure();
    r.p.assign(p.begin(), p.end());
    r.broken = sim.broken_bond_count();
    return r;
  };
  for (const int dim : {3, 2}) {
    const Run lu = run(dim, "umfpack"), cond = run(dim, dim == 3 ? "auto" : "conductance");
    EXPECT_GT(lu.fracture, 0) << dim << "D";
    EXPECT_EQ(lu.broken, cond.broken) << dim << "D";
    if (dim == 3) {
      EXPECT_GT(lu.broken, 0) << "bonds break in the 3D block";
    }
    ASSERT_EQ(lu.p.size(), cond.p.size());
    double diff = 0.0, scale = 0.0;
    for (std::size_t i = 0; i < lu.p.size(); ++i) {
      diff = std::max(diff, std::abs(lu.p[i] - cond.p[i]));
      scale = std::max(scale, std::abs(lu.p[i]));
    }
    std::cout << dim << "D: broken " << lu.broken << ", fracture unknowns " << lu.fracture
              << ", max |p - p_umfpack| / max |p| = " << diff / scale << ", water balance "
              << lu.balance << " / " << cond.balance << "\n";
    EXPECT_GT(scale, 1e3);
    EXPECT_LT(diff, 1e-7 * scale) << dim << "D";
    EXPECT_LT(cond.balance, 1e-8) << dim << "D";
  }
}

// The memory estimate follows the solver: matrix-free pcg_bond holds no 2 delta tangent
// and factors the bond stiffness of the 26-neighbour stencil, so a 3D block of 10^6 points
// at m = 3 needs a fraction of what CHOLMOD on the assembled tangent would.
TEST(SolverPaths, MemoryEstimateFollowsTheSolver) {
  auto estimate = [](const char* linear, bool matrix_free) {
    return estimate_memory(io::parse_scene_text(block_scene(linear, matrix_free), "block.yaml"),
                           1000000);
  };
  const auto direct = estimate("cholmod", true), pcg = estimate("pcg_bond", false),
             free = estimate("pcg_bond", true);
  EXPECT_EQ(direct.family_bytes, free.family_bytes);
  EXPECT_GT(direct.tangent_nonzeros, 20 * free.tangent_nonzeros / 4);  // 2 delta vs delta
  EXPECT_LT(pcg.factor_bytes, direct.factor_bytes / 5.0);
  EXPECT_EQ(pcg.factor_bytes, free.factor_bytes);
  EXPECT_LT(free.tangent_bytes, pcg.tangent_bytes / 5.0);
  EXPECT_LT(free.total_bytes(), direct.total_bytes() / 5.0);
  EXPECT_FALSE(direct.pcg_bond);
  EXPECT_TRUE(free.pcg_bond);
  // auto: CHOLMOD while the direct estimate fits in half the machine (a 1,000-point block
  // on any machine), pcg_bond beyond (10^6 points at m = 3 need terabytes with CHOLMOD).
  const auto small = io::parse_scene_text(block_scene("auto", true), "block.yaml");
  EXPECT_FALSE(uses_pcg_bond(small, 1000));
  EXPECT_TRUE(uses_pcg_bond(small, 1000000));
  EXPECT_EQ(estimate_memory(small, 1000000).total_bytes(), free.total_bytes());
  EXPECT_TRUE(estimate_memory(small, 1000000).describe().find("pcg_bond") != std::string::npos);
  EXPECT_EQ(direct.flow_bytes, 0.0) << "a dry scene has no flow stage";
  // The flow stage: in 3D (auto = conductance) its short-bond matrix and factor instead of
  // the 2 delta tangent's; the line says which.
  const auto wet3 = io::parse_scene_text(wet_scene(3, "auto"), "wet.yaml");
  const auto lu3 = io::parse_scene_text(wet_scene(3, "umfpack"), "wet.yaml");
  EXPECT_TRUE(uses_flow_conductance(wet3));
  EXPECT_FALSE(uses_flow_conductance(lu3));
  EXPECT_FALSE(uses_flow_conductance(io::parse_scene_text(wet_scene(2, "auto"), "wet.yaml")));
  const auto ew = estimate_memory(wet3, 100000), el = estimate_memory(lu3, 100000);
  EXPECT_GT(ew.flow_bytes, 0.0);
  EXPECT_LT(ew.flow_bytes, el.flow_bytes / 4.0);
  EXPECT_EQ(ew.total_bytes() - ew.flow_bytes, el.total_bytes() - el.flow_bytes);
  EXPECT_NE(ew.describe().find("(flow: conductance)"), std::string::npos) << ew.describe();
  EXPECT_NE(el.describe().find(" + flow "), std::string::npos) << el.describe();
}

}  // namespace
}  // namespace ppm::simulation
