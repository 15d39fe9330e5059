// Unsaturated infiltration on a rigid skeleton (issue 4): a 1D column (periodic in x) with
// the Gardner model, gravity on, the water table (p = rho_w g (-y)) held on a layer below
// y = 0 and the surface flux imposed through a layer of thickness delta above y = L. From
// the discrete steady state for q_A the flux switches to q_B at t = 0; the relative
// permeability K* = k_r = S_e is compared with Srivastava & Yeh (1991) at t* = 0.5, 2, 5
// (oracles.md: L* = 10, q_A* = 0.1, q_B* = 0.9, alpha delta = 0.03).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <numbers>
#include <sstream>
#include <vector>

#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

constexpr double kAlpha = 1.0;   // Gardner alpha [1/m] (pressure-head form)
constexpr double kLstar = 10.0;  // alpha L
constexpr double kQa = 0.1, kQb = 0.9;
constexpr double kKs = 1.0e-6;  // saturated hydraulic conductivity [m/s]
constexpr double kPhi = 0.4;    // theta_s - theta_r with S_res = 0, S_sat = 1
constexpr double kRho = 1000.0, kG = 9.81, kMu = 1.0e-3;

/// The roots of tan(lambda L*) + 2 lambda = 0, one in each ((k - 1/2) pi, k pi) / L*.
std::vector<double> eigenvalues(int count) {
  std::vector<double> out;
  for (int k = 1; k <= count; ++k) {
    double lo = (k - 0.5) * std::numbers::pi / kLstar + 1e-12, hi = k * std::numbers::pi / kLstar;
    auto f = [](double l) { return std::tan(l * kLstar) + 2.0 * l; };
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      (f(mid) > 0.0 ? hi : lo) = mid;  // f runs from -inf to 2 l > 0 on the interval
    }
    out.push_back(0.5 * (lo + hi));
  }
  return out;
}

double k_star(double zs, double ts, const std::vector<double>& lambda) {
  double sum = 0.0;
  for (double l : lambda)
    sum += std::sin(l * zs) * std::sin(l * kLstar) * std::exp(-l * l * ts) /
           (1.0 + kLstar / 2.0 + 2.0 * l * l * kLstar);
  return kQb - (kQb - 1.0) * std::exp(-zs) -
         4.0 * (kQb - kQa) * std::exp((kLstar - zs) / 2.0) * std::exp(-ts / 4.0) * sum;
}

TEST(Infiltration, GardnerColumnMatchesSrivastavaYeh) {
  const auto lambda = eigenvalues(400);
  // The oracle's sample values (oracles.md) check the series itself.
  EXPECT_NEAR(k_star(kLstar, 0.5, lambda), 0.56462, 2e-5);
  EXPECT_NEAR(k_star(kLstar, 2.0, lambda), 0.77950, 2e-5);
  EXPECT_NEAR(k_star(kLstar, 5.0, lambda), 0.87043, 2e-5);

  const double L = kLstar / kAlpha, d = 0.01, delta = 3 * d;  // alpha delta = 0.03
  const double k = kKs * kMu / (kRho * kG), alpha_p = kAlpha / (kRho * kG);
  const double t_scale = kPhi / (kAlpha * kKs);  // t = t* t_scale
  // Fluxes enter through the top layer (thickness delta): source per layer volume.
  const double src_a = kRho * kQa * kKs / delta, src_b = kRho * kQb * kKs / delta;
  // Steady state for q_A up to t_switch; sources are evaluated at the end of a step, so
  // the switch sits just after t_switch (the first transient step sees q_B).
  const double t_switch = 200.0 * t_scale;
  std::ostringstream os;
  os.precision(17);
  os << "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, " << -delta << "], max: ["
     << 7 * d << ", " << L + delta << "]}}\n  spacing: " << d
     << "\n  horizon_ratio: 3\n  periodic: [x]\n  sets:\n"
     << "    table: {box: {min: [-1, -1], max: [1, 0]}}\n"
     << "    top: {box: {min: [-1, " << L << "], max: [1, " << 2 * L << "]}}\n"
     << "materials:\n  soil:\n    model: correspondence_elastic\n    bulk_modulus: 1.0e7\n"
     << "    shear_modulus: 0.6e7\n    porosity: " << kPhi << "\n    fluid: {permeability: " << k
     << ", retention: {model: gardner, alpha: " << alpha_p << "}}\n"
     << "physics: {fluid: unsaturated, rigid_skeleton: true, gravity: [0, " << -kG << "]}\n"
     << "boundary_conditions:\n"
     << "  - {set: table, pressure: '" << -kRho * kG << " * y'}\n"
     << "  - {set: top, water_flux: '" << src_a << " + " << src_b - src_a << " * step(t - "
     << t_switch + 1e-6 * t_scale << ")'}\n"
     << "time: {end: " << t_switch + 5.0 * t_scale << ", step: " << 0.02 * t_scale << "}\n"
     << "solver: {newton: {rtol: 1.0e-8, max_iterations: 40}}\n";
  const auto scene = io::parse_scene_text(os.str(), "infiltration.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  EXPECT_EQ(sim.layout().displacement_unknowns, 0);
  EXPECT_EQ(sim.layout().pressure_unknowns, model.points.size());

  // Steady state for q_A: backward-Euler steps growing to 10 t_scale (L-stable).
  double dt = 0.01 * t_scale;
  while (sim.time() < t_switch - 1e-6 * t_scale) {
    dt = std::min({dt * 2.0, 10.0 * t_scale, t_switch - sim.time()});
    std::string why;
    ASSERT_TRUE(sim.advance(dt, &why)) << why;
  }
  auto worst_error = [&](double ts) {
    const auto s = sim.saturation();
    double worst = 0.0;
    for (Index i = 0; i < model.points.size(); ++i) {
      const double y = model.points.coords(i)[1];
      if (y < 0.0 || y > L) continue;  // the table and flux layers
      worst = std::max(worst, std::abs(s[i] - k_star(kAlpha * y, ts, lambda)));
    }
    return worst;
  };
  // The discrete steady state against K*_A(z*) = q_A* - (q_A* - 1) e^{-z*}.
  {
    const auto s = sim.saturation();
    double worst = 0.0;
    for (Index i = 0; i < model.points.size(); ++i) {
      const double y = model.points.coords(i)[1];
      if (y < 0.0 || y > L) continue;
      worst = std::max(worst, std::abs(s[i] - (kQa - (kQa - 1.0) * std::exp(-kAlpha * y))));
    }
    std::cout << "steady state for q_A: max |K* - K*_A| = " << worst << "\n";

    EXPECT_LT(worst, 0.01);
  }
  // Transient: steps growing from 0.005 to 0.05 t_scale.
  for (double ts : {0.5, 2.0, 5.0}) {
    while (sim.time() < t_switch + ts * t_scale - 1e-9 * t_scale) {
      const double tau = (sim.time() - t_switch) / t_scale;
      const double step = std::min(tau < 0.2 ? 0.005 : tau < 1.0 ? 0.02 : 0.05, ts - tau) * t_scale;
      std::string why;
      ASSERT_TRUE(sim.advance(step, &why)) << why;
      EXPECT_LT(std::abs(sim.water_balance_error()), 1e-8);
    }
    const double e = worst_error(ts);
    std::cout << "t* = " << ts << ": max |K* - K*_exact| over the column = " << e << "\n";
    EXPECT_LT(e, 0.02);
  }
}

}  // namespace
}  // namespace ppm::simulation
