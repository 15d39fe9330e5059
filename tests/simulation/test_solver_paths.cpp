// Solver paths of the mechanical stage (issue 8): the bond-preconditioned CG (pcg_bond)
// gives the direct solver's answer on a small cracked 3D correspondence block, with bonds
// breaking (the preconditioner is rebuilt on the new bonds).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

std::string block_scene(const std::string& linear) {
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
     << "solver: {newton: {rtol: 1.0e-10}, linear: " << linear << ", linear_rtol: 1.0e-12}\n";
  return os.str();
}

TEST(SolverPaths, BondPreconditionedCgMatchesCholmodWithBreakage) {
  std::vector<double> u_direct, u_pcg;
  Index broken_direct = 0, broken_pcg = 0;
  for (const char* linear : {"cholmod", "pcg_bond"}) {
    const auto scene = io::parse_scene_text(block_scene(linear), "block.yaml");
    const auto model = build_model(scene);
    Simulation sim(scene, model);
    const auto summary = sim.run({});
    EXPECT_EQ(summary.steps, 3);
    const auto u = sim.displacement();
    (std::string(linear) == "cholmod" ? u_direct : u_pcg).assign(u.begin(), u.end());
    (std::string(linear) == "cholmod" ? broken_direct : broken_pcg) = sim.broken_bond_count();
  }
  ASSERT_EQ(u_direct.size(), u_pcg.size());
  double diff = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < u_direct.size(); ++i) {
    diff = std::max(diff, std::abs(u_direct[i] - u_pcg[i]));
    scale = std::max(scale, std::abs(u_direct[i]));
  }
  std::cout << "broken bonds: " << broken_direct << " (cholmod), " << broken_pcg
            << " (pcg_bond); max |u_pcg - u_direct| / max |u| = " << diff / scale << "\n";
  EXPECT_GT(broken_direct, 0);
  EXPECT_EQ(broken_direct, broken_pcg);
  EXPECT_LT(diff, 1e-8 * scale);
}

}  // namespace
}  // namespace ppm::simulation
