// The zero-total-stress initial state (design §6.3, issue 4): an intact free body whose
// initial effective stress is derived from its suction, sigma'_0 = -S(s_0) s_0, carries no
// net force bond by bond, so it stays at rest (rigid-body modes pinned by a small set at the
// centre). With a pre-cut crack the effective force vanishes on the cut bonds while the
// water force stays on them (design §6.1): the faces are then unbalanced, and the test
// records what that does.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <sstream>

#include "core/error.hpp"
#include "io/scene.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

std::string free_body(bool cracked, const std::string& water_force = "consistent") {
  std::ostringstream os;
  os << "ppm: 1\ndimension: 2\ngeometry:\n"
     << "  domain: {box: {min: [0, 0], max: [0.02, 0.02]}}\n  spacing: 0.001\n"
     << "  horizon_ratio: 3\n";
  if (cracked) os << "  cracks:\n    - {polyline: [[-0.001, 0.01], [0.008, 0.01]]}\n";
  os << "  sets:\n    pin: {box: {min: [0.0139, 0.0139], max: [0.0161, 0.0161]}}\n"
     << "materials:\n  soil:\n    model: correspondence_elastic\n    bulk_modulus: 1.0e7\n"
     << "    shear_modulus: 0.6e7\n    porosity: 0.4\n"
     << "    fluid: {permeability: 1.0e-15, retention: {model: van_genuchten, n: 1.8, "
        "air_entry: 1.0e4}}\n"
     << "physics: {fluid: unsaturated, inertia: false, water_force: " << water_force << "}\n"
     << "initial: {suction: 2.0e4, zero_total_stress: true}\n"
     << "boundary_conditions:\n  - {set: pin, displacement: {x: 0, y: 0}}\n"
     << "time: {end: 100, step: 1}\n";
  return os.str();
}

struct Motion {
  double max_u = 0.0, max_dp = 0.0, u_near_crack = 0.0, u_far = 0.0;
};

Motion run_free_body(bool cracked, const std::string& water_force = "consistent") {
  const auto scene = io::parse_scene_text(free_body(cracked, water_force), "free_body.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  const double p0 = sim.pressure()[0];
  Motion m;
  for (int k = 0; k < 100; ++k) {
    std::string why;
    EXPECT_TRUE(sim.advance(1.0, &why)) << why;
  }
  const auto u = sim.displacement();
  const auto p = sim.pressure();
  for (Index i = 0; i < model.points.size(); ++i) {
    const double* x = model.points.coords(i);
    const double ui = std::hypot(u[2 * i], u[2 * i + 1]);
    m.max_u = std::max(m.max_u, ui);
    m.max_dp = std::max(m.max_dp, std::abs(p[i] - p0));
    // Within 2 delta of the crack (x < 0.008 + 0.006, |y - 0.01| < 0.006), or beyond.
    if (x[0] < 0.014 && std::abs(x[1] - 0.01) < 0.006)
      m.u_near_crack = std::max(m.u_near_crack, ui);
    else if (x[0] > 0.014 || std::abs(x[1] - 0.01) > 0.008)
      m.u_far = std::max(m.u_far, ui);
  }
  return m;
}

TEST(InitialState, IntactZeroTotalStressBodyStaysAtRestFor100Steps) {
  const Motion m = run_free_body(false);
  std::cout << "intact: max |u| = " << m.max_u << " m, max |p - p0| = " << m.max_dp << " Pa\n";
  EXPECT_LT(m.max_u, 1e-12 * 0.001);  // round-off of a 1 mm lattice
  EXPECT_LT(m.max_dp, 1e-9 * 2.0e4);
}

// physics.water_force: paper — (46)'s sign: the water force adds to the effective stress
// instead of cancelling it, so the free body carries twice the initial effective stress
// on its surfaces and contracts, by about 2 S s_0 / K x L/2.
TEST(InitialState, PaperWaterForceSignsMoveTheZeroTotalStressBody) {
  const Motion m = run_free_body(false, "paper");
  std::cout << "intact, the paper's water force: max |u| = " << m.max_u
            << " m, max |p - p0| = " << m.max_dp << " Pa\n";
  EXPECT_GT(m.max_u, 1e-5);
  EXPECT_LT(m.max_u, 3.0 * 2.0 * 2.0e4 / 1.0e7 * 0.01);
  // The scene check: the paper's form is small strain only.
  std::string neo = free_body(false, "paper");
  neo.replace(neo.find("    porosity: 0.4"), 0, "    strain: neo_hookean\n");
  EXPECT_THROW(io::parse_scene_text(neo, "free_body.yaml"), InputError);
}

// With the pre-cut crack the model does NOT stay at rest: the cut bonds lose their
// (compressive, -S s_0) effective force while keeping the water force, so the crack faces
// are no longer balanced and the two halves move about the pin. Measured (edge crack 9 mm in
// a 20 mm plate, s_0 = 20 kPa, K = 1e7 Pa): max |u| = 5.9e-5 m (0.06 d; largest at the far
// corners, i.e. a rotation of the halves about the pin, not a local closure), max |p - p0| =
// 271 Pa through the volume change. Asserted: it moves, stays bounded by the strain scale
// s_0/K (2e-3 x 20 mm = 4e-5 m, within a factor 3), and the pressure change stays small.
TEST(InitialState, PrecutCrackUnderSuctionMovesBoundedly) {
  const Motion m = run_free_body(true);
  std::cout << "cracked: max |u| = " << m.max_u << " m (near the crack " << m.u_near_crack
            << ", far " << m.u_far << "), max |p - p0| = " << m.max_dp << " Pa\n";
  EXPECT_GT(m.max_u, 1e-5);
  EXPECT_LT(m.max_u, 3.0 * 2.0e4 / 1.0e7 * 0.02);
  EXPECT_LT(m.max_dp, 0.05 * 2.0e4);
}

// The weight of an unsaturated soil is its mixture density (2), (92): rho_s (1 - phi) +
// rho_w S_r phi. The internal forces are pairwise, so the reaction of the held base of a
// block under gravity equals the total weight exactly, which must include the pore water
// at the state of t_n (S from the initial suction here).
TEST(InitialState, BaseReactionUnderGravityIsTheMixtureWeight) {
  std::ostringstream os;
  os << "ppm: 1\ndimension: 2\ngeometry:\n"
     << "  domain: {box: {min: [0, 0], max: [0.02, 0.03]}}\n  spacing: 0.001\n"
     << "  horizon_ratio: 3\n"
     << "  sets:\n    base: {box: {min: [-1, -1], max: [1, 0.00101]}}\n"
     << "materials:\n  soil:\n    model: correspondence_elastic\n    bulk_modulus: 1.0e7\n"
     << "    shear_modulus: 0.6e7\n    solid_density: 2650\n    porosity: 0.4\n"
     << "    fluid: {density: 1000, permeability: 1.0e-15, retention: {model: van_genuchten, "
        "n: 1.8, air_entry: 1.0e4}}\n"
     << "physics: {fluid: unsaturated, gravity: [0, -9.81]}\n"
     << "initial: {suction: 2.0e4, zero_total_stress: true}\n"
     << "boundary_conditions:\n  - {set: base, displacement: {x: 0, y: 0}}\n"
     << "time: {end: 1, step: 1}\nsolver: {newton: {rtol: 1.0e-10}}\n";
  const auto scene = io::parse_scene_text(os.str(), "weight.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  const auto s0 = sim.saturation();
  std::string why;
  ASSERT_TRUE(sim.advance(1.0, &why)) << why;
  double mixture = 0.0, dry = 0.0;
  for (Index i = 0; i < model.points.size(); ++i) {
    const double v = model.points.volume[i];
    dry += 2650.0 * 0.6 * v * 9.81;
    mixture += (2650.0 * 0.6 + 1000.0 * s0[i] * 0.4) * v * 9.81;
  }
  const auto r = sim.reaction("base");
  std::cout << "base reaction " << r[1] << " N/m, mixture weight " << mixture << ", dry " << dry
            << " (S_0 = " << s0[0] << ")\n";
  EXPECT_GT(s0[0], 0.5);
  EXPECT_LT(s0[0], 0.999);
  EXPECT_NEAR(r[1], mixture, 1e-7 * mixture);
  EXPECT_NEAR(r[0], 0.0, 1e-7 * mixture);
}

}  // namespace
}  // namespace ppm::simulation
