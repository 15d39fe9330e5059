// physics.volume_rate (design §6.4): the volume-coupling rate of the undrained predictor
// (71) and the flow stage (84), (99). With the pressure's beta3 rule an undrained step
// satisfies phi (C + S/K_w) dp + S d eps_v = 0 exactly, so a block compressed at a constant
// rate with no drainage gains the same pressure every step; with the Newmark velocity (64)
// (the paper's literal form) the first step sees 2 beta2 beta3 / beta1 times its volume
// change and the pressure oscillates about the exact line even without flow.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "io/scene.hpp"
#include "physics/flow.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

constexpr double kRate = 1.0e-6;  // compression rate [1/s]
constexpr double kPorosity = 0.3, kWater = 2.2e9;

/// A saturated column 10 x 20 mm (d = 1 mm), periodic in x, under uniaxial compression at
/// kRate (the bottom and top layers move with the affine field u_y = -kRate y t), nearly
/// impermeable (k = 1e-22 m^2): undrained. Returns p / (the exact undrained increment of one
/// step) at every point after each of `steps` steps.
std::vector<std::vector<double>> compress(const std::string& rule, double beta1, double beta2,
                                          int steps) {
  const std::string u = "\"-" + std::to_string(kRate) + "*y*t\"";
  const std::string yaml = R"(ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.01, 0.019]}}
  spacing: 0.001
  horizon_ratio: 3
  periodic: [x]
  sets:
    bottom: {box: {min: [-1, -1], max: [1, 0.0061]}}
    top: {box: {min: [-1, 0.0129], max: [1, 1]}}
materials:
  soil:
    bulk_modulus: 1.0e9
    shear_modulus: 0.6e9
    porosity: 0.3
    fluid: {permeability: 1.0e-22}
physics: {fluid: saturated, volume_rate: )" +
                           rule +
                           R"(}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: )" +
                           u + R"(}}
  - {set: top, displacement: {x: 0, y: )" +
                           u + R"(}}
time: {end: 10, step: 1, newmark: {beta1: )" +
                           std::to_string(beta1) + ", beta2: " + std::to_string(beta2) +
                           R"(}}
solver: {newton: {rtol: 1.0e-9}}
)";
  const auto scene = io::parse_scene_text(yaml, "volume_rate.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  const double dp = kRate * 1.0 / (kPorosity / kWater);  // S d eps_v / (phi S / K_w), S = 1
  std::vector<std::vector<double>> out;
  for (int k = 0; k < steps; ++k) {
    std::string why;
    EXPECT_TRUE(sim.advance(1.0, &why)) << rule << ": " << why;
    const auto p = sim.pressure();
    std::vector<double> r(p.begin(), p.end());
    for (double& v : r) v /= dp;
    out.push_back(r);
  }
  return out;
}

/// The flow stage's discrete answer, step by step (p / dp): with S = 1 its storage
/// A_n [m(p) - m(p_n)] + m(p) e = 0, m = 1 + p/K_w, A_n = phi_0 + eps_v,n, e = dt vdot_n+1
/// (the beta3 rule: e = d eps_v; Newmark: (64)) gives p = (A_n p_n - e K_w) / (A_n + e).
std::vector<double> discrete(bool newmark, double beta1, double beta2, int steps) {
  const double de = -kRate, dt = 1.0, dp = kRate / (kPorosity / kWater);
  double p = 0.0, eps = 0.0, v = 0.0, a = 0.0;
  std::vector<double> out;
  for (int k = 0; k < steps; ++k) {
    double e = de;
    if (newmark) {
      const double v1 = physics::newmark_rate(de, dt, beta1, beta2, v, a);
      a = physics::newmark_acceleration(de, dt, beta1, v, a);
      v = v1;
      e = dt * v;
    }
    const double an = kPorosity + eps;
    p = (an * p - e * kWater) / (an + e);
    eps += de;
    out.push_back(p / dp);
  }
  return out;
}

double worst(const std::vector<std::vector<double>>& run, const std::vector<double>& expected) {
  double err = 0.0;
  for (std::size_t k = 0; k < run.size(); ++k)
    for (double v : run[k]) err = std::max(err, std::abs(v - expected[k]) / expected[k]);
  return err;
}

TEST(VolumeRate, Beta3RuleIsExactAndNewmarkOscillates) {
  // beta3 rule (default): p_k = k dp (to the porosity change and p/K_w, 2e-5 per step),
  // exactly the flow stage's discrete answer.
  const auto beta3 = compress("beta3", 0.6, 0.6, 6);
  const auto exact = discrete(false, 0.6, 0.6, 6);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(exact[k], k + 1, 2e-4 * (k + 1));
  const double e3 = worst(beta3, exact);
  std::cout << "beta3 rule: max relative deviation from the discrete answer " << e3
            << "; p_6 / dp = " << beta3[5][0] << "\n";
  EXPECT_LT(e3, 1e-8);
  // Newmark (64) with beta1 = beta2: vdot_n+1 = 2 d eps/dt - vdot_n alternates between 2 and
  // 0 times the rate, so p / dp = 2, 2, 4, 4, 6, 6 (the first step 2 beta2 beta3 / beta1 = 2x).
  const auto newmark = compress("paper", 0.6, 0.6, 6);
  const auto saw = discrete(true, 0.6, 0.6, 6);
  const double sawtooth[6] = {2, 2, 4, 4, 6, 6};
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(saw[k], sawtooth[k], 2e-4 * sawtooth[k]);
  const double enm = worst(newmark, saw);
  std::cout << "Newmark rule (0.6, 0.6): p / dp =";
  for (const auto& pk : newmark) std::cout << " " << pk[0];
  std::cout << "; max relative deviation from the discrete answer " << enm << "\n";
  EXPECT_LT(enm, 1e-8);
  // beta1 = 0.8, beta2 = 0.6: the first step 2 beta2 / beta1 = 1.5 times the exact increment.
  const auto other = compress("paper", 0.8, 0.6, 1);
  EXPECT_LT(worst(other, discrete(true, 0.8, 0.6, 1)), 1e-8);
  EXPECT_NEAR(other[0][0], 1.5, 1e-4);
}

TEST(VolumeRate, PaperRuleIsRefusedWithTheFixedStressSplit) {
  const std::string yaml = R"(ppm: 1
dimension: 2
geometry: {domain: {box: {min: [0, 0], max: [0.01, 0.01]}}, spacing: 0.001}
materials:
  soil: {bulk_modulus: 1.0e9, shear_modulus: 0.6e9, porosity: 0.3, fluid: {permeability: 1.0e-15}}
physics: {fluid: saturated, split: fixed_stress, volume_rate: paper}
)";
  try {
    io::parse_scene_text(yaml, "fixed_stress.yaml");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("physics.volume_rate"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ppm::simulation
